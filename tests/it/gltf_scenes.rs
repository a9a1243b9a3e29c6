//! glTF 2.0 input: the shipped sample, node transforms against the same geometry written as TOML,
//! `.gltf` (data URI or external buffer) against `.glb`, a glTF object inside a TOML scene, the
//! material, light and camera mapping, and malformed files that must be refused naming the file
//! and the glTF element.

use crate::gpu_common;
use base64::Engine as _;

use beamseg::scene::{load_scene, Face, Scene, SceneError, SceneErrorKind};
use glam::DVec3;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A unit cube centred on the origin, corner i with x from bit 0, y from bit 1, z from bit 2.
fn cube_positions() -> Vec<[f32; 3]> {
    (0..8)
        .map(|i| {
            let c = |bit: u32| if i & (1 << bit) != 0 { 0.5 } else { -0.5 };
            [c(0), c(1), c(2)]
        })
        .collect()
}

/// The cube's 12 triangles, counter-clockwise seen from outside.
fn cube_triangles() -> Vec<[u16; 3]> {
    let quads = [[1, 3, 7, 5], [0, 4, 6, 2], [2, 6, 7, 3], [0, 1, 5, 4], [4, 5, 7, 6], [0, 2, 3, 1]];
    quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect()
}

/// A glTF document being built: its JSON and the bytes of its one buffer.
struct Doc {
    json: Value,
    bin: Vec<u8>,
}

impl Doc {
    /// The base document: cube positions (accessor 0), cube indices (accessor 1), one cube mesh
    /// with an orange diffuse material, a node `cube` moved to (1, 0.5, 0), a camera at
    /// (0, 1, 6) looking down -z and one point light of 100 cd at (2, 4, 3).
    fn base() -> Doc {
        let mut d = Doc { json: Value::Null, bin: Vec::new() };
        let pos: Vec<f32> = cube_positions().into_iter().flatten().collect();
        let idx: Vec<u16> = cube_triangles().into_iter().flatten().collect();
        let (pv, pl) = d.push(&pos.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>());
        let (iv, il) = d.push(&idx.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>());
        d.json = json!({
            "asset": {"version": "2.0"},
            "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [
                {"type": "point", "color": [1.0, 1.0, 1.0], "intensity": 100.0}]}},
            "scene": 0,
            "scenes": [{"nodes": [0, 1, 2]}],
            "nodes": [
                {"name": "cube", "mesh": 0, "translation": [1.0, 0.5, 0.0]},
                {"name": "camera", "camera": 0, "translation": [0.0, 1.0, 6.0]},
                {"name": "lamp", "translation": [2.0, 4.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}
            ],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
            "materials": [{"name": "orange", "pbrMetallicRoughness":
                {"baseColorFactor": [0.8, 0.4, 0.1, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7}}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                 "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
                {"bufferView": 1, "componentType": 5123, "count": 36, "type": "SCALAR"}
            ],
            "bufferViews": [
                {"buffer": 0, "byteOffset": pv, "byteLength": pl},
                {"buffer": 0, "byteOffset": iv, "byteLength": il}
            ],
            "buffers": [{"byteLength": 0}]
        });
        d
    }

    /// Appends bytes 4-aligned; returns their offset and length.
    fn push(&mut self, bytes: &[u8]) -> (usize, usize) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let at = self.bin.len();
        self.bin.extend_from_slice(bytes);
        (at, bytes.len())
    }

    /// The JSON with buffer 0 given as `uri` (or none, for GLB) and its true byte length,
    /// unless the test has already set one.
    fn json_with(&self, uri: Option<String>) -> Value {
        let mut j = self.json.clone();
        let b = &mut j["buffers"][0];
        if b["byteLength"] == json!(0) {
            b["byteLength"] = json!(self.bin.len());
        }
        if let Some(u) = uri {
            if b.get("uri").is_none() {
                b["uri"] = json!(u);
            }
        }
        j
    }

    /// Writes `NAME.gltf` with the buffer embedded as a base64 data URI.
    fn write_gltf(&self, dir: &Path, name: &str) -> PathBuf {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, serde_json::to_vec_pretty(&self.json_with(Some(uri))).unwrap()).unwrap();
        path
    }

    /// Writes `NAME.gltf` and its buffer as the external file `NAME.bin`.
    fn write_external(&self, dir: &Path, name: &str) -> PathBuf {
        std::fs::write(dir.join(format!("{name}.bin")), &self.bin).unwrap();
        let path = dir.join(format!("{name}.gltf"));
        let j = self.json_with(Some(format!("{name}.bin")));
        std::fs::write(&path, serde_json::to_vec_pretty(&j).unwrap()).unwrap();
        path
    }

    /// The GLB container: header, JSON chunk, BIN chunk, each padded to 4 bytes.
    fn glb_bytes(&self) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.json_with(None)).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }

    /// Writes `NAME.glb`.
    fn write_glb(&self, dir: &Path, name: &str) -> PathBuf {
        let path = dir.join(format!("{name}.glb"));
        std::fs::write(&path, self.glb_bytes()).unwrap();
        path
    }
}

/// Loads a scene, failing the test with the loader's message.
fn load(path: &Path) -> Scene {
    load_scene(path).unwrap_or_else(|e| panic!("{e}"))
}

/// The largest distance between corresponding vertices of two face lists (infinite if their
/// shapes differ).
fn face_distance(a: &[Face], b: &[Face]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    let mut worst = 0.0f64;
    for (f, g) in a.iter().zip(b) {
        if f.vertices.len() != g.vertices.len() {
            return f64::INFINITY;
        }
        for (v, w) in f.vertices.iter().zip(&g.vertices) {
            worst = worst.max(v.distance(*w));
        }
        worst = worst.max((f.plane.normal - g.plane.normal).length());
    }
    worst
}

/// Claim: the shipped sample loads with its 42 triangles (floor 2, two mirror walls 2 each,
/// three boxes 12 each), 4 of them mirrors, one light, the 40° camera and no warnings; the child
/// box sits on the pedestal (its lowest corner at the pedestal's top, y = 1).
#[test]
fn the_sample_scene_loads_with_its_faces_mirrors_and_light() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mirror-hall.gltf");
    let s = load(&path);
    assert_eq!(s.faces.len(), 42, "faces");
    assert_eq!(s.mirror_count(), 4, "mirror faces");
    assert_eq!(s.lights.len(), 1, "lights");
    assert!(s.lights[0].shadows, "glTF lights cast shadows");
    assert!((s.camera.fov_y_deg - 40.0).abs() < 1e-4, "fov {}", s.camera.fov_y_deg);
    assert!(s.warnings.is_empty(), "warnings: {:?}", s.warnings);
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.objects[0].kind, "gltf");
    // Faces 6..18 are the pedestal, 18..30 the box on top of it (depth-first node order).
    let lowest = |r: std::ops::Range<usize>| {
        s.faces[r].iter().flat_map(|f| &f.vertices).map(|v| v.y).fold(f64::INFINITY, f64::min)
    };
    let top_box_floor = lowest(18..30);
    // Pedestal: centre y 0.5, height 1 → top at y 1; the top box's centre is 0.85 above the
    // pedestal's centre in its frame, half-height 0.35 → bottom at 0.5 + 0.85 - 0.35 = 1.0.
    assert!((top_box_floor - 1.0).abs() < 1e-6, "the top box's bottom is at y = {top_box_floor}");
    assert!(lowest(6..18).abs() < 1e-6, "the pedestal stands on the floor: {}", lowest(6..18));
}

/// A parent node (translation, rotation about y, uniform scale 2) with a child (translation,
/// rotation about y, scale 0.5) and a third node placed by a matrix, all carrying the cube; and
/// the same cubes written as TOML polyhedra whose transform keys compose the node chain by hand:
/// scale 2 · 0.5 = 1, angle 30° + 45° = 75°, translation t1 + 2 · R(30°) t2. The TOML has the
/// glTF's light as 100 cd / π with shadows. Returns (glTF scene, TOML scene).
fn node_scenes(dir: &Path) -> (Scene, Scene) {
    let mut d = Doc::base();
    let q = |deg: f64| {
        let h = deg.to_radians() / 2.0;
        json!([0.0, h.sin(), 0.0, h.cos()])
    };
    // The matrix node: scale 1.5 along x, then translate (-3, 1, -2) (column-major).
    let matrix = json!([1.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -3, 1, -2, 1]);
    d.json["nodes"] = json!([
        {"name": "parent", "mesh": 0, "translation": [1.0, 0.5, -1.0], "rotation": q(30.0), "scale": [2, 2, 2], "children": [3]},
        {"name": "camera", "camera": 0, "translation": [0.0, 1.0, 9.0]},
        {"name": "lamp", "translation": [2.0, 4.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "child", "mesh": 0, "translation": [0.0, 0.75, 0.5], "rotation": q(45.0), "scale": [0.5, 0.5, 0.5]},
        {"name": "matrix", "mesh": 0, "matrix": matrix}
    ]);
    d.json["scenes"][0]["nodes"] = json!([0, 1, 2, 4]);
    let gltf = load(&d.write_gltf(dir, "nodes"));

    let r30 = glam::DMat3::from_rotation_y(30f64.to_radians());
    let child_t = DVec3::new(1.0, 0.5, -1.0) + r30 * (2.0 * DVec3::new(0.0, 0.75, 0.5));
    let verts: Vec<String> =
        cube_positions().iter().map(|p| format!("[{}, {}, {}]", p[0], p[1], p[2])).collect();
    let tris: Vec<String> =
        cube_triangles().iter().map(|t| format!("[{}, {}, {}]", t[0], t[1], t[2])).collect();
    let cube = |translate: DVec3, rotate_y: f64, scale: &str| {
        format!(
            "[[object]]\ntype = \"polyhedron\"\nmaterial = \"orange\"\nvertices = [{}]\nfaces = [{}]\n\
             translate = [{}, {}, {}]\nrotate = [0.0, {rotate_y}, 0.0]\nscale = {scale}\n\n",
            verts.join(", "),
            tris.join(", "),
            translate.x,
            translate.y,
            translate.z
        )
    };
    let i = 100.0 / std::f64::consts::PI;
    let toml = format!(
        "[camera]\neye = [0.0, 1.0, 9.0]\nlook_at = [0.0, 1.0, 8.0]\nfov = {}\n\n\
         [[light]]\nposition = [2.0, 4.0, 3.0]\nintensity = [{i}, {i}, {i}]\nshadows = true\n\n\
         [material.orange]\ntype = \"diffuse\"\ncolor = [0.8, 0.4, 0.1]\n\n{}{}{}",
        0.8f64.to_degrees(),
        cube(DVec3::new(1.0, 0.5, -1.0), 30.0, "2.0"),
        cube(child_t, 75.0, "1.0"),
        cube(DVec3::new(-3.0, 1.0, -2.0), 0.0, "[1.5, 1.0, 1.0]"),
    );
    let toml_path = dir.join("nodes.toml");
    std::fs::write(&toml_path, toml).unwrap();
    (gltf, load(&toml_path))
}

/// Claim: node transforms compose parent to child exactly like the TOML transform written out by
/// hand: the faces agree to 1e-6, and so do the camera and the materials.
#[test]
fn node_transforms_compose_parent_to_child_like_the_toml_transform() {
    let dir = tempfile::tempdir().unwrap();
    let (gltf, by_hand) = node_scenes(dir.path());
    let dist = face_distance(&gltf.faces, &by_hand.faces);
    assert!(
        dist < 1e-6,
        "glTF faces differ from the TOML's by {dist:e} ({} vs {} faces)",
        gltf.faces.len(),
        by_hand.faces.len()
    );
    assert!((gltf.camera.eye - by_hand.camera.eye).length() < 1e-9, "{:?}", gltf.camera);
    assert!((gltf.camera.fov_y_deg - by_hand.camera.fov_y_deg).abs() < 1e-4);
    let orange = |s: &Scene| {
        s.faces.iter().all(|f| (s.materials[f.material].color - DVec3::new(0.8, 0.4, 0.1)).length() < 1e-6)
    };
    assert!(orange(&gltf) && orange(&by_hand), "every face is orange in both");
}

/// The largest distance between a face's corners and a set of points, both ways: from each
/// corner to its nearest point, and from each point to its nearest corner.
fn corner_error(face: &Face, points: &[DVec3]) -> f64 {
    let nearest = |p: DVec3, to: &[DVec3]| to.iter().map(|q| p.distance(*q)).fold(f64::INFINITY, f64::min);
    let there = face.vertices.iter().map(|&v| nearest(v, points)).fold(0.0, f64::max);
    let back = points.iter().map(|&p| nearest(p, &face.vertices)).fold(0.0, f64::max);
    there.max(back)
}

/// A parent node carrying the cube (translation (1, -0.5, 2), 50° about the axis (1, 1, 0), scale
/// (2, 0.5, 1.5)), a child carrying it too (translation (0.5, 1, -1), -35° about x, scale
/// (1, 3, 0.5)), and a second child with the child's transform given as a `matrix`. Neither the
/// rotations nor the scales commute, so T·S·R instead of T·R·S, or child · parent instead of
/// parent · child, moves corners by tenths of a unit. Claim: each cube's world-space corners are
/// the cube's corners under the parent's T·R·S, and for the children under parent · child, as
/// glam composes them from separate translation, rotation and scale matrices (to 1e-5: the file
/// holds f32).
#[test]
fn node_transforms_are_t_r_s_composed_parent_to_child() {
    use glam::{DMat4, DQuat};
    let dir = tempfile::tempdir().unwrap();
    let trs = |t: DVec3, q: DQuat, s: DVec3| {
        DMat4::from_translation(t) * DMat4::from_quat(q) * DMat4::from_scale(s)
    };
    let (tp, qp, sp) = (
        DVec3::new(1.0, -0.5, 2.0),
        DQuat::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), 50f64.to_radians()),
        DVec3::new(2.0, 0.5, 1.5),
    );
    let (tc, qc, sc) =
        (DVec3::new(0.5, 1.0, -1.0), DQuat::from_rotation_x(-35f64.to_radians()), DVec3::new(1.0, 3.0, 0.5));
    let (parent, child) = (trs(tp, qp, sp), trs(tc, qc, sc));
    let v3 = |v: DVec3| json!([v.x, v.y, v.z]);
    let q4 = |q: DQuat| json!([q.x, q.y, q.z, q.w]);
    let mut d = Doc::base();
    d.json["nodes"] = json!([
        {"name": "parent", "mesh": 0, "translation": v3(tp), "rotation": q4(qp), "scale": v3(sp), "children": [3, 4]},
        {"name": "camera", "camera": 0, "translation": [0.0, 1.0, 12.0]},
        {"name": "lamp", "translation": [2.0, 4.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "child", "mesh": 0, "translation": v3(tc), "rotation": q4(qc), "scale": v3(sc)},
        {"name": "child-matrix", "mesh": 0, "matrix": child.to_cols_array()}
    ]);
    let s = load(&d.write_gltf(dir.path(), "hierarchy"));
    assert_eq!(s.faces.len(), 36, "three cubes of 12 triangles");
    let cube = cube_positions();
    // Triangle k of a cube instance: cube triangle k's corners under the world matrix `m`.
    let expected = |m: DMat4, k: usize| -> Vec<DVec3> {
        let p = |i: u16| cube[i as usize].map(f64::from);
        cube_triangles()[k].iter().map(|&i| m.transform_point3(DVec3::from_array(p(i)))).collect()
    };
    // Depth-first node order: the parent's cube, then the child's, then the matrix child's.
    for (what, first, m) in [
        ("parent (T·R·S)", 0, parent),
        ("child (parent · child)", 12, parent * child),
        ("matrix child (parent · matrix)", 24, parent * child),
    ] {
        for k in 0..12 {
            let err = corner_error(&s.faces[first + k], &expected(m, k));
            assert!(
                err < 1e-5,
                "the {what} cube's triangle {k} is {err:e} from the expected corners {:?}: {:?}",
                expected(m, k),
                s.faces[first + k].vertices
            );
        }
    }
}

/// The reference tracer's 64x48 image of a scene, as 8-bit sRGB.
fn image(gpu: &beamseg::gpu::Gpu, scene: &Scene) -> Vec<u8> {
    let effects = beamseg::scene::Effects::of(scene, scene.settings.max_level);
    let gscene = beamseg::render::GpuScene::upload(gpu, scene).unwrap();
    let ctx = beamseg::render::FrameContext::new(gpu, &gscene, scene, &effects, (64, 48));
    let r = beamseg::render::reference::render_reference(&ctx, 1).unwrap();
    beamseg::render::image::to_srgb8(&r.pixels.colors)
}

/// Claim (GPU): the glTF node scene renders like its TOML twin (at most 1% of the pixels differ
/// by more than one 8-bit level: the faces agree only to 1e-6, so an edge pixel may flip), and
/// the `.gltf` and `.glb` of one document render identically.
#[test]
fn gltf_images_equal_the_toml_twin_and_the_glb() {
    let dir = tempfile::tempdir().unwrap();
    let (gltf, by_hand) = node_scenes(dir.path());
    let d = Doc::base();
    let text = load(&d.write_gltf(dir.path(), "a"));
    let glb = load(&d.write_glb(dir.path(), "a"));
    gpu_common::with_gpu(|gpu| {
        let (a, b) = (image(gpu, &gltf), image(gpu, &by_hand));
        let off =
            a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 1)).count();
        assert!(off <= 64 * 48 / 100, "{off} of {} pixels differ between the glTF and the TOML", 64 * 48);
        let lit = a.chunks(4).filter(|p| p[0] > 40).count();
        assert!(lit > 100, "the cubes are seen and lit: {lit} bright pixels");
        assert!(image(gpu, &text) == image(gpu, &glb), ".gltf and .glb images differ");
    });
}

/// A scene's faces, material values, lights (printed) and camera with settings (printed).
type Content = (Vec<Face>, Vec<(DVec3, f64, f64, DVec3)>, String, String);

/// The scene without material names, sources and warnings (which name the file they came from).
fn content(s: &Scene) -> Content {
    let mats = s.materials.iter().map(|m| (m.color, m.kd, m.ks, m.tint)).collect();
    (s.faces.clone(), mats, format!("{:?}", s.lights), format!("{:?} {:?}", s.camera, s.settings))
}

/// Claim: one document written as `.gltf` with a data URI, as `.gltf` with an external `.bin`
/// and as `.glb` gives the same faces, materials, lights, camera and settings; the external
/// buffer is listed among the scene's sources.
#[test]
fn gltf_with_data_uri_external_buffer_and_glb_are_the_same_scene() {
    let dir = tempfile::tempdir().unwrap();
    let d = Doc::base();
    let embedded = load(&d.write_gltf(dir.path(), "a"));
    let external = load(&d.write_external(dir.path(), "b"));
    let glb = load(&d.write_glb(dir.path(), "c"));
    assert_eq!(embedded.faces.len(), 12);
    assert!(content(&embedded) == content(&external), "data URI and external buffer differ");
    assert!(content(&embedded) == content(&glb), ".gltf and .glb differ");
    assert!(external.sources.contains(&dir.path().join("b.bin")), "sources: {:?}", external.sources);
}

/// Claim: a TOML `type = "gltf"` object gets its transform (scale 2, then 90° about y, then
/// translate) on top of the node transforms, keeps its own materials, and the TOML's camera and
/// light win over the glTF's; without `[camera]` and `[[light]]` the glTF's are used, moved by the
/// object's transform.
#[test]
fn a_gltf_object_in_a_toml_scene_gets_its_transform() {
    let dir = tempfile::tempdir().unwrap();
    let d = Doc::base();
    d.write_gltf(dir.path(), "cube");
    let plain = load(&dir.path().join("cube.gltf"));
    let object = "[[object]]\ntype = \"gltf\"\nname = \"c\"\nfile = \"cube.gltf\"\nscale = 2.0\n\
                  rotate = [0.0, 90.0, 0.0]\ntranslate = [0.0, 0.0, -5.0]\n";
    let with_camera = format!(
        "[camera]\neye = [0.0, 2.0, 8.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 50.0\n\n\
         [[light]]\nposition = [0.0, 9.0, 0.0]\nintensity = [5.0, 5.0, 5.0]\n\n{object}"
    );
    let path = dir.path().join("with.toml");
    std::fs::write(&path, with_camera).unwrap();
    let s = load(&path);
    let rot = glam::DMat3::from_rotation_y(90f64.to_radians());
    let moved = |v: DVec3| rot * (2.0 * v) + DVec3::new(0.0, 0.0, -5.0);
    let worst = plain
        .faces
        .iter()
        .zip(&s.faces)
        .flat_map(|(f, g)| f.vertices.iter().zip(&g.vertices).map(|(v, w)| moved(*v).distance(*w)))
        .fold(0.0f64, f64::max);
    assert_eq!(s.faces.len(), plain.faces.len());
    assert!(worst < 1e-9, "vertices are off the transformed ones by {worst:e}");
    assert_eq!(s.objects[0].name, "c");
    assert_eq!(s.camera.fov_y_deg, 50.0, "the TOML camera wins");
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].intensity, DVec3::splat(5.0), "the TOML light wins");
    assert!(s.sources.contains(&dir.path().join("cube.gltf")), "{:?}", s.sources);

    let path = dir.path().join("without.toml");
    std::fs::write(&path, object).unwrap();
    let s = load(&path);
    let eye = moved(DVec3::new(0.0, 1.0, 6.0));
    assert!((s.camera.eye - eye).length() < 1e-9, "camera eye {} should be {eye}", s.camera.eye);
    let lamp = moved(DVec3::new(2.0, 4.0, 3.0));
    assert!((s.lights[0].position - lamp).length() < 1e-9, "light {} should be {lamp}", s.lights[0].position);
}

/// Claims about the mapping: metallic 1 / roughness 0 is a mirror with tint = base colour and
/// ks = KHR_materials_specular's specularFactor (1 without it); a rough metal stays diffuse;
/// a point light of I cd becomes intensity I / π; a double-sided primitive gives both sides;
/// a textured material warns once naming it; a LINES primitive is skipped with a warning.
#[test]
fn materials_lights_and_sides_follow_the_documented_rules() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::base();
    d.json["extensionsUsed"] = json!(["KHR_lights_punctual", "KHR_materials_specular"]);
    d.json["materials"] = json!([
        {"name": "chrome", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
        {"name": "half", "pbrMetallicRoughness": {"metallicFactor": 1.0, "roughnessFactor": 0.02},
         "extensions": {"KHR_materials_specular": {"specularFactor": 0.5}}},
        {"name": "brushed", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 1.0, "roughnessFactor": 0.4},
         "doubleSided": true}
    ]);
    d.json["textures"] = json!([{"source": 0}]);
    d.json["images"] = json!([{"uri": "wood.png"}]);
    d.json["meshes"][0]["primitives"] = json!([
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 0},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 1},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 2},
        {"attributes": {"POSITION": 0}, "indices": 1, "mode": 1}
    ]);
    let s = load(&d.write_gltf(dir.path(), "m"));
    let mat = |name: &str| s.materials.iter().find(|m| m.name.starts_with(name)).unwrap().clone();
    let chrome = mat("chrome");
    assert!(
        chrome.ks == 1.0 && (chrome.tint - DVec3::new(0.9, 0.8, 0.7)).length() < 1e-6 && chrome.kd == 0.0,
        "{chrome:?}"
    );
    let half = mat("half");
    assert!(half.ks == 0.5 && half.tint == DVec3::ONE, "{half:?}");
    let brushed = mat("brushed");
    assert!(!brushed.is_mirror() && brushed.color == DVec3::ONE, "{brushed:?}");
    assert_eq!(s.faces.len(), 12 + 12 + 24, "the double-sided cube counts twice");
    assert_eq!(s.mirror_count(), 24);
    let texture_warnings = s.warnings.iter().filter(|w| w.contains("textures are ignored")).count();
    assert_eq!(texture_warnings, 1, "{:?}", s.warnings);
    assert!(s.warnings.iter().any(|w| w.contains("brushed")), "{:?}", s.warnings);
    assert!(
        s.warnings.iter().any(|w| w.contains("primitives[3]") && w.contains("Lines")),
        "{:?}",
        s.warnings
    );
    let expected = 100.0 / std::f64::consts::PI;
    assert!(
        (s.lights[0].intensity.x - expected).abs() < 1e-9,
        "light {} should be {expected}",
        s.lights[0].intensity
    );
}

/// Claims: a node with a mirroring scale (-1 in x) keeps its faces counter-clockwise seen from
/// outside (every normal points away from the cube's centre); a strip and a fan of one quad give
/// two front-facing triangles; a file without lights gets one at the eye with a warning.
#[test]
fn mirrored_nodes_strips_fans_and_the_fallback_light() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::base();
    d.json["nodes"][0]["scale"] = json!([-1.0, 1.0, 1.0]);
    let s = load(&d.write_gltf(dir.path(), "mirrored"));
    let centre = DVec3::new(1.0, 0.5, 0.0);
    for (i, f) in s.faces.iter().enumerate() {
        assert!(f.plane.normal.dot(f.centroid() - centre) > 0.0, "face {i} points inward: {:?}", f.plane);
    }

    let mut d = Doc::base();
    // A unit quad in the xy-plane facing +z: strip order 0 1 3 2, fan order 0 1 2 3.
    let quad: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]]
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let (qv, ql) = d.push(&quad);
    let (sv, sl) = d.push(&[0u8, 1, 3, 2]);
    let (fv, fl) = d.push(&[0u8, 1, 2, 3]);
    let views = d.json["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": qv, "byteLength": ql}));
    views.push(json!({"buffer": 0, "byteOffset": sv, "byteLength": sl}));
    views.push(json!({"buffer": 0, "byteOffset": fv, "byteLength": fl}));
    let accs = d.json["accessors"].as_array_mut().unwrap();
    accs.push(json!({"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}));
    accs.push(json!({"bufferView": 3, "componentType": 5121, "count": 4, "type": "SCALAR"}));
    accs.push(json!({"bufferView": 4, "componentType": 5121, "count": 4, "type": "SCALAR"}));
    d.json["meshes"][0]["primitives"] = json!([
        {"attributes": {"POSITION": 2}, "indices": 3, "mode": 5},
        {"attributes": {"POSITION": 2}, "indices": 4, "mode": 6}
    ]);
    d.json["nodes"].as_array_mut().unwrap().truncate(2);
    d.json["scenes"][0]["nodes"] = json!([0, 1]);
    d.json["extensionsUsed"] = json!([]);
    d.json.as_object_mut().unwrap().remove("extensions");
    let s = load(&d.write_gltf(dir.path(), "strips"));
    assert_eq!(s.faces.len(), 4, "two triangles each from the strip and the fan");
    assert!(s.faces.iter().all(|f| (f.plane.normal - DVec3::Z).length() < 1e-12), "all face +z");
    assert_eq!(s.lights.len(), 1, "a fallback light");
    assert_eq!(s.lights[0].position, s.camera.eye, "at the eye");
    assert!(s.warnings.iter().any(|w| w.contains("no lights")), "{:?}", s.warnings);
}

/// Claim: a glTF file without a camera, given as the scene, is refused with a message that
/// suggests a TOML `[camera]`; in a TOML scene with `[camera]` it loads.
#[test]
fn a_gltf_without_a_camera_needs_a_toml_camera() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::base();
    d.json["nodes"][1].as_object_mut().unwrap().remove("camera");
    let path = d.write_gltf(dir.path(), "nocam");
    let err = load_scene(&path).expect_err("no camera");
    assert_eq!(err.kind, SceneErrorKind::MissingKey, "{err}");
    assert!(err.message.contains("[camera]"), "{err}");
    let toml = dir.path().join("s.toml");
    std::fs::write(&toml, "[camera]\neye = [0, 1, 6]\nlook_at = [0, 0, 0]\nfov = 45\n\n[[object]]\ntype = \"gltf\"\nfile = \"nocam.gltf\"\n")
        .unwrap();
    assert_eq!(load(&toml).faces.len(), 12);
}

/// One malformed file: how it is made from the base document, and what the error must say.
struct Bad {
    /// File stem, also the case's name.
    name: &'static str,
    /// Turns the base document into the malformed one.
    make: fn(&mut Doc),
    /// Write as `.glb` (with the bytes cut to `truncate` if given) instead of `.gltf`.
    glb: bool,
    /// Expected kind.
    kind: SceneErrorKind,
    /// Text the displayed error must contain (the element at fault).
    names: &'static str,
}

/// Writes one bad case and returns the loader's error.
fn bad_error(dir: &Path, b: &Bad) -> (PathBuf, SceneError) {
    let mut d = Doc::base();
    (b.make)(&mut d);
    let path = if b.glb {
        let mut bytes = d.glb_bytes();
        if b.name == "truncated-glb" {
            bytes.truncate(bytes.len() / 2);
        }
        let p = dir.join(format!("{}.glb", b.name));
        std::fs::write(&p, bytes).unwrap();
        p
    } else if b.name == "not-json" {
        let p = dir.join("not-json.gltf");
        std::fs::write(&p, "this is not { JSON").unwrap();
        p
    } else if b.name == "missing-buffer-file" {
        d.json["buffers"][0]["uri"] = json!("nowhere.bin");
        let p = dir.join("missing-buffer-file.gltf");
        std::fs::write(&p, serde_json::to_vec(&d.json_with(None)).unwrap()).unwrap();
        p
    } else {
        d.write_gltf(dir, b.name)
    };
    match load_scene(&path) {
        Ok(s) => panic!("{}: accepted with {} faces", b.name, s.faces.len()),
        Err(e) => (path, e),
    }
}

const BAD: &[Bad] = &[
    // glTF 1.0 and a future 3.0 parsed and were read as 2.0.
    Bad {
        name: "version-1",
        make: |d| d.json["asset"]["version"] = json!("1.0"),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "asset.version",
    },
    Bad {
        name: "version-3",
        make: |d| d.json["asset"]["version"] = json!("3.0"),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "asset.version",
    },
    Bad {
        name: "accessor-past-view",
        make: |d| d.json["accessors"][0]["count"] = json!(1000),
        glb: false,
        kind: SceneErrorKind::OutOfRange,
        names: "accessors[0]",
    },
    Bad {
        name: "index-out-of-range",
        make: |d| {
            // The first index (bytes 96..98 of the buffer: after 8 × 12 bytes of positions).
            d.bin[96..98].copy_from_slice(&99u16.to_le_bytes());
        },
        glb: false,
        kind: SceneErrorKind::BadIndex,
        names: "indices accessors[1]",
    },
    Bad {
        name: "missing-buffer-file",
        make: |_| {},
        glb: false,
        kind: SceneErrorKind::Io,
        names: "buffers[0]",
    },
    Bad {
        name: "position-of-shorts",
        make: |d| d.json["accessors"][0]["componentType"] = json!(5123),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "accessors[0]",
    },
    Bad {
        name: "indices-of-floats",
        make: |d| {
            d.json["accessors"][1]["componentType"] = json!(5126);
            d.json["accessors"][1]["count"] = json!(18);
        },
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "accessors[1]",
    },
    // FLOAT indices were blamed on the bufferView's size (36 floats do not fit in 72 bytes).
    Bad {
        name: "indices-of-floats-beyond-the-view",
        make: |d| d.json["accessors"][1]["componentType"] = json!(5126),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names:
            "meshes[0].primitives[0] indices accessors[1]: indices must be SCALAR of UNSIGNED_BYTE (5121), \
                UNSIGNED_SHORT (5123) or UNSIGNED_INT (5125), not Scalar of F32 (5126)",
    },
    // A node matrix with TRS beside it, a projective one and a shearing one were read silently
    // (the gltf crate takes the matrix and drops the TRS).
    Bad {
        name: "matrix-and-trs",
        make: |d| d.json["nodes"][0]["matrix"] = json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0.5, 0, 1]),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[0] \"cube\": has both `matrix` and `translation`",
    },
    Bad {
        name: "projective-matrix",
        make: |d| {
            let node = d.json["nodes"][0].as_object_mut().unwrap();
            node.remove("translation");
            node.insert("matrix".into(), json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5, 1, 0.5, 0, 1]));
        },
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[0] \"cube\": its `matrix` has the last row (0, 0, 0.5, 1), not (0, 0, 0, 1)",
    },
    Bad {
        name: "shearing-matrix",
        make: |d| {
            let node = d.json["nodes"][0].as_object_mut().unwrap();
            node.remove("translation");
            node.remove("name");
            node.insert("matrix".into(), json!([1, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 1, 0.5, 0, 1]));
        },
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[0]: its `matrix` has columns 0 and 1 at 45.0000°, not 90°",
    },
    Bad {
        name: "nan-position",
        make: |d| d.bin[12..16].copy_from_slice(&f32::NAN.to_le_bytes()),
        glb: false,
        kind: SceneErrorKind::InvalidNumber,
        names: "accessors[0]",
    },
    Bad {
        name: "node-cycle",
        make: |d| {
            d.json["nodes"][0]["children"] = json!([3]);
            d.json["nodes"].as_array_mut().unwrap().push(json!({"name": "loop", "children": [0]}));
        },
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[",
    },
    Bad {
        name: "two-parents",
        make: |d| {
            d.json["nodes"][1]["children"] = json!([3]);
            d.json["nodes"][2]["children"] = json!([3]);
            d.json["nodes"].as_array_mut().unwrap().push(json!({"mesh": 0}));
        },
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[3]",
    },
    Bad {
        name: "buffer-shorter-than-claimed",
        make: |d| d.json["buffers"][0]["byteLength"] = json!(100_000),
        glb: false,
        kind: SceneErrorKind::OutOfRange,
        names: "buffers[0]",
    },
    Bad {
        name: "view-past-buffer",
        make: |d| d.json["bufferViews"][1]["byteOffset"] = json!(4000),
        glb: false,
        kind: SceneErrorKind::OutOfRange,
        names: "bufferViews[1]",
    },
    Bad { name: "truncated-glb", make: |_| {}, glb: true, kind: SceneErrorKind::Syntax, names: "truncated" },
    Bad {
        name: "not-json",
        make: |_| {},
        glb: false,
        kind: SceneErrorKind::Syntax,
        names: "not a valid glTF",
    },
    Bad {
        name: "unknown-mode",
        make: |d| d.json["meshes"][0]["primitives"][0]["mode"] = json!(9),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "meshes[0].primitives[0].mode",
    },
    Bad {
        name: "accessor-index-out-of-bounds",
        make: |d| d.json["meshes"][0]["primitives"][0]["indices"] = json!(7),
        glb: false,
        kind: SceneErrorKind::BadIndex,
        names: "meshes[0].primitives[0].indices",
    },
    Bad {
        name: "zero-quaternion",
        make: |d| d.json["nodes"][0]["rotation"] = json!([0.0, 0.0, 0.0, 0.0]),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "nodes[0].rotation",
    },
    Bad {
        name: "too-many-faces",
        make: |d| d.json["accessors"][1]["count"] = json!(9_000_000),
        glb: false,
        kind: SceneErrorKind::TooManyFaces,
        names: "meshes[0].primitives[0]",
    },
    Bad {
        name: "bad-base64",
        make: |d| d.json["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@@"),
        glb: false,
        kind: SceneErrorKind::InvalidValue,
        names: "buffers[0]",
    },
    Bad {
        // Found by the gltf_loader fuzz target: gltf-json's own validation indexed the accessors
        // with this before checking it, and panicked.
        name: "position-accessor-out-of-bounds",
        make: |d| d.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(6),
        glb: false,
        kind: SceneErrorKind::BadIndex,
        names: "meshes[0].primitives[0].attributes.POSITION",
    },
    Bad {
        name: "bin-chunk-missing",
        make: |d| d.json["buffers"][0]["uri"] = Value::Null,
        glb: false,
        kind: SceneErrorKind::MissingKey,
        names: "buffers[0]",
    },
];

/// Claim: every malformed file is refused, without a panic, with the expected kind, an error
/// whose file is the glTF file and whose text names the element at fault.
#[test]
fn malformed_gltf_files_are_refused_naming_the_file_and_element() {
    let dir = tempfile::tempdir().unwrap();
    for b in BAD {
        let (path, err) = bad_error(dir.path(), b);
        let shown = err.to_string();
        assert_eq!(err.kind, b.kind, "{}: {shown}", b.name);
        assert_eq!(err.file, path, "{}: the error names another file: {shown}", b.name);
        assert!(shown.starts_with(&path.display().to_string()), "{}: {shown}", b.name);
        assert!(shown.contains(b.names), "{}: does not name `{}`: {shown}", b.name, b.names);
    }
}

/// `KHR_materials_transmission` with a factor of at least 0.5, plus `KHR_materials_ior`, reads as
/// glass of that index tinted by the base colour; a factor below 0.5 stays diffuse, and no ior
/// gives glTF's default 1.5.
#[test]
fn transmission_with_ior_reads_as_glass() {
    let dir = tempfile::tempdir().unwrap();
    for (factor, ior, want) in
        [(0.9, Some(1.45), Some(1.45)), (0.5, None, Some(1.5)), (0.3, Some(1.45), None)]
    {
        let mut d = Doc::base();
        d.json["extensionsUsed"] =
            json!(["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior"]);
        let mut ext = json!({"KHR_materials_transmission": {"transmissionFactor": factor}});
        if let Some(ior) = ior {
            ext["KHR_materials_ior"] = json!({"ior": ior});
        }
        d.json["materials"][0]["extensions"] = ext;
        let s = load(&d.write_gltf(dir.path(), "glass"));
        let m = s.material_of(0);
        match want {
            Some(ior) => {
                let g = m.glass.unwrap_or_else(|| panic!("factor {factor}: not glass: {m:?}"));
                assert!((g.ior - ior).abs() < 1e-6, "factor {factor}: ior {}", g.ior);
                assert!((g.tint - DVec3::new(0.8, 0.4, 0.1)).length() < 1e-6, "tint {}", g.tint);
            }
            None => assert!(!m.is_glass() && m.kd == 1.0, "factor {factor}: {m:?}"),
        }
    }
}

/// A glTF file is one object, so its glass is checked on its glass faces alone: a closed glass
/// cube beside an open diffuse box (five of its six sides) loads, and the same open box made of
/// glass is refused, naming an open edge.
#[test]
fn glass_in_a_gltf_file_is_closed_by_its_glass_faces_alone() {
    let dir = tempfile::tempdir().unwrap();
    for open_glass in [false, true] {
        let mut d = Doc::base();
        d.json["extensionsUsed"] = json!(["KHR_lights_punctual", "KHR_materials_transmission"]);
        d.json["materials"] = json!([
            {"name": "orange", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.4, 0.1, 1.0], "metallicFactor": 0.0}},
            {"name": "glass", "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}}
        ]);
        // Accessor 2: the first 30 indices, five of the cube's six sides.
        d.json["accessors"]
            .as_array_mut()
            .unwrap()
            .push(json!({"bufferView": 1, "componentType": 5123, "count": 30, "type": "SCALAR"}));
        let (open_material, closed_material) = if open_glass { (1, 0) } else { (0, 1) };
        d.json["meshes"] = json!([
            {"primitives": [{"attributes": {"POSITION": 0}, "indices": 2, "material": open_material}]},
            {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": closed_material}]}
        ]);
        d.json["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!({"name": "glass-cube", "mesh": 1, "translation": [-2.0, 0.5, 0.0]}));
        d.json["scenes"][0]["nodes"] = json!([0, 1, 2, 3]);
        let path = d.write_gltf(dir.path(), "glass-beside-open");
        match load_scene(&path) {
            Ok(s) if !open_glass => {
                assert_eq!(s.glass_count(), 12, "the glass cube's 12 triangles");
                assert_eq!(s.faces.len(), 22, "10 triangles of the open box beside them");
            }
            Err(e) if open_glass => {
                assert!(e.is(SceneErrorKind::Glass) && e.to_string().contains("edge from"), "{e}")
            }
            other => panic!("open glass {open_glass}: {other:?}"),
        }
    }
}
