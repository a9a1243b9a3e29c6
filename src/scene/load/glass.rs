//! The checks that glass objects need: each is a closed solid (a ray that enters it leaves it),
//! none lies inside another (the tracers know only glass against air), and the camera is in air.

use super::context::FileContext;
use super::locate;
use super::mesh::Mesh;
use crate::scene::{Camera, Face, Material, ObjectInfo, SceneError, SceneErrorKind};
use crate::trace::{intersect_face, Ray};
use glam::DVec3;
use rustc_hash::FxHashMap as HashMap;
use std::ops::Range;

/// Most sample points of one glass object tested against the others for nesting.
const NESTING_SAMPLES: usize = 64;

/// A vertex position's bits, for welding by exact position.
type Key = [u64; 3];

/// An edge of `mesh` (welded by exact position) that is not used once in each direction, as its
/// two end points: `None` when the mesh is closed.
pub(super) fn open_edge(mesh: &Mesh) -> Option<(DVec3, DVec3)> {
    let key = |v: DVec3| [(v.x + 0.0).to_bits(), (v.y + 0.0).to_bits(), (v.z + 0.0).to_bits()];
    let mut uses: HashMap<(Key, Key), (i32, DVec3, DVec3)> = HashMap::default();
    for f in &mesh.faces {
        for k in 0..f.idx.len() {
            let (a, b) = (mesh.vertices[f.idx[k]], mesh.vertices[f.idx[(k + 1) % f.idx.len()]]);
            let (ka, kb) = (key(a), key(b));
            if ka == kb {
                continue;
            }
            let (lo, hi, dir) = if ka < kb { (ka, kb, 1) } else { (kb, ka, -1) };
            let e = uses.entry((lo, hi)).or_insert((0, a, b));
            e.0 += dir;
        }
    }
    let mut open: Vec<_> = uses.into_values().filter(|u| u.0 != 0).map(|u| (u.1, u.2)).collect();
    // The same edge for the same file, whatever the map's order.
    open.sort_by(|x, y| x.0.to_array().partial_cmp(&y.0.to_array()).unwrap_or(std::cmp::Ordering::Equal));
    open.first().copied()
}

/// The error for a glass object whose faces do not close: it names the object and an open edge.
pub(super) fn not_closed(
    ctx: &FileContext<'_>,
    element: &str,
    span: Option<Range<usize>>,
    edge: (DVec3, DVec3),
) -> SceneError {
    ctx.err(
        SceneErrorKind::Glass,
        element,
        span,
        format!(
            "a glass object must be a closed solid, but the edge from {} to {} has no face on one side \
             (or two on one side): a ray entering the glass there would never leave it",
            edge.0, edge.1
        ),
    )
}

/// Whether point `p` lies inside the closed solid `faces`: the parity of the crossings of a ray
/// from it (two-sided faces; a direction no axis-aligned or diagonal face is parallel to).
pub(crate) fn inside_solid(faces: &[&Face], p: DVec3) -> bool {
    let ray = Ray { origin: p, dir: DVec3::new(0.5731, 0.6217, 0.5339) };
    faces.iter().filter(|f| intersect_face(&ray, &f.vertices, f.plane.normal, false).is_some()).count() % 2
        == 1
}

/// The box of some faces.
fn bounds(faces: &[&Face]) -> crate::geometry::Aabb {
    faces.iter().fold(crate::geometry::Aabb::EMPTY, |b, f| b.union(f.bounds()))
}

/// The glass objects' faces, by object.
fn glass_objects<'a>(
    faces: &'a [Face],
    objects: &[ObjectInfo],
    materials: &[Material],
) -> Vec<(usize, Vec<&'a Face>)> {
    objects
        .iter()
        .enumerate()
        .filter_map(|(oi, o)| {
            let fs: Vec<&Face> = faces[o.first_face..o.first_face + o.face_count].iter().collect();
            fs.iter().any(|f| materials[f.material].is_glass()).then_some((oi, fs))
        })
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
    for (oi, fs) in &glass {
        if inside_solid(fs, camera.eye) {
            return Err(ctx.err(
                SceneErrorKind::Glass,
                &element(*oi),
                None,
                format!(
                    "the camera (eye {}) is inside this glass solid; beamseg renders glass seen from the air",
                    camera.eye
                ),
            ));
        }
    }
    for (a, fa) in &glass {
        let box_a = bounds(fa);
        for (b, fb) in &glass {
            if a == b {
                continue;
            }
            let box_b = bounds(fb);
            if box_a.lo.cmpgt(box_b.hi).any() || box_b.lo.cmpgt(box_a.hi).any() {
                continue;
            }
            let step = fa.len().div_ceil(NESTING_SAMPLES).max(1);
            if let Some(f) = fa.iter().step_by(step).find(|f| inside_solid(fb, f.centroid())) {
                return Err(ctx.err(
                    SceneErrorKind::Glass,
                    &element(*a),
                    None,
                    format!(
                        "this glass solid has a point ({}) inside the glass object {:?}; beamseg's glass \
                         meets only air, so glass inside glass is refused (make them one solid, or move them apart)",
                        f.centroid(),
                        objects[*b].name
                    ),
                ));
            }
        }
    }
    Ok(())
}
