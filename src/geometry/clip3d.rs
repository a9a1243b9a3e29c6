//! 3D convex polygons that remember the edge each side came from, and splitting them by planes.
//!
//! A [`Poly3`] edge carries two *support* points: the endpoints of the original scene edge it lies
//! on (or, for an edge created by a split, the two split points). Screen lines are always built
//! from the supports, never from clipped endpoints, so an edge shared by two faces yields a
//! bit-identical line however each face was split or clipped (Overbeck et al.: build every edge line
//! from the same two endpoints in a canonical order).
//!
//! Vertices within `tol` of a splitting plane count as on it and stay where they are; crossing
//! points are computed from the edge's endpoints in a canonical (lexicographic) order, so the same
//! edge split by the same plane gives the same point whichever face does it.

use super::{Aabb, Plane};
use glam::DVec3;
use std::cmp::Ordering;

/// A planar convex polygon with per-edge support points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Poly3 {
    /// Vertices, counter-clockwise seen from the front of the face it belongs to.
    pub verts: Vec<DVec3>,
    /// `supports[i]` are two points on the line of edge `verts[i] -> verts[i+1]`, in that direction.
    pub supports: Vec<[DVec3; 2]>,
}

impl Poly3 {
    /// A polygon whose supports are its own edges.
    pub fn new(verts: Vec<DVec3>) -> Self {
        let n = verts.len();
        let supports = (0..n).map(|i| [verts[i], verts[(i + 1) % n]]).collect();
        Poly3 { verts, supports }
    }

    /// Axis-aligned bounding box.
    pub fn bounds(&self) -> Aabb {
        Aabb::of_points(&self.verts)
    }
}

/// Lexicographic total order on points, the canonical endpoint order of edges.
pub fn point_cmp(p: &DVec3, q: &DVec3) -> Ordering {
    p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(p.z.total_cmp(&q.z))
}

/// Where a polygon lies relative to a plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaneSide {
    /// Every vertex within `tol` of the plane.
    Coplanar,
    /// No vertex more than `tol` behind, some more than `tol` in front.
    Front,
    /// No vertex more than `tol` in front, some more than `tol` behind.
    Back,
    /// Vertices on both sides.
    Spanning,
}

/// Where `verts` lie relative to `plane` with tolerance `tol` ([`classify_points`] without the
/// per-vertex signs, and without allocating: the visibility structure's build calls it per item
/// and candidate).
pub fn plane_side(verts: &[DVec3], plane: &Plane, tol: f64) -> PlaneSide {
    let (mut front, mut back) = (false, false);
    for v in verts {
        let d = plane.distance(*v);
        front |= d > tol;
        back |= d < -tol;
    }
    match (front, back) {
        (false, false) => PlaneSide::Coplanar,
        (true, false) => PlaneSide::Front,
        (false, true) => PlaneSide::Back,
        (true, true) => PlaneSide::Spanning,
    }
}

/// Classifies the vertices of `verts` against `plane` with tolerance `tol`: `+1`, `0` or `-1` each.
pub fn classify_points(verts: &[DVec3], plane: &Plane, tol: f64) -> (Vec<i8>, PlaneSide) {
    let mut front = false;
    let mut back = false;
    let s: Vec<i8> = verts
        .iter()
        .map(|v| {
            let d = plane.distance(*v);
            if d > tol {
                front = true;
                1
            } else if d < -tol {
                back = true;
                -1
            } else {
                0
            }
        })
        .collect();
    let side = match (front, back) {
        (false, false) => PlaneSide::Coplanar,
        (true, false) => PlaneSide::Front,
        (false, true) => PlaneSide::Back,
        (true, true) => PlaneSide::Spanning,
    };
    (s, side)
}

/// The point where segment `p q` crosses `plane`, computed from the endpoints in canonical order.
/// The caller guarantees that the two endpoints are strictly on opposite sides.
pub fn crossing(p: DVec3, q: DVec3, plane: &Plane) -> DVec3 {
    let (lo, hi) = if point_cmp(&p, &q) == Ordering::Greater { (q, p) } else { (p, q) };
    let (dl, dh) = (plane.distance(lo), plane.distance(hi));
    let t = dl / (dl - dh);
    lo + (hi - lo) * t
}

/// Splits `poly` by `plane` into (front, back) parts; either may be `None`. Coplanar polygons
/// come back as `(None, None)`: the caller decides where they go.
pub fn split(poly: &Poly3, plane: &Plane, tol: f64) -> (Option<Poly3>, Option<Poly3>) {
    let (s, side) = classify_points(&poly.verts, plane, tol);
    match side {
        PlaneSide::Coplanar => (None, None),
        PlaneSide::Front => (Some(poly.clone()), None),
        PlaneSide::Back => (None, Some(poly.clone())),
        PlaneSide::Spanning => {
            // Crossing points of strictly crossing edges, computed once for both halves.
            let x = crossings(&poly.verts, &s, plane);
            (half(poly, &s, &x, 1), half(poly, &s, &x, -1))
        }
    }
}

/// The points where the edges `i -> i + 1` of `verts` whose ends lie strictly on opposite sides
/// (classes `s`) cross `plane`.
fn crossings(verts: &[DVec3], s: &[i8], plane: &Plane) -> Vec<Option<DVec3>> {
    let n = verts.len();
    (0..n)
        .map(|i| {
            let j = (i + 1) % n;
            (s[i] * s[j] < 0).then(|| crossing(verts[i], verts[j], plane))
        })
        .collect()
}

/// The part of `poly` on side `keep` (`+1` front, `-1` back) of the plane, given the vertex
/// classes `s` and the crossing points `x` of strictly crossing edges.
fn half(poly: &Poly3, s: &[i8], x: &[Option<DVec3>], keep: i8) -> Option<Poly3> {
    let n = poly.verts.len();
    // Output vertices, each with the original edge its outgoing output edge lies on (None: the
    // outgoing edge runs along the plane).
    let mut out: Vec<(DVec3, Option<usize>)> = Vec::with_capacity(n + 2);
    for i in 0..n {
        let j = (i + 1) % n;
        let (si, sj) = (s[i] * keep, s[j] * keep);
        if si >= 0 {
            // Kept vertex: its edge continues along edge i unless it leaves the kept side from the plane.
            let along = !(si == 0 && sj < 0);
            out.push((poly.verts[i], along.then_some(i)));
        }
        if let Some(p) = x[i] {
            // Entering (si < 0 < sj): continues along edge i; leaving: runs along the plane.
            out.push((p, (si < 0).then_some(i)));
        }
    }
    if out.len() < 3 {
        return None;
    }
    let m = out.len();
    let verts: Vec<DVec3> = out.iter().map(|o| o.0).collect();
    let supports = (0..m)
        .map(|k| match out[k].1 {
            Some(i) => poly.supports[i],
            None => [out[k].0, out[(k + 1) % m].0],
        })
        .collect();
    Some(Poly3 { verts, supports })
}

/// The part of `poly` in front of (or on) `plane`: `None` if nothing of it is more than `tol` in
/// front. The front half of [`split`], without making the back one.
pub fn clip_front(poly: &Poly3, plane: &Plane, tol: f64) -> Option<Poly3> {
    let (s, side) = classify_points(&poly.verts, plane, tol);
    match side {
        PlaneSide::Coplanar | PlaneSide::Back => None,
        PlaneSide::Front => Some(poly.clone()),
        PlaneSide::Spanning => half(poly, &s, &crossings(&poly.verts, &s, plane), 1),
    }
}

/// The vertices of [`clip_front`]`(Poly3::new(verts), plane, tol)`, the same points, computed in
/// place and without the supports, for callers that need no screen lines from the result.
pub fn clip_front_points(verts: &mut Vec<DVec3>, plane: &Plane, tol: f64) -> bool {
    let (s, side) = classify_points(verts, plane, tol);
    match side {
        PlaneSide::Coplanar | PlaneSide::Back => false,
        PlaneSide::Front => true,
        PlaneSide::Spanning => {
            let n = verts.len();
            let mut out = Vec::with_capacity(n + 2);
            // As `half` with keep = +1: kept vertices, and each strict crossing where it falls.
            for i in 0..n {
                let j = (i + 1) % n;
                if s[i] >= 0 {
                    out.push(verts[i]);
                }
                if s[i] * s[j] < 0 {
                    out.push(crossing(verts[i], verts[j], plane));
                }
            }
            *verts = out;
            verts.len() >= 3
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Poly3 {
        Poly3::new(vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(2.0, 2.0, 0.0),
            DVec3::new(0.0, 2.0, 0.0),
        ])
    }

    #[test]
    fn split_keeps_supports_of_original_edges_and_adds_one_plane_edge() {
        let plane = Plane { normal: DVec3::X, d: 1.0 };
        let (f, b) = split(&quad(), &plane, 1e-12);
        let (f, b) = (f.unwrap(), b.unwrap());
        assert_eq!(f.verts.len(), 4);
        assert_eq!(b.verts.len(), 4);
        assert!(f.verts.iter().all(|v| v.x >= 1.0));
        // The front half's bottom edge (1,0)->(2,0) lies on original edge 0, support (0,0)->(2,0).
        let q = quad();
        assert!(f.supports.contains(&q.supports[0]));
        // Exactly one plane edge in each half, with the same two points in opposite order.
        let fp: Vec<_> = f.supports.iter().filter(|s| !q.supports.contains(s)).collect();
        let bp: Vec<_> = b.supports.iter().filter(|s| !q.supports.contains(s)).collect();
        assert_eq!((fp.len(), bp.len()), (1, 1));
        assert_eq!(fp[0][0], bp[0][1]);
        assert_eq!(fp[0][1], bp[0][0]);
        assert!(fp[0].iter().all(|p| p.x == 1.0));
    }

    #[test]
    fn vertices_on_the_plane_stay_put() {
        // The diagonal plane through (0,0) and (2,2) splits the quad into two triangles without new points.
        let n = DVec3::new(1.0, -1.0, 0.0).normalize();
        let plane = Plane { normal: n, d: 0.0 };
        let (f, b) = split(&quad(), &plane, 1e-12);
        let (f, b) = (f.unwrap(), b.unwrap());
        assert_eq!(f.verts.len(), 3);
        assert_eq!(b.verts.len(), 3);
        for v in f.verts.iter().chain(&b.verts) {
            assert!(quad().verts.contains(v), "{v} is not an original vertex");
        }
    }

    #[test]
    fn clip_front_is_the_front_half_of_split_and_its_points_are_clip_front_points() {
        // A pentagon cut by planes at every kind of position: through vertices, spanning, one-sided.
        let poly = Poly3::new(vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.1),
            DVec3::new(2.5, 1.5, 0.2),
            DVec3::new(1.0, 2.5, 0.1),
            DVec3::new(-0.5, 1.2, 0.0),
        ]);
        let mut compared = 0;
        for k in 0..64 {
            let a = f64::from(k) * 0.37;
            let normal = DVec3::new(a.cos(), a.sin(), 0.3 * (2.0 * a).sin()).normalize();
            for d in [-1.0, 0.0, 0.4, 1.0, 1.7, 4.0] {
                let plane = Plane { normal, d };
                let front = clip_front(&poly, &plane, 1e-12);
                assert_eq!(front, split(&poly, &plane, 1e-12).0, "plane {normal} {d}");
                let mut points = poly.verts.clone();
                let kept = clip_front_points(&mut points, &plane, 1e-12);
                assert_eq!(kept, front.is_some(), "plane {normal} {d}");
                if let Some(f) = front {
                    assert_eq!(points, f.verts, "plane {normal} {d}");
                    compared += 1;
                }
            }
        }
        assert!(compared > 100, "only {compared} clipped polygons compared");
    }

    #[test]
    fn crossing_is_independent_of_edge_direction() {
        let plane = Plane { normal: DVec3::new(0.3, 0.5, 0.7).normalize(), d: 0.123 };
        let p = DVec3::new(-1.1, 0.3, -0.7);
        let q = DVec3::new(1.3, 0.9, 1.7);
        assert_eq!(crossing(p, q, &plane).to_array(), crossing(q, p, &plane).to_array());
    }

    #[test]
    fn coplanar_and_one_sided_polygons() {
        let q = quad();
        assert_eq!(split(&q, &Plane { normal: DVec3::Z, d: 0.0 }, 1e-12), (None, None));
        let (f, b) = split(&q, &Plane { normal: DVec3::X, d: -1.0 }, 1e-12);
        assert_eq!(f.as_ref(), Some(&q));
        assert!(b.is_none());
        // Touching the plane along an edge is still "front".
        let (f, b) = split(&q, &Plane { normal: DVec3::X, d: 0.0 }, 1e-12);
        assert!(f.is_some() && b.is_none());
    }
}
