//! Oriented planes in 3D: signed distance and mirror images.

use glam::DVec3;

/// A plane `normal · x = d` with a unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal, pointing to the front side.
    pub normal: DVec3,
    /// Offset: `normal · x = d` on the plane.
    pub d: f64,
}

impl Plane {
    /// Signed distance of `p` from the plane (positive on the front side).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.d
    }

    /// Mirror image of `p` through the plane.
    pub fn reflect_point(&self, p: DVec3) -> DVec3 {
        p - self.normal * (2.0 * self.distance(p))
    }

    /// Mirror image of direction `v` through the plane.
    pub fn reflect_dir(&self, v: DVec3) -> DVec3 {
        v - self.normal * (2.0 * self.normal.dot(v))
    }
}
