//! One shadow polygon per convex solid: the shadows that a solid's faces cast on a piece's face,
//! merged into their outline before the piece is cut along them.
//!
//! The faces of a convex solid that face a light cast shadows that meet only along shared
//! edges, and those edges are no shadow edges (both sides lie in the solid's shadow). Their
//! convex hull cuts a piece into the same lit and shadowed parts with fewer lines: on boxes-40 a
//! box's two or three lit faces cast one polygon instead of three, each of which cut its own fan
//! of lit parts around it.

use crate::geometry::polygon::{area, convex_hull};
use glam::DVec2;

/// How far (relative) a hull's area may be from the sum of its faces' shadows and stand for them.
const TILING_TOL: f64 = 1e-9;

/// The polygons to cut along, from the shadows of single faces in face order, each with the
/// object it belongs to: the consecutive shadows of one convex solid (`solid`) become their
/// convex hull where they tile it (its area is their sum); elsewhere, where clipping left a gap
/// between them or they overlap, and for every other object's faces, they stay as they are.
pub(super) fn merged(shadows: Vec<(usize, Vec<DVec2>)>, solid: impl Fn(usize) -> bool) -> Vec<Vec<DVec2>> {
    let mut out = Vec::with_capacity(shadows.len());
    let mut group: Vec<Vec<DVec2>> = Vec::new();
    let mut current = None;
    for (object, shadow) in shadows {
        let key = solid(object).then_some(object);
        if key.is_none() || key != current {
            flush(&mut group, &mut out);
        }
        current = key;
        group.push(shadow);
    }
    flush(&mut group, &mut out);
    out
}

/// Moves `group` (the shadows of one solid, or a single shadow) to `out`: as one hull where they
/// tile it, else one by one.
fn flush(group: &mut Vec<Vec<DVec2>>, out: &mut Vec<Vec<DVec2>>) {
    if group.len() > 1 {
        let hull = convex_hull(group.iter().flatten().copied().collect());
        let (whole, parts) = (area(&hull), group.iter().map(|g| area(g)).sum::<f64>());
        if hull.len() >= 3 && (whole - parts).abs() <= TILING_TOL * whole {
            out.push(hull);
            group.clear();
            return;
        }
    }
    out.append(group);
}

#[cfg(test)]
mod tests {
    use super::merged;
    use crate::geometry::polygon::area;
    use glam::DVec2;

    fn square(x: f64, y: f64, s: f64) -> Vec<DVec2> {
        vec![DVec2::new(x, y), DVec2::new(x + s, y), DVec2::new(x + s, y + s), DVec2::new(x, y + s)]
    }

    #[test]
    fn a_solids_tiling_shadows_become_their_outline() {
        // Two unit squares side by side (one solid, object 3): one 2 x 1 rectangle, 4 corners.
        let out = merged(vec![(3, square(0.0, 0.0, 1.0)), (3, square(1.0, 0.0, 1.0))], |_| true);
        assert_eq!(out.len(), 1, "{out:?}");
        let hull = &out[0];
        assert_eq!(hull.len(), 4, "the shared edge's ends are not corners of the outline: {hull:?}");
        assert!((area(hull) - 2.0).abs() < 1e-12, "area {}", area(hull));
    }

    #[test]
    fn shadows_with_a_gap_or_of_other_objects_stay_apart() {
        // A gap between one solid's shadows: the hull would shadow it, so they stay apart.
        let gap = merged(vec![(0, square(0.0, 0.0, 1.0)), (0, square(1.5, 0.0, 1.0))], |_| true);
        assert_eq!(gap.len(), 2, "{gap:?}");
        // Overlapping shadows: the sum of their areas exceeds the hull's.
        let overlap = merged(vec![(0, square(0.0, 0.0, 1.0)), (0, square(0.5, 0.0, 1.0))], |_| true);
        assert_eq!(overlap.len(), 2, "{overlap:?}");
        // Tiling, but of two objects, or of an object that is not a convex solid.
        let two = merged(vec![(0, square(0.0, 0.0, 1.0)), (1, square(1.0, 0.0, 1.0))], |_| true);
        assert_eq!(two.len(), 2, "{two:?}");
        let open = merged(vec![(0, square(0.0, 0.0, 1.0)), (0, square(1.0, 0.0, 1.0))], |_| false);
        assert_eq!(open.len(), 2, "{open:?}");
    }

    #[test]
    fn only_consecutive_shadows_of_one_solid_merge() {
        // Solid 0, then solid 1, then solid 0 again: three groups, the polygons in order.
        let shadows = vec![
            (0, square(0.0, 0.0, 1.0)),
            (0, square(1.0, 0.0, 1.0)),
            (1, square(5.0, 0.0, 1.0)),
            (0, square(9.0, 0.0, 1.0)),
        ];
        let out = merged(shadows, |_| true);
        assert_eq!(out.len(), 3, "{out:?}");
        assert_eq!(out[1], square(5.0, 0.0, 1.0));
        assert_eq!(out[2], square(9.0, 0.0, 1.0));
    }
}
