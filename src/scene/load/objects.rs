//! Object kinds → indexed polygon meshes in world space, plus the orientation check of closed solids.

use super::gltf::GltfExtras;
use super::raw::{RawObject, RawScale, V3};
use super::FileContext;
use crate::scene::{SceneError, SceneErrorKind, MAX_FACES};
use glam::{DMat3, DVec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::ops::Range;
use toml::Spanned;

/// One polygon of an object before clean-up: indices into [`Mesh::vertices`].
#[derive(Debug, Clone)]
pub(super) struct MeshFace {
    /// Vertex indices, counter-clockwise seen from the front.
    pub idx: Vec<usize>,
    /// Material index.
    pub material: usize,
    /// How messages name this face within its object (`3`, `+y`, `top`).
    pub label: Label,
    /// Where in the TOML the face comes from, if anywhere more precise than the object.
    pub span: Option<Range<usize>>,
}

/// A face's name in messages: its number in a file, or a word. Numbers are formatted only when a
/// message needs them (a million-face mesh made a million strings that no message used).
#[derive(Debug, Clone)]
pub(super) enum Label {
    /// The face's index in its file or list.
    Index(usize),
    /// A name (`+y`, `top`, `side 3`, a glTF triangle).
    Text(String),
}

impl std::fmt::Display for Label {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Label::Index(i) => write!(f, "{i}"),
            Label::Text(t) => f.write_str(t),
        }
    }
}

/// Whether an object's faces must bound a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Closure {
    /// A generated solid (box, thick plate, prism): must be closed and outward.
    Solid,
    /// User geometry (polyhedron, mesh): checked only if every edge has exactly two faces.
    IfClosed,
    /// Single faces (quad, thin plate): never checked.
    Open,
}

/// An object's polygons in world space.
#[derive(Debug)]
pub(super) struct Mesh {
    /// Vertex positions (world space once [`transform`] has run).
    pub vertices: Vec<DVec3>,
    /// Polygons.
    pub faces: Vec<MeshFace>,
    /// Which orientation check applies.
    pub closure: Closure,
    /// Materials of the object's own (an OBJ's MTL with `obj_materials`), referred to by faces as
    /// `OWN_MATERIAL + k`; the builder appends them to the scene's and renumbers.
    pub own_materials: Vec<crate::scene::Material>,
}

/// Material indices from here on refer to [`Mesh::own_materials`].
pub(super) const OWN_MATERIAL: usize = usize::MAX / 2;

/// Keys each object kind allows beyond type, name, material and the transform.
const KIND_KEYS: &[(&str, &[&str])] = &[
    ("box", &["min", "max", "face_materials"]),
    ("quad", &["vertices"]),
    ("plate", &["size", "thickness", "side_material"]),
    ("prism", &["base", "height", "side_material", "cap_material"]),
    ("polyhedron", &["vertices", "faces"]),
    ("mesh", &["file", "obj_materials"]),
    ("gltf", &["file"]),
];

/// Box face labels in the order [`box_faces`] produces them.
const BOX_LABELS: [&str; 6] = ["+x", "-x", "+y", "-y", "+z", "-z"];

/// Builds object `index` in local coordinates, then applies its transform (to a glTF object's
/// camera and lights too).
pub(super) fn build(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    element: &str,
) -> Result<(Mesh, Option<GltfExtras>), SceneError> {
    let kind = obj.kind.get_ref().as_str();
    let unknown_kind = || {
        let kinds: Vec<&str> = KIND_KEYS.iter().map(|(k, _)| *k).collect();
        ctx.err(
            SceneErrorKind::InvalidValue,
            element,
            Some(obj.kind.span()),
            format!("unknown object type `{kind}`, expected one of {}", kinds.join(", ")),
        )
    };
    let Some((_, allowed)) = KIND_KEYS.iter().find(|(k, _)| *k == kind) else {
        return Err(unknown_kind());
    };
    for (key, span) in obj.present_keys() {
        if !allowed.contains(&key) {
            return Err(ctx.err(
                SceneErrorKind::UnknownKey,
                element,
                Some(span),
                format!("key `{key}` is not allowed for a {kind} object (allowed: {})", allowed.join(", ")),
            ));
        }
    }
    // A glTF object's faces have the file's own materials; `material` only fills in for
    // primitives without one.
    let material = match (&obj.material, kind) {
        (Some(m), _) => Some(ctx.material(m, element)?),
        (None, "gltf") => None,
        (None, _) => {
            return Err(ctx.err(
                SceneErrorKind::MissingKey,
                element,
                Some(obj.kind.span()),
                format!("a {kind} object needs `material`"),
            ))
        }
    };
    if kind == "gltf" {
        let file = require(ctx, &obj.file, "file", kind, element, obj)?;
        let path = ctx.dir.join(file.get_ref());
        if !path.is_file() {
            return Err(ctx.err(
                SceneErrorKind::Io,
                element,
                Some(file.span()),
                format!("cannot read glTF file `{}`: not a regular file, or missing", path.display()),
            ));
        }
        let (mut mesh, mut extras) = super::gltf::read(&path, material)?;
        transform(ctx, obj, element, &mut mesh, Some(&mut extras))?;
        return Ok((mesh, Some(extras)));
    }
    let material = material.expect("only gltf objects go without a material");
    let mut mesh = match kind {
        "box" => box_object(ctx, obj, kind, element, material)?,
        "quad" => quad_object(ctx, obj, kind, element, material)?,
        "plate" => plate_object(ctx, obj, kind, element, material)?,
        "prism" => prism(ctx, obj, kind, element, material)?,
        "polyhedron" => polyhedron(ctx, obj, kind, element, material)?,
        "mesh" => obj_mesh(ctx, obj, kind, element, material)?,
        _ => return Err(unknown_kind()),
    };
    transform(ctx, obj, element, &mut mesh, None)?;
    Ok((mesh, None))
}

/// A `box` object: six faces, `face_materials` by face label.
fn box_object(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let min = require(ctx, &obj.min, "min", kind, element, obj)?;
    let max = require(ctx, &obj.max, "max", kind, element, obj)?;
    let (lo, hi) = (DVec3::from(*min.get_ref()), DVec3::from(*max.get_ref()));
    if !(lo.cmplt(hi).all()) {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            Some(max.span()),
            format!("box `max` {hi} must exceed `min` {lo} in every coordinate"),
        ));
    }
    let mut mats = [material; 6];
    if let Some(fm) = &obj.face_materials {
        for (key, name) in fm.get_ref() {
            let Some(k) = BOX_LABELS.iter().position(|l| l == key.get_ref()) else {
                return Err(ctx.err(
                    SceneErrorKind::UnknownKey,
                    element,
                    Some(key.span()),
                    format!(
                        "unknown box face `{}` in `face_materials`, expected one of {}",
                        key.get_ref(),
                        BOX_LABELS.join(" ")
                    ),
                ));
            };
            mats[k] = ctx.material(name, element)?;
        }
    }
    Ok(box_mesh(lo, hi, mats))
}

/// A `quad` object: one convex polygon.
fn quad_object(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let verts = require(ctx, &obj.vertices, "vertices", kind, element, obj)?;
    if verts.get_ref().len() < 3 {
        return Err(ctx.err(
            SceneErrorKind::BadIndex,
            element,
            Some(verts.span()),
            format!("a quad needs at least 3 vertices, {} given", verts.get_ref().len()),
        ));
    }
    let vertices: Vec<DVec3> = verts.get_ref().iter().map(|v| DVec3::from(*v.get_ref())).collect();
    let idx = (0..vertices.len()).collect();
    Ok(Mesh {
        vertices,
        faces: vec![MeshFace { idx, material, label: Label::Index(0), span: Some(verts.span()) }],
        closure: Closure::Open,
        own_materials: Vec::new(),
    })
}

/// A `plate` object: one face, or a thin box with `thickness`.
fn plate_object(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let size = require(ctx, &obj.size, "size", kind, element, obj)?;
    let [w, d] = size.get_ref().0;
    if !(w > 0.0 && d > 0.0) {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            Some(size.span()),
            format!("plate `size` [{w}, {d}] must be positive"),
        ));
    }
    let (hw, hd) = (0.5 * w, 0.5 * d);
    Ok(match &obj.thickness {
        Some(t) => {
            let t_val = *t.get_ref();
            if t_val <= 0.0 {
                return Err(ctx.err(
                    SceneErrorKind::OutOfRange,
                    element,
                    Some(t.span()),
                    format!("plate `thickness` = {t_val} must be > 0"),
                ));
            }
            let side = match &obj.side_material {
                Some(s) => ctx.material(s, element)?,
                None => material,
            };
            let mut mats = [side; 6];
            mats[2] = material;
            box_mesh(DVec3::new(-hw, -t_val, -hd), DVec3::new(hw, 0.0, hd), mats)
        }
        None => {
            if let Some(s) = &obj.side_material {
                return Err(ctx.err(
                    SceneErrorKind::UnknownKey,
                    element,
                    Some(s.span()),
                    "`side_material` needs `thickness`: a plate without thickness has one face",
                ));
            }
            let vertices = vec![
                DVec3::new(-hw, 0.0, -hd),
                DVec3::new(-hw, 0.0, hd),
                DVec3::new(hw, 0.0, hd),
                DVec3::new(hw, 0.0, -hd),
            ];
            Mesh {
                vertices,
                faces: vec![MeshFace {
                    idx: vec![0, 1, 2, 3],
                    material,
                    label: Label::Text("+y".into()),
                    span: None,
                }],
                closure: Closure::Open,
                own_materials: Vec::new(),
            }
        }
    })
}

/// The value of a required key, or a MissingKey error pointing at the object's `type`.
fn require<'a, T>(
    ctx: &FileContext<'_>,
    v: &'a Option<T>,
    key: &str,
    kind: &str,
    element: &str,
    obj: &RawObject,
) -> Result<&'a T, SceneError> {
    v.as_ref().ok_or_else(|| {
        ctx.err(
            SceneErrorKind::MissingKey,
            element,
            Some(obj.kind.span()),
            format!("a {kind} object needs `{key}`"),
        )
    })
}

/// An axis-aligned box; `mats` in [`BOX_LABELS`] order. Outward counter-clockwise by construction.
fn box_mesh(lo: DVec3, hi: DVec3, mats: [usize; 6]) -> Mesh {
    // Vertex i has x from bit 0, y from bit 1, z from bit 2 (0 = lo, 1 = hi).
    let vertices = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 != 0 { hi.x } else { lo.x },
                if i & 2 != 0 { hi.y } else { lo.y },
                if i & 4 != 0 { hi.z } else { lo.z },
            )
        })
        .collect();
    let quads: [[usize; 4]; 6] = [
        [1, 3, 7, 5], // +x
        [0, 4, 6, 2], // -x
        [2, 6, 7, 3], // +y
        [0, 1, 5, 4], // -y
        [4, 5, 7, 6], // +z
        [0, 2, 3, 1], // -z
    ];
    let faces = quads
        .iter()
        .zip(BOX_LABELS)
        .zip(mats)
        .map(|((q, label), material)| MeshFace {
            idx: q.to_vec(),
            material,
            label: Label::Text(label.into()),
            span: None,
        })
        .collect();
    Mesh { vertices, faces, closure: Closure::Solid, own_materials: Vec::new() }
}

/// An extruded polygon from y = 0 to y = height; caps are split into convex pieces later.
fn prism(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let base = require(ctx, &obj.base, "base", kind, element, obj)?;
    let height = require(ctx, &obj.height, "height", kind, element, obj)?;
    let h = *height.get_ref();
    if h <= 0.0 {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            Some(height.span()),
            format!("prism `height` = {h} must be > 0"),
        ));
    }
    // Repeated points would only make zero-area side walls.
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for p in base.get_ref() {
        if pts.last() != Some(p.get_ref()) {
            pts.push(p.get_ref().0);
        }
    }
    while pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    if pts.len() < 3 {
        return Err(ctx.err(
            SceneErrorKind::BadIndex,
            element,
            Some(base.span()),
            format!("a prism `base` needs at least 3 distinct points, {} given", pts.len()),
        ));
    }
    // y component of the Newell normal of the top cap (x, h, z): positive means counter-clockwise
    // seen from +y, which the construction below needs.
    let n = pts.len();
    let ny: f64 = (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            a[1] * b[0] - a[0] * b[1]
        })
        .sum();
    if ny == 0.0 {
        return Err(ctx.err(
            SceneErrorKind::InvalidValue,
            element,
            Some(base.span()),
            "prism `base` polygon has zero area",
        ));
    }
    if ny < 0.0 {
        pts.reverse();
    }
    let side = match &obj.side_material {
        Some(s) => ctx.material(s, element)?,
        None => material,
    };
    let cap = match &obj.cap_material {
        Some(s) => ctx.material(s, element)?,
        None => material,
    };
    let mut vertices: Vec<DVec3> = pts.iter().map(|p| DVec3::new(p[0], 0.0, p[1])).collect();
    vertices.extend(pts.iter().map(|p| DVec3::new(p[0], h, p[1])));
    let mut faces = vec![
        MeshFace {
            idx: (n..2 * n).collect(),
            material: cap,
            label: Label::Text("top".into()),
            span: Some(base.span()),
        },
        MeshFace {
            idx: (0..n).rev().collect(),
            material: cap,
            label: Label::Text("bottom".into()),
            span: Some(base.span()),
        },
    ];
    for i in 0..n {
        let j = (i + 1) % n;
        // Bottom edge i → j runs counter-clockwise seen from above, so (b_i, b_j, t_j, t_i)
        // has the outward normal edge × up.
        faces.push(MeshFace {
            idx: vec![i, j, n + j, n + i],
            material: side,
            label: Label::Text(format!("side {i}")),
            span: Some(base.span()),
        });
    }
    Ok(Mesh { vertices, faces, closure: Closure::Solid, own_materials: Vec::new() })
}

/// Inline vertices and index faces.
fn polyhedron(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let verts = require(ctx, &obj.vertices, "vertices", kind, element, obj)?;
    let faces = require(ctx, &obj.faces, "faces", kind, element, obj)?;
    let vertices: Vec<DVec3> = verts.get_ref().iter().map(|v| DVec3::from(*v.get_ref())).collect();
    let nv = vertices.len();
    let mut out = Vec::with_capacity(faces.get_ref().len());
    for (fi, face) in faces.get_ref().iter().enumerate() {
        let face_el = format!("{element} face {fi}");
        if face.get_ref().len() < 3 {
            return Err(ctx.err(
                SceneErrorKind::BadIndex,
                &face_el,
                Some(face.span()),
                format!("a face needs at least 3 vertex indices, {} given", face.get_ref().len()),
            ));
        }
        let mut idx = Vec::with_capacity(face.get_ref().len());
        for i in face.get_ref() {
            let v = *i.get_ref();
            if v < 0 || v as u64 >= nv as u64 {
                return Err(ctx.err(
                    SceneErrorKind::BadIndex,
                    &face_el,
                    Some(i.span()),
                    if nv == 0 {
                        format!("vertex index {v} is out of range: the object has no vertices")
                    } else {
                        format!(
                            "vertex index {v} is out of range: the object has {nv} vertices (0 to {})",
                            nv - 1
                        )
                    },
                ));
            }
            idx.push(v as usize);
        }
        out.push(MeshFace { idx, material, label: Label::Index(fi), span: Some(face.span()) });
    }
    Ok(Mesh { vertices, faces: out, closure: Closure::IfClosed, own_materials: Vec::new() })
}

/// A Wavefront OBJ file, polygons kept as polygons.
fn obj_mesh(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let file = require(ctx, &obj.file, "file", kind, element, obj)?;
    let path = ctx.dir.join(file.get_ref());
    let obj_err = |msg: String| ctx.err(SceneErrorKind::ObjFile, element, Some(file.span()), msg);
    let bytes = super::read_input(&path, super::MAX_MESH_BYTES)
        .map_err(|e| obj_err(format!("cannot read OBJ file `{}`: {e}", path.display())))?;
    // tobj drops faces of fewer than 3 vertices silently and reports parse errors without a line:
    // a scan of our own names the line first. It runs beside tobj's parse (a third of a 1M-face
    // load before), and its finding wins over whatever tobj made of the file.
    // The struct update keeps this compiling when another crate turns on tobj's optional fields.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials come from the scene file unless `obj_materials` asks for the OBJ's own libraries.
    let own = obj.obj_materials.as_ref().is_some_and(|b| *b.get_ref());
    let obj_dir = path.parent().map_or_else(|| ctx.dir.to_path_buf(), |d| d.to_path_buf());
    let mtl_problem: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    let set_problem = |why: String| *mtl_problem.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
    let (problem, parsed) = rayon::join(
        || obj_first_problem(&bytes),
        || {
            tobj::load_obj_buf(&mut bytes.as_slice(), &options, |lib| {
                if !own {
                    return Err(tobj::LoadError::GenericFailure);
                }
                let lib_path = obj_dir.join(lib);
                match super::read_input(&lib_path, super::MAX_SCENE_BYTES) {
                    Ok(text) => tobj::load_mtl_buf(&mut text.as_slice()).inspect_err(|e| {
                        set_problem(format!("cannot parse material library `{}`: {e}", lib_path.display()));
                    }),
                    Err(e) => {
                        set_problem(format!("cannot read material library `{}`: {e}", lib_path.display()));
                        Err(tobj::LoadError::OpenFileFailed)
                    }
                }
            })
        },
    );
    if let Some((line, why)) = problem {
        return Err(obj_err(format!("OBJ file `{}` line {line}: {why}", path.display())));
    }
    let (models, mtl) =
        parsed.map_err(|e| obj_err(format!("cannot parse OBJ file `{}`: {e}", path.display())))?;
    let own_materials = if own {
        if let Some(why) = mtl_problem.into_inner().unwrap_or_else(|e| e.into_inner()) {
            return Err(obj_err(format!("OBJ file `{}` (`obj_materials = true`): {why}", path.display())));
        }
        let mtl = mtl.unwrap_or_default();
        let file_name = file.get_ref();
        mtl.iter().map(|m| mtl_material(m, file_name).map_err(&obj_err)).collect::<Result<Vec<_>, _>>()?
    } else {
        Vec::new()
    };
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = vertices.len();
        if let Some(k) = m.positions.iter().position(|v| !v.is_finite()) {
            return Err(obj_err(format!(
                "OBJ file `{}`: vertex {} of object `{}` has a coordinate that is not a finite number ({})",
                path.display(),
                vertices.len() + k / 3 + 1,
                model.name,
                m.positions[k]
            )));
        }
        vertices
            .extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        let nv = m.positions.len() / 3;
        let arities: Vec<usize> = if m.face_arities.is_empty() {
            vec![3; m.indices.len() / 3]
        } else {
            m.face_arities.iter().map(|&a| a as usize).collect()
        };
        if faces.len() + arities.len() > MAX_FACES {
            return Err(ctx.err(
                SceneErrorKind::TooManyFaces,
                element,
                Some(file.span()),
                format!(
                    "OBJ file `{}` has more than {MAX_FACES} faces; beamseg refuses scenes that large \
                     (their GPU tables would exceed the per-buffer limit)",
                    path.display()
                ),
            ));
        }
        let mut at = 0;
        for arity in arities {
            let Some(ids) = m.indices.get(at..at + arity) else {
                return Err(obj_err(format!("OBJ file `{}` has a truncated face list", path.display())));
            };
            at += arity;
            let fi = faces.len();
            if arity < 3 {
                return Err(ctx.err(
                    SceneErrorKind::BadIndex,
                    &format!("{element} face {fi}"),
                    Some(file.span()),
                    format!("OBJ file `{}`: face with {arity} vertices", path.display()),
                ));
            }
            if let Some(bad) = ids.iter().find(|&&i| i as usize >= nv) {
                return Err(ctx.err(
                    SceneErrorKind::BadIndex,
                    &format!("{element} face {fi}"),
                    Some(file.span()),
                    format!("OBJ file `{}`: vertex index {bad} out of range ({nv} vertices)", path.display()),
                ));
            }
            faces.push(MeshFace {
                idx: ids.iter().map(|&i| base + i as usize).collect(),
                material: match m.material_id {
                    Some(k) if k < own_materials.len() => OWN_MATERIAL + k,
                    _ => material,
                },
                label: Label::Index(fi),
                span: None,
            });
        }
    }
    Ok(Mesh { vertices, faces, closure: Closure::IfClosed, own_materials })
}

/// A beamseg material from an MTL material (`obj_materials = true`): `Kd` is the diffuse colour;
/// `illum` 3, 5 or 7, or `Ks` with `Ns` ≥ 1000, makes a mirror with `ks` = the largest component of
/// `Ks` and `tint` = `Ks` / `ks` (a zero `Ks` stays diffuse). Named `NAME (FILE)`.
fn mtl_material(m: &tobj::Material, file: &str) -> Result<crate::scene::Material, String> {
    let name = format!("{} ({file})", m.name);
    let unit = |what: &str, v: [f32; 3]| -> Result<DVec3, String> {
        let d = DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
        if d.is_finite() && d.min_element() >= 0.0 && d.max_element() <= 1.0 {
            Ok(d)
        } else {
            Err(format!("material `{}` in its MTL: `{what}` {d} must be in [0, 1]", m.name))
        }
    };
    let color = match m.diffuse {
        Some(kd) => unit("Kd", kd)?,
        None => DVec3::splat(0.8),
    };
    let specular = m.specular.map(|ks| unit("Ks", ks)).transpose()?.unwrap_or(DVec3::ZERO);
    let shiny = m.shininess.is_some_and(|ns| ns >= 1000.0);
    let mirror_illum = matches!(m.illumination_model, Some(3 | 5 | 7));
    let ks = specular.max_element();
    if (mirror_illum || shiny) && ks > 0.0 {
        Ok(crate::scene::Material { name, color, kd: 1.0, ks, tint: specular / ks, fresnel: false })
    } else {
        Ok(crate::scene::Material { name, color, kd: 1.0, ks: 0.0, tint: DVec3::ONE, fresnel: false })
    }
}

/// The per-axis scale factors; zero would flatten the object, so it is rejected.
fn scale_of(ctx: &FileContext<'_>, s: &Spanned<RawScale>, element: &str) -> Result<DVec3, SceneError> {
    let v = match *s.get_ref() {
        RawScale::Uniform(k) => DVec3::splat(k),
        RawScale::Axes(a) => DVec3::from(a),
    };
    if v.x == 0.0 || v.y == 0.0 || v.z == 0.0 {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            Some(s.span()),
            format!("`scale` {v} must be nonzero in every component"),
        ));
    }
    Ok(v)
}

/// Applies scale, then rotation (about x, then y, then z), then translation, and keeps faces
/// counter-clockwise when the scale mirrors the object.
fn transform(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    element: &str,
    mesh: &mut Mesh,
    extras: Option<&mut GltfExtras>,
) -> Result<(), SceneError> {
    let scale = match &obj.scale {
        Some(s) => scale_of(ctx, s, element)?,
        None => DVec3::ONE,
    };
    let deg = |v: &Option<V3>| v.as_ref().map_or(DVec3::ZERO, |v| DVec3::from(*v.get_ref()));
    // Reduced mod 360 in f64 first (exact): 1e20 degrees is exactly 280, but its radians are not.
    let r = deg(&obj.rotate);
    let r = DVec3::new(r.x % 360.0, r.y % 360.0, r.z % 360.0);
    let rot = DMat3::from_rotation_z(r.z.to_radians())
        * DMat3::from_rotation_y(r.y.to_radians())
        * DMat3::from_rotation_x(r.x.to_radians());
    let t = deg(&obj.translate);
    let identity = scale == DVec3::ONE && r == DVec3::ZERO && t == DVec3::ZERO;
    if !identity {
        for v in &mut mesh.vertices {
            *v = rot * (*v * scale) + t;
        }
        if let Some(x) = extras {
            if let Some(c) = &mut x.camera {
                let dir = rot * ((c.look_at - c.eye) * scale);
                c.eye = rot * (c.eye * scale) + t;
                c.look_at = c.eye + dir.normalize();
                c.up = (rot * (c.up * scale)).normalize();
            }
            for l in &mut x.lights {
                l.position = rot * (l.position * scale) + t;
            }
        }
    }
    // The f32 range of the GPU (see `scene::MAX_COORD`), checked before anything else is derived
    // from the vertices (a far-out vertex used to be reported as a solid that is "not closed").
    if let Some(v) = mesh.vertices.iter().find(|v| v.is_nan() || v.abs().max_element() > super::MAX_COORD) {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            obj.translate.as_ref().map(|t| t.span()).or_else(|| obj.scale.as_ref().map(|s| s.span())),
            format!(
                "a vertex lies at {v} after the transform, too far out; beamseg computes in f32 on the GPU \
                 and supports coordinates within ±{:e}",
                super::MAX_COORD
            ),
        ));
    }
    if scale.x * scale.y * scale.z < 0.0 {
        for f in &mut mesh.faces {
            f.idx.reverse();
        }
    }
    Ok(())
}

/// For closed solids: every edge traversed once in each direction and positive volume. Returns
/// whether the mesh is a closed, outward solid.
pub(super) fn check_winding(
    ctx: &FileContext<'_>,
    mesh: &Mesh,
    element: &str,
    span: Option<Range<usize>>,
) -> Result<bool, SceneError> {
    if mesh.closure == Closure::Open {
        return Ok(false);
    }
    // Weld by exact position, so that meshes listing one corner twice still count as closed.
    let mut canon: HashMap<[u64; 3], usize> = HashMap::default();
    canon.reserve(mesh.vertices.len());
    let weld: Vec<usize> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| {
            // + 0.0 folds -0.0 into 0.0 so both weld together.
            let key = [(v.x + 0.0).to_bits(), (v.y + 0.0).to_bits(), (v.z + 0.0).to_bits()];
            *canon.entry(key).or_insert(i)
        })
        .collect();
    // Edges as (low vertex, high vertex, whether it runs low to high, face), packed into one
    // u128 (32 bits each) and sorted on all cores: the uses of one edge are a run, each direction
    // in face order. (One sort of a flat list: a map of vectors made three million small vectors
    // for a million faces, and sorting tuples of four usizes moved twice the bytes.)
    let pack = |lo: usize, hi: usize, up: bool, face: usize| -> u128 {
        (lo as u128) << 96 | (hi as u128) << 64 | (up as u128) << 32 | face as u128
    };
    let unpack = |e: u128| -> (usize, usize, bool, usize) {
        let w = |k: u32| ((e >> k) & 0xffff_ffff) as usize;
        (w(96), w(64), w(32) == 1, w(0))
    };
    let mut edges: Vec<u128> = Vec::with_capacity(mesh.faces.iter().map(|f| f.idx.len()).sum());
    let mut l: Vec<usize> = Vec::new();
    // The signed volume, from the same welded loops (read only once the mesh proves closed).
    let c = mesh.vertices.iter().copied().sum::<DVec3>() / mesh.vertices.len().max(1) as f64;
    let mut volume = 0.0;
    for (fi, f) in mesh.faces.iter().enumerate() {
        l.clear();
        for &i in &f.idx {
            let w = weld[i];
            if l.last() != Some(&w) {
                l.push(w);
            }
        }
        while l.len() > 1 && l.first() == l.last() {
            l.pop();
        }
        for k in 1..l.len().saturating_sub(1) {
            let (p, q, r) = (mesh.vertices[l[0]] - c, mesh.vertices[l[k]] - c, mesh.vertices[l[k + 1]] - c);
            volume += p.dot(q.cross(r)) / 6.0;
        }
        if l.len() < 2 {
            continue;
        }
        for k in 0..l.len() {
            let (a, b) = (l[k], l[(k + 1) % l.len()]);
            edges.push(pack(a.min(b), a.max(b), a < b, fi));
        }
    }
    edges.par_sort_unstable();
    // Closed: every edge used exactly twice. Then consistent: never twice in one direction; the
    // reported pair is the one with the least directed edge (from, to), its faces in face order.
    let mut closed = true;
    let mut twice: Option<((usize, usize), [usize; 2])> = None;
    for run in edges.chunk_by(|x, y| x >> 64 == y >> 64) {
        if run.len() != 2 {
            closed = false;
            break;
        }
        let (e0, e1) = (unpack(run[0]), unpack(run[1]));
        if e0.2 == e1.2 {
            let from_to = if e0.2 { (e0.0, e0.1) } else { (e0.1, e0.0) };
            if twice.is_none_or(|(e, _)| from_to < e) {
                twice = Some((from_to, [e0.3, e1.3]));
            }
        }
    }
    if !closed {
        if mesh.closure == Closure::Solid {
            return Err(ctx.err(
                SceneErrorKind::WindingInconsistent,
                element,
                span.clone(),
                "generated solid is not closed",
            ));
        }
        return Ok(false);
    }
    if let Some(((a, b), fs)) = twice {
        let label = |fi: usize| mesh.faces[fi].label.to_string();
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            mesh.faces[fs[1]].span.clone().or(span),
            format!(
                "faces {} and {} both run from vertex {a} to vertex {b}: the faces of a closed solid must all be \
                 counter-clockwise seen from outside",
                label(fs[0]),
                label(fs[1])
            ),
        ));
    }
    if mesh.faces.is_empty() {
        return Err(ctx.err(SceneErrorKind::EmptyScene, element, span.clone(), "the object has no faces"));
    }
    if volume == 0.0 || !volume.is_finite() {
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            span.clone(),
            format!(
                "the closed solid has no volume to compute ({volume:e}): it is flat, or scaled beyond what \
                 f64 can hold"
            ),
        ));
    }
    if volume < 0.0 {
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            span.clone(),
            format!(
                "the closed solid's faces point inward (signed volume {volume:.6}): they must be \
                 counter-clockwise seen from outside"
            ),
        ));
    }
    Ok(true)
}

/// The first line of an OBJ file that beamseg cannot take, and why: a vertex without three
/// numbers, a face with fewer than three vertices, or a face index that is not a nonzero integer.
fn obj_first_problem(bytes: &[u8]) -> Option<(usize, String)> {
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = String::from_utf8_lossy(raw);
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let nums: Vec<&str> = words.collect();
                if nums.len() < 3 || nums[..3].iter().any(|w| w.parse::<f64>().is_err()) {
                    return Some((k + 1, format!("vertex `{line}` does not have three numbers")));
                }
            }
            Some("f") => {
                let refs: Vec<&str> = words.collect();
                if refs.len() < 3 {
                    return Some((
                        k + 1,
                        format!("face `{line}` has {} vertices (at least 3 are needed)", refs.len()),
                    ));
                }
                if let Some(bad) = refs
                    .iter()
                    .find(|r| r.split('/').next().and_then(|i| i.parse::<i64>().ok()).is_none_or(|i| i == 0))
                {
                    return Some((k + 1, format!("face vertex `{bad}` is not a vertex index")));
                }
            }
            _ => {}
        }
    }
    None
}
