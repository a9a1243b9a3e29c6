//! Object kinds → indexed polygon meshes in world space, plus the orientation check of closed solids.

use super::gltf::GltfExtras;
use super::raw::{Exact, RawObject, RawScale, V3};
use super::FileContext;
use crate::scene::{SceneError, SceneErrorKind};
use glam::{DMat3, DVec3};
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
        "mesh" => super::obj::obj_mesh(ctx, obj, kind, element, material)?,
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
pub(super) fn require<'a, T>(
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
    let pts = prism_base(ctx, base, element)?;
    let n = pts.len();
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

/// A prism's base polygon: repeated points dropped (they would only make zero-area side walls),
/// at least 3 left, counter-clockwise seen from +y.
fn prism_base(
    ctx: &FileContext<'_>,
    base: &Spanned<Vec<Spanned<Exact<2>>>>,
    element: &str,
) -> Result<Vec<[f64; 2]>, SceneError> {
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
    Ok(pts)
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
