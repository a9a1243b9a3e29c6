//! Shadow beams: the pyramid from a light through the part of a face that a piece's rays hit,
//! grown by a margin that bounds the GPU's `f32` error, and what in the scene it may meet.

use super::Slot;
use crate::bvh::Bvh;
use crate::path::BACKGROUND;
use crate::scene::{Effects, Face, Scene, View};
use crate::trace::{intersect_face, Ray, SHADOW_EPS};
use glam::{DVec2, DVec3};
use std::ops::ControlFlow;

/// Relative size of an `f32` rounding step with room to spare (about 8 ulps): the unit of the
/// error bounds below.
const F32_ERR: f64 = 1e-6;

/// Margin over the error bound: pixels between the piece's vertices may stray a little further
/// than the vertices' own bound, and the bound is an estimate, not a proof.
const SAFETY: f64 = 8.0;

/// How far (relative to the scene's scale) a light must lie behind a face's plane for its
/// shading to ask no shadow test: the GPU's cosine is `n · (light - p)` at a hit `p` that lies
/// off the plane by its `f32` rounding only (a few `F32_ERR` of the scale, however grazing the
/// ray: the ray parameter's error moves the hit along the ray, whose distance from the plane it
/// scales by exactly as much as it scales the parameter), so this leaves a hundredfold room.
const BEHIND: f64 = 1e-4;

/// A hit more grazing than this (|cos| of the incidence) has no trustworthy margin.
const MIN_COS: f64 = 1e-4;

/// A half-space bound of the shadow beam: `normal · x - offset > margin` is outside.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bound {
    normal: DVec3,
    offset: f64,
    /// `normal.abs()`, for box tests (made once: the BVH walks test thousands of boxes a beam).
    abs_normal: DVec3,
}

impl Bound {
    fn new(normal: DVec3, offset: f64) -> Bound {
        Bound { normal, offset, abs_normal: normal.abs() }
    }

    fn outside(&self, x: DVec3, m: f64) -> bool {
        self.normal.dot(x) - self.offset > m
    }
}

/// The pyramid from a light through a convex polygon, grown by a margin.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ShadowPyramid {
    pub(super) light: DVec3,
    pub(super) base: Vec<DVec3>,
    bounds: Vec<Bound>,
    /// Where its rays start, if that is clear of the base's plane (see [`StartCap`]).
    cap: Option<StartCap>,
    lo: DVec3,
    hi: DVec3,
    pub(super) margin: f64,
}

/// The plane parallel to a beam's base beyond which its shadow rays start: a ray from a point
/// within `slack` of the base's plane reaches `SHADOW_EPS * side - slack` from it at its first
/// counted point (`side`: the light's distance from the plane), so a face wholly nearer than
/// that, or behind the plane (a mesh face's neighbours, the rest of a convex solid), cannot
/// block it, in the GPU's test or the reference's. Unlike the pyramid's sides this needs no
/// room for the hits' slide along the plane (their large error at grazing angles), only for
/// their rounding off it, so it holds where the margin is far wider than the rays' start.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StartCap {
    /// `normal · x - offset > 0`: nearer to the base's plane (or behind it) than the rays start.
    bound: Bound,
    /// The error bound it leaves room for: a beam grown by `factor` leaves `factor` times it.
    slack: f64,
}

impl StartCap {
    /// The cap of rays from within `slack` of `face`'s plane to a light `side` from it
    /// (signed), if the rays start clear of the plane by more than twice that.
    fn new(face: &Face, side: f64, slack: f64) -> Option<StartCap> {
        let (s, reach) = (side.signum(), SHADOW_EPS * side.abs());
        (reach > 2.0 * slack).then(|| StartCap {
            bound: Bound::new(-s * face.plane.normal, -(s * face.plane.d + reach - slack)),
            slack,
        })
    }

    /// Whether every point of `face` lies short of the cap, with `factor` times its slack.
    fn clears(&self, face: &Face, factor: f64) -> bool {
        let m = (factor - 1.0) * self.slack;
        face.vertices.iter().all(|&v| self.bound.outside(v, m))
    }

    /// Whether the box lies short of the cap, with `factor` times its slack.
    fn clears_box(&self, c: DVec3, e: DVec3, factor: f64) -> bool {
        let b = &self.bound;
        b.normal.dot(c) - b.offset - e.dot(b.abs_normal) > (factor - 1.0) * self.slack
    }
}

impl ShadowPyramid {
    /// `None` when the light lies (within the margin) in the polygon's plane. `off_plane`
    /// bounds how far the rays' starts may lie off the face's plane (see [`StartCap`]).
    fn new(
        light: DVec3,
        base: Vec<DVec3>,
        face: &Face,
        margin: f64,
        off_plane: f64,
    ) -> Option<ShadowPyramid> {
        let side = face.plane.distance(light);
        if side.abs() <= margin {
            return None;
        }
        let cap = StartCap::new(face, side, off_plane);
        // Behind the face, on the side away from the light.
        let s = side.signum();
        let mut bounds = vec![Bound::new(-s * face.plane.normal, -s * face.plane.d)];
        let centre = base.iter().copied().sum::<DVec3>() / base.len() as f64;
        for (i, &a) in base.iter().enumerate() {
            let b = base[(i + 1) % base.len()];
            let n = (a - light).cross(b - light);
            let len = n.length();
            if len <= 1e-12 * (a - light).length() * (b - light).length() {
                continue;
            }
            let mut n = n / len;
            let inner = n.dot(centre - light);
            if inner.abs() <= 1e-9 * (centre - light).length() {
                // A degenerate base (seen edge-on): this side bounds nothing reliably.
                continue;
            }
            if inner > 0.0 {
                n = -n;
            }
            bounds.push(Bound::new(n, n.dot(light)));
        }
        let (mut lo, mut hi) = (light, light);
        for &p in &base {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let m = DVec3::splat(margin);
        Some(ShadowPyramid { light, base, bounds, cap, lo: lo - m, hi: hi + m, margin })
    }

    /// False only when a plane separates the box from the grown beam.
    fn meets_box(&self, lo: DVec3, hi: DVec3) -> bool {
        self.meets_box_within(lo, hi, 1.0)
    }

    /// [`Self::meets_box`] for the beam grown by `factor` times its margin.
    pub(super) fn meets_box_within(&self, lo: DVec3, hi: DVec3, factor: f64) -> bool {
        let (m, grow) = (factor * self.margin, DVec3::splat((factor - 1.0) * self.margin));
        if lo.cmpgt(self.hi + grow).any() || hi.cmplt(self.lo - grow).any() {
            return false;
        }
        let (c, e) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        if self.cap.is_some_and(|cap| cap.clears_box(c, e, factor)) {
            return false;
        }
        self.bounds.iter().all(|b| b.normal.dot(c) - b.offset - e.dot(b.abs_normal) <= m)
    }

    /// False only when a plane separates `face` from the grown beam.
    pub(super) fn may_meet(&self, face: &Face) -> bool {
        self.may_meet_within(face, 1.0)
    }

    /// [`Self::may_meet`] for the beam grown by `factor` times its margin.
    pub(super) fn may_meet_within(&self, face: &Face, factor: f64) -> bool {
        let m = factor * self.margin;
        // One pass over the beam's points: is every one beyond the face's plane, on one side?
        let (mut above, mut below) = (true, true);
        for x in std::iter::once(self.light).chain(self.base.iter().copied()) {
            let d = face.plane.distance(x);
            above &= d > m;
            below &= d < -m;
            if !above && !below {
                break;
            }
        }
        if above || below || self.cap.is_some_and(|cap| cap.clears(face, factor)) {
            return false;
        }
        !self.bounds.iter().any(|b| face.vertices.iter().all(|&v| b.outside(v, m)))
    }

    /// Whether `face` blocks, with room to spare, the shadow ray of every point within twice the
    /// margin of the base: then every pixel of the part is in its shadow and none needs a ray.
    /// The base's shadow on the face's plane is the convex hull of its vertices' shadows, so
    /// checking the vertices, each well inside every edge and well within the segment's ends,
    /// is enough.
    fn covers(&self, face: &Face) -> bool {
        let eps = SHADOW_EPS;
        let m = 2.0 * self.margin;
        let d_l = face.plane.distance(self.light);
        let k = face.vertices.len();
        self.base.iter().all(|&p| {
            let d_p = face.plane.distance(p);
            let t = d_p / (d_p - d_l);
            let slack = m / (self.light - p).length() + 1e-6;
            if !(t > eps + slack && t < 1.0 - eps - slack) {
                return false;
            }
            let x = p + (self.light - p) * t;
            (0..k).all(|i| {
                let (a, b) = (face.vertices[i], face.vertices[(i + 1) % k]);
                face.plane.normal.cross(b - a).normalize_or_zero().dot(x - a) > m
            })
        })
    }

    /// How many of the base's vertex shadow rays `face` blocks: the likeliest blockers go first.
    fn blocked_corners(&self, face: &Face) -> usize {
        self.base
            .iter()
            .filter(|&&p| {
                let ray = Ray { origin: p, dir: self.light - p };
                intersect_face(&ray, &face.vertices, face.plane.normal, false).is_some_and(|h| h.t < 1.0)
            })
            .count()
    }
}

/// Whether the shadow rays of `beam` need not test `face`: faces of an object in `exits` that
/// face away from the light are left out, since a segment from outside a convex solid to a light
/// outside it that crosses the solid also crosses a face whose front faces the light, on its way
/// out.
pub(super) fn skipped_exit(face: &Face, beam: &ShadowPyramid, exits: &[bool]) -> bool {
    exits[face.object] && face.plane.distance(beam.light) < -beam.margin
}

/// Faces but `from` that may block a shadow ray inside `beam` (see [`skipped_exit`]), found by
/// walking the BVH, or `None` if more than `cap`.
pub(super) fn candidates(
    scene: &Scene,
    bvh: &Bvh,
    origin: DVec3,
    beam: &ShadowPyramid,
    from: u32,
    exits: &[bool],
    cap: usize,
) -> Option<Vec<u32>> {
    let mut found = Vec::new();
    let mut over = false;
    bvh.walk(
        |n| beam.meets_box(n.lo.as_dvec3() + origin, n.hi.as_dvec3() + origin),
        |f| {
            let face = &scene.faces[f as usize];
            if f != from && !skipped_exit(face, beam, exits) && beam.may_meet(face) {
                if found.len() == cap {
                    over = true;
                    return ControlFlow::Break(());
                }
                found.push(f);
            }
            ControlFlow::Continue(())
        },
    );
    (!over).then_some(found)
}

/// The blockers of `beam` among `found` (all that may block it): the list, likeliest first, or
/// the one face that blocks every ray.
pub(super) fn blockers(scene: &Scene, beam: &ShadowPyramid, found: Vec<u32>) -> Blockers {
    let mut scored: Vec<(usize, u32)> =
        found.into_iter().map(|f| (beam.blocked_corners(&scene.faces[f as usize]), f)).collect();
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let covering = scored
        .iter()
        .take_while(|(corners, _)| *corners == beam.base.len())
        .find(|(_, f)| beam.covers(&scene.faces[*f as usize]));
    match covering {
        Some(_) => Blockers::Covered,
        None => Blockers::List(scored.into_iter().map(|(_, f)| f).collect()),
    }
}

/// What can block the shadow rays of a beam.
pub(super) enum Blockers {
    /// These faces, likeliest first (empty: nothing, the part is lit).
    List(Vec<u32>),
    /// This face blocks all of them.
    Covered,
}

/// Per light, per object: whether only the object's faces toward the light need testing. So for
/// a convex solid with the eye outside it (every shaded point is then outside too: it is seen)
/// and the light outside it by more than the shadow rays' end tolerance (so that the exit
/// crossing is never the one the reference ignores).
pub(super) fn exit_faces_suffice(scene: &Scene, scale: f64) -> Vec<Vec<bool>> {
    let gap = 4.0 * SHADOW_EPS * scale;
    let outside = |o: &crate::scene::ObjectInfo, x: DVec3, by: f64| {
        scene.faces[o.first_face..o.first_face + o.face_count].iter().any(|f| f.plane.distance(x) > by)
    };
    scene
        .lights
        .iter()
        .map(|l| {
            scene
                .objects
                .iter()
                .map(|o| o.convex_solid && outside(o, scene.camera.eye, 0.0) && outside(o, l.position, gap))
                .collect()
        })
        .collect()
}

/// GPU cost of the reference's BVH shadow walk for a beam's rays (from face `from`), estimated
/// from the rays of its base's vertices and centre, each walked to the light without stopping
/// at a blocker (a lit pixel's walk): box tests plus face tests, in list entries (a box test
/// loads two rows against an entry's five; a face, its three vertices).
pub(super) fn walk_cost(bvh: &Bvh, origin: DVec3, beam: &ShadowPyramid, from: u32) -> f64 {
    const BOX_COST: f64 = 0.4;
    const FACE_COST: f64 = 0.7;
    let centre = beam.base.iter().copied().sum::<DVec3>() / beam.base.len() as f64;
    let mut total = 0.0;
    for p in beam.base.iter().copied().chain(std::iter::once(centre)) {
        let (o, d) = (p - origin, beam.light - p);
        let inv = d.recip();
        let (mut boxes, mut faces) = (0usize, 0usize);
        bvh.walk(
            |n| {
                boxes += 1;
                let (a, b) = ((n.lo.as_dvec3() - o) * inv, (n.hi.as_dvec3() - o) * inv);
                let (near, far) = (a.min(b).max_element().max(0.0), a.max(b).min_element().min(1.0));
                near <= far
            },
            |f| {
                faces += usize::from(f != from);
                ControlFlow::Continue(())
            },
        );
        total += boxes as f64 * BOX_COST + faces as f64 * FACE_COST;
    }
    total / (beam.base.len() + 1) as f64
}

/// The shadow beams of one screen polygon whose rays follow `path` through `view`, relative to
/// the GPU's `origin`, with errors in units of `scale` (see [`scale_of`]): a slot for every
/// shaded depth and shadow-casting light.
pub(super) fn beams(
    scene: &Scene,
    view: &View,
    origin: DVec3,
    effects: &Effects,
    scale: f64,
    path: &[u32],
    polygon: &[DVec2],
) -> Vec<Slot> {
    let light_count = scene.lights.len();
    let n = polygon.len();
    let mut origins = vec![view.eye; n];
    let mut dirs: Vec<DVec3> = polygon.iter().map(|&q| view.ray_dir(q).normalize()).collect();
    let mut errors = vec![0.0f64; n];
    let mut out = Vec::new();
    for (k, &f) in path.iter().enumerate() {
        if f == BACKGROUND {
            break;
        }
        let face = &scene.faces[f as usize];
        let mut hits = Vec::with_capacity(n);
        let mut trusted = true;
        let (mut worst, mut worst_off) = (0.0f64, 0.0f64);
        for v in 0..n {
            let (o, d) = (origins[v], dirs[v]);
            let cos = face.plane.normal.dot(d);
            let t = (face.plane.d - face.plane.normal.dot(o)) / cos;
            let p = o + d * t;
            let rel = |x: DVec3| (x - origin).length();
            // The origin's error slides along the plane by 1/|cos|, and so do the ray
            // parameter's rounding and the direction's (about F32_ERR per step of the path).
            let along = errors[v] + F32_ERR * ((k + 1) as f64 * t.abs() + rel(o) + rel(p));
            errors[v] = along / cos.abs().max(1e-300) + F32_ERR * rel(p);
            // Off the plane only the hit's own rounding counts: however wrong the ray, its hit
            // is computed on the plane (or on the triangle, whose vertices lie within the
            // scale's rounding of it).
            worst_off = worst_off.max(along + F32_ERR * rel(p));
            trusted &= cos.abs() >= MIN_COS && t.is_finite() && errors[v].is_finite();
            worst = worst.max(errors[v]);
            hits.push(p);
            origins[v] = p;
            dirs[v] = face.plane.reflect_dir(d);
        }
        let lit = effects.lambert && scene.materials[face.material].kd > 0.0;
        if !effects.shadows || !lit {
            continue;
        }
        let margin = SAFETY * worst + F32_ERR * scale;
        let off_plane = 2.0 * (worst_off + F32_ERR * scale);
        for (i, light) in scene.lights.iter().enumerate() {
            // A light behind the face's plane gives every pixel a cosine below zero, so no shadow
            // test is asked (see `BEHIND`). The same for every polygon of the face, so that a
            // piece's parts have the slots of the whole.
            let behind = face.plane.distance(light.position) < -BEHIND * scale;
            if !light.shadows || behind {
                continue;
            }
            let beam = if trusted && margin < 0.05 * scale {
                ShadowPyramid::new(light.position, hits.clone(), face, margin, off_plane)
            } else {
                None
            };
            out.push(Slot { pair: k * light_count + i, light: i, face: f, beam });
        }
    }
    out
}

/// The length unit of the error bounds: the scene's extent, or the farthest light from `origin`.
pub(super) fn scale_of(scene: &Scene, origin: DVec3) -> f64 {
    scene.lights.iter().fold(scene.extent(), |s, l| s.max((l.position - origin).length()))
}
