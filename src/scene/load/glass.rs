//! The checks that glass objects need: each is a closed solid (a ray that enters it leaves it),
//! none lies inside another (the tracers know only glass against air), and the camera is in air.

use super::context::FileContext;
use super::locate;
use super::mesh::{Closure, Mesh, MeshFace};
use super::winding::{check_winding, Closed};
use crate::scene::{faces_bounds, Aabb, Camera, Face, Material, ObjectInfo, SceneError, SceneErrorKind};
use crate::trace::{intersect_face, Ray};
use glam::DVec3;
use std::ops::Range;

/// Most sample points of one glass object tested against the others for nesting.
const NESTING_SAMPLES: usize = 64;

/// That the glass faces of an object (`mesh`, whose own check gave `closure`) bound a closed,
/// outward solid by themselves: the error names the object and an open edge. The object's other
/// faces do not count (a glTF file is one object, its open floor beside a glass cube), and a
/// glass face on a solid of another material is refused (a ray entering it would meet that
/// solid's faces from behind).
pub(super) fn check_closed(
    ctx: &FileContext<'_>,
    mesh: &Mesh,
    closure: Closed,
    materials: &[Material],
    element: &str,
    span: Option<Range<usize>>,
) -> Result<(), SceneError> {
    let is_glass = |f: &&MeshFace| materials[f.material].is_glass();
    if !mesh.faces.iter().any(|f| is_glass(&f)) {
        return Ok(());
    }
    // The whole object's check says it where every face is glass and it was checked.
    let glass_closure = if mesh.closure != Closure::Open && mesh.faces.iter().all(|f| is_glass(&f)) {
        closure
    } else {
        let glass_only = Mesh {
            vertices: mesh.vertices.clone(),
            faces: mesh.faces.iter().filter(is_glass).cloned().collect(),
            closure: Closure::IfClosed,
            own_materials: Vec::new(),
        };
        check_winding(ctx, &glass_only, element, span.clone())?
    };
    match glass_closure {
        Closed::No(Some((from, to))) => Err(ctx.err(
            SceneErrorKind::Glass,
            element,
            span,
            format!(
                "a glass object must be a closed solid, but the edge from {from} to {to} has no glass \
                 face on one side (or more than one): a ray entering the glass there would never leave it"
            ),
        )),
        _ => Ok(()),
    }
}

/// Whether point `p` lies inside the closed solid `faces`: the parity of the crossings of a ray
/// from it (two-sided faces; a direction no axis-aligned or diagonal face is parallel to).
pub(crate) fn inside_solid(faces: &[Face], p: DVec3) -> bool {
    let ray = Ray { origin: p, dir: DVec3::new(0.5731, 0.6217, 0.5339) };
    faces.iter().filter(|f| intersect_face(&ray, &f.vertices, f.plane.normal, false).is_some()).count() % 2
        == 1
}

/// The glass objects: index, faces and their box.
fn glass_objects<'a>(
    faces: &'a [Face],
    objects: &[ObjectInfo],
    materials: &[Material],
) -> Vec<(usize, &'a [Face], Aabb)> {
    objects
        .iter()
        .enumerate()
        .map(|(oi, o)| (oi, &faces[o.first_face..o.first_face + o.face_count]))
        .filter(|(_, fs)| fs.iter().any(|f| materials[f.material].is_glass()))
        .map(|(oi, fs)| (oi, fs, faces_bounds(fs)))
        .collect()
}

/// The scene-wide glass checks: the camera is not inside a glass solid, and no glass solid has a
/// point (its face centres, up to [`NESTING_SAMPLES`]) inside another.
pub(super) fn check_scene(
    ctx: &FileContext<'_>,
    camera: &Camera,
    faces: &[Face],
    objects: &[ObjectInfo],
    materials: &[Material],
) -> Result<(), SceneError> {
    let glass = glass_objects(faces, objects, materials);
    let element = |oi: usize| locate::object_element(Some(&objects[oi].name), None, oi);
    for &(oi, fs, _) in &glass {
        if inside_solid(fs, camera.eye) {
            return Err(ctx.err(
                SceneErrorKind::Glass,
                &element(oi),
                None,
                format!(
                    "the camera (eye {}) is inside this glass solid; beamseg renders glass seen from the air",
                    camera.eye
                ),
            ));
        }
    }
    for &(a, fa, box_a) in &glass {
        for &(b, fb, box_b) in &glass {
            if a == b || box_a.lo.cmpgt(box_b.hi).any() || box_b.lo.cmpgt(box_a.hi).any() {
                continue;
            }
            let step = fa.len().div_ceil(NESTING_SAMPLES).max(1);
            if let Some(f) = fa.iter().step_by(step).find(|f| inside_solid(fb, f.centroid())) {
                return Err(ctx.err(
                    SceneErrorKind::Glass,
                    &element(a),
                    None,
                    format!(
                        "this glass solid has a point ({}) inside the glass object {:?}; beamseg's glass \
                         meets only air, so glass inside glass is refused (make them one solid, or move them apart)",
                        f.centroid(),
                        objects[b].name
                    ),
                ));
            }
        }
    }
    Ok(())
}
