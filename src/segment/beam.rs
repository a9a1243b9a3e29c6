//! A beam: what one visibility step sees through one region. The (virtual) eye in world space, the
//! camera matrix composed with the unfolding, and the plane of the last mirror as near plane.
//!
//! A face `F` seen below mirrors `M1..Mk` is `T_k(F)` in unfolded space, projected by the ordinary
//! camera. In camera coordinates relative to the real eye, a world point `v` is
//! `P = Rcam * L_k * (v - e_k)` with `e_k = T_k⁻¹(eye)` (because `T_k(e_k) = eye`), so one matrix
//! `cam = Rcam * L_k` and the virtual eye are all a level needs. The screen trace of the plane
//! through the eye and an edge `(p, q)` is the line of `N = P(p) × P(q)` ([`screen_line`]); it is
//! defined even when the edge passes behind the eye, and the intersection of a face's edge
//! half-planes is exactly the set of screen points whose rays hit the face (the cone over a
//! convex polygon is pointed), so faces crossing the eye plane need no near-plane clipping.

use super::bsp::Fragment;
use crate::geometry::clip3d::{self, point_cmp, PlaneSide, Poly3};
use crate::geometry::{screen_line, Aabb, CutLine, ScreenLine};
use crate::scene::{FaceId, Plane, Scene, View};
use glam::{DMat3, DVec2, DVec3};
use std::cmp::Ordering;

/// One level's view of the world through one region.
#[derive(Clone, Debug)]
pub(crate) struct Beam {
    /// Virtual eye `e_k` in world space.
    pub eye: DVec3,
    /// `Rcam * L_k`: world offsets from `eye` to camera coordinates of the unfolded point.
    pub cam: DMat3,
    /// Screen half-extents of the camera.
    pub half_w: f64,
    /// See `half_w`.
    pub half_h: f64,
    /// Whether `L_k` reverses orientation (odd number of mirrors): flips which side is inside.
    pub odd: bool,
    /// The mirror this beam looks through and its plane (only geometry in front of it counts).
    pub mirror: Option<(FaceId, Plane)>,
    /// 3D distance tolerance.
    pub tol: f64,
}

/// The screen half-planes of a face as seen by a beam.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum FaceLines {
    /// Not visible at all (back-facing, behind the mirror, coplanar with it, or off screen).
    Hidden,
    /// The face covers the screen points with `side(line) == inside` for every pair.
    Lines(Vec<(CutLine, bool)>),
}

impl Beam {
    /// The level-1 beam of `view`.
    pub fn primary(view: &View, tol: f64) -> Beam {
        let rcam = DMat3::from_cols(view.right, view.up, -view.forward).transpose();
        Beam {
            eye: view.eye,
            cam: rcam,
            half_w: view.half_w,
            half_h: view.half_h,
            odd: false,
            mirror: None,
            tol,
        }
    }

    /// The beam seen in mirror face `m` (with plane `plane`) from this beam.
    pub fn reflected(&self, m: FaceId, plane: &Plane) -> Beam {
        // L_{k+1} = L_k * L_R: cam_{k+1} = Rcam * L_k * L_R; e_{k+1} = R(e_k) (so T_{k+1}(e_{k+1}) = eye).
        let r = super::tree::Unfold::reflection(plane).linear;
        Beam {
            eye: plane.reflect_point(self.eye),
            cam: self.cam * r,
            half_w: self.half_w,
            half_h: self.half_h,
            odd: !self.odd,
            mirror: Some((m, *plane)),
            tol: self.tol,
        }
    }

    /// Camera coordinates (relative to the real eye) of world point `v` at this level.
    pub fn to_camera(&self, v: DVec3) -> DVec3 {
        self.cam * (v - self.eye)
    }

    /// Whether fragment `frag` turns its back to the (virtual) eye, so that it claims nothing.
    /// Strict and without tolerance, like the tracer's per-ray test: an eye a hair above a large
    /// face still sees it over a large part of the screen (the floor below the horizon from 1e-9
    /// above it), so a tolerance here would drop whole regions. An eye exactly in the plane gets
    /// an empty cone (zero area, no claim).
    pub fn faces_away(&self, scene: &Scene, frag: &Fragment) -> bool {
        let d = scene.faces[frag.face as usize].plane.distance(self.eye);
        d.is_nan() || d <= 0.0
    }

    /// The half-planes of fragment `frag`, after back-face culling with the virtual eye (strict) and
    /// clipping by the mirror plane (with tolerance `tol`: vertices on it stay put; the mirror itself
    /// and faces coplanar with it are excluded).
    pub fn face_lines(&self, scene: &Scene, frag: &Fragment) -> FaceLines {
        if self.faces_away(scene, frag) {
            return FaceLines::Hidden;
        }
        let clipped;
        let poly: &Poly3 = match &self.mirror {
            None => &frag.poly,
            Some((m, mp)) => {
                if *m == frag.face {
                    return FaceLines::Hidden;
                }
                match clip3d::plane_side(&frag.poly.verts, mp, self.tol) {
                    PlaneSide::Coplanar | PlaneSide::Back => return FaceLines::Hidden,
                    PlaneSide::Front => &frag.poly,
                    PlaneSide::Spanning => match clip3d::clip_front(&frag.poly, mp, self.tol) {
                        Some(p) => {
                            clipped = p;
                            &clipped
                        }
                        None => return FaceLines::Hidden,
                    },
                }
            }
        };
        let mut out = Vec::with_capacity(poly.supports.len());
        for [p, q] in &poly.supports {
            let swapped = point_cmp(p, q) == Ordering::Greater;
            let (lo, hi) = if swapped { (q, p) } else { (p, q) };
            let n = self.to_camera(*lo).cross(self.to_camera(*hi));
            // Seen from the front, counter-clockwise: interior points have N·P < 0 for N built in
            // edge order; the canonical order and an orientation-reversing unfolding each flip it.
            let inside = swapped != self.odd;
            match screen_line(n, self.half_w, self.half_h) {
                ScreenLine::Cut(l) => {
                    if !out.iter().any(|(o, s)| *o == l && *s == inside) {
                        out.push((l, inside));
                    }
                }
                ScreenLine::Constant(v) => {
                    if v != inside {
                        return FaceLines::Hidden;
                    }
                }
                ScreenLine::Degenerate => {}
            }
        }
        FaceLines::Lines(out)
    }

    /// Screen bounding box of the world box `b` for culling: `None` when nothing in it can be seen
    /// (entirely behind the mirror plane or behind the eye), an unbounded box when it reaches the
    /// eye plane.
    pub fn screen_bounds(&self, b: &Aabb) -> Option<(DVec2, DVec2)> {
        let Aabb { lo, hi } = *b;
        if lo.x.is_nan() || lo.x > hi.x {
            return None;
        }
        let corners = (0..8).map(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        });
        if let Some((_, mp)) = &self.mirror {
            if corners.clone().all(|c| mp.distance(c) < -self.tol) {
                return None;
            }
        }
        let mut blo = DVec2::splat(f64::INFINITY);
        let mut bhi = DVec2::splat(f64::NEG_INFINITY);
        let mut behind = 0;
        let mut unbounded = false;
        for c in corners {
            let p = self.to_camera(c);
            // Depth along the view direction; corners near or behind the eye plane make the
            // projection unbounded.
            let depth = -p.z;
            if depth <= 0.0 {
                behind += 1;
            }
            if depth <= 1e-9 * p.length() {
                unbounded = true;
                continue;
            }
            let s = DVec2::new(p.x / (depth * self.half_w), p.y / (depth * self.half_h));
            blo = blo.min(s);
            bhi = bhi.max(s);
        }
        if behind == 8 {
            return None;
        }
        if unbounded {
            return Some((DVec2::splat(f64::NEG_INFINITY), DVec2::splat(f64::INFINITY)));
        }
        Some((blo, bhi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::side;
    use crate::scene::Camera;

    fn view() -> View {
        Camera { eye: DVec3::new(0.0, 0.0, 5.0), look_at: DVec3::ZERO, up: DVec3::Y, fov_y_deg: 90.0 }
            .view(1.0)
    }

    fn square(z: f64, flip: bool) -> Fragment {
        let mut v = vec![
            DVec3::new(-1.0, -1.0, z),
            DVec3::new(1.0, -1.0, z),
            DVec3::new(1.0, 1.0, z),
            DVec3::new(-1.0, 1.0, z),
        ];
        if flip {
            v.reverse();
        }
        Fragment { face: 0, poly: Poly3::new(v) }
    }

    fn scene_of(f: &Fragment) -> Scene {
        let mut s = crate::segment::testing::empty_scene(Camera {
            eye: DVec3::new(0.0, 0.0, 5.0),
            look_at: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 90.0,
        });
        s.faces.push(crate::segment::testing::face(f.poly.verts.clone(), 0));
        s
    }

    #[test]
    fn a_facing_square_covers_its_projection_and_nothing_else() {
        // Square of half-size 1 at distance 5 with a 90° fov: NDC half-size 1/5.
        let f = square(0.0, false);
        let s = scene_of(&f);
        let beam = Beam::primary(&view(), 1e-9);
        let FaceLines::Lines(lines) = beam.face_lines(&s, &f) else { panic!("square must be visible") };
        assert_eq!(lines.len(), 4);
        let inside = |x: f32, y: f32| lines.iter().all(|(l, s)| side(l, x, y) == *s);
        assert!(inside(0.0, 0.0));
        assert!(inside(0.19, -0.19));
        assert!(!inside(0.21, 0.0));
        assert!(!inside(0.0, -0.21));
    }

    #[test]
    fn back_faces_are_hidden_and_reflection_flips_inside() {
        let f = square(0.0, true);
        let s = scene_of(&f);
        let beam = Beam::primary(&view(), 1e-9);
        assert_eq!(beam.face_lines(&s, &f), FaceLines::Hidden);
        // Seen in a mirror at z = -10 facing +z, from the virtual eye at z = -25, the flipped square
        // faces the virtual eye; unfolded it sits at z = -20, 25 from the eye: NDC half-size 1/25.
        let mirror = Plane { normal: DVec3::Z, d: -10.0 };
        let r = beam.reflected(7, &mirror);
        assert!((r.eye - DVec3::new(0.0, 0.0, -25.0)).length() < 1e-12);
        let FaceLines::Lines(lines) = r.face_lines(&s, &f) else {
            panic!("reflected square must be visible")
        };
        let inside = |x: f32, y: f32| lines.iter().all(|(l, s)| side(l, x, y) == *s);
        assert!(inside(0.0, 0.0));
        assert!(inside(0.039, -0.039));
        assert!(!inside(0.041, 0.0));
        // The unflipped square faces away from the virtual eye.
        let g = square(0.0, false);
        assert_eq!(r.face_lines(&scene_of(&g), &g), FaceLines::Hidden);
    }

    #[test]
    fn a_face_through_the_eye_plane_is_its_visible_part() {
        // A floor y = -1 from z = -100 to z = +100 (well behind the eye at z = 5), facing up.
        let v = vec![
            DVec3::new(-100.0, -1.0, 100.0),
            DVec3::new(100.0, -1.0, 100.0),
            DVec3::new(100.0, -1.0, -100.0),
            DVec3::new(-100.0, -1.0, -100.0),
        ];
        let f = Fragment { face: 0, poly: Poly3::new(v) };
        let s = scene_of(&f);
        let beam = Beam::primary(&view(), 1e-9);
        let FaceLines::Lines(lines) = beam.face_lines(&s, &f) else { panic!("floor must be visible") };
        let inside = |x: f32, y: f32| lines.iter().all(|(l, s)| side(l, x, y) == *s);
        assert!(inside(0.0, -0.5), "below the horizon is floor");
        assert!(inside(0.9, -0.9));
        assert!(!inside(0.0, 0.1), "above the horizon is not");
        // The far edge at z = -100 sits at y = -1/105 on the screen.
        assert!(!inside(0.0, -0.009));
        assert!(inside(0.0, -0.0096));
    }
}
