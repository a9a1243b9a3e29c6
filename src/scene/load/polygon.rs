//! Face clean-up: planarity check, removal of duplicate and collinear vertices, and convex
//! decomposition of concave faces (ear clipping, then Hertel–Mehlhorn merging of the triangles).

use glam::{DVec2, DVec3};

/// Vertices closer than this fraction of the face diameter count as one point.
const MERGE_REL: f64 = 1e-12;
/// Vertices closer than this fraction of the diameter to the line through their neighbours are
/// dropped: such needle corners carry no area and only make downstream predicates fragile.
const COLLINEAR_REL: f64 = 1e-9;
/// Faces with area at most this fraction of diameter² are dropped as degenerate.
const AREA_REL: f64 = 1e-12;
/// Faces whose vertices stray further than this fraction of the diameter from their plane are rejected.
pub(super) const PLANAR_REL: f64 = 1e-6;
/// Above this deviation (relative) vertices are moved onto the plane, so that downstream code sees
/// exactly planar faces; below it they are left alone so that shared vertices of neighbours stay
/// bit-identical.
const PROJECT_REL: f64 = 1e-12;
/// Beyond this many vertices the bounding-box diagonal stands in for the exact diameter (O(n²)).
const EXACT_DIAMETER_MAX: usize = 128;

/// A face that survived clean-up: its unit normal and its convex pieces, all counter-clockwise
/// seen from the side the normal points to.
#[derive(Debug)]
pub(super) struct Cleaned {
    /// Unit normal of the face (Newell's method), pointing to the counter-clockwise side.
    pub normal: DVec3,
    /// Convex pieces; one piece when the face was convex already.
    pub pieces: Vec<Vec<DVec3>>,
}

/// Why a face yields nothing or cannot be accepted.
#[derive(Debug, PartialEq)]
pub(super) enum FaceIssue {
    /// Zero area or too few distinct vertices: dropped with a warning.
    Degenerate(String),
    /// Vertices are not in one plane: an error.
    NonPlanar { deviation: f64, tolerance: f64 },
    /// The boundary crosses or touches itself: an error.
    SelfIntersecting(String),
    /// A vertex coordinate is NaN or infinite (an overflowing transform): an error.
    NonFinite,
}

/// Checks and cleans one face given in counter-clockwise order, splitting it into convex pieces.
pub(super) fn clean_face(points: &[DVec3]) -> Result<Cleaned, FaceIssue> {
    if points.iter().any(|p| !p.is_finite()) {
        return Err(FaceIssue::NonFinite);
    }
    let diam = diameter(points);
    if !diam.is_finite() {
        return Err(FaceIssue::NonFinite);
    }
    if points.len() < 3 || diam <= 0.0 {
        return Err(FaceIssue::Degenerate(format!(
            "fewer than 3 distinct vertices ({} given)",
            points.len()
        )));
    }
    let merge = MERGE_REL * diam;
    let mut pts = dedup_cyclic(points, merge);
    if pts.len() < 3 {
        return Err(FaceIssue::Degenerate(format!(
            "fewer than 3 distinct vertices ({} after merging duplicates)",
            pts.len()
        )));
    }
    let newell = newell_normal(&pts);
    let area = 0.5 * newell.length();
    if !area.is_finite() {
        return Err(FaceIssue::NonFinite);
    }
    if area <= AREA_REL * diam * diam {
        // Zero net area but vertices that span a plane: loops of opposite orientation cancel, as
        // in a symmetric bowtie. That is a boundary crossing itself, not a degenerate face.
        let p0 = pts[0];
        let far = pts
            .iter()
            .copied()
            .max_by(|a, b| (*a - p0).length().total_cmp(&(*b - p0).length()))
            .unwrap_or(p0);
        let spread = pts.iter().map(|p| (far - p0).cross(*p - p0).length()).fold(0.0, f64::max);
        if pts.len() >= 4 && spread > 2.0 * AREA_REL * diam * diam {
            return Err(FaceIssue::SelfIntersecting(
                "its boundary crosses itself (loops of opposite orientation cancel to zero area)".into(),
            ));
        }
        return Err(FaceIssue::Degenerate(format!(
            "zero area ({area:.3e} <= {:.3e})",
            AREA_REL * diam * diam
        )));
    }
    let normal = newell / newell.length();
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
    let d = normal.dot(centroid);
    let deviation = pts.iter().map(|p| (normal.dot(*p) - d).abs()).fold(0.0, f64::max);
    let tolerance = PLANAR_REL * diam;
    if deviation > tolerance {
        return Err(FaceIssue::NonPlanar { deviation, tolerance });
    }
    if deviation > PROJECT_REL * diam {
        for p in &mut pts {
            *p -= normal * (normal.dot(*p) - d);
        }
    }

    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    // (u, v, normal) is right-handed, so counter-clockwise seen from the front stays
    // counter-clockwise (positive signed area) in these 2D coordinates.
    let flat: Vec<DVec2> = pts
        .iter()
        .map(|p| {
            let q = *p - centroid;
            DVec2::new(q.dot(u), q.dot(v))
        })
        .collect();
    let collinear = COLLINEAR_REL * diam;
    let keep = drop_collinear(&flat, (0..flat.len()).collect(), collinear);
    if keep.len() < 3 {
        return Err(FaceIssue::Degenerate("fewer than 3 vertices that are not collinear".to_string()));
    }
    let pieces = convex_pieces(&flat, &keep, collinear).map_err(FaceIssue::SelfIntersecting)?;
    // Coordinates near the f64 limit can overflow in the products above; never hand on NaN.
    if !normal.is_finite() || flat.iter().any(|q| !q.is_finite()) {
        return Err(FaceIssue::NonFinite);
    }
    Ok(Cleaned {
        normal,
        pieces: pieces.into_iter().map(|piece| piece.into_iter().map(|i| pts[i]).collect()).collect(),
    })
}

/// Newell's normal: twice the vector area of the polygon, robust for slightly non-planar input.
pub(super) fn newell_normal(pts: &[DVec3]) -> DVec3 {
    // Relative to the first vertex, to lose fewer digits far from the origin.
    let o = pts[0];
    let mut n = DVec3::ZERO;
    for (i, a) in pts.iter().enumerate() {
        let a = *a - o;
        let b = pts[(i + 1) % pts.len()] - o;
        n += a.cross(b);
    }
    n
}

/// Largest distance between two vertices (bounding-box diagonal for very large polygons).
pub(super) fn diameter(pts: &[DVec3]) -> f64 {
    if pts.len() > EXACT_DIAMETER_MAX {
        let b = crate::geometry::Aabb::of_points(pts);
        return (b.hi - b.lo).length();
    }
    let mut d2: f64 = 0.0;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            d2 = d2.max(a.distance_squared(*b));
        }
    }
    d2.sqrt()
}

/// Removes consecutive (cyclically) vertices closer than `eps` to the one kept before them.
fn dedup_cyclic(pts: &[DVec3], eps: f64) -> Vec<DVec3> {
    let mut out: Vec<DVec3> = Vec::with_capacity(pts.len());
    for p in pts {
        if out.last().is_none_or(|q| q.distance(*p) > eps) {
            out.push(*p);
        }
    }
    while out.len() > 1 && out[0].distance(out[out.len() - 1]) <= eps {
        out.pop();
    }
    out
}

/// `(b - a) × (c - b)`: positive for a left (counter-clockwise) turn at `b`.
fn turn(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - b)
}

/// Removes, until none is left, vertices within `eps` of their neighbour or of the line through
/// their two neighbours (this also removes zero-width spikes).
fn drop_collinear(p: &[DVec2], mut idx: Vec<usize>, eps: f64) -> Vec<usize> {
    let mut changed = true;
    while changed && idx.len() >= 3 {
        changed = false;
        let mut k = 0;
        while k < idx.len() && idx.len() >= 3 {
            let n = idx.len();
            let a = p[idx[(k + n - 1) % n]];
            let b = p[idx[k]];
            let c = p[idx[(k + 1) % n]];
            let ac = c - a;
            let len = ac.length();
            let off_line = if len <= eps { a.distance(b) } else { (b - a).perp_dot(ac).abs() / len };
            if off_line <= eps || a.distance(b) <= eps {
                idx.remove(k);
                changed = true;
            } else {
                k += 1;
            }
        }
    }
    idx
}

/// Splits the simple counter-clockwise polygon `p[idx]` into convex pieces (indices into `p`).
fn convex_pieces(p: &[DVec2], idx: &[usize], eps: f64) -> Result<Vec<Vec<usize>>, String> {
    let n = idx.len();
    let all_left = (0..n).all(|k| turn(p[idx[(k + n - 1) % n]], p[idx[k]], p[idx[(k + 1) % n]]) > 0.0);
    if all_left {
        // All left turns can still wind around twice (a pentagram); a simple one turns once.
        let total: f64 = (0..n)
            .map(|k| {
                let e0 = p[idx[k]] - p[idx[(k + n - 1) % n]];
                let e1 = p[idx[(k + 1) % n]] - p[idx[k]];
                e0.perp_dot(e1).atan2(e0.dot(e1))
            })
            .sum();
        if (total - std::f64::consts::TAU).abs() < 1e-6 {
            return Ok(vec![idx.to_vec()]);
        }
        return Err(format!("boundary winds {:.0} times around its interior", total / std::f64::consts::TAU));
    }
    if let Some((i, j)) = first_self_intersection(p, idx) {
        return Err(format!("edges {i} and {j} of the boundary cross or touch"));
    }
    let (tris, diagonals) = ear_clip(p, idx)?;
    let pieces = merge_convex(p, tris, &diagonals);
    Ok(pieces
        .into_iter()
        .map(|piece| drop_collinear(p, piece, eps))
        .filter(|piece| piece.len() >= 3)
        .collect())
}

/// Orientation sign of `c` relative to the directed line `a → b` (-1, 0, 1).
fn orient(a: DVec2, b: DVec2, c: DVec2) -> i32 {
    let x = (b - a).perp_dot(c - a);
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// Whether `c`, known to be collinear with `a b`, lies within their bounding box.
fn on_segment(a: DVec2, b: DVec2, c: DVec2) -> bool {
    c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
}

/// Whether the closed segments `a b` and `c d` share a point.
fn segments_meet(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (o1, o2, o3, o4) = (orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b));
    if o1 * o2 < 0 && o3 * o4 < 0 {
        return true;
    }
    (o1 == 0 && on_segment(a, b, c))
        || (o2 == 0 && on_segment(a, b, d))
        || (o3 == 0 && on_segment(c, d, a))
        || (o4 == 0 && on_segment(c, d, b))
}

/// The first pair of boundary edges that meet although they are not neighbours, if any.
fn first_self_intersection(p: &[DVec2], idx: &[usize]) -> Option<(usize, usize)> {
    let n = idx.len();
    for i in 0..n {
        let (a, b) = (p[idx[i]], p[idx[(i + 1) % n]]);
        for j in i + 1..n {
            // Neighbouring edges share exactly one vertex by construction.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (c, d) = (p[idx[j]], p[idx[(j + 1) % n]]);
            if segments_meet(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether `q` lies inside or on the counter-clockwise triangle `a b c`.
fn in_triangle(a: DVec2, b: DVec2, c: DVec2, q: DVec2) -> bool {
    (b - a).perp_dot(q - a) >= 0.0 && (c - b).perp_dot(q - b) >= 0.0 && (a - c).perp_dot(q - c) >= 0.0
}

/// Triangles (as index lists) and the diagonals cut between them.
type Triangulation = (Vec<Vec<usize>>, Vec<(usize, usize)>);

/// Ear clipping of a simple counter-clockwise polygon: its triangles and the diagonals cut.
fn ear_clip(p: &[DVec2], idx: &[usize]) -> Result<Triangulation, String> {
    let mut ring = idx.to_vec();
    let mut tris = Vec::with_capacity(ring.len() - 2);
    let mut diagonals = Vec::with_capacity(ring.len() - 3);
    while ring.len() > 3 {
        let m = ring.len();
        // Only reflex (or flat) vertices can lie inside an ear of a simple polygon.
        let reflex: Vec<usize> = (0..m)
            .filter(|&k| turn(p[ring[(k + m - 1) % m]], p[ring[k]], p[ring[(k + 1) % m]]) <= 0.0)
            .map(|k| ring[k])
            .collect();
        // Of all ears take the fattest one (largest smallest angle proxy), which keeps slivers,
        // and the rounding trouble they bring, out of the triangulation.
        let mut best: Option<(usize, f64)> = None;
        for k in 0..m {
            let (ia, ib, ic) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
            let (a, b, c) = (p[ia], p[ib], p[ic]);
            let t = turn(a, b, c);
            if t <= 0.0 {
                continue;
            }
            let blocked = reflex.iter().any(|&j| j != ia && j != ib && j != ic && in_triangle(a, b, c, p[j]));
            if blocked {
                continue;
            }
            let longest = a.distance_squared(b).max(b.distance_squared(c)).max(c.distance_squared(a));
            let quality = t / longest;
            if best.is_none_or(|(_, q)| quality > q) {
                best = Some((k, quality));
            }
        }
        let Some((k, _)) = best else {
            return Err("no ear found while splitting (nearly self-touching boundary)".to_string());
        };
        let (ia, ib, ic) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
        tris.push(vec![ia, ib, ic]);
        diagonals.push((ia, ic));
        ring.remove(k);
    }
    tris.push(ring);
    Ok((tris, diagonals))
}

/// Position of directed edge `x → y` in the cyclic polygon `poly`, as the index of `x`.
fn find_edge(poly: &[usize], x: usize, y: usize) -> Option<usize> {
    let n = poly.len();
    (0..n).find(|&k| poly[k] == x && poly[(k + 1) % n] == y)
}

/// Hertel–Mehlhorn: removes every diagonal whose removal leaves both its ends convex. The result
/// has at most four times the minimum number of convex pieces.
fn merge_convex(p: &[DVec2], mut pieces: Vec<Vec<usize>>, diagonals: &[(usize, usize)]) -> Vec<Vec<usize>> {
    for &(x, y) in diagonals.iter().rev() {
        let found_p = pieces.iter().enumerate().find_map(|(i, poly)| find_edge(poly, x, y).map(|k| (i, k)));
        let found_q = pieces.iter().enumerate().find_map(|(i, poly)| find_edge(poly, y, x).map(|k| (i, k)));
        let (Some((pi, pk)), Some((qi, qk))) = (found_p, found_q) else {
            continue;
        };
        if pi == qi {
            continue;
        }
        let (pp, qq) = (&pieces[pi], &pieces[qi]);
        // pp rotated to run y .. x, then qq's vertices strictly between x and y.
        let np = pp.len();
        let nq = qq.len();
        let mut merged: Vec<usize> = (0..np).map(|t| pp[(pk + 1 + t) % np]).collect();
        merged.extend((1..nq - 1).map(|t| qq[(qk + 1 + t) % nq]));
        let m = merged.len();
        let convex_at = |k: usize| {
            let (a, b, c) = (p[merged[(k + m - 1) % m]], p[merged[k]], p[merged[(k + 1) % m]]);
            // Collinear (to rounding) is as good as convex: the vertex is dropped afterwards.
            turn(a, b, c) >= -1e-12 * (b - a).length() * (c - b).length()
        };
        // merged starts at y and x sits at position np - 1.
        if convex_at(0) && convex_at(np - 1) {
            let (lo, hi) = if pi < qi { (pi, qi) } else { (qi, pi) };
            pieces.swap_remove(hi);
            pieces[lo] = merged;
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2D points lifted into the z = 0 plane.
    fn d3(pts: &[[f64; 2]]) -> Vec<DVec3> {
        pts.iter().map(|p| DVec3::new(p[0], p[1], 0.0)).collect()
    }

    /// Area of a planar polygon.
    fn area(piece: &[DVec3]) -> f64 {
        0.5 * newell_normal(piece).length()
    }

    /// Every corner turns left (strictly) around `normal`.
    fn assert_convex_ccw(piece: &[DVec3], normal: DVec3) {
        let n = piece.len();
        assert!(n >= 3);
        for k in 0..n {
            let a = piece[(k + n - 1) % n];
            let b = piece[k];
            let c = piece[(k + 1) % n];
            let t = (b - a).cross(c - b).dot(normal);
            assert!(t > 1e-12, "reflex or collinear vertex {k} in {piece:?}");
        }
    }

    /// Cleans a z = 0 polygon and checks area, convexity and the piece count bound.
    fn check(pts: &[[f64; 2]], expected_area: f64, max_pieces: usize) -> Cleaned {
        let c = clean_face(&d3(pts)).expect("face accepted");
        assert!((c.normal - DVec3::Z).length() < 1e-12);
        let total: f64 = c.pieces.iter().map(|p| area(p)).sum();
        assert!((total - expected_area).abs() < 1e-9 * expected_area, "area {total} vs {expected_area}");
        for p in &c.pieces {
            assert_convex_ccw(p, c.normal);
        }
        assert!(c.pieces.len() <= max_pieces, "{} pieces", c.pieces.len());
        c
    }

    #[test]
    fn convex_face_stays_one_piece() {
        let c = check(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], 2.0, 1);
        assert_eq!(c.pieces[0].len(), 4);
    }

    #[test]
    fn l_shape_splits_into_two() {
        let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        check(&l, 3.0, 2);
    }

    #[test]
    fn chevron_and_star_split_with_area_kept() {
        let chevron = [[0.0, 0.0], [2.0, 1.0], [4.0, 0.0], [2.0, 3.0]];
        check(&chevron, 4.0, 2);
        let mut star = Vec::new();
        for k in 0..10 {
            let r = if k % 2 == 0 { 2.0 } else { 0.8 };
            let a = std::f64::consts::TAU * k as f64 / 10.0;
            star.push([r * a.cos(), r * a.sin()]);
        }
        // Ten triangles from the centre, each of area r1 r2 sin(36°) / 2.
        let expected = 10.0 * 0.5 * 2.0 * 0.8 * (std::f64::consts::TAU / 10.0).sin();
        let c = check(&star, expected, 6);
        // Five reflex vertices need at least ceil(5 / 2) + 1 convex pieces.
        assert!(c.pieces.len() >= 4, "{} pieces", c.pieces.len());
    }

    #[test]
    fn comb_polygon_with_many_reflex_vertices() {
        // A comb: teeth of width 1 and gaps of width 1 along the top.
        let mut pts = vec![[0.0, 0.0], [9.0, 0.0]];
        let mut x = 9.0;
        while x > 0.0 {
            pts.push([x, 3.0]);
            pts.push([x - 1.0, 3.0]);
            pts.push([x - 1.0, 1.0]);
            pts.push([x - 2.0, 1.0]);
            x -= 2.0;
        }
        pts.pop();
        pts.pop();
        // Teeth at x in [8,9], [6,7], .., [0,1]: 5 teeth of height 2 on a 9 x 1 base.
        check(&pts, 9.0 + 5.0 * 2.0, 4 * 5);
    }

    #[test]
    fn collinear_and_duplicate_vertices_are_dropped() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 1.0]];
        let c = check(&pts, 4.0, 1);
        assert_eq!(c.pieces[0].len(), 4);
    }

    #[test]
    fn degenerate_faces_are_reported() {
        let line = d3(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
        assert!(matches!(clean_face(&line), Err(FaceIssue::Degenerate(_))));
        let point = d3(&[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]);
        assert!(matches!(clean_face(&point), Err(FaceIssue::Degenerate(_))));
        let two = d3(&[[0.0, 0.0], [1.0, 0.0]]);
        assert!(matches!(clean_face(&two), Err(FaceIssue::Degenerate(_))));
    }

    #[test]
    fn non_planar_face_is_rejected_with_deviation() {
        let pts = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.1),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        match clean_face(&pts) {
            Err(FaceIssue::NonPlanar { deviation, tolerance }) => {
                assert!(deviation > 0.02 && tolerance < 1e-5);
            }
            other => panic!("expected NonPlanar, got {other:?}"),
        }
    }

    #[test]
    fn a_symmetric_bowtie_is_self_intersecting_not_zero_area() {
        let bowtie = d3(&[[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]]);
        match clean_face(&bowtie) {
            Err(FaceIssue::SelfIntersecting(why)) => assert!(why.contains("crosses itself"), "{why}"),
            other => panic!("expected SelfIntersecting, got {other:?}"),
        }
        // Collinear points stay degenerate.
        let line = d3(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]);
        assert!(matches!(clean_face(&line), Err(FaceIssue::Degenerate(_))));
    }

    #[test]
    fn self_intersecting_faces_are_rejected() {
        // Lopsided, so that the two lobes do not cancel to zero area (which would be dropped).
        let bowtie = d3(&[[0.0, 0.0], [3.0, 3.0], [3.0, 0.0], [0.0, 1.0]]);
        assert!(matches!(clean_face(&bowtie), Err(FaceIssue::SelfIntersecting(_))));
        let mut pentagram = Vec::new();
        for k in 0..5 {
            let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
            pentagram.push([a.cos(), a.sin()]);
        }
        assert!(matches!(clean_face(&d3(&pentagram)), Err(FaceIssue::SelfIntersecting(_))));
    }

    #[test]
    fn tilted_concave_face_keeps_its_normal_and_plane() {
        let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        let axis = DVec3::new(1.0, 2.0, 3.0).normalize();
        let rot = glam::DQuat::from_axis_angle(axis, 0.7);
        let pts: Vec<DVec3> = d3(&l).into_iter().map(|p| rot * p + DVec3::new(5.0, -3.0, 2.0)).collect();
        let c = clean_face(&pts).expect("accepted");
        assert!((c.normal - rot * DVec3::Z).length() < 1e-12);
        let total: f64 = c.pieces.iter().map(|p| area(p)).sum();
        assert!((total - 3.0).abs() < 1e-12);
        for p in &c.pieces {
            assert_convex_ccw(p, c.normal);
            let d = c.normal.dot(p[0]);
            for v in p {
                assert!((c.normal.dot(*v) - d).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn random_star_shaped_polygons_keep_their_area() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            let n = rng.random_range(3..30);
            let mut pts = Vec::new();
            for k in 0..n {
                // Strictly increasing angles around the origin keep the polygon simple.
                let a = std::f64::consts::TAU * (k as f64 + rng.random_range(0.1..0.9)) / n as f64;
                let r = rng.random_range(0.2..3.0);
                pts.push([r * a.cos(), r * a.sin()]);
            }
            let expected = 0.5 * newell_normal(&d3(&pts)).length();
            check(&pts, expected, n);
        }
    }
}
