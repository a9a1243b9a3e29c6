//! The shading model's shared pieces, used by the renderer, the occluder lists and the CPU twins
//! alike: ray / convex-face intersection (twin of `shaders/include/intersect.glsl`), the shadow
//! margin [`SHADOW_EPS`] and Schlick's Fresnel term.
//!
//! Watertight in the manner of Woop, Benthin and Wald (2013), generalised from triangles to convex
//! polygons: the vertices are moved into a ray-aligned frame where the ray is the z axis, and the
//! polygon contains the ray iff the 2D edge functions `e(P, Q) = Qx*Py - Qy*Px` all have one sign.
//! A shared edge is evaluated from the same two vertices by both faces, in opposite order, and
//! floating-point subtraction of the same two products is exactly antisymmetric, so a ray through
//! the edge gets `e = 0` on one face exactly when it does on the other: it can never slip between.
//! Zero counts as inside, so a ray through an edge or vertex hits (at least) one of its faces.

use glam::DVec3;

/// Shadow-ray parameter margin at both ends of the segment to the light, relative to its length:
/// large enough for the GPU's f32 hits on faces that touch the shaded point, shared with it.
pub const SHADOW_EPS: f64 = 1e-4;

/// How far a ray leaving a mirror must rise above the mirror's plane before a hit counts, as a
/// share of the size of its coordinates (f64: 2^-40, past the rounding of a hit point and of a
/// reversed twin face's plane). The segmentation clips a reflected beam to the open half-space in
/// front of the mirror; this is the tracer's form of that rule, so that a face lying in the
/// mirror's plane (the reversed twin of a double-sided face) is not hit at t ~ 0.
pub const LEAVE_TOLERANCE: f64 = 1.0 / 1_099_511_627_776.0;

/// The least `t` a hit of `ray` may have when the ray leaves a mirror on `plane` from a point on
/// it (see [`LEAVE_TOLERANCE`]): 0 for a ray that does not rise above the plane.
pub fn leave_t_min(ray: &Ray, plane: &crate::geometry::Plane) -> f64 {
    let rise = ray.dir.dot(plane.normal);
    let o = ray.origin.abs();
    let size = o.x.max(o.y).max(o.z).max(plane.d.abs());
    // A refracted or internally reflected ray leaves a glass face to its back: |rise|. A ray that
    // leaves a mirror always rises (it reflects off the front).
    let rise = rise.abs();
    if rise > 0.0 {
        LEAVE_TOLERANCE * size / rise
    } else {
        0.0
    }
}

/// Schlick's approximation of the Fresnel reflectance with normal-incidence reflectance `f0`.
pub fn schlick(f0: f64, cos_theta: f64) -> f64 {
    f0 + (1.0 - f0) * (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5)
}

/// The exact unpolarised Fresnel split of unit direction `d` at a glass face of unit normal `n`
/// and index `ior` (twin of `glass_split` in trace.glsl): the reflectance `R` and, unless the
/// reflection is total, the refracted unit direction (its weight share is `1 - R`). A ray
/// arriving at the front enters (`eta = 1 / ior`), one from behind leaves (`eta = ior`).
pub fn glass_split(n: DVec3, d: DVec3, ior: f64) -> (f64, Option<DVec3>) {
    let mut c = -n.dot(d);
    let (mut eta, mut nn) = (1.0 / ior, n);
    if c < 0.0 {
        c = -c;
        eta = ior;
        nn = -n;
    }
    let sin2_t = eta * eta * (1.0 - c * c);
    if sin2_t >= 1.0 {
        return (1.0, None);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (eta * c - cos_t) / (eta * c + cos_t);
    let rp = (c - eta * cos_t) / (c + eta * cos_t);
    (0.5 * (rs * rs + rp * rp), Some(eta * d + (eta * c - cos_t) * nn))
}

/// A ray `origin + t * dir`, `t > 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: DVec3,
    /// Direction (need not be unit length; `t` is measured in its units).
    pub dir: DVec3,
}

/// Result of a successful intersection test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit point.
    pub t: f64,
    /// Whether the ray arrived at the front side (`dir · normal < 0`).
    pub front: bool,
}

/// Intersects `ray` with the convex polygon `vertices` lying in the plane with unit `normal`.
///
/// Returns `None` for rays parallel to the plane (including rays inside it), for hits at `t <= 0`,
/// and, when `one_sided`, for rays arriving from behind.
pub fn intersect_face(ray: &Ray, vertices: &[DVec3], normal: DVec3, one_sided: bool) -> Option<Hit> {
    let d = ray.dir;
    let denom = normal.dot(d);
    if denom == 0.0 || (one_sided && denom > 0.0) {
        return None;
    }
    let kz = d.abs().max_position();
    let kx = (kz + 1) % 3;
    let ky = (kx + 1) % 3;
    let sx = d[kx] / d[kz];
    let sy = d[ky] / d[kz];
    let project = |v: DVec3| {
        let a = v - ray.origin;
        (a[kx] - sx * a[kz], a[ky] - sy * a[kz])
    };
    let mut has_pos = false;
    let mut has_neg = false;
    let mut p = project(vertices[vertices.len() - 1]);
    for &v in vertices {
        let q = project(v);
        let e = q.0 * p.1 - q.1 * p.0;
        has_pos |= e > 0.0;
        has_neg |= e < 0.0;
        if has_pos && has_neg {
            return None;
        }
        p = q;
    }
    let t = (normal.dot(vertices[0]) - normal.dot(ray.origin)) / denom;
    (t > 0.0).then_some(Hit { t, front: denom < 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> (Vec<DVec3>, DVec3) {
        let v = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        (v, DVec3::Z)
    }

    #[test]
    fn hits_inside_edge_and_vertex_misses_outside() {
        let (v, n) = square();
        let down = DVec3::new(0.0, 0.0, -1.0);
        for (x, y, want) in [(0.5, 0.5, true), (1.0, 0.5, true), (1.0, 1.0, true), (1.0001, 0.5, false)] {
            let ray = Ray { origin: DVec3::new(x, y, 2.0), dir: down };
            let hit = intersect_face(&ray, &v, n, true);
            assert_eq!(hit.is_some(), want, "ray at ({x}, {y}): {hit:?}");
            if let Some(h) = hit {
                assert!((h.t - 2.0).abs() < 1e-15 && h.front);
            }
        }
    }

    #[test]
    fn one_sided_culls_back_and_parallel_misses() {
        let (v, n) = square();
        let up = Ray { origin: DVec3::new(0.5, 0.5, -1.0), dir: DVec3::Z };
        assert!(intersect_face(&up, &v, n, true).is_none());
        assert_eq!(intersect_face(&up, &v, n, false).map(|h| h.front), Some(false));
        let parallel = Ray { origin: DVec3::new(-1.0, 0.5, 0.0), dir: DVec3::X };
        assert!(intersect_face(&parallel, &v, n, false).is_none());
    }
}
