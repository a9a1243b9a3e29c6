//! Occluder lists for `exact` shading: for every leaf piece, every face on its path and every
//! shadow-casting light, the faces that can block a shadow ray from that piece's part of the face
//! to the light. They are found once per segmentation, on the CPU, by walking the BVH with the
//! shadow beam: the pyramid from the light through the polygon where the piece's rays hit the face
//! (the piece's vertex rays traced along the path; the hits of a convex screen polygon on a plane
//! are the convex hull of its vertices' hits, and reflection keeps that true at every depth).
//!
//! Every test is conservative by a margin that bounds the GPU's `f32` error (its hit points and
//! the pixels the side function gives the piece), so the per-pixel shadow test against a list
//! gives the reference tracer's answer: an empty list means lit with no ray at all, a short list
//! replaces the BVH walk, and where no margin can be trusted (grazing hits, a light in the face's
//! plane) or the list would be long, the pair says [`WALK_BVH`] and the pixel walks the BVH.

use crate::bvh::Bvh;
use crate::cpu::intersect::{intersect_face, Ray};
use crate::cpu::path::BACKGROUND;
use crate::geometry::polygon::{bbox, clip_rect, grow};
use crate::scene::{Effects, Face, Scene, View};
use crate::segment::RegionTree;
use glam::{DVec2, DVec3};
use serde::Serialize;

/// `count` of a pair whose pixels walk the BVH instead of testing a list.
pub const WALK_BVH: u32 = u32::MAX;

/// Longest list kept: a longer one costs more per pixel than the BVH walk it replaces.
pub const MAX_LIST: usize = 32;

/// Relative size of an `f32` rounding step with room to spare (about 8 ulps): the unit of the
/// error bounds below.
const F32_ERR: f64 = 1e-6;

/// Margin over the error bound: pixels between the piece's vertices may stray a little further
/// than the vertices' own bound, and the bound is an estimate, not a proof.
const SAFETY: f64 = 8.0;

/// A hit more grazing than this (|cos| of the incidence) has no trustworthy margin.
const MIN_COS: f64 = 1e-4;

/// Lists per (piece, depth, light), packed for upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OccluderLists {
    /// Per piece (in `RegionTree::pieces` order): `[first pair, x0 | y0 << 16, across | down << 16,
    /// stride]`: the piece covers grid cells x0 .. x0 + across, y0 .. y0 + down (y up, as NDC),
    /// and the pair of cell (cx, cy), depth k (0 = the path's first face) and light i is
    /// `first + ((cy - y0) * across + (cx - x0)) * stride + k * light_count + i`, with stride =
    /// path length x light count.
    pub pieces: Vec<[u32; 4]>,
    /// `[first, count]` into `faces`, or `[0, WALK_BVH]`.
    pub pairs: Vec<[u32; 2]>,
    /// Concatenated lists, likeliest blockers first.
    pub faces: Vec<u32>,
    /// What was found.
    pub stats: OccluderStats,
}

/// Counts over the lists that a shadow test can read (shaded faces and shadow-casting lights).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OccluderStats {
    /// Lists made.
    pub lists: usize,
    /// Lists with no face: every pixel of the piece is lit by that light without a ray.
    pub empty: usize,
    /// Pairs left to the BVH walk.
    pub walk_bvh: usize,
    /// Faces in all lists together.
    pub faces: usize,
}

/// A half-space bound of the shadow beam: `normal · x - offset > margin` is outside.
#[derive(Clone, Copy, Debug)]
struct Bound {
    normal: DVec3,
    offset: f64,
}

impl Bound {
    fn outside(&self, x: DVec3, m: f64) -> bool {
        self.normal.dot(x) - self.offset > m
    }
}

/// The pyramid from a light through a convex polygon, grown by a margin.
struct Beam {
    light: DVec3,
    base: Vec<DVec3>,
    bounds: Vec<Bound>,
    lo: DVec3,
    hi: DVec3,
    margin: f64,
}

impl Beam {
    /// `None` when the light lies (within the margin) in the polygon's plane.
    fn new(light: DVec3, base: Vec<DVec3>, face: &Face, margin: f64) -> Option<Beam> {
        let side = face.plane.distance(light);
        if side.abs() <= margin {
            return None;
        }
        // Behind the face, on the side away from the light.
        let s = side.signum();
        let mut bounds = vec![Bound { normal: -s * face.plane.normal, offset: -s * face.plane.d }];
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
            bounds.push(Bound { normal: n, offset: n.dot(light) });
        }
        let (mut lo, mut hi) = (light, light);
        for &p in &base {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let m = DVec3::splat(margin);
        Some(Beam { light, base, bounds, lo: lo - m, hi: hi + m, margin })
    }

    fn meets_box(&self, lo: DVec3, hi: DVec3) -> bool {
        if lo.cmpgt(self.hi).any() || hi.cmplt(self.lo).any() {
            return false;
        }
        let (c, e) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        self.bounds.iter().all(|b| b.normal.dot(c) - b.offset - e.dot(b.normal.abs()) <= self.margin)
    }

    /// False only when a plane separates `face` from the grown beam.
    fn may_meet(&self, face: &Face) -> bool {
        let m = self.margin;
        let beam_points = || std::iter::once(self.light).chain(self.base.iter().copied());
        if beam_points().all(|x| face.plane.distance(x) > m)
            || beam_points().all(|x| face.plane.distance(x) < -m)
        {
            return false;
        }
        !self.bounds.iter().any(|b| face.vertices.iter().all(|&v| b.outside(v, m)))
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

/// Faces but `from` that may block a shadow ray inside `beam`, or `None` if more than
/// [`MAX_LIST`].
fn occluders(scene: &Scene, bvh: &Bvh, origin: DVec3, beam: &Beam, from: u32) -> Option<Vec<u32>> {
    let mut found = Vec::new();
    if bvh.nodes.is_empty() {
        return Some(found);
    }
    let mut stack = vec![0usize];
    while let Some(i) = stack.pop() {
        let n = &bvh.nodes[i];
        if !beam.meets_box(n.lo.as_dvec3() + origin, n.hi.as_dvec3() + origin) {
            continue;
        }
        if n.count == 0 {
            stack.push(n.right_or_first as usize);
            stack.push(i + 1);
            continue;
        }
        let first = n.right_or_first as usize;
        for &f in &bvh.order[first..first + n.count as usize] {
            if f != from && beam.may_meet(&scene.faces[f as usize]) {
                if found.len() == MAX_LIST {
                    return None;
                }
                found.push(f);
            }
        }
    }
    let mut scored: Vec<(usize, u32)> =
        found.into_iter().map(|f| (beam.blocked_corners(&scene.faces[f as usize]), f)).collect();
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    Some(scored.into_iter().map(|(_, f)| f).collect())
}

/// Cells per screen axis of the occluder grid. Each piece gets its lists per grid cell it covers:
/// the beams from a cell-sized part of a piece are narrow, so most lists are empty or short.
/// The grid is in NDC, so the lists do not depend on the image size.
pub const GRID: u32 = 32;

/// Slack (NDC) around a cell: the GPU's `f32` cell index may round across a cell's edge.
const CELL_SLACK: f64 = 1e-5;

/// Growth (NDC) of a piece's polygon: a pixel can be given to a piece up to about 1e-6 outside it
/// (see `segment::tables::BBOX_MARGIN`).
const PIECE_SLACK: f64 = 2e-6;

/// The grid cell of NDC coordinate `x` (as the shader computes it).
fn cell_of(x: f64) -> u32 {
    ((x + 1.0) * 0.5 * f64::from(GRID)).floor().clamp(0.0, f64::from(GRID - 1)) as u32
}

/// NDC range of cell `c` with slack; the outer cells reach past the screen edge.
fn cell_range(c: u32) -> (f64, f64) {
    let lo = if c == 0 { -2.0 } else { f64::from(c) * 2.0 / f64::from(GRID) - 1.0 };
    let hi = if c + 1 == GRID { 2.0 } else { f64::from(c + 1) * 2.0 / f64::from(GRID) - 1.0 };
    (lo - CELL_SLACK, hi + CELL_SLACK)
}

/// Builds the lists for every piece of `tree` seen through `view`, for a BVH built relative to
/// `origin` (the GPU's coordinate origin; errors are bounded in those coordinates).
pub fn build(
    scene: &Scene,
    tree: &RegionTree,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
) -> OccluderLists {
    let light_count = scene.lights.len();
    let scale = scene.lights.iter().fold(scene.extent(), |s, l| s.max((l.position - origin).length()));
    let mut out = OccluderLists::default();
    for piece in &tree.pieces {
        let path = &tree.regions[piece.region].path;
        let grown = grow(&piece.polygon, PIECE_SLACK);
        let (lo, hi) = bbox(&grown);
        let (x0, x1) = (cell_of(lo.x - CELL_SLACK), cell_of(hi.x + CELL_SLACK));
        let (y0, y1) = (cell_of(lo.y - CELL_SLACK), cell_of(hi.y + CELL_SLACK));
        let stride = (path.len() * light_count) as u32;
        out.pieces.push([
            out.pairs.len() as u32,
            x0 | (y0 << 16),
            (x1 - x0 + 1) | ((y1 - y0 + 1) << 16),
            stride,
        ]);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let ((ax, bx), (ay, by)) = (cell_range(cx), cell_range(cy));
                let part = clip_rect(&grown, DVec2::new(ax, ay), DVec2::new(bx, by));
                let first = out.pairs.len();
                out.pairs.extend(std::iter::repeat([0, WALK_BVH]).take(stride as usize));
                if part.len() >= 3 {
                    let lists = beam_lists(scene, view, bvh, origin, effects, path, &part, scale);
                    for (slot, list) in lists {
                        out.stats.lists += 1;
                        match list {
                            Some(list) => {
                                out.stats.empty += usize::from(list.is_empty());
                                out.stats.faces += list.len();
                                out.pairs[first + slot] = [out.faces.len() as u32, list.len() as u32];
                                out.faces.extend(list);
                            }
                            None => out.stats.walk_bvh += 1,
                        }
                    }
                }
            }
        }
    }
    out
}

/// The lists of one screen polygon whose rays follow `path`: `(k * light_count + light, list)`
/// for every shaded depth k and shadow-casting light, `None` where the BVH must be walked.
#[allow(clippy::too_many_arguments)]
fn beam_lists(
    scene: &Scene,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
    path: &[u32],
    polygon: &[DVec2],
    scale: f64,
) -> Vec<(usize, Option<Vec<u32>>)> {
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
        let mut worst = 0.0f64;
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
        for (i, light) in scene.lights.iter().enumerate() {
            if !light.shadows {
                continue;
            }
            let beam = if trusted && margin < 0.05 * scale {
                Beam::new(light.position, hits.clone(), face, margin)
            } else {
                None
            };
            out.push((k * light_count + i, beam.and_then(|b| occluders(scene, bvh, origin, &b, f))));
        }
    }
    out
}
