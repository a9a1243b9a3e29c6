//! 2D convex polygons in `f64` (NDC): area, bounding box, centroid, and splitting by a cut line.
//!
//! Polygons are counter-clockwise vertex lists. Splitting evaluates the `f32` cut line promoted to
//! `f64` at each vertex, keeps vertices with value `>= 0` on the `true` side and `<= 0` on the
//! `false` side (a vertex on the line goes to both), and computes each crossing point once, so the
//! two halves share it: their areas add up to the parent's up to rounding.
//! Nothing here divides by a quantity that can be zero: an intersection parameter is
//! `d_i / (d_i - d_j)` with `d_i`, `d_j` of strictly opposite signs.

use super::line::CutLine;
use glam::DVec2;

/// Twice the signed area, computed relative to the first vertex (less cancellation far from the
/// origin); positive for counter-clockwise polygons.
fn area2(poly: &[DVec2]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let o = poly[0];
    let mut s = 0.0;
    for w in poly[1..].windows(2) {
        s += (w[0] - o).perp_dot(w[1] - o);
    }
    s
}

/// Signed area (positive when counter-clockwise); zero for fewer than three vertices.
pub fn signed_area(poly: &[DVec2]) -> f64 {
    0.5 * area2(poly)
}

/// Area of a counter-clockwise polygon, clamped at zero (a polygon that rounding turned inside out
/// has no area, never a negative one).
pub fn area(poly: &[DVec2]) -> f64 {
    signed_area(poly).max(0.0)
}

/// Axis-aligned bounding box (min, max); `(+inf, -inf)` for an empty polygon.
pub fn bbox(poly: &[DVec2]) -> (DVec2, DVec2) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for p in poly {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    (lo, hi)
}

/// Whether two boxes overlap with positive area (touching boxes do not).
pub fn bbox_overlap(a: &(DVec2, DVec2), b: &(DVec2, DVec2)) -> bool {
    a.0.x < b.1.x && b.0.x < a.1.x && a.0.y < b.1.y && b.0.y < a.1.y
}

/// Union of two boxes.
pub fn bbox_union(a: &(DVec2, DVec2), b: &(DVec2, DVec2)) -> (DVec2, DVec2) {
    (a.0.min(b.0), a.1.max(b.1))
}

/// Area centroid; the vertex mean when the area is zero.
pub fn centroid(poly: &[DVec2]) -> DVec2 {
    if poly.is_empty() {
        return DVec2::ZERO;
    }
    let o = poly[0];
    let mut c = DVec2::ZERO;
    let mut a = 0.0;
    for w in poly[1..].windows(2) {
        let (p, q) = (w[0] - o, w[1] - o);
        let t = p.perp_dot(q);
        a += t;
        c += (p + q) * t;
    }
    if a > 0.0 {
        o + c / (3.0 * a)
    } else {
        poly.iter().copied().sum::<DVec2>() / poly.len() as f64
    }
}

/// The counter-clockwise axis-aligned rectangle `[lo, hi]` (an array: the visibility step starts
/// a polygon from it per visited face, without allocating).
pub fn rect(lo: DVec2, hi: DVec2) -> [DVec2; 4] {
    [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
}

/// Result of splitting a polygon by a line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Split {
    /// Part where the line value is `>= 0` (the `true` side); may be empty.
    pub pos: Vec<DVec2>,
    /// Part where the line value is `<= 0` (the `false` side); may be empty.
    pub neg: Vec<DVec2>,
}

impl Split {
    /// The part on side `s`.
    pub fn part(&self, s: bool) -> &[DVec2] {
        if s {
            &self.pos
        } else {
            &self.neg
        }
    }
}

/// Splits a convex polygon by `l` (evaluated in `f64` on the `f32` coefficients). A side that only
/// touches the line (no vertex strictly on it) comes back empty.
pub fn split(poly: &[DVec2], l: &CutLine) -> Split {
    // Pieces have a handful of vertices: the values live on the stack (the segmentation splits
    // millions of polygons, and the allocator was a third of its time).
    let d: smallvec::SmallVec<[f64; 16]> = poly.iter().map(|p| l.eval_f64(*p)).collect();
    split_with(poly, &d)
}

/// Whether `l` leaves some vertex of `poly` strictly on side `s`, i.e. whether the part of `poly`
/// on side `s` can have area. When it is `false`, [`split`] returns that part empty: a caller that
/// only needs "does this line cut anything off" asks this and allocates nothing.
pub fn reaches(poly: &[DVec2], l: &CutLine, s: bool) -> bool {
    poly.iter().any(|p| {
        let v = l.eval_f64(*p);
        if s {
            v > 0.0
        } else {
            v < 0.0
        }
    })
}

/// [`clip`] into `out` (cleared first), reusing its allocation: the part [`split`] gives on side
/// `keep`, vertex for vertex.
pub fn clip_into(poly: &[DVec2], l: &CutLine, keep: bool, out: &mut Vec<DVec2>) {
    out.clear();
    let d: smallvec::SmallVec<[f64; 16]> = poly.iter().map(|p| l.eval_f64(*p)).collect();
    let any_pos = d.iter().any(|&v| v > 0.0);
    let any_neg = d.iter().any(|&v| v < 0.0);
    let (has_keep, has_other) = if keep { (any_pos, any_neg) } else { (any_neg, any_pos) };
    if !has_other {
        // Everything on the kept side (or on the line): `split_with` returns the polygon whole
        // when the kept side has a vertex strictly on it, else nothing.
        if has_keep {
            out.extend_from_slice(poly);
        }
        return;
    }
    if !has_keep {
        return;
    }
    let n = poly.len();
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (p, dp, dq) = (poly[i], d[i], d[j]);
        if (keep && dp >= 0.0) || (!keep && dp <= 0.0) {
            out.push(p);
        }
        if (dp > 0.0 && dq < 0.0) || (dp < 0.0 && dq > 0.0) {
            let t = dp / (dp - dq);
            out.push(p + (poly[j] - p) * t);
        }
    }
    dedup_ring(out);
    if out.len() < 3 {
        out.clear();
    }
}

/// [`split`] with the vertex values already computed.
pub fn split_with(poly: &[DVec2], d: &[f64]) -> Split {
    let any_pos = d.iter().any(|&v| v > 0.0);
    let any_neg = d.iter().any(|&v| v < 0.0);
    if !any_neg {
        return Split { pos: if any_pos { poly.to_vec() } else { Vec::new() }, neg: Vec::new() };
    }
    if !any_pos {
        return Split { pos: Vec::new(), neg: poly.to_vec() };
    }
    let n = poly.len();
    let mut pos = Vec::with_capacity(n + 1);
    let mut neg = Vec::with_capacity(n + 1);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (p, dp, dq) = (poly[i], d[i], d[j]);
        if dp >= 0.0 {
            pos.push(p);
        }
        if dp <= 0.0 {
            neg.push(p);
        }
        if (dp > 0.0 && dq < 0.0) || (dp < 0.0 && dq > 0.0) {
            let t = dp / (dp - dq);
            let x = p + (poly[j] - p) * t;
            pos.push(x);
            neg.push(x);
        }
    }
    dedup_ring(&mut pos);
    dedup_ring(&mut neg);
    if pos.len() < 3 {
        pos.clear();
    }
    if neg.len() < 3 {
        neg.clear();
    }
    Split { pos, neg }
}

/// The part of `poly` on side `keep` of `l` (empty if none).
pub fn clip(poly: &[DVec2], l: &CutLine, keep: bool) -> Vec<DVec2> {
    let mut out = Vec::new();
    clip_into(poly, l, keep, &mut out);
    out
}

/// Removes exactly repeated consecutive vertices (including last == first).
fn dedup_ring(v: &mut Vec<DVec2>) {
    v.dedup();
    while v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
}

/// An approximate centre of the largest circle inside a convex counter-clockwise polygon and its
/// radius (the Chebyshev centre): bisection on the radius `r`, shrinking the polygon by moving
/// every edge `r` inwards; the centroid of the last non-empty shrunk polygon is returned. The
/// point farthest from every edge is where a representative ray is safest from the boundary.
/// `None` for polygons with fewer than three vertices.
pub fn inscribed_centre(poly: &[DVec2]) -> Option<(DVec2, f64)> {
    if poly.len() < 3 {
        return None;
    }
    let n = poly.len();
    if n == 3 {
        // A triangle's incircle in closed form (most mesh pieces are triangles): the centre is the
        // mean of the vertices weighted by the opposite sides, the radius 2 area / perimeter.
        let (p, q, r) = (poly[0], poly[1], poly[2]);
        let (a, b, c) = ((q - r).length(), (r - p).length(), (p - q).length());
        let twice_area = (q - p).perp_dot(r - p);
        let perimeter = a + b + c;
        if a > 0.0 && b > 0.0 && c > 0.0 && twice_area > 0.0 && perimeter.is_finite() {
            return Some(((p * a + q * b + r * c) / perimeter, twice_area / perimeter));
        }
    }
    // Inward unit normals and offsets: inside is `normal · x - offset >= 0`.
    let edges: Vec<(DVec2, f64)> = (0..n)
        .filter_map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            let d = q - p;
            let len = d.length();
            (len > 0.0).then(|| {
                let nrm = DVec2::new(-d.y, d.x) / len;
                (nrm, nrm.dot(p))
            })
        })
        .collect();
    let (lo, hi) = bbox(poly);
    let (mut a, mut b) = (Vec::with_capacity(n + 4), Vec::with_capacity(n + 4));
    if edges.len() <= EXACT_CENTRE_EDGES {
        if let Some(found) = largest_circle(&edges, (hi - lo).max_element()) {
            // The largest circle may slide along a band between parallel edges: take the middle
            // of the centres, the centroid of the polygon shrunk by (just under) its radius.
            let r = found * (1.0 - 1e-6);
            if let Some(c) = shrunk_centroid(poly, &edges, r, &mut a, &mut b) {
                return Some((c, r));
            }
        }
    }
    Some(bisected_centre(poly, &edges, 0.5 * (hi - lo).min_element(), &mut a, &mut b))
}

/// The inscribed centre by bisection on the radius below `r_out`: the largest `r` for which the
/// polygon shrunk by `r` is not empty, and that polygon's centroid.
fn bisected_centre(
    poly: &[DVec2],
    edges: &[(DVec2, f64)],
    mut r_out: f64,
    a: &mut Vec<DVec2>,
    b: &mut Vec<DVec2>,
) -> (DVec2, f64) {
    let mut r_in = 0.0;
    let mut best = centroid(poly);
    // 24 halvings: the radius to 6e-8 of the polygon's size, plenty for a representative point.
    for _ in 0..24 {
        let r = 0.5 * (r_in + r_out);
        match shrunk_centroid(poly, edges, r, a, b) {
            Some(c) => {
                r_in = r;
                best = c;
            }
            None => r_out = r,
        }
    }
    (best, r_in)
}

/// Polygons of at most this many edges get their inscribed circle by enumeration (cheaper than
/// 24 bisection steps of n clips each up to here; most pieces have 3-6 edges).
const EXACT_CENTRE_EDGES: usize = 8;

/// Radius of the largest circle inside the half-planes `normal · x - offset >= 0`: the best
/// vertex of the linear programme max r, `normal_i · c - offset_i >= r`, which lies equidistant
/// from three of the lines. `None` when no triple gives a positive radius.
fn largest_circle(edges: &[(DVec2, f64)], size: f64) -> Option<f64> {
    let tol = 1e-12 * size;
    let mut best: Option<f64> = None;
    let n = edges.len();
    // The determinant of the 3x3 matrix with columns a, b, c.
    let det3 = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
    };
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (p, q, s) = (edges[i], edges[j], edges[k]);
                // n·c - r = o for the three lines (Cramer's rule on the 3x3 system).
                let (c0, c1, c2) = ([p.0.x, q.0.x, s.0.x], [p.0.y, q.0.y, s.0.y], [-1.0, -1.0, -1.0]);
                let rhs = [p.1, q.1, s.1];
                let det = det3(c0, c1, c2);
                if det.is_nan() || det.abs() <= 1e-12 {
                    continue;
                }
                let r = det3(c0, c1, rhs) / det;
                if r.is_nan() || r <= 0.0 || best.is_some_and(|b| r <= b) {
                    continue;
                }
                let c = DVec2::new(det3(rhs, c1, c2), det3(c0, rhs, c2)) / det;
                if edges.iter().all(|(nrm, off)| nrm.dot(c) - off >= r - tol) {
                    best = Some(r);
                }
            }
        }
    }
    best
}

/// Centroid of `poly` with every edge moved inwards by `r`, or `None` if nothing is left.
fn shrunk_centroid(
    poly: &[DVec2],
    edges: &[(DVec2, f64)],
    r: f64,
    a: &mut Vec<DVec2>,
    b: &mut Vec<DVec2>,
) -> Option<DVec2> {
    a.clear();
    a.extend_from_slice(poly);
    for (nrm, off) in edges {
        clip_keep_into(a, |p| nrm.dot(p) - off - r, b);
        std::mem::swap(a, b);
        if a.len() < 3 {
            return None;
        }
    }
    Some(centroid(a))
}

/// Convex counter-clockwise `poly` grown by `r`: every edge moved `r` outwards, the new vertices
/// where neighbouring moved edges meet (so it contains every point within `r` of `poly`).
/// Vertices whose edges are (nearly) parallel move straight out along the edge normal.
pub fn grow(poly: &[DVec2], r: f64) -> Vec<DVec2> {
    let n = poly.len();
    // Outward unit normals of the edges poly[i] -> poly[i + 1] (zero for repeated vertices).
    let normals: Vec<DVec2> = (0..n)
        .map(|i| {
            let d = poly[(i + 1) % n] - poly[i];
            DVec2::new(d.y, -d.x).normalize_or_zero()
        })
        .collect();
    (0..n)
        .map(|i| {
            let (a, b) = (normals[(i + n - 1) % n], normals[i]);
            let det = a.perp_dot(b);
            if det.abs() < 1e-9 {
                return poly[i] + if b == DVec2::ZERO { a } else { b } * r;
            }
            // Solve a·x = a·v + r, b·x = b·v + r for x = v + u: a·u = r, b·u = r.
            poly[i] + DVec2::new(r * (b.y - a.y), r * (a.x - b.x)) / det
        })
        .collect()
}

/// The part of convex `poly` inside the axis-aligned rectangle [lo, hi] (empty if none).
pub fn clip_rect(poly: &[DVec2], lo: DVec2, hi: DVec2) -> Vec<DVec2> {
    // A polygon whose box is inside the rectangle keeps every vertex and gains none from the four
    // clips, and one whose box lies beyond a side loses every vertex to that side's: no clip
    // needed for the same result. (The occluder lists clip every piece to every grid cell it
    // touches, and most pieces lie in one cell or are far from most of their box's cells.)
    let inside = |p: &DVec2| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
    if poly.len() >= 3 && poly.iter().all(inside) {
        return poly.to_vec();
    }
    let (plo, phi) = bbox(poly);
    if phi.x < lo.x || plo.x > hi.x || phi.y < lo.y || plo.y > hi.y {
        return Vec::new();
    }
    let mut a = poly.to_vec();
    let mut b = Vec::with_capacity(poly.len() + 4);
    // Four calls rather than a loop over `&dyn Fn`s: each side's test is inlined.
    for side in 0..4 {
        match side {
            0 => clip_keep_into(&a, |p: DVec2| p.x - lo.x, &mut b),
            1 => clip_keep_into(&a, |p: DVec2| hi.x - p.x, &mut b),
            2 => clip_keep_into(&a, |p: DVec2| p.y - lo.y, &mut b),
            _ => clip_keep_into(&a, |p: DVec2| hi.y - p.y, &mut b),
        }
        std::mem::swap(&mut a, &mut b);
        if a.len() < 3 {
            return Vec::new();
        }
    }
    a
}

/// The part of convex `src` where `f >= 0`, written to `dst` (Sutherland-Hodgman, one plane).
fn clip_keep_into(src: &[DVec2], f: impl Fn(DVec2) -> f64, dst: &mut Vec<DVec2>) {
    dst.clear();
    let n = src.len();
    for i in 0..n {
        let (p, q) = (src[i], src[(i + 1) % n]);
        let (dp, dq) = (f(p), f(q));
        if dp >= 0.0 {
            dst.push(p);
        }
        if (dp > 0.0 && dq < 0.0) || (dp < 0.0 && dq > 0.0) {
            dst.push(p + (q - p) * (dp / (dp - dq)));
        }
    }
}

/// Convex hull (counter-clockwise, Andrew's monotone chain) of `points`.
pub fn convex_hull(mut points: Vec<DVec2>) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<DVec2> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 {
                let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
                if (b - a).perp_dot(p - a) <= 0.0 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Whether the polygon is convex and counter-clockwise, allowing turns of `-tol * scale²` where
/// `scale` is the bounding-box diagonal (rounding of nearly collinear vertices).
pub fn is_convex_ccw(poly: &[DVec2], tol: f64) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let (lo, hi) = bbox(poly);
    let s2 = (hi - lo).length_squared();
    (0..n).all(|i| {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        (b - a).perp_dot(c - b) >= -tol * s2
    })
}

#[cfg(test)]
mod tests;
