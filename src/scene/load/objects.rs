//! Object kinds → indexed polygon meshes in world space: each object's keys checked for its
//! kind, its builder called (`shapes`, `obj`, `gltf`), and its transform applied.

use super::context::{require, FileContext};
use super::gltf::GltfExtras;
use super::mesh::Mesh;
use super::raw::{RawObject, RawScale, V3};
use super::shapes::{box_object, plate_object, polyhedron, prism, quad_object};
use crate::scene::error::Vector;
use crate::scene::{SceneError, SceneErrorKind};
use glam::{DMat3, DVec3};
use toml::Spanned;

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
            format!("`scale` {} must be nonzero in every component", Vector(v)),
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
    // The f32 range of the GPU (see `scene::load::limits::MAX_COORD`), checked before anything else is derived
    // from the vertices (a far-out vertex used to be reported as a solid that is "not closed").
    if let Some(v) =
        mesh.vertices.iter().find(|v| v.is_nan() || v.abs().max_element() > super::limits::MAX_COORD)
    {
        return Err(ctx.err(
            SceneErrorKind::OutOfRange,
            element,
            obj.translate.as_ref().map(|t| t.span()).or_else(|| obj.scale.as_ref().map(|s| s.span())),
            format!(
                "a vertex lies at {} after the transform, too far out; beamseg computes in f32 on the GPU \
                 and supports coordinates within ±{:e}",
                Vector(*v),
                super::limits::MAX_COORD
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
