//! The built-in object kinds (`box`, `quad`, `plate`, `prism`, `polyhedron`) as meshes in local
//! coordinates.

use super::context::{require, FileContext};
use super::mesh::{Closure, Label, Mesh, MeshFace};
use super::raw::{Exact, RawObject};
use crate::scene::error::{Num, Vector};
use crate::scene::{SceneError, SceneErrorKind};
use glam::DVec3;
use toml::Spanned;

/// The value of `what` (a field of `element`), which must be > 0.
fn positive(ctx: &FileContext<'_>, element: &str, what: &str, v: &Spanned<f64>) -> Result<f64, SceneError> {
    let value = *v.get_ref();
    if value <= 0.0 {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            Some(v.span()),
            format!("{what} = {value} must be > 0"),
        ));
    }
    Ok(value)
}

/// The material named by an optional field of `element` (`side_material`, `cap_material`), else
/// the object's own `material`.
fn material_or(
    ctx: &FileContext<'_>,
    name: &Option<super::raw::Str>,
    element: &str,
    material: usize,
) -> Result<usize, SceneError> {
    name.as_ref().map_or(Ok(material), |s| ctx.material(s, element))
}

/// Box face labels in the order [`box_mesh`] produces them.
const BOX_LABELS: [&str; 6] = ["+x", "-x", "+y", "-y", "+z", "-z"];

/// A `box` object: six faces, `face_materials` by face label.
pub(super) fn box_object(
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
            format!("box `max` {} must exceed `min` {} in every coordinate", Vector(hi), Vector(lo)),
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
pub(super) fn quad_object(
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
pub(super) fn plate_object(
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
            format!("plate `size` [{}, {}] must be positive", Num(w), Num(d)),
        ));
    }
    let (hw, hd) = (0.5 * w, 0.5 * d);
    Ok(match &obj.thickness {
        Some(t) => {
            let t_val = positive(ctx, element, "plate `thickness`", t)?;
            let side = material_or(ctx, &obj.side_material, element, material)?;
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
pub(super) fn prism(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let base = require(ctx, &obj.base, "base", kind, element, obj)?;
    let height = require(ctx, &obj.height, "height", kind, element, obj)?;
    let h = positive(ctx, element, "prism `height`", height)?;
    let pts = prism_base(ctx, base, element)?;
    let n = pts.len();
    let side = material_or(ctx, &obj.side_material, element, material)?;
    let cap = material_or(ctx, &obj.cap_material, element, material)?;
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
pub(super) fn polyhedron(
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
