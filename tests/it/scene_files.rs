//! The scene loader against the shipped scenes, the malformed files in `tests/bad_scenes/`, and
//! small inline scenes for face splitting, degenerate faces, transforms and OBJ meshes.

use beamseg::scene::{load_scene, parse_scene, Face, Scene, SceneError, SceneErrorKind};
use glam::{DVec2, DVec3};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Root of the crate, where `scenes/` and `tests/` live.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `scenes/*.toml`, sorted.
fn shipped_scenes() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("scenes"))
        .expect("scenes/ exists")
        .map(|e| e.expect("readable dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// Loads a shipped scene by file name, failing the test with the loader's message.
fn shipped(name: &str) -> Scene {
    let path = root().join("scenes").join(name);
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses inline scene text, failing the test with the loader's message.
fn parse_ok(text: &str) -> Scene {
    parse_scene(text, Path::new("inline.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses inline scene text that must be rejected.
fn parse_err(text: &str) -> SceneError {
    match parse_scene(text, Path::new("inline.toml")) {
        Ok(_) => panic!("scene was accepted:\n{text}"),
        Err(e) => e,
    }
}

/// A camera and two materials, to put in front of inline objects.
const PRELUDE: &str = r#"
[camera]
eye = [4.0, 3.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 45.0

[material.red]
type = "diffuse"
color = [0.8, 0.2, 0.2]

[material.silver]
type = "mirror"
ks = 0.9
"#;

/// Checks the invariants every accepted face must satisfy: unit normal, counter-clockwise
/// convex, planar to 1e-9 relative, `d` consistent, nothing NaN.
fn check_face(f: &Face, what: &str) {
    assert!(f.vertices.len() >= 3, "{what}: {} vertices", f.vertices.len());
    let n = f.plane.normal;
    assert!(n.is_finite() && f.plane.d.is_finite(), "{what}: non-finite plane");
    assert!((n.length() - 1.0).abs() < 1e-12, "{what}: normal length {}", n.length());
    let diam =
        f.vertices.iter().flat_map(|a| f.vertices.iter().map(move |b| a.distance(*b))).fold(0.0, f64::max);
    assert!(diam > 0.0, "{what}: zero diameter");
    for v in &f.vertices {
        assert!(v.is_finite(), "{what}: vertex {v}");
        let dist = (n.dot(*v) - f.plane.d).abs();
        assert!(dist <= 1e-9 * diam, "{what}: vertex {v} is {dist} off the plane");
    }
    let m = f.vertices.len();
    for k in 0..m {
        let a = f.vertices[(k + m - 1) % m];
        let b = f.vertices[k];
        let c = f.vertices[(k + 1) % m];
        let turn = (b - a).cross(c - b).dot(n);
        let scale = (b - a).length() * (c - b).length();
        assert!(
            turn > 1e-12 * scale,
            "{what}: vertex {k} is reflex or collinear (turn {turn}, scale {scale})"
        );
    }
    assert!(f.area() > 0.0, "{what}: zero area");
}

#[test]
fn every_shipped_scene_loads_and_is_well_formed() {
    let scenes = shipped_scenes();
    assert!(scenes.len() >= 6, "expected at least 6 scenes, found {scenes:?}");
    for path in scenes {
        let name = path.display().to_string();
        let s = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.faces.is_empty(), "{name}: no faces");
        assert!(s.warnings.is_empty(), "{name}: warnings {:?}", s.warnings);
        for (i, f) in s.faces.iter().enumerate() {
            check_face(f, &format!("{name} face {i}"));
            assert!(f.material < s.materials.len(), "{name} face {i}: material index");
            assert!(f.object < s.objects.len(), "{name} face {i}: object index");
        }
        // Object ranges tile the face list in order.
        let mut next = 0;
        for (oi, o) in s.objects.iter().enumerate() {
            assert_eq!(o.first_face, next, "{name}: object {}", o.name);
            assert!(o.face_count > 0, "{name}: object {} has no faces", o.name);
            for f in &s.faces[o.first_face..o.first_face + o.face_count] {
                assert_eq!(f.object, oi, "{name}: face of object {} points elsewhere", o.name);
            }
            next += o.face_count;
        }
        assert_eq!(next, s.faces.len(), "{name}: object ranges do not cover all faces");
        let v = s.camera.view(4.0 / 3.0);
        assert!(v.right.is_finite() && v.up.is_finite() && v.forward.is_finite(), "{name}: camera frame");
        assert!(s.extent().is_finite() && s.extent() > 0.0, "{name}: extent");
        for m in &s.materials {
            for x in [m.color.x, m.color.y, m.color.z, m.kd, m.ks, m.tint.x, m.tint.y, m.tint.z] {
                assert!((0.0..=1.0).contains(&x), "{name}: material {} out of range", m.name);
            }
        }
    }
}

#[test]
fn shipped_scenes_have_their_advertised_content() {
    let cube = shipped("cube-mirror.toml");
    assert_eq!(cube.faces.len(), 12);
    assert_eq!(cube.mirror_count(), 1);
    assert_eq!(cube.lights.len(), 1);
    assert!(!cube.lights[0].shadows);

    let concave = shipped("concave-mirror.toml");
    let prism = concave.objects.iter().find(|o| o.kind == "prism").expect("a prism");
    let faces = &concave.faces[prism.first_face..prism.first_face + prism.face_count];
    let mut corners = HashSet::new();
    for f in faces {
        for v in &f.vertices {
            corners.insert([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    assert_eq!(corners.len(), 16, "8-vertex base extruded");
    // 8 side walls plus caps that had to be split.
    assert!(faces.len() > 8 + 2, "caps were not split: {} faces", faces.len());
    assert!(faces.iter().all(|f| concave.materials[f.material].is_mirror() || f.plane.normal.y.abs() > 0.99));

    let two = shipped("two-mirrors.toml");
    assert_eq!(two.settings.max_level, 8);
    assert_eq!(two.mirror_count(), 2);
    let (a, b) = (&two.faces[0].plane, &two.faces[1].plane);
    assert!((a.normal + b.normal).length() < 1e-12, "the two mirrors face each other");

    let corner = shipped("corner-reflector.toml");
    assert_eq!(corner.mirror_count(), 3);
    let normals: Vec<DVec3> = corner
        .faces
        .iter()
        .filter(|f| corner.materials[f.material].is_mirror())
        .map(|f| f.plane.normal)
        .collect();
    for i in 0..3 {
        for j in i + 1..3 {
            assert!(normals[i].dot(normals[j]).abs() < 1e-12, "corner mirrors are perpendicular");
        }
    }

    let boxes = shipped("boxes-40.toml");
    assert_eq!(boxes.objects.iter().filter(|o| o.kind == "box").count(), 40);
    let mirror_boxes = boxes
        .objects
        .iter()
        .filter(|o| o.kind == "box" && boxes.materials[boxes.faces[o.first_face].material].is_mirror())
        .count();
    assert_eq!(mirror_boxes, 10);
    assert_eq!(boxes.lights.len(), 2);
    assert!(boxes.lights.iter().all(|l| l.shadows));
    assert_eq!(boxes.settings.max_level, 3);
    // Materials keep file order (the TOML table itself is sorted by name: "blue" would come first).
    assert_eq!(boxes.materials[0].name, "floor");

    let diffuse = shipped("diffuse-only.toml");
    assert_eq!(diffuse.mirror_count(), 0);
    assert!(diffuse.lights.iter().any(|l| l.shadows));
}

/// One malformed file and what the loader must say about it.
struct Bad {
    /// File name in `tests/bad_scenes/`.
    file: &'static str,
    /// Expected kind.
    kind: SceneErrorKind,
    /// Whether the TOML has a place to point at.
    located: bool,
    /// Expected element, exactly.
    element: Option<&'static str>,
    /// Text the message must contain.
    mentions: &'static str,
}

const BAD: &[Bad] = &[
    Bad {
        file: "glass-ior-one.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("material \"glass\""),
        mentions: "ior",
    },
    Bad {
        file: "glass-ior-large.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("material \"glass\""),
        mentions: "(1, 10]",
    },
    Bad {
        file: "glass-ior-nan.toml",
        kind: SceneErrorKind::InvalidNumber,
        located: true,
        element: Some("material \"glass\""),
        mentions: "nan",
    },
    Bad {
        file: "glass-open.toml",
        kind: SceneErrorKind::Glass,
        located: true,
        element: Some("object \"pane\""),
        mentions: "closed solid",
    },
    Bad {
        file: "glass-nested.toml",
        kind: SceneErrorKind::Glass,
        located: false,
        element: Some("object \"inner\""),
        mentions: "\"outer\"",
    },
    Bad {
        file: "glass-camera-inside.toml",
        kind: SceneErrorKind::Glass,
        located: false,
        element: Some("object \"block\""),
        mentions: "camera",
    },
    Bad {
        file: "glass-with-kd.toml",
        kind: SceneErrorKind::UnknownKey,
        located: true,
        element: Some("material \"glass\""),
        mentions: "kd",
    },
    Bad { file: "syntax.toml", kind: SceneErrorKind::Syntax, located: true, element: None, mentions: "" },
    Bad {
        file: "unknown-key.toml",
        kind: SceneErrorKind::UnknownKey,
        located: true,
        element: Some("camera.fvo"),
        mentions: "fvo",
    },
    Bad {
        file: "nan.toml",
        kind: SceneErrorKind::InvalidNumber,
        located: true,
        element: Some("light #0"),
        mentions: "nan",
    },
    Bad {
        file: "inf.toml",
        kind: SceneErrorKind::InvalidNumber,
        located: true,
        element: Some("object \"endless\""),
        mentions: "inf",
    },
    Bad {
        file: "ks-out-of-range.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("material \"silver\""),
        mentions: "ks",
    },
    Bad {
        file: "kd-negative.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("material \"red\""),
        mentions: "kd",
    },
    Bad {
        file: "missing-material.toml",
        kind: SceneErrorKind::UnknownMaterial,
        located: true,
        element: Some("object \"cube\""),
        mentions: "gold",
    },
    Bad {
        file: "non-planar.toml",
        kind: SceneErrorKind::NonPlanarFace,
        located: true,
        element: Some("object \"warped\" face 0"),
        mentions: "tolerance",
    },
    Bad {
        file: "empty-scene.toml",
        kind: SceneErrorKind::EmptyScene,
        located: false,
        element: None,
        mentions: "no faces",
    },
    Bad {
        file: "missing-obj.toml",
        kind: SceneErrorKind::ObjFile,
        located: true,
        element: Some("object \"teapot\""),
        mentions: "no-such-teapot.obj",
    },
    Bad {
        file: "broken-obj.toml",
        kind: SceneErrorKind::ObjFile,
        located: true,
        element: Some("object \"broken-mesh\""),
        mentions: "broken.obj",
    },
    Bad {
        file: "bad-fov.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("camera.fov"),
        mentions: "fov",
    },
    Bad {
        file: "zero-up.toml",
        kind: SceneErrorKind::DegenerateCamera,
        located: true,
        element: Some("camera.up"),
        mentions: "zero length",
    },
    Bad {
        file: "up-parallel.toml",
        kind: SceneErrorKind::DegenerateCamera,
        located: true,
        element: Some("camera.up"),
        mentions: "parallel",
    },
    Bad {
        file: "eye-at-look-at.toml",
        kind: SceneErrorKind::DegenerateCamera,
        located: true,
        element: Some("camera.look_at"),
        mentions: "eye",
    },
    Bad {
        file: "max-level-zero.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("render.max_level"),
        mentions: "max_level",
    },
    Bad {
        file: "bad-index.toml",
        kind: SceneErrorKind::BadIndex,
        located: true,
        element: Some("object \"tet\" face 2"),
        mentions: "index 4",
    },
    Bad {
        file: "two-index-face.toml",
        kind: SceneErrorKind::BadIndex,
        located: true,
        element: Some("object \"stub\" face 1"),
        mentions: "at least 3",
    },
    Bad {
        file: "winding.toml",
        kind: SceneErrorKind::WindingInconsistent,
        located: true,
        element: Some("object \"bad-cube\""),
        mentions: "counter-clockwise",
    },
    Bad {
        file: "inside-out.toml",
        kind: SceneErrorKind::WindingInconsistent,
        located: true,
        element: Some("object \"inverted-tet\""),
        mentions: "inward",
    },
    Bad {
        file: "wrong-type.toml",
        kind: SceneErrorKind::InvalidValue,
        located: true,
        element: Some("camera.fov"),
        mentions: "string",
    },
    Bad {
        file: "missing-key.toml",
        kind: SceneErrorKind::MissingKey,
        located: true,
        element: Some("camera"),
        mentions: "eye",
    },
    Bad {
        file: "self-intersecting.toml",
        kind: SceneErrorKind::SelfIntersectingFace,
        located: true,
        element: Some("object \"bow-tie\" face 0"),
        mentions: "simple",
    },
    Bad {
        file: "key-of-other-kind.toml",
        kind: SceneErrorKind::UnknownKey,
        located: true,
        element: Some("object \"cube\""),
        mentions: "vertices",
    },
    Bad {
        file: "zero-scale.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("object \"flat\""),
        mentions: "scale",
    },
    Bad {
        file: "diffuse-with-ks.toml",
        kind: SceneErrorKind::UnknownKey,
        located: true,
        element: Some("material \"red\""),
        mentions: "ks",
    },
    Bad {
        file: "bad-face-label.toml",
        kind: SceneErrorKind::UnknownKey,
        located: true,
        element: Some("object \"cube\""),
        mentions: "top",
    },
    Bad {
        file: "unknown-object-type.toml",
        kind: SceneErrorKind::InvalidValue,
        located: true,
        element: Some("object \"ball\""),
        mentions: "sphere",
    },
    Bad {
        file: "inverted-box.toml",
        kind: SceneErrorKind::OutOfRange,
        located: true,
        element: Some("object \"backwards\""),
        mentions: "min",
    },
    Bad {
        file: "no-camera.toml",
        kind: SceneErrorKind::MissingKey,
        located: false,
        element: None,
        mentions: "camera",
    },
];

#[test]
fn every_bad_scene_is_rejected_with_kind_place_and_element() {
    let dir = root().join("tests").join("bad_scenes");
    let mut listed = HashSet::new();
    for b in BAD {
        listed.insert(b.file);
        let path = dir.join(b.file);
        let err = match load_scene(&path) {
            Ok(_) => panic!("{}: accepted", b.file),
            Err(e) => e,
        };
        let shown = err.to_string();
        assert_eq!(err.kind, b.kind, "{}: {shown}", b.file);
        assert!(err.is(b.kind));
        assert_eq!(err.file, path, "{}: error names another file", b.file);
        if b.located {
            let (line, column) = (err.line.expect("a line"), err.column.expect("a column"));
            assert!(line >= 2 && column >= 1, "{}: {line}:{column}", b.file);
            assert!(shown.starts_with(&format!("{}:{line}:{column}: ", path.display())), "{shown}");
        } else if b.element.is_none() {
            assert!(shown.starts_with(&format!("{}: ", path.display())), "{shown}");
        }
        assert_eq!(err.element.as_deref(), b.element, "{}: {shown}", b.file);
        if let Some(el) = b.element {
            assert!(shown.contains(el), "{}: message does not name {el}: {shown}", b.file);
        }
        assert!(err.message.contains(b.mentions), "{}: {shown}", b.file);
    }
    // Every file in the folder is covered by the table above.
    for entry in std::fs::read_dir(&dir).expect("bad_scenes/ exists") {
        let name = entry.expect("dir entry").file_name().to_string_lossy().into_owned();
        if name.ends_with(".toml") {
            assert!(listed.contains(name.as_str()), "{name} has no expectation in BAD");
        }
    }
}

#[test]
fn errors_point_at_the_offending_value() {
    let path = root().join("tests/bad_scenes/ks-out-of-range.toml");
    let text = std::fs::read_to_string(&path).expect("readable");
    let err = load_scene(&path).expect_err("rejected");
    let line = text.lines().nth(err.line.expect("line") - 1).expect("line exists");
    assert_eq!(&line[err.column.expect("column") - 1..], "1.5");

    let path = root().join("tests/bad_scenes/unknown-key.toml");
    let text = std::fs::read_to_string(&path).expect("readable");
    let err = load_scene(&path).expect_err("rejected");
    let line = text.lines().nth(err.line.expect("line") - 1).expect("line exists");
    assert!(line[err.column.expect("column") - 1..].starts_with("fvo"));
}

#[test]
fn truncated_and_mangled_scenes_never_panic() {
    // Cutting a valid file anywhere and flipping characters must give errors or scenes, not panics.
    for path in shipped_scenes() {
        let text = std::fs::read_to_string(&path).expect("readable");
        let lines: Vec<&str> = text.lines().collect();
        for cut in 0..lines.len() {
            let partial = lines[..cut].join("\n");
            let _ = parse_scene(&partial, &path);
        }
        let bytes = text.as_bytes();
        for (k, swap) in
            [(b'1', b'-'), (b'.', b'e'), (b'0', b'9'), (b'"', b' '), (b']', b',')].iter().enumerate()
        {
            let mangled: Vec<u8> = bytes
                .iter()
                .enumerate()
                .map(|(i, &c)| if c == swap.0 && (i + k) % 7 == 0 { swap.1 } else { c })
                .collect();
            if let Ok(s) = std::str::from_utf8(&mangled) {
                if let Ok(scene) = parse_scene(s, &path) {
                    for f in &scene.faces {
                        check_face(f, &path.display().to_string());
                    }
                }
            }
        }
    }
}

#[test]
fn io_error_names_the_path() {
    let path = root().join("scenes/there-is-no-such-scene.toml");
    let err = load_scene(&path).expect_err("missing file");
    assert_eq!(err.kind, SceneErrorKind::Io);
    assert!(err.to_string().contains("there-is-no-such-scene.toml"));
    assert!(err.line.is_none());
}

/// Sum of face areas.
fn total_area(faces: &[Face]) -> f64 {
    faces.iter().map(Face::area).sum()
}

#[test]
fn concave_quad_is_split_into_convex_faces_of_equal_area() {
    // An L-shaped (hexagonal) face in the plane x + y + z = const, tilted on purpose.
    let l = [[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
    let rot = glam::DQuat::from_rotation_arc(DVec3::Z, DVec3::ONE.normalize());
    let verts: Vec<String> = l
        .iter()
        .map(|p| {
            let v = rot * DVec3::new(p[0], p[1], 0.0) + DVec3::new(0.5, 0.25, -1.0);
            format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
        })
        .collect();
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nname = \"ell\"\nmaterial = \"red\"\nvertices = [{}]\n",
        verts.join(", ")
    ));
    assert!(s.faces.len() >= 2, "concave face was not split");
    assert_eq!(s.objects[0].face_count, s.faces.len());
    assert!((total_area(&s.faces) - 4.0).abs() < 1e-12, "area {}", total_area(&s.faces));
    for (i, f) in s.faces.iter().enumerate() {
        check_face(f, &format!("piece {i}"));
        assert!((f.plane.normal - DVec3::ONE.normalize()).length() < 1e-12, "piece {i} keeps the normal");
    }
}

#[test]
fn zero_area_face_is_dropped_with_a_warning() {
    let s = parse_ok(&format!(
        "{PRELUDE}
[[object]]
type = \"box\"
material = \"red\"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]

[[object]]
type = \"quad\"
name = \"needle\"
material = \"red\"
vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
"
    ));
    assert_eq!(s.faces.len(), 6);
    assert_eq!(s.objects[1].face_count, 0);
    assert_eq!(s.objects[0].name, "box#0");
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].contains("object \"needle\" face 0"), "{}", s.warnings[0]);
    assert!(s.warnings[0].starts_with("inline.toml:"), "{}", s.warnings[0]);
}

/// Checks that every face of a convex solid faces away from its centroid.
fn assert_outward_convex(faces: &[Face]) {
    let c = faces.iter().map(Face::centroid).sum::<DVec3>() / faces.len() as f64;
    for (i, f) in faces.iter().enumerate() {
        check_face(f, &format!("face {i}"));
        assert!(f.plane.distance(c) < 0.0, "face {i} (normal {}) faces inward", f.plane.normal);
    }
}

/// Signed volume enclosed by the faces (positive when they face outward).
fn signed_volume(faces: &[Face]) -> f64 {
    faces.iter().map(|f| f.plane.d * f.area() / 3.0).sum()
}

#[test]
fn mirrored_box_keeps_outward_normals() {
    for scale in ["[-1.0, 1.0, 1.0]", "[2.0, -0.5, -1.5]", "[-1.0, -1.0, -1.0]", "-2.0"] {
        let s = parse_ok(&format!(
            "{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.5, 0.0, 0.2]\nmax = [1.5, 2.0, 1.0]\n\
             scale = {scale}\nrotate = [10.0, 20.0, 30.0]\ntranslate = [1.0, 2.0, 3.0]\n"
        ));
        assert_eq!(s.faces.len(), 6, "scale {scale}");
        assert_outward_convex(&s.faces);
        assert!(signed_volume(&s.faces) > 0.0);
    }
}

#[test]
fn transform_is_scale_then_rotate_then_translate() {
    // The point (1, 0, 0) scaled by 2 → (2, 0, 0), rotated 90° about z → (0, 2, 0), moved by
    // (10, 0, 0) → (10, 2, 0); about y first would have sent it to -z instead.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nmaterial = \"red\"\nvertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]\n\
         scale = 2.0\nrotate = [0.0, 0.0, 90.0]\ntranslate = [10.0, 0.0, 0.0]\n"
    ));
    let f = &s.faces[0];
    assert!(
        f.vertices.iter().any(|v| (*v - DVec3::new(10.0, 2.0, 0.0)).length() < 1e-12),
        "{:?}",
        f.vertices
    );
    // Rotation order: x first, then y: (0, 1, 0) about x by 90° → (0, 0, 1), then about y by 90° → (1, 0, 0).
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nmaterial = \"red\"\nvertices = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\
         rotate = [90.0, 90.0, 0.0]\n"
    ));
    assert!(
        s.faces[0].vertices.iter().any(|v| (*v - DVec3::X).length() < 1e-12),
        "{:?}",
        s.faces[0].vertices
    );
}

#[test]
fn generated_solids_are_closed_and_outward() {
    // Thick plate: a box from y = -thickness to 0 whose top keeps the plate's material.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"plate\"\nmaterial = \"silver\"\nside_material = \"red\"\nsize = [2.0, 1.0]\n\
         thickness = 0.1\nrotate = [0.0, 0.0, 90.0]\n"
    ));
    assert_eq!(s.faces.len(), 6);
    assert_outward_convex(&s.faces);
    let mirrors: Vec<&Face> = s.faces.iter().filter(|f| s.materials[f.material].is_mirror()).collect();
    assert_eq!(mirrors.len(), 1);
    // The top (+y) turned 90° about z now faces -x.
    assert!((mirrors[0].plane.normal - DVec3::NEG_X).length() < 1e-12);

    // Thin plate: one face, facing +y.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"plate\"\nmaterial = \"red\"\nsize = [2.0, 1.0]\n"
    ));
    assert_eq!(s.faces.len(), 1);
    assert_eq!(s.faces[0].plane.normal, DVec3::Y);
    assert!((s.faces[0].area() - 2.0).abs() < 1e-12);

    // Box with per-face materials.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [-1.0, 0.0, -1.0]\nmax = [1.0, 2.0, 1.0]\n\
         face_materials = {{ \"+y\" = \"silver\", \"-x\" = \"silver\" }}\n"
    ));
    assert_outward_convex(&s.faces);
    for f in &s.faces {
        let n = f.plane.normal;
        let mirror = s.materials[f.material].is_mirror();
        assert_eq!(mirror, n == DVec3::Y || n == DVec3::NEG_X, "face with normal {n}");
    }
}

/// Point-in-polygon (even-odd) in the xz plane.
fn inside_xz(poly: &[[f64; 2]], p: DVec2) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p.y) != (b[1] > p.y) {
            let x = a[0] + (p.y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[test]
fn prism_with_concave_base_in_either_orientation_is_outward() {
    let star: Vec<[f64; 2]> = (0..8)
        .map(|k| {
            let r = if k % 2 == 0 { 2.0 } else { 0.9 };
            let a = std::f64::consts::TAU * k as f64 / 8.0;
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    let base_area: f64 = 0.5
        * (0..8)
            .map(|i| {
                let (a, b) = (star[i], star[(i + 1) % 8]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            .abs();
    for reversed in [false, true] {
        let mut base = star.clone();
        if reversed {
            base.reverse();
        }
        let pts: Vec<String> = base.iter().map(|p| format!("[{:?}, {:?}]", p[0], p[1])).collect();
        let s = parse_ok(&format!(
            "{PRELUDE}\n[[object]]\ntype = \"prism\"\nmaterial = \"silver\"\ncap_material = \"red\"\nheight = 1.5\nbase = [{}]\n",
            pts.join(", ")
        ));
        assert!(s.faces.len() > 8 + 2, "caps split");
        assert!(
            (signed_volume(&s.faces) - 1.5 * base_area).abs() < 1e-9,
            "volume {}",
            signed_volume(&s.faces)
        );
        for (i, f) in s.faces.iter().enumerate() {
            check_face(f, &format!("prism face {i}"));
            let n = f.plane.normal;
            let c = f.centroid();
            if s.materials[f.material].is_mirror() {
                assert!(n.y.abs() < 1e-12);
                let probe = c + n * 1e-3;
                assert!(!inside_xz(&base, DVec2::new(probe.x, probe.z)), "side face {i} points inward");
            } else if c.y > 0.75 {
                assert!((n - DVec3::Y).length() < 1e-12, "top faces up");
            } else {
                assert!((n + DVec3::Y).length() < 1e-12, "bottom faces down");
            }
        }
    }
}

#[test]
fn polyhedron_and_open_surfaces() {
    // A closed tetrahedron, outward.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"polyhedron\"\nmaterial = \"red\"\n\
         vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\
         faces = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]\n"
    ));
    assert_eq!(s.faces.len(), 4);
    assert_outward_convex(&s.faces);
    assert_eq!(s.objects[0].kind, "polyhedron");
    // An open surface (two triangles of a tetrahedron) may face any way: no winding check applies.
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"polyhedron\"\nmaterial = \"red\"\n\
         vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\
         faces = [[0, 1, 2], [0, 1, 3]]\n"
    ));
    assert_eq!(s.faces.len(), 2);
}

#[test]
fn inconsistent_inline_polyhedron_names_both_faces() {
    let err = parse_err(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"polyhedron\"\nname = \"tet\"\nmaterial = \"red\"\n\
         vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\
         faces = [[0, 2, 1], [0, 1, 3], [1, 3, 2], [0, 3, 2]]\n"
    ));
    assert_eq!(err.kind, SceneErrorKind::WindingInconsistent);
    assert_eq!(err.element.as_deref(), Some("object \"tet\""));
    assert!(err.message.contains("faces "), "{err}");
}

#[test]
fn defaults_are_applied() {
    let s = parse_ok(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"plate\"\nmaterial = \"silver\"\nsize = [1.0, 1.0]\n"
    ));
    assert_eq!(s.camera.up, DVec3::Y);
    assert_eq!(s.settings.max_level, 3);
    assert_eq!(s.settings.ambient, DVec3::splat(0.1));
    assert_eq!(s.settings.background, DVec3::ZERO);
    assert!(s.lights.is_empty());
    let red = &s.materials[0];
    assert_eq!((red.name.as_str(), red.kd, red.ks, red.fresnel), ("red", 1.0, 0.0, false));
    let silver = &s.materials[1];
    assert_eq!((silver.name.as_str(), silver.kd, silver.ks), ("silver", 0.0, 0.9));
    assert_eq!((silver.color, silver.tint), (DVec3::ZERO, DVec3::ONE));
    assert_eq!(s.objects[0].name, "plate#0");
}

#[test]
fn inline_errors_carry_locations() {
    let err = parse_err(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\ncolour = 1\n"
    ));
    assert_eq!(err.kind, SceneErrorKind::UnknownKey);
    assert!(err.line.is_some());
    assert!(err.message.contains("colour"));
    assert_eq!(err.element.as_deref(), Some("object \"box#0\""));

    let err = parse_err(&format!(
        "{PRELUDE}\n[[light]]\nposition = [0.0, 1.0, 0.0]\nintensity = [1.0, -1.0, 1.0]\n\
         [[object]]\ntype = \"plate\"\nmaterial = \"red\"\nsize = [1.0, 1.0]\n"
    ));
    assert_eq!(err.kind, SceneErrorKind::OutOfRange);
    assert_eq!(err.element.as_deref(), Some("light #0"));

    let err = parse_err(&format!("{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\n"));
    assert_eq!(err.kind, SceneErrorKind::MissingKey);
    assert!(err.message.contains("file"));
}

/// Writes `files` into a fresh temporary directory.
fn temp_scene(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, text) in files {
        let path = dir.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("mkdir");
        }
        std::fs::write(path, text).expect("write");
    }
    dir
}

/// A unit cube as OBJ quads, counter-clockwise seen from outside.
const CUBE_OBJ: &str = "\
# unit cube
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
v 0 0 1
v 1 0 1
v 0 1 1
v 1 1 1
f 2 4 8 6
f 1 5 7 3
f 3 7 8 4
f 1 2 6 5
f 5 6 8 7
f 1 3 4 2
";

#[test]
fn obj_mesh_loads_relative_to_the_scene_file() {
    let scene = format!(
        "{PRELUDE}\n[[object]]\ntype = \"mesh\"\nname = \"cube\"\nmaterial = \"red\"\nfile = \"meshes/cube.obj\"\n\
         scale = [1.0, 2.0, 1.0]\n"
    );
    let dir = temp_scene(&[("scene.toml", &scene), ("meshes/cube.obj", CUBE_OBJ)]);
    let s = load_scene(&dir.path().join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.faces.len(), 6);
    assert_eq!(s.objects[0].kind, "mesh");
    assert_outward_convex(&s.faces);
    assert!((signed_volume(&s.faces) - 2.0).abs() < 1e-6);

    // An L-shaped OBJ polygon is split like any other concave face.
    let ell = "v 0 0 0\nv 3 0 0\nv 3 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 1 2 3 4 5 6\n";
    let dir = temp_scene(&[("scene.toml", &scene.replace("meshes/cube.obj", "ell.obj")), ("ell.obj", ell)]);
    let s = load_scene(&dir.path().join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.faces.len() >= 2);
    assert!((total_area(&s.faces) - 2.0 * 4.0).abs() < 1e-5, "area {}", total_area(&s.faces));

    // A closed OBJ with one face turned over.
    let flipped = CUBE_OBJ.replace("f 3 7 8 4", "f 4 8 7 3");
    let dir = temp_scene(&[("scene.toml", &scene), ("meshes/cube.obj", &flipped)]);
    let err = load_scene(&dir.path().join("scene.toml")).expect_err("inconsistent winding");
    assert_eq!(err.kind, SceneErrorKind::WindingInconsistent);
    assert_eq!(err.element.as_deref(), Some("object \"cube\""));
}

#[test]
fn display_is_file_line_column_element_message() {
    let err = parse_err(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"box\"\nname = \"b\"\nmaterial = \"blue\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n"
    ));
    let (line, col) = (err.line.expect("line"), err.column.expect("column"));
    assert_eq!(err.to_string(), format!("inline.toml:{line}:{col}: object \"b\": {}", err.message));
    assert_eq!(err.kind, SceneErrorKind::UnknownMaterial);
}

#[test]
fn the_example_in_the_format_reference_loads() {
    let doc = std::fs::read_to_string(root().join("docs/scene-format.md")).expect("docs/scene-format.md");
    let start = doc.find("```toml\n").expect("a toml example") + "```toml\n".len();
    let len = doc[start..].find("```").expect("closed example");
    let s = parse_scene(&doc[start..start + len], &root().join("docs/example.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.faces.len(), 12);
    assert_eq!(s.mirror_count(), 1);
}

#[test]
fn huge_coordinates_give_errors_not_nan() {
    let err = parse_err(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nname = \"huge\"\nmaterial = \"red\"\n\
         vertices = [[0.0, 0.0, 0.0], [1e200, 0.0, 0.0], [0.0, 1e200, 0.0]]\n"
    ));
    // Beyond the f32 range the GPU supports (scene::load::limits::MAX_COORD), before any f64 overflow.
    assert_eq!(err.kind, SceneErrorKind::OutOfRange, "{err}");
    assert_eq!(err.element.as_deref(), Some("object \"huge\""));
    assert!(err.to_string().contains("too far out"), "{err}");

    let err = parse_err(&format!(
        "{PRELUDE}\n[[object]]\ntype = \"box\"\nname = \"blown-up\"\nmaterial = \"red\"\n\
         min = [0.0, 0.0, 0.0]\nmax = [1e300, 1.0, 1.0]\nscale = 1e300\n"
    ));
    assert_eq!(err.kind, SceneErrorKind::OutOfRange, "{err}");

    let text = PRELUDE
        .replace("eye = [4.0, 3.0, 6.0]", "eye = [1.7e308, 0.0, 0.0]")
        .replace("look_at = [0.0, 0.0, 0.0]", "look_at = [-1.7e308, 0.0, 0.0]");
    let err =
        parse_err(&format!("{text}\n[[object]]\ntype = \"plate\"\nmaterial = \"red\"\nsize = [1.0, 1.0]\n"));
    assert_eq!(err.kind, SceneErrorKind::DegenerateCamera, "{err}");
}

/// A mesh with more than `MAX_FACES` faces is refused with a clear error naming the object and
/// the limit, before any face is built (memory stays bounded by the OBJ parse itself).
#[test]
fn scenes_beyond_the_face_limit_are_refused() {
    use std::fmt::Write as _;
    let dir = tempfile::tempdir().unwrap();
    let n = 1001usize; // an n x n vertex grid: 2 (n-1)^2 = 2,000,000 triangles, plus one more
    let mut obj = String::with_capacity(90 << 20);
    for j in 0..n {
        for i in 0..n {
            let _ = writeln!(obj, "v {i} 0 {j}");
        }
    }
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i + 1;
            let _ = writeln!(obj, "f {a} {} {}", a + n, a + 1);
            let _ = writeln!(obj, "f {} {} {}", a + 1, a + n, a + n + 1);
        }
    }
    obj.push_str("f 1 2 3\n");
    std::fs::write(dir.path().join("huge.obj"), obj).unwrap();
    let text = r#"
[camera]
eye = [500.0, 300.0, -300.0]
look_at = [500.0, 0.0, 500.0]
fov = 60.0
[material.grey]
type = "diffuse"
[[object]]
type = "mesh"
name = "huge"
material = "grey"
file = "huge.obj"
"#;
    let err =
        parse_scene(text, &dir.path().join("huge.toml")).expect_err("a 2,000,001-face scene must be refused");
    assert_eq!(err.kind, SceneErrorKind::TooManyFaces, "{err}");
    let msg = err.to_string();
    assert!(msg.contains("huge") && msg.contains(&beamseg::scene::MAX_FACES.to_string()), "{msg}");
}

/// Out-of-range numbers are quoted in the error as short as they are written: a box whose `min`
/// is 1e300, a light at -1e30 and a camera whose `fov` is 1e30 name the value in exponent form,
/// not as a run of hundreds of digits.
#[test]
fn huge_and_tiny_numbers_are_quoted_short_in_errors() {
    let bx = |min: &str| {
        format!("\n[[object]]\ntype = \"box\"\nname = \"b\"\nmaterial = \"red\"\nmin = {min}\nmax = [1.0, 1.0, 1.0]\n")
    };
    let cases: Vec<(String, &str)> = vec![
        (format!("{PRELUDE}{}", bx("[0.0, 0.0, 1e300]")), "`min` [0, 0, 1e300]"),
        (format!("{PRELUDE}{}", bx("[0.0, 2.0, 1e-30]")), "`min` [0, 2, 1e-30]"),
        (
            format!(
                "{PRELUDE}{}\n[[light]]\nposition = [-1e30, 0.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
                bx("[0.0, 0.0, 0.0]")
            ),
            "position [-1e30, 0, 0]",
        ),
        (
            format!("{}{}", PRELUDE.replace("fov = 45.0", "fov = 1e30"), bx("[0.0, 0.0, 0.0]")),
            "`fov` = 1e30 ",
        ),
    ];
    for (text, want) in &cases {
        let e = parse_err(text).to_string();
        assert!(e.contains(want), "want {want:?} in: {e}");
        assert!(!e.contains("0000000000"), "a run of digits in: {e}");
    }
}

/// The dynamic range the f32 GPU arithmetic supports, as families of scenes: coordinates beyond
/// ±1e12 (vertices after transforms, eye, look_at, lights), faces below 1e-6 of the scene seen
/// from the eye (a box scaled by 1e-16 beside a floor, a unit box seen from 1e11 away), fields of
/// view beyond 179 degrees. Each is refused with the element and the reason; the edges of the
/// range are accepted.
#[test]
fn scenes_beyond_the_f32_dynamic_range_are_refused_by_name() {
    let floor = "\n[[object]]\ntype = \"plate\"\nname = \"floor\"\nmaterial = \"red\"\nsize = [4.0, 4.0]\n";
    let bx = |extra: &str| {
        format!("\n[[object]]\ntype = \"box\"\nname = \"b\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n{extra}\n")
    };
    let with_camera =
        |eye: &str, fov: &str| PRELUDE.replace("eye = [4.0, 3.0, 6.0]", eye).replace("fov = 45.0", fov);
    let refused: Vec<(String, &str)> = vec![
        (
            format!(
                "{PRELUDE}{}\n[[light]]\nposition = [1e39, 0.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
                bx("")
            ),
            "light #0",
        ),
        (
            format!(
                "{PRELUDE}{}\n[[light]]\nposition = [0.0, 2e12, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
                bx("")
            ),
            "too far out",
        ),
        (format!("{PRELUDE}{}", bx("translate = [1e13, 0.0, 0.0]")), "object \"b\""),
        (format!("{}{}", with_camera("eye = [1e17, 3.0, 6.0]", "fov = 45.0"), bx("")), "camera"),
        (format!("{PRELUDE}{floor}{}", bx("scale = 1e-16")), "too small"),
        (format!("{PRELUDE}{floor}{}", bx("scale = 1e-7")), "too small"),
        (format!("{}{}", with_camera("eye = [1e11, 3.0, 6.0]", "fov = 45.0"), bx("")), "too small"),
        (format!("{}{}", with_camera("eye = [4.0, 3.0, 6.0]", "fov = 179.9999"), bx("")), "camera.fov"),
        (format!("{}{}", with_camera("eye = [4.0, 3.0, 6.0]", "fov = 179.5"), bx("")), "179"),
    ];
    for (text, want) in &refused {
        let e = parse_err(text).to_string();
        assert!(e.contains(want), "want {want:?} in: {e}");
    }
    // The edges of the range load.
    parse_ok(&format!("{PRELUDE}{floor}{}", bx("scale = 1e-5")));
    parse_ok(&format!("{}{}", with_camera("eye = [4.0, 3.0, 6.0]", "fov = 179.0"), bx("")));
    parse_ok(&format!("{}{}", with_camera("eye = [1e5, 3.0, 6.0]", "fov = 45.0"), bx("")));
}

/// Rotation angles are reduced mod 360 in f64 before the radians: `1e20` degrees (exactly 280 mod
/// 360) gives the faces of `280`, and `360 + 30` those of `30`.
#[test]
fn huge_rotation_angles_are_reduced_exactly() {
    let text = |deg: &str| {
        format!("{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 2.0, 3.0]\nrotate = [{deg}, 0.0, 0.0]\n")
    };
    for (big, small) in [("1e20", "280.0"), ("390.0", "30.0"), ("-1e20", "-280.0")] {
        let (a, b) = (parse_ok(&text(big)), parse_ok(&text(small)));
        for (fa, fb) in a.faces.iter().zip(&b.faces) {
            for (va, vb) in fa.vertices.iter().zip(&fb.vertices) {
                assert!((*va - *vb).length() < 1e-12, "rotate {big} vs {small}: {va} vs {vb}");
            }
        }
    }
}

/// A face of more vertices than the limit is refused before it is split or segmented.
#[test]
fn faces_with_too_many_vertices_are_refused() {
    let n = beamseg::scene::MAX_FACE_VERTICES + 1;
    let verts: Vec<String> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            format!("[{:?}, {:?}, 0.0]", a.cos(), a.sin())
        })
        .collect();
    let text = format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nname = \"disc\"\nmaterial = \"red\"\nvertices = [{}]\n",
        verts.join(", ")
    );
    let e = parse_err(&text).to_string();
    assert!(e.contains("object \"disc\"") && e.contains(&format!("{n} vertices")), "{e}");
}

/// Inputs are read only from regular files, within a size limit: `/dev/zero` and a FIFO as the
/// scene or as a mesh are refused at once (no hang, no gigabytes), naming the file.
#[test]
fn inputs_must_be_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.obj");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for path in [Path::new("/dev/zero"), fifo.as_path()] {
        let e = load_scene(path).unwrap_err().to_string();
        assert!(e.contains("not a regular file") && e.contains(&path.display().to_string()), "{e}");
        let scene = dir.path().join("s.toml");
        std::fs::write(
            &scene,
            format!(
                "{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"{}\"\n",
                path.display()
            ),
        )
        .unwrap();
        let e = load_scene(&scene).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "mesh {}: {e}", path.display());
    }
}

/// Arrays must have exactly the length their key takes: extra or missing numbers in a point, a
/// colour, a size or a base point are errors at the value's line and column, naming the element
/// and both lengths (serde's fixed arrays used to drop extra elements silently).
#[test]
fn arrays_of_the_wrong_length_are_errors() {
    let bx =
        "\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (PRELUDE.replace("eye = [4.0, 3.0, 6.0]", "eye = [4.0, 3.0, 6.0, 999.0]") + bx, "camera.eye", "of 3 numbers, found 4"),
        (PRELUDE.replace("color = [0.8, 0.2, 0.2]", "color = [0.8, 0.2, 0.2, 0.5]") + bx, "inline.toml:9:9: material \"red\"", "found 4"),
        (PRELUDE.replace("look_at = [0.0, 0.0, 0.0]", "look_at = [0.0, 0.0]") + bx, "look_at", "found 2"),
        (format!("{PRELUDE}\n[[object]]\ntype = \"plate\"\nmaterial = \"red\"\nsize = [1.0, 2.0, 3.0]\n"), "inline.toml:18:8: object \"plate#0\"", "of 2 numbers, found 3"),
        (
            format!("{PRELUDE}\n[[object]]\ntype = \"prism\"\nmaterial = \"red\"\nheight = 1.0\nbase = [[0.0, 0.0], [1.0, 0.0, 5.0], [0.0, 1.0]]\n"),
            "object \"prism#0\"",
            "found 3",
        ),
        (
            format!("{PRELUDE}\n[[object]]\ntype = \"quad\"\nmaterial = \"red\"\nvertices = [[0.0, 0.0, 0.0], [1.0, 0.0], [0.0, 1.0, 0.0]]\n"),
            "object \"quad#0\"",
            "found 2",
        ),
        (format!("{PRELUDE}{bx}translate = [1.0, 2.0, 3.0, 4.0]\n"), "object \"box#0\"", "found 4"),
    ];
    for (text, key, want) in &cases {
        let e = parse_err(text).to_string();
        assert!(e.contains(key) && e.contains(want), "want {key:?} and {want:?} in: {e}");
    }
}

/// Messages name the real cause: an empty OBJ and `faces = []` have no faces (not "faces point
/// inward"), a box scaled by 1e-300 has no volume f64 can hold, a box moved by 1e39 is too far
/// out (not "not closed"), and a NaN OBJ coordinate is not a number (not an f64 overflow).
#[test]
fn messages_name_the_real_cause() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("empty.obj"), "# nothing\n").unwrap();
    std::fs::write(dir.path().join("nan.obj"), "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n").unwrap();
    let cases: Vec<(String, &str)> = vec![
        (format!("{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"empty.obj\"\n"), "no faces"),
        (format!("{PRELUDE}\n[[object]]\ntype = \"polyhedron\"\nmaterial = \"red\"\nvertices = []\nfaces = []\n"), "no faces"),
        (format!("{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\nscale = 1e-300\n"), "no volume"),
        (format!("{PRELUDE}\n[[object]]\ntype = \"box\"\nmaterial = \"red\"\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\ntranslate = [1e39, 0.0, 0.0]\n"), "too far out"),
        (format!("{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"nan.obj\"\n"), "vertex 3"),
    ];
    for (text, want) in &cases {
        let path = dir.path().join("s.toml");
        std::fs::write(&path, text).unwrap();
        let e = load_scene(&path).unwrap_err().to_string();
        assert!(e.contains(want), "want {want:?} in: {e}");
        assert!(!e.contains("point inward") && !e.contains("not closed") && !e.contains("overflow"), "{e}");
    }
}

/// More messages that name the cause and the place: a duplicate key names the key; a symmetric
/// bowtie quad crosses itself (it is not "zero area"); OBJ problems name the OBJ line (a face of
/// two vertices, which tobj would drop silently; a face index that is no index; a short vertex).
#[test]
fn duplicate_keys_bowties_and_obj_lines_are_named() {
    let e = parse_err(&PRELUDE.replace("fov = 45.0", "fov = 45.0\nfov = 50.0")).to_string();
    assert!(e.contains("duplicate key `fov`"), "{e}");
    let bowtie = format!(
        "{PRELUDE}\n[[object]]\ntype = \"quad\"\nname = \"tie\"\nmaterial = \"red\"\n\
         vertices = [[0.0, 0.0, 0.0], [2.0, 2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]\n"
    );
    let e = parse_err(&bowtie).to_string();
    assert!(e.contains("object \"tie\"") && e.contains("crosses itself"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    for (obj, want) in [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n", "line 5: face `f 1 2` has 2 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n# a comment\nf 1 2 x\n", "line 5: face vertex `x`"),
        ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2: vertex `v 1 0`"),
        // tobj says "face vertex index out of bounds" without a line.
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: face vertex `4` is out of bounds: 3 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "line 4: face vertex `-4` is out of bounds"),
        ("v 0 0 0\nf 1 2 3\nv 1 0 0\nv 0 1 0\n", "line 2: face vertex `2` is out of bounds: 1 vertices"),
        // Lone-CR line endings made one line of the whole file (named as a material library).
        ("mtllib x.mtl\rv 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r", "line 1: the line holds a carriage return"),
    ] {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let scene = dir.path().join("s.toml");
        std::fs::write(
            &scene,
            format!("{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"m.obj\"\n"),
        )
        .unwrap();
        let e = load_scene(&scene).unwrap_err().to_string();
        assert!(e.contains(want), "want {want:?} in: {e}");
    }
    // A UTF-16 file (little-endian, with its mark), as Windows tools write one.
    let utf16: Vec<u8> =
        [0xff, 0xfe].into_iter().chain("v 0 0 0\n".encode_utf16().flat_map(u16::to_le_bytes)).collect();
    std::fs::write(dir.path().join("m.obj"), utf16).unwrap();
    let e = load_scene(&dir.path().join("s.toml")).unwrap_err().to_string();
    assert!(e.contains("UTF-16") && e.contains("line 1"), "{e}");
    // Valid OBJ that tobj refused: a texture coordinate of one number, CRLF line endings.
    // And a UTF-8 byte-order mark, which hid the first line's vertex from tobj.
    for obj in [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nvt 0.25 # u only\nf 1/1 2/2 3/1\n",
        "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nvt 0.5\r\nf 1/1 2/1 3/1\r\n",
        "\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    ] {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let s = load_scene(&dir.path().join("s.toml")).unwrap_or_else(|e| panic!("{obj:?}: {e}"));
        assert_eq!(s.faces.len(), 1, "{obj:?}");
    }
}

/// OBJ lines tobj refused naming no line ("normal parse error", "texcoord parse error", "face
/// parse error", "material parse error"), or read wrong. Claims: each bad line is an error naming
/// its line; blanks between words may be tabs or runs of spaces and lines may be indented, in
/// name lines too (`usemtl<TAB>red` was "material parse error", `mtllib<TAB>x.mtl` asked for a
/// library named ""); a line element `l` of three or more vertices adds no face (tobj made it a
/// polygon).
#[test]
fn obj_lines_tobj_refuses_are_named_and_blanks_may_be_tabs() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!("{PRELUDE}\n[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"m.obj\"\n"),
    )
    .unwrap();
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (obj, want) in [
        (format!("{tri}vn 0 1\nf 1 2 3\n"), "line 4: normal `vn 0 1` does not have three numbers"),
        (format!("{tri}vt\nf 1 2 3\n"), "line 4: texture coordinate `vt` needs one to three numbers"),
        (format!("{tri}vt u v\nf 1 2 3\n"), "line 4: texture coordinate `vt u v` needs one to three"),
        (format!("{tri}vt 0 0\nf 1/x 2/1 3/1\n"), "line 5: face vertex `1/x` is not a vertex index"),
        (format!("{tri}f 1//y 2 3\n"), "line 4: face vertex `1//y` is not a vertex index"),
        (format!("{tri}f 1/1/1/1 2 3\n"), "line 4: face vertex `1/1/1/1` is not a vertex index"),
        (format!("{tri}usemtl\nf 1 2 3\n"), "line 4: `usemtl` needs a material name"),
        (format!("mtllib \t\n{tri}f 1 2 3\n"), "line 1: `mtllib` needs a material library file"),
    ] {
        std::fs::write(dir.path().join("m.obj"), &obj).unwrap();
        let e = load_scene(&scene).expect_err(&obj).to_string();
        assert!(e.contains("m.obj") && e.contains(want), "{obj:?}: want {want:?} in: {e}");
    }
    for (obj, what) in [
        (
            "mtllib\tnone.mtl\n\tv\t0\t0\t0\n  v  1  0  0\nv 0 1 0\t\no\tpart\ng \t side\n usemtl\tred\n\tf\t1\t2\t3\n",
            "tabs and indentation",
        ),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nl 1 2 4 3\nl 2 4\nl 1 2 4\n", "polylines"),
    ] {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let s = load_scene(&scene).unwrap_or_else(|e| panic!("{what}: {e}"));
        let corners: Vec<_> = s.faces.iter().map(|f| &f.vertices).collect();
        assert_eq!(s.faces.len(), 1, "{what}: faces {corners:?}");
    }
}

/// Large TOML stays bounded: more objects or materials than the limits are refused with the
/// count and the limit (700,000 one-quad objects took 4.6 GB to check).
#[test]
fn too_many_objects_or_materials_are_refused() {
    let quad = "[[object]]\ntype = \"quad\"\nmaterial = \"red\"\nvertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\n";
    let n = beamseg::scene::MAX_OBJECTS + 1;
    let e = parse_err(&format!("{PRELUDE}{}", quad.repeat(n))).to_string();
    assert!(e.contains(&format!("{n} objects")) && e.contains("limit"), "{e}");
    let m = beamseg::scene::MAX_MATERIALS + 1;
    let mats: String = (0..m).map(|i| format!("[material.m{i}]\ntype = \"diffuse\"\n")).collect();
    let e = parse_err(&format!("{PRELUDE}{mats}{quad}")).to_string();
    assert!(e.contains(&format!("{} materials", m + 2)), "{e}");
}

/// The unit cube with one face (face 2), then two faces (0 and 5), turned clockwise. Claim: the
/// error names the least directed edge used twice and its two faces in face order, as it did
/// before the edge check was rewritten as one sort (messages pinned from that version).
#[test]
fn a_face_turned_clockwise_names_the_faces_and_the_edge_they_share() {
    let cases = [
        (CUBE_OBJ.replace("f 3 7 8 4", "f 4 8 7 3"), "faces 0 and 2 both run from vertex 1 to vertex 2"),
        (
            CUBE_OBJ.replace("f 2 4 8 6", "f 6 8 4 2").replace("f 1 3 4 2", "f 2 4 3 1"),
            "faces 0 and 4 both run from vertex 0 to vertex 1",
        ),
    ];
    for (obj, want) in cases {
        let scene = format!(
            "{PRELUDE}\n[[object]]\ntype = \"mesh\"\nname = \"cube\"\nmaterial = \"red\"\nfile = \"cube.obj\"\n"
        );
        let dir = temp_scene(&[("scene.toml", &scene), ("cube.obj", &obj)]);
        let e = load_scene(&dir.path().join("scene.toml")).expect_err("a clockwise face is refused");
        assert_eq!(e.kind, SceneErrorKind::WindingInconsistent, "{e}");
        assert!(e.to_string().contains(want), "expected `{want}` in: {e}");
    }
}
