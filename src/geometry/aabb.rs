//! Axis-aligned boxes in 3D: the one bounding-box type of faces, polygons, the scene, the BVH and
//! the world BSP.

use glam::DVec3;

/// An axis-aligned box `lo <= x <= hi`; [`Aabb::EMPTY`] (inverted, infinite) contains nothing and
/// is the identity of [`Aabb::union`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub lo: DVec3,
    /// Maximum corner.
    pub hi: DVec3,
}

impl Aabb {
    /// The empty box.
    pub const EMPTY: Aabb = Aabb { lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY) };

    /// The box of `points` (empty for none).
    pub fn of_points<'a>(points: impl IntoIterator<Item = &'a DVec3>) -> Aabb {
        points.into_iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    /// The smallest box holding `self` and `p`.
    #[inline]
    pub fn grow(self, p: DVec3) -> Aabb {
        Aabb { lo: self.lo.min(p), hi: self.hi.max(p) }
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    /// Whether the box holds no point (also when a corner is NaN).
    pub fn is_empty(&self) -> bool {
        !(self.lo.x <= self.hi.x && self.lo.y <= self.hi.y && self.lo.z <= self.hi.z)
    }

    /// Centre point.
    pub fn centre(&self) -> DVec3 {
        (self.lo + self.hi) * 0.5
    }

    /// Half the surface area (0 for an empty box): the SAH's cost measure.
    pub fn half_area(&self) -> f64 {
        let d = (self.hi - self.lo).max(DVec3::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    }

    /// The box moved by `-origin`.
    pub fn relative_to(self, origin: DVec3) -> Aabb {
        Aabb { lo: self.lo - origin, hi: self.hi - origin }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_is_the_identity_of_union_and_holds_nothing() {
        let b = Aabb::of_points(&[DVec3::new(1.0, -2.0, 3.0), DVec3::new(-1.0, 4.0, 0.5)]);
        assert_eq!(b, Aabb { lo: DVec3::new(-1.0, -2.0, 0.5), hi: DVec3::new(1.0, 4.0, 3.0) });
        assert_eq!(Aabb::EMPTY.union(b), b);
        assert!(Aabb::EMPTY.is_empty() && !b.is_empty());
        assert_eq!(Aabb::EMPTY.half_area(), 0.0);
        assert_eq!(b.half_area(), 2.0 * 6.0 + 6.0 * 2.5 + 2.5 * 2.0);
    }
}
