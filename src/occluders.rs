//! Occluder lists for `exact` shading: for every leaf piece, every cell of a screen grid it covers
//! ([`GRID`], finer where a list would be long: [`MAX_GRID_SHIFT`]), every face on its path and
//! every shadow-casting light in front of that face (one behind it lights no pixel of it, so no
//! pixel asks), the faces that can block a shadow ray from that part of the face to the light.
//! They are found once per segmentation, on the CPU (all cores), by walking the BVH with the
//! shadow beam: the pyramid from the light through the polygon where the part's rays hit the face
//! (its vertex rays traced along the path; the hits of a convex screen polygon on a plane are the
//! convex hull of its vertices' hits, and reflection keeps that true at every depth). The beam
//! starts where the shadow rays start counting ([`SHADOW_EPS`] of the way to the light; see
//! `StartCap`), so the faces next to a mesh face are not in its lists.
//!
//! Every test is conservative by a margin that bounds the GPU's `f32` error (its hit points and
//! the pixels the side function gives the piece), so the per-pixel shadow test against a list
//! gives the reference tracer's answer: an empty list means lit with no ray at all, a face that
//! covers the whole beam with room to spare means in shadow with no ray at all ([`SHADOWED`]), a
//! short list replaces the BVH walk (each face with its [`shadow_test`]), and where no margin can
//! be trusted (grazing hits, a light in the face's plane) or the list would be long (beyond
//! [`MAX_LIST`] where the BVH walk is estimated cheaper, beyond [`LONGEST_LIST`] always), the
//! pair says [`WALK_BVH`] and the pixel walks the BVH.

use crate::bvh::Bvh;
use crate::geometry::polygon::{bbox, clip_rect, grow};
use crate::path::BACKGROUND;
use crate::scene::{Effects, Face, Scene, View};
use crate::segment::RegionTree;
use crate::trace::SHADOW_EPS;
use crate::trace::{intersect_face, Ray};
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;
use std::ops::ControlFlow;

/// `count` of a pair whose pixels walk the BVH instead of testing a list.
pub const WALK_BVH: u32 = u32::MAX;

/// `count` of a pair whose pixels are all in one face's shadow: occluded, no ray needed.
pub const SHADOWED: u32 = u32::MAX - 1;

/// Longest list always kept: a list this short costs less per pixel than any BVH walk.
pub const MAX_LIST: usize = 32;

/// Longest list ever kept. One between [`MAX_LIST`] and this is kept only where it costs less
/// than the BVH walk it replaces (`walk_cost`): behind a fine mesh's silhouette a shadow ray
/// passes near many small faces, and the walk then costs more than a long list, while inside
/// a concave mesh's self-shadow the walk stops at its first blocker.
pub const LONGEST_LIST: usize = 160;

/// GPU cost of testing one list entry (its plane, light distance and edge rows), in the units
/// of [`walk_cost`].
const ENTRY_COST: f64 = 0.7;

/// Most candidates kept for a whole piece's beam (its cells filter them); beyond, each cell
/// walks the BVH itself.
const PIECE_CANDIDATES: usize = 512;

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

/// Lists per (piece, grid cell, depth, light), packed for upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OccluderLists {
    /// Per piece (in `RegionTree::pieces` order): `[first pair, x0 | y0 << 16, across | down << 16,
    /// stride | shift << 24]`: the piece covers cells x0 .. x0 + across, y0 .. y0 + down (y up,
    /// as NDC) of the grid of `GRID << shift` cells per axis, and the pair of cell (cx, cy),
    /// depth k (0 = the path's first face) and light i is `first + ((cy - y0) * across + (cx -
    /// x0)) * stride + k * light_count + i`, with stride = path length x light count (see
    /// [`PieceCells`]).
    pub pieces: Vec<[u32; 4]>,
    /// `[first, count]` into `faces`, or `[0, SHADOWED]`, or `[0, WALK_BVH]`.
    pub pairs: Vec<[u32; 2]>,
    /// Concatenated lists, likeliest blockers first.
    pub faces: Vec<u32>,
    /// Per entry of `faces`: where its shadow test data starts in `tests`.
    pub test_at: Vec<u32>,
    /// The shadow test of each (face, light), see [`shadow_test`].
    pub tests: Vec<[f32; 4]>,
    /// Pieces with a pair left to the BVH walk: the GPU reshades their pixels with it.
    pub walk_pieces: Vec<u32>,
    /// The grid cells of those pieces where a pair that the shading reads is left to the BVH
    /// walk, as `[piece, cx | cy << 16]` (in the piece's own grid) in piece order: only their
    /// pixels need the walk.
    pub walk_cells: Vec<[u32; 2]>,
    /// What was found.
    pub stats: OccluderStats,
    /// What was found per piece, `[lists, empty, walk_bvh, shadowed, faces]` as in `stats` (not
    /// uploaded: a later frame copying a piece's lists adds these).
    pub piece_stats: Vec<[u32; 5]>,
    /// Per piece, its shadow beams as a whole (not uploaded: a later frame whose piece is the
    /// same, or lies in this one, checks the movers against them instead of tracing them again);
    /// empty for a segmentation of more than [`KEEP_BEAMS`] pieces.
    pub piece_beams: Vec<PieceBeams>,
}

/// Bits per depth in a piece's light mask ([`OccluderLists::light_mask`]): bit `k * MASK_LIGHTS +
/// j` is light `j` at depth `k` (`MASK_LIGHTS` in `shade_spans.comp`).
pub const MASK_LIGHTS: u32 = 4;

/// Per light of `scene`: whether it casts shadows in a render of `effects` (the lights whose
/// lists the shading reads).
pub fn shadow_casters(scene: &Scene, effects: &Effects) -> Vec<bool> {
    scene.lights.iter().map(|l| effects.shadows && effects.lambert && l.shadows).collect()
}

impl OccluderLists {
    /// [`Self::light_mask`] of every piece.
    pub fn light_masks(&self, casts: &[bool]) -> Vec<Option<u32>> {
        (0..self.pieces.len()).map(|p| self.light_mask(p, casts)).collect()
    }

    /// The lights that every pixel of piece `p` sees, if they are the same for all of them: bit
    /// `k * MASK_LIGHTS + j` is set where the piece lies wholly in light `j`'s shadow at depth `k`
    /// ([`SHADOWED`] in every one of its cells) and clear where it is wholly lit (every list
    /// empty). `None` where a cell holds faces to test or leaves the test to the BVH walk, where
    /// its cells disagree, or where the path is deeper than a mask holds. `casts[j]`: whether
    /// light `j` casts shadows here; the pairs of the others are never read, so they count as lit.
    pub fn light_mask(&self, p: usize, casts: &[bool]) -> Option<u32> {
        if !casts.contains(&true) {
            return Some(0);
        }
        let cells = PieceCells::of(*self.pieces.get(p)?);
        let lights = casts.len() as u32;
        if cells.stride == 0 {
            return Some(0);
        }
        let depths = cells.stride / lights;
        if depths * MASK_LIGHTS > 32 || lights > MASK_LIGHTS {
            return None;
        }
        let (mut shadowed, mut lit) = (0u32, 0u32);
        for cell in 0..cells.cells() {
            let first = (cells.first + cell * cells.stride) as usize;
            for (i, &[_, count]) in self.pairs[first..first + cells.stride as usize].iter().enumerate() {
                let (k, j) = (i as u32 / lights, i as u32 % lights);
                if !casts[j as usize] {
                    continue;
                }
                let bit = 1 << (k * MASK_LIGHTS + j);
                match count {
                    0 => lit |= bit,
                    SHADOWED => shadowed |= bit,
                    _ => return None,
                }
            }
        }
        (shadowed & lit == 0).then_some(shadowed)
    }
}

/// The shadow beams of one whole piece, as the lists trace them: per shaded depth and
/// shadow-casting light, its slot, the face and the beam (`None` without a trusted margin).
/// Shared, so that a frame copying a piece's lists keeps them for the next at no cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PieceBeams(std::sync::Arc<[Slot]>);

/// Most pieces whose beams are kept in [`OccluderLists::piece_beams`] (about 0.5 KB a piece): a
/// larger segmentation is a mesh's, where a still image is the likely use, and a next frame
/// traces them again.
pub const KEEP_BEAMS: usize = 1 << 16;

/// One shadow beam of a piece: its slot (depth x light count + light), the face at that depth,
/// and the beam.
type Slot = (usize, u32, Option<ShadowPyramid>);

/// Counts over the lists that a shadow test can read (shaded faces and shadow-casting lights).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OccluderStats {
    /// Lists made.
    pub lists: usize,
    /// Lists with no face: every pixel of the piece is lit by that light without a ray.
    pub empty: usize,
    /// Pairs left to the BVH walk.
    pub walk_bvh: usize,
    /// Pairs whose pixels are all in one face's shadow: no ray needed.
    pub shadowed: usize,
    /// Faces in all lists together.
    pub faces: usize,
    /// Lists (of those counted in `lists`) copied from the previous frame's (see [`Previous`])
    /// instead of found again.
    pub reused: usize,
}

impl OccluderStats {
    /// Counts one pair that a shadow test can read.
    fn tally(&mut self, [_, count]: [u32; 2]) {
        self.lists += 1;
        match count {
            WALK_BVH => self.walk_bvh += 1,
            SHADOWED => self.shadowed += 1,
            0 => self.empty += 1,
            n => self.faces += n as usize,
        }
    }
}

/// Distance (NDC) by which a piece's corner may lie outside a previous piece said to hold it:
/// rounding of the edges both have, far below the lists' own margins.
const CONTAIN_SLACK: f64 = 1e-12;

/// How much wider than a piece's own beam the beam is that [`Reuse`] checks for a whole piece:
/// room for the margins of its cells' beams, which are estimated from the cells' own corners.
const WIDEN: f64 = 4.0;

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
struct ShadowPyramid {
    light: DVec3,
    base: Vec<DVec3>,
    bounds: Vec<Bound>,
    /// Where its rays start, if that is clear of the base's plane (see [`StartCap`]).
    cap: Option<StartCap>,
    lo: DVec3,
    hi: DVec3,
    margin: f64,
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
    fn meets_box_within(&self, lo: DVec3, hi: DVec3, factor: f64) -> bool {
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
    fn may_meet(&self, face: &Face) -> bool {
        self.may_meet_within(face, 1.0)
    }

    /// [`Self::may_meet`] for the beam grown by `factor` times its margin.
    fn may_meet_within(&self, face: &Face, factor: f64) -> bool {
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
fn skipped_exit(face: &Face, beam: &ShadowPyramid, exits: &[bool]) -> bool {
    exits[face.object] && face.plane.distance(beam.light) < -beam.margin
}

/// Faces but `from` that may block a shadow ray inside `beam` (see [`skipped_exit`]), found by
/// walking the BVH, or `None` if more than `cap`.
fn candidates(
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
fn blockers(scene: &Scene, beam: &ShadowPyramid, found: Vec<u32>) -> Blockers {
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
enum Blockers {
    /// These faces, likeliest first (empty: nothing, the part is lit).
    List(Vec<u32>),
    /// This face blocks all of them.
    Covered,
}

/// Per light, per object: whether only the object's faces toward the light need testing. So for
/// a convex solid with the eye outside it (every shaded point is then outside too: it is seen)
/// and the light outside it by more than the shadow rays' end tolerance (so that the exit
/// crossing is never the one the reference ignores).
fn exit_faces_suffice(scene: &Scene, scale: f64) -> Vec<Vec<bool>> {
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

/// The shadow test of face `f` for the light at `light`, in coordinates relative to `origin`, as
/// `f32` rows for the GPU: `[n, w]` (the face's plane `n·x = w`), `[d, count, 0, 0]` (the light's
/// signed distance from that plane; `count` as bits), then per edge `[m, o]`, the plane through
/// the light and the edge with the face on its side `m·x <= o`. A segment from `p` to the light
/// crosses the face iff `t = (n·p - w) / ((n·p - w) - d)` is in (eps, 1 - eps) and `m·p <= o` for
/// every edge. Each edge's plane is computed from its endpoints in one canonical order and only
/// then turned towards its face, so two faces sharing an edge get exactly opposite planes and no
/// segment slips between them (the same watertightness as the reference's edge functions).
pub fn shadow_test(scene: &Scene, f: u32, light: DVec3, origin: DVec3) -> Vec<[f32; 4]> {
    let face = &scene.faces[f as usize];
    let l = light - origin;
    let verts: Vec<DVec3> = face.vertices.iter().map(|&v| v - origin).collect();
    let n = face.plane.normal;
    let w = face.plane.d - n.dot(origin);
    let centre = verts.iter().copied().sum::<DVec3>() / verts.len() as f64;
    let row = |v: DVec3, o: f64| [v.x as f32, v.y as f32, v.z as f32, o as f32];
    let mut out = vec![row(n, w), [(n.dot(l) - w) as f32, f32::from_bits(verts.len() as u32), 0.0, 0.0]];
    for (i, &a) in verts.iter().enumerate() {
        let b = verts[(i + 1) % verts.len()];
        let (p, q) = if a.to_array() < b.to_array() { (a, b) } else { (b, a) };
        let m = (p - l).cross(q - l);
        let len = m.length();
        if len == 0.0 {
            // The light on the edge's line lies in the face's plane: t never passes.
            out.push([0.0; 4]);
            continue;
        }
        let m = if m.dot(centre - l) > 0.0 { -m / len } else { m / len };
        out.push(row(m, m.dot(l)));
    }
    out
}

/// Cells per screen axis of the occluder grid. Each piece gets its lists per grid cell it covers:
/// the beams from a cell-sized part of a piece are narrow, so most lists are empty or short.
/// The grid is in NDC, so the lists do not depend on the image size.
pub const GRID: u32 = 32;

/// Finest grid of a piece's cells: `GRID << MAX_GRID_SHIFT` per axis. A cell whose list would be
/// too long (its pixels walk the BVH: behind a fine mesh's silhouette, where shadow rays pass
/// near many small faces) is split into four of the next finer grid, each with its own list, a
/// shorter one; the piece's other cells keep their lists in each of their quarters.
pub const MAX_GRID_SHIFT: u32 = 2;

/// Bits of an [`OccluderLists::pieces`] entry's last word that hold the stride (the top byte
/// holds the grid shift).
const STRIDE_BITS: u32 = 0x00ff_ffff;

/// An entry of [`OccluderLists::pieces`], unpacked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PieceCells {
    /// Index of its first pair.
    pub first: u32,
    /// Its first cell's column.
    pub x0: u32,
    /// Its first cell's row.
    pub y0: u32,
    /// Its cells per row.
    pub across: u32,
    /// Its rows of cells.
    pub down: u32,
    /// Pairs per cell: path length x light count.
    pub stride: u32,
    /// Cells per screen axis of its grid: `GRID << shift`.
    pub grid: u32,
}

impl PieceCells {
    /// The entry `e` unpacked.
    pub fn of(e: [u32; 4]) -> PieceCells {
        PieceCells {
            first: e[0],
            x0: e[1] & 0xffff,
            y0: e[1] >> 16,
            across: e[2] & 0xffff,
            down: e[2] >> 16,
            stride: e[3] & STRIDE_BITS,
            grid: GRID << (e[3] >> 24),
        }
    }

    /// Its grid's shift from [`GRID`].
    pub fn shift(&self) -> u32 {
        (self.grid / GRID).trailing_zeros()
    }

    /// The packed entry.
    fn entry(&self) -> [u32; 4] {
        [
            self.first,
            self.x0 | (self.y0 << 16),
            self.across | (self.down << 16),
            self.stride | (self.shift() << 24),
        ]
    }

    /// How many cells it covers.
    pub fn cells(&self) -> u32 {
        self.across * self.down
    }

    /// Column and row of its `i`-th cell (row by row from `(x0, y0)`).
    pub fn cell(&self, i: u32) -> (u32, u32) {
        (self.x0 + i % self.across, self.y0 + i / self.across)
    }

    /// Index of the first pair of cell `(cx, cy)` of its grid, if it covers that cell.
    pub fn pairs_of(&self, cx: u32, cy: u32) -> Option<usize> {
        let (dx, dy) = (cx.checked_sub(self.x0)?, cy.checked_sub(self.y0)?);
        (dx < self.across && dy < self.down)
            .then(|| self.first as usize + ((dy * self.across + dx) * self.stride) as usize)
    }
}

/// Slack (NDC) around a cell: the GPU's `f32` cell index may round across a cell's edge.
const CELL_SLACK: f64 = 1e-5;

/// Growth (NDC) of a piece's polygon: a pixel can be given to a piece up to about 1e-6 outside it
/// (see `segment::tables::BBOX_MARGIN`).
const PIECE_SLACK: f64 = 2e-6;

/// The cell of NDC coordinate `x` in a grid of `grid` cells per axis (as the shader computes it).
pub fn cell_of(x: f64, grid: u32) -> u32 {
    ((x + 1.0) * 0.5 * f64::from(grid)).floor().clamp(0.0, f64::from(grid - 1)) as u32
}

/// NDC range of cell `c` of a grid of `grid` cells, with slack; the outer cells reach past the
/// screen edge.
fn cell_range(c: u32, grid: u32) -> (f64, f64) {
    let lo = if c == 0 { -2.0 } else { f64::from(c) * 2.0 / f64::from(grid) - 1.0 };
    let hi = if c + 1 == grid { 2.0 } else { f64::from(c + 1) * 2.0 / f64::from(grid) - 1.0 };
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
    build_reusing(scene, tree, view, bvh, origin, effects, None)
}

/// The lists of the previous frame of an animation, and what they were built from.
///
/// [`build_reusing`] copies a piece's lists from them, instead of finding them again, when
/// nothing they depend on changed:
/// * the camera, lights, materials, objects, effects, GPU origin and error scale are the same;
/// * the previous frame has a piece of the same path that is the same (path and polygon, bit
///   for bit: the same grid cells and shadow beams) or, failing that, one that holds the new
///   piece (under its centroid in the previous cut BSP; every corner of the new grown polygon in
///   the old one), so each of its beams holds the new piece's beam of the same cell;
/// * no face of the path moved, and no face that moved, where it was or where it is now, may
///   meet the old beam (the test that admits a face to a list; for a whole piece, the beam with
///   `WIDEN` (4) times its margin, room for its cells' own margins).
///
/// The old list then holds every face that can block a ray of the new beam, an old covering face
/// still covers it, and an empty list stays empty. A copy differs from a fresh search only in
/// faces that cannot block (which candidates survive depends on the BVH's boxes and on the
/// beam's size), so the image is the same. Copying from an unchanged frame gives exactly the
/// fresh lists.
pub struct Previous<'a> {
    /// The previous frame's scene.
    pub scene: &'a Scene,
    /// Its segmentation.
    pub tree: &'a RegionTree,
    /// The view its lists were built for.
    pub view: View,
    /// Their GPU origin.
    pub origin: DVec3,
    /// The effects they were built for.
    pub effects: &'a Effects,
    /// The lists.
    pub lists: &'a OccluderLists,
}

/// What a frame may take from [`Previous`]: its pieces by path and polygon, and the faces that
/// moved since, as they were and as they are.
struct Reuse<'a> {
    prev: &'a Previous<'a>,
    pieces: rustc_hash::FxHashMap<u64, usize>,
    moved: Vec<bool>,
    /// Per moved object: its box then and now, and its faces then and now.
    movers: Vec<((DVec3, DVec3), Vec<&'a Face>)>,
}

impl<'a> Reuse<'a> {
    /// `None` when anything but face positions changed (then every list is found afresh).
    fn new(prev: &'a Previous<'a>, ctx: &ListInputs<'a>) -> Option<Reuse<'a>> {
        let (old, new) = (prev.scene, ctx.scene);
        let same = old.lights == new.lights
            && old.materials == new.materials
            && old.objects == new.objects
            && old.faces.len() == new.faces.len()
            && prev.view == *ctx.view
            && prev.origin == ctx.origin
            && prev.effects == ctx.effects
            && scale_of(old, prev.origin).to_bits() == ctx.scale.to_bits()
            && prev.lists.pieces.len() == prev.tree.pieces.len()
            && prev.lists.piece_stats.len() == prev.tree.pieces.len();
        if !same {
            return None;
        }
        let moved: Vec<bool> = old.faces.iter().zip(&new.faces).map(|(a, b)| a != b).collect();
        let mut movers = Vec::new();
        for o in &new.objects {
            let range = o.first_face..o.first_face + o.face_count;
            if !moved[range.clone()].iter().any(|&m| m) {
                continue;
            }
            let faces: Vec<&Face> = old.faces[range.clone()].iter().chain(&new.faces[range]).collect();
            let b = faces.iter().fold(crate::geometry::Aabb::EMPTY, |b, f| b.union(f.bounds()));
            movers.push(((b.lo, b.hi), faces));
        }
        let pieces = (0..prev.tree.pieces.len()).map(|p| (piece_key(prev.tree, p), p)).collect();
        Some(Reuse { prev, pieces, moved, movers })
    }

    /// The previous frame's piece equal to piece `p` of `tree`, if its lists may be reused.
    fn piece(&self, tree: &RegionTree, p: usize) -> Option<usize> {
        let q = *self.pieces.get(&piece_key(tree, p))?;
        let (a, b) = (&tree.pieces[p], &self.prev.tree.pieces[q]);
        let path = &tree.regions[a.region].path;
        let same = a.polygon == b.polygon
            && *path == self.prev.tree.regions[b.region].path
            && !self.path_moved(path);
        same.then_some(q)
    }

    /// The previous frame's piece that holds piece `p` of `tree` (grown to `grown`), on the same
    /// path, none of whose faces moved, with its grown polygon: the one under `p`'s centroid in
    /// the previous cut BSP, if every corner of `grown` lies in its own grown polygon.
    fn container(&self, tree: &RegionTree, p: usize, grown: &[DVec2]) -> Option<(usize, Vec<DVec2>)> {
        let piece = &tree.pieces[p];
        let c = crate::geometry::polygon::centroid(&piece.polygon);
        let old = self.prev.tree;
        let q = old.classify(c.x as f32, c.y as f32);
        let path = &tree.regions[piece.region].path;
        let o = &old.pieces[q];
        if old.regions[o.region].path != *path
            || old.regions[o.region].is_traced()
            || self.path_moved(path)
            || !self.on_grid(q)
        {
            return None;
        }
        let outer = grow(&o.polygon, PIECE_SLACK);
        // A hair of slack: edges the two share are computed twice.
        let inside = |v: DVec2| {
            (0..outer.len()).all(|i| {
                let (a, b) = (outer[i], outer[(i + 1) % outer.len()]);
                (b - a).perp_dot(v - a) >= -CONTAIN_SLACK * (b - a).length()
            })
        };
        grown.iter().all(|&v| inside(v)).then_some((q, outer))
    }

    /// Whether the previous piece `q`'s cells are those of [`GRID`] (not split finer), so that a
    /// new piece's cell is one of them.
    fn on_grid(&self, q: usize) -> bool {
        PieceCells::of(self.prev.lists.pieces[q]).grid == GRID
    }

    /// Whether a face of `path` moved.
    fn path_moved(&self, path: &[u32]) -> bool {
        path.iter().any(|&f| f != BACKGROUND && f != crate::path::TRACED && self.moved[f as usize])
    }

    /// Whether no moved face, then or now, may meet `beam` grown by `factor` times its margin.
    fn clear(&self, beam: &ShadowPyramid, factor: f64) -> bool {
        self.movers.iter().all(|((lo, hi), faces)| {
            !beam.meets_box_within(*lo, *hi, factor) || faces.iter().all(|f| !beam.may_meet_within(f, factor))
        })
    }

    /// Whether every beam of a whole piece has a margin and, `WIDEN` times as wide, meets no
    /// moved face: then neither does any beam of its cells.
    fn all_clear(&self, beams: &[Slot]) -> bool {
        beams.iter().all(|(_, _, b)| b.as_ref().is_some_and(|b| self.clear(b, WIDEN)))
    }

    /// The whole beams of the previous frame's piece `q`, if that frame kept them.
    fn beams_of(&self, q: usize) -> Option<&PieceBeams> {
        self.prev
            .lists
            .piece_beams
            .get(q)
            .filter(|_| self.prev.lists.piece_beams.len() == self.prev.tree.pieces.len())
    }

    /// Appends piece `q`'s lists of the previous frame to `out`, as piece `pi`'s (the same piece:
    /// the same cells), with the shadow tests of this frame's faces (of `scene`, relative to
    /// `origin`).
    ///
    /// A list may hold a face that moved: one that its beam's test admitted but that cannot meet
    /// it, then or now (else the piece would not be copied). It stays in the list, harmless, but
    /// with its test of now: `test_of` is shared with the lists found afresh, where the same face
    /// may block.
    fn copy_piece(
        &self,
        scene: &Scene,
        origin: DVec3,
        q: usize,
        out: &mut OccluderLists,
        test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
        pi: usize,
    ) {
        let lists = self.prev.lists;
        let light_count = scene.lights.len();
        let old = PieceCells::of(lists.pieces[q]);
        out.pieces.push(PieceCells { first: out.pairs.len() as u32, ..old }.entry());
        let (first, stride) = (old.first, old.stride);
        for i in 0..(old.cells() * stride) as usize {
            let light = i % stride as usize % light_count;
            let pair = self.copy_pair(scene, origin, first as usize + i, light, out, test_of);
            out.pairs.push(pair);
        }
        let [l, e, w, sh, fa] = lists.piece_stats[q];
        let st = &mut out.stats;
        (st.lists, st.empty, st.walk_bvh, st.shadowed, st.faces) = (
            st.lists + l as usize,
            st.empty + e as usize,
            st.walk_bvh + w as usize,
            st.shadowed + sh as usize,
            st.faces + fa as usize,
        );
        st.reused += l as usize;
        if w > 0 {
            out.walk_pieces.push(pi as u32);
        }
    }

    /// Copies pair `at` of the previous lists (for light `light`) into `out`: its faces, with
    /// their shadow tests of now (see [`Reuse::copy_piece`]); returns the pair.
    fn copy_pair(
        &self,
        scene: &Scene,
        origin: DVec3,
        at: usize,
        light: usize,
        out: &mut OccluderLists,
        test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
    ) -> [u32; 2] {
        let lists = self.prev.lists;
        let [f, c] = lists.pairs[at];
        if c == 0 || c >= SHADOWED {
            return [f, c];
        }
        let pair = [out.faces.len() as u32, c];
        for k in f as usize..(f + c) as usize {
            let g = lists.faces[k];
            let at = *test_of.entry((g, light)).or_insert_with(|| {
                let at = out.tests.len() as u32;
                if self.moved[g as usize] {
                    out.tests.extend(shadow_test(scene, g, scene.lights[light].position, origin));
                } else {
                    // The face, the light and the origin are the same: its test is the
                    // previous frame's, rows `[n, w]`, `[d, count]` and one per edge.
                    let rows = lists.test_at[k] as usize
                        ..lists.test_at[k] as usize + 2 + scene.faces[g as usize].vertices.len();
                    out.tests.extend_from_slice(&lists.tests[rows]);
                }
                at
            });
            out.faces.push(g);
            out.test_at.push(at);
        }
        pair
    }

    /// What pair `at` of the previous lists says.
    fn pair(&self, at: usize) -> Option<Blockers> {
        let lists = self.prev.lists;
        match lists.pairs[at] {
            [_, WALK_BVH] => None,
            [_, SHADOWED] => Some(Blockers::Covered),
            [first, count] => {
                Some(Blockers::List(lists.faces[first as usize..(first + count) as usize].to_vec()))
            }
        }
    }
}

/// A hash of piece `p`'s path and polygon bits.
fn piece_key(tree: &RegionTree, p: usize) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = rustc_hash::FxHasher::default();
    let piece = &tree.pieces[p];
    tree.regions[piece.region].path.hash(&mut h);
    for v in &piece.polygon {
        (v.x.to_bits(), v.y.to_bits()).hash(&mut h);
    }
    h.finish()
}

/// The length unit of the error bounds: the scene's extent, or the farthest light from `origin`.
fn scale_of(scene: &Scene, origin: DVec3) -> f64 {
    scene.lights.iter().fold(scene.extent(), |s, l| s.max((l.position - origin).length()))
}

/// [`build`], copying from `previous` the lists whose inputs did not change (see [`Previous`]).
pub fn build_reusing(
    scene: &Scene,
    tree: &RegionTree,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
    previous: Option<&Previous<'_>>,
) -> OccluderLists {
    if !(effects.shadows && effects.lambert && scene.lights.iter().any(|l| l.shadows)) {
        // No shadow test will be asked for (no shadow-casting light, or the shaders compile the
        // test out): no lists, and every piece covers no cell.
        return OccluderLists { pieces: vec![[0; 4]; tree.pieces.len()], ..OccluderLists::default() };
    }
    let scale = scale_of(scene, origin);
    let exits = exit_faces_suffice(scene, scale);
    let keep = tree.pieces.len() <= KEEP_BEAMS;
    let mut ctx = ListInputs { scene, tree, view, bvh, origin, effects, scale, exits, keep, reuse: None };
    ctx.reuse = previous.and_then(|p| Reuse::new(p, &ctx));
    // The pieces are independent: the pool's cores take chunks of 32 (their costs vary a lot),
    // then the tables are joined in piece order.
    let n = tree.pieces.len();
    let chunk = 32;
    let parts: Vec<OccluderLists> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .with_max_len(1)
        .map(|c| build_pieces(&ctx, c * chunk..((c + 1) * chunk).min(n)))
        .collect();
    let mut out = OccluderLists::default();
    for part in parts {
        let (pairs0, faces0, tests0) =
            (out.pairs.len() as u32, out.faces.len() as u32, out.tests.len() as u32);
        out.pieces.extend(part.pieces.iter().map(|p| [p[0] + pairs0, p[1], p[2], p[3]]));
        out.pairs.extend(
            part.pairs.iter().map(|&[f, c]| if c > 0 && c < SHADOWED { [f + faces0, c] } else { [f, c] }),
        );
        out.faces.extend_from_slice(&part.faces);
        out.test_at.extend(part.test_at.iter().map(|&t| t + tests0));
        out.tests.extend_from_slice(&part.tests);
        out.walk_pieces.extend_from_slice(&part.walk_pieces);
        out.walk_cells.extend_from_slice(&part.walk_cells);
        out.piece_stats.extend_from_slice(&part.piece_stats);
        out.piece_beams.extend(part.piece_beams);
        let (a, b) = (&mut out.stats, part.stats);
        a.lists += b.lists;
        a.empty += b.empty;
        a.walk_bvh += b.walk_bvh;
        a.shadowed += b.shadowed;
        a.faces += b.faces;
        a.reused += b.reused;
    }
    out
}

/// What every piece's lists are built from.
struct ListInputs<'a> {
    scene: &'a Scene,
    tree: &'a RegionTree,
    view: &'a View,
    bvh: &'a Bvh,
    origin: DVec3,
    effects: &'a Effects,
    scale: f64,
    exits: Vec<Vec<bool>>,
    /// Whether to keep each piece's beams for the next frame (see [`KEEP_BEAMS`]).
    keep: bool,
    reuse: Option<Reuse<'a>>,
}

/// The lists of pieces `range` (indices into the tables it returns start at 0; `walk_pieces`
/// holds absolute piece indices).
fn build_pieces(ctx: &ListInputs<'_>, range: std::ops::Range<usize>) -> OccluderLists {
    let mut out = OccluderLists::default();
    let mut test_of: rustc_hash::FxHashMap<(u32, usize), u32> = rustc_hash::FxHashMap::default();
    for pi in range {
        let before = out.stats;
        piece_lists(ctx, pi, &mut out, &mut test_of);
        let s = out.stats;
        let d = |a: usize, b: usize| (a - b) as u32;
        out.piece_stats.push([
            d(s.lists, before.lists),
            d(s.empty, before.empty),
            d(s.walk_bvh, before.walk_bvh),
            d(s.shadowed, before.shadowed),
            d(s.faces, before.faces),
        ]);
    }
    out
}

/// Appends the lists of piece `pi` to `out` (`test_of`: where each (face, light)'s shadow test
/// already is in `out.tests`).
fn piece_lists(
    ctx: &ListInputs<'_>,
    pi: usize,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) {
    let ListInputs { scene, tree, bvh, origin, ref exits, ref reuse, .. } = *ctx;
    let light_count = scene.lights.len();
    let piece = &tree.pieces[pi];
    if tree.regions[piece.region].is_traced() {
        // Traced per pixel (render::walk): no cell, so every shadow ray of it walks the BVH.
        out.pieces.push([out.pairs.len() as u32, 0, 0, 0]);
        keep_beams(ctx, out, PieceBeams::default());
        return;
    }
    let path = &tree.regions[piece.region].path;
    // The previous frame's twin of this piece, its whole beams (the same: so are their inputs),
    // and whether no mover reaches any of them (then every list is copied without looking at
    // its cells' beams).
    let before = reuse.as_ref().and_then(|r| Some((r, r.piece(tree, pi)?)));
    // The grown polygon, made here only when the beams are traced (a copied piece needs none).
    let mut grown = None;
    let whole_beams = match before.and_then(|(r, q)| r.beams_of(q)) {
        Some(kept) => kept.clone(),
        None => PieceBeams(beams(ctx, path, grown.insert(grow(&piece.polygon, PIECE_SLACK))).into()),
    };
    if let Some((r, q)) = before.filter(|(r, _)| r.all_clear(&whole_beams.0)) {
        r.copy_piece(scene, origin, q, out, test_of, pi);
        note_walk_cells(out, pi, &whole_beams.0);
        keep_beams(ctx, out, whole_beams);
        return;
    }
    let (mut walks, mut long_lists) = (false, false);
    // The counts before this piece: refining its cells counts them again.
    let stats_before = out.stats;
    let grown = grown.unwrap_or_else(|| grow(&piece.polygon, PIECE_SLACK));
    let (lo, hi) = bbox(&grown);
    let grid = GRID;
    let (x0, x1) = (cell_of(lo.x - CELL_SLACK, grid), cell_of(hi.x + CELL_SLACK, grid));
    let (y0, y1) = (cell_of(lo.y - CELL_SLACK, grid), cell_of(hi.y + CELL_SLACK, grid));
    let stride = (path.len() * light_count) as u32;
    let (across, down) = (x1 - x0 + 1, y1 - y0 + 1);
    out.pieces.push(PieceCells { first: out.pairs.len() as u32, x0, y0, across, down, stride, grid }.entry());
    // The whole piece's beams, walked through the BVH once (on first need): each cell then
    // only filters these candidates (where the piece's margin covers the cell's).
    let whole_of = || -> Vec<Option<(f64, Vec<u32>)>> {
        whole_beams
            .0
            .iter()
            .map(|(slot, f, beam)| {
                let beam = beam.as_ref()?;
                let light = slot % light_count;
                let found = candidates(scene, bvh, origin, beam, *f, &exits[light], PIECE_CANDIDATES)?;
                Some((beam.margin, found))
            })
            .collect()
    };
    let mut whole = None;
    // Else a previous piece of the same path that holds this one: its lists hold every face that
    // can block a beam of this piece, since each of its beams holds this piece's.
    let within = match before {
        Some(_) => None,
        None => reuse.as_ref().and_then(|r| {
            let (q, old) = r.container(tree, pi, &grown)?;
            // The old piece's whole beams: kept, or traced again from its grown polygon.
            let clear = match r.beams_of(q) {
                Some(kept) => r.all_clear(&kept.0),
                None => r.all_clear(&beams(ctx, path, &old)),
            };
            Some((r, q, old, clear))
        }),
    };
    for cy in y0..=y1 {
        for cx in x0..=x1 {
            let ((ax, bx), (ay, by)) = (cell_range(cx, grid), cell_range(cy, grid));
            let part = clip_rect(&grown, DVec2::new(ax, ay), DVec2::new(bx, by));
            let first = out.pairs.len();
            // Pairs that no shading reads (a depth without diffuse shading, a light that casts
            // no shadow or lies behind the face) keep an empty list; the others are set below.
            out.pairs.extend(std::iter::repeat_n([0, 0], stride as usize));
            if part.len() < 3 {
                // No pixel of the piece can be in this cell (the part is empty even with
                // the slack), so nothing reads these pairs either.
                continue;
            }
            // Where pair `slot` of this cell is in the previous piece `q`'s lists (one on the
            // same grid: see `Reuse::on_grid`).
            let old_at = |r: &Reuse<'_>, q: usize, slot: usize| {
                Some(PieceCells::of(r.prev.lists.pieces[q]).pairs_of(cx, cy)? + slot)
            };
            let old_pair = |r: &Reuse<'_>, q: usize, slot: usize| r.pair(old_at(r, q, slot)?);
            if let Some((r, q, _, true)) = &within {
                // Every beam of the previous piece that holds this one is clear: each pair of
                // this cell is the previous piece's of the same cell (outside its cells: walk).
                for &(slot, _, _) in whole_beams.0.iter() {
                    let pair = match old_at(r, *q, slot) {
                        Some(at) => r.copy_pair(scene, origin, at, slot % light_count, out, test_of),
                        None => [0, WALK_BVH],
                    };
                    out.pairs[first + slot] = pair;
                    out.stats.reused += 1;
                    out.stats.tally(pair);
                    walks |= pair[1] == WALK_BVH;
                }
                continue;
            }
            // Per slot: what blocks it, and whether it walks because its list was too long.
            let found: Vec<(usize, Option<Blockers>, bool)> = {
                // The beams the previous piece's lists were found for, where it holds this one.
                let old_part = within.as_ref().map(|(r, q, old, _)| {
                    (*r, *q, beams(ctx, path, &clip_rect(old, DVec2::new(ax, ay), DVec2::new(bx, by))))
                });
                // A piece inside one cell (most of a fine mesh's) is its own part there: the
                // part's beams are the whole piece's, bit for bit, and so are its candidates.
                let whole_part = part == grown;
                let traced;
                let cell_beams: &[Slot] = if whole_part {
                    &whole_beams.0
                } else {
                    traced = beams(ctx, path, &part);
                    &traced
                };
                cell_beams
                    .iter()
                    .enumerate()
                    .map(|(i, &(slot, f, ref beam))| {
                        let Some(beam) = beam.as_ref() else { return (slot, None, false) };
                        let copied = match (before, &old_part) {
                            (Some((r, q)), _) if r.on_grid(q) && r.clear(beam, 1.0) => Some((r, q)),
                            (_, Some((r, q, old))) if old[i].2.as_ref().is_some_and(|b| r.clear(b, 1.0)) => {
                                Some((*r, *q))
                            }
                            _ => None,
                        };
                        match copied {
                            Some((r, q)) => {
                                out.stats.reused += 1;
                                (slot, old_pair(r, q, slot), false)
                            }
                            None => {
                                let whole = whole.get_or_insert_with(whole_of);
                                let list =
                                    cell_blockers(ctx, beam, f, slot % light_count, &whole[i], whole_part);
                                let long = list.is_none();
                                (slot, list, long)
                            }
                        }
                    })
                    .collect()
            };
            for (slot, list, long) in found {
                long_lists |= long;
                walks |= put_pair(ctx, out, test_of, first + slot, slot % light_count, list);
                out.stats.tally(out.pairs[first + slot]);
            }
        }
    }
    // Finer cells where a list was too long, unless lists were copied from a previous frame
    // (whose cells must then be this grid's: see `Reuse::on_grid`).
    if long_lists && reuse.is_none() {
        let whole = whole.get_or_insert_with(whole_of);
        walks = refine(ctx, path, &grown, &whole_beams.0, whole, stats_before, out, test_of);
    }
    if walks {
        out.walk_pieces.push(pi as u32);
    }
    note_walk_cells(out, pi, &whole_beams.0);
    keep_beams(ctx, out, whole_beams);
}

/// Writes pair `at` of `out` (for light `light`) as `list` says, with the faces and their shadow
/// tests; returns whether it walks the BVH.
fn put_pair(
    ctx: &ListInputs<'_>,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
    at: usize,
    light: usize,
    list: Option<Blockers>,
) -> bool {
    let (scene, origin) = (ctx.scene, ctx.origin);
    match list {
        Some(Blockers::Covered) => out.pairs[at] = [0, SHADOWED],
        Some(Blockers::List(list)) => {
            // An empty list points nowhere, like a cell the piece does not reach.
            let first = if list.is_empty() { 0 } else { out.faces.len() as u32 };
            out.pairs[at] = [first, list.len() as u32];
            for f in list {
                let test = *test_of.entry((f, light)).or_insert_with(|| {
                    let test = out.tests.len() as u32;
                    out.tests.extend(shadow_test(scene, f, scene.lights[light].position, origin));
                    test
                });
                out.faces.push(f);
                out.test_at.push(test);
            }
        }
        None => {
            out.pairs[at] = [0, WALK_BVH];
            return true;
        }
    }
    false
}

/// Splits the cells of the last piece in `out` (one of `path`, polygon `grown`, beams `slots`,
/// whole candidates `whole`) where a list was too long into the four cells of the next finer
/// grid, each with lists of its own, and again where one is still too long, down to
/// [`MAX_GRID_SHIFT`]. Its other cells keep their lists in each quarter: a cell's list holds
/// every face that can block a ray from any part of it. `out.stats` then counts the finest table
/// on top of `before`, the counts before the piece. Returns whether a pair still walks.
#[allow(clippy::too_many_arguments)]
fn refine(
    ctx: &ListInputs<'_>,
    path: &[u32],
    grown: &[DVec2],
    slots: &[Slot],
    whole: &[Option<(f64, Vec<u32>)>],
    before: OccluderStats,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) -> bool {
    let (lo, hi) = bbox(grown);
    let mut walks = true;
    let mut long = true;
    while long && PieceCells::of(out.pieces[out.pieces.len() - 1]).shift() < MAX_GRID_SHIFT {
        let coarse = PieceCells::of(out.pieces.pop().expect("the piece being refined"));
        out.stats = before;
        let grid = coarse.grid * 2;
        let (x0, x1) = (cell_of(lo.x - CELL_SLACK, grid), cell_of(hi.x + CELL_SLACK, grid));
        let (y0, y1) = (cell_of(lo.y - CELL_SLACK, grid), cell_of(hi.y + CELL_SLACK, grid));
        let stride = coarse.stride as usize;
        // The coarse table, then the fine one in its place.
        let old: Vec<[u32; 2]> = out.pairs.drain(coarse.first as usize..).collect();
        let fine = PieceCells {
            first: out.pairs.len() as u32,
            x0,
            y0,
            across: x1 - x0 + 1,
            down: y1 - y0 + 1,
            stride: coarse.stride,
            grid,
        };
        (walks, long) = (false, false);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let first = out.pairs.len();
                // The grids nest: this cell lies in cell (cx / 2, cy / 2) of the coarse one.
                let parent = coarse.pairs_of(cx / 2, cy / 2).map(|at| at - coarse.first as usize);
                match parent {
                    Some(at) => out.pairs.extend_from_slice(&old[at..at + stride]),
                    None => out.pairs.extend(std::iter::repeat_n([0, 0], stride)),
                }
                let ((ax, bx), (ay, by)) = (cell_range(cx, grid), cell_range(cy, grid));
                let part = clip_rect(grown, DVec2::new(ax, ay), DVec2::new(bx, by));
                if part.len() < 3 {
                    // As in the coarse table: no pixel of the piece is here.
                    out.pairs[first..first + stride].fill([0, 0]);
                    continue;
                }
                let walk_slot = |out: &OccluderLists| {
                    slots.iter().any(|&(slot, _, _)| out.pairs[first + slot][1] == WALK_BVH)
                };
                if walk_slot(out) {
                    long |= refine_cell(ctx, path, grown, &part, slots, whole, first, out, test_of);
                }
                walks |= walk_slot(out);
                for &(slot, _, _) in slots {
                    out.stats.tally(out.pairs[first + slot]);
                }
            }
        }
        out.pieces.push(fine.entry());
    }
    walks
}

/// The lists of one finer cell (`part` of the piece, its pairs from `first`, copied from the
/// coarser cell) for each of `slots` that walks there; returns whether one is still too long.
#[allow(clippy::too_many_arguments)]
fn refine_cell(
    ctx: &ListInputs<'_>,
    path: &[u32],
    grown: &[DVec2],
    part: &[DVec2],
    slots: &[Slot],
    whole: &[Option<(f64, Vec<u32>)>],
    first: usize,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) -> bool {
    let light_count = ctx.scene.lights.len();
    let mut long = false;
    let whole_part = part == grown;
    let traced;
    let cell_beams: &[Slot] = if whole_part {
        slots
    } else {
        traced = beams(ctx, path, part);
        &traced
    };
    for (i, &(slot, f, ref beam)) in cell_beams.iter().enumerate() {
        if out.pairs[first + slot][1] != WALK_BVH {
            continue;
        }
        let Some(beam) = beam.as_ref() else { continue };
        let list = cell_blockers(ctx, beam, f, slot % light_count, &whole[i], whole_part);
        long |= list.is_none();
        put_pair(ctx, out, test_of, first + slot, slot % light_count, list);
    }
    long
}

/// Records in `out.walk_cells` the cells of piece `pi` (the last in `out.pieces`) where a pair of
/// one of its `slots` (those the shading reads: its beams') walks the BVH, if it is a walk piece.
fn note_walk_cells(out: &mut OccluderLists, pi: usize, slots: &[Slot]) {
    if out.walk_pieces.last() != Some(&(pi as u32)) {
        return;
    }
    let cells = PieceCells::of(out.pieces[out.pieces.len() - 1]);
    for cell in 0..cells.cells() {
        let at = (cells.first + cell * cells.stride) as usize;
        if slots.iter().any(|&(slot, _, _)| out.pairs[at + slot][1] == WALK_BVH) {
            let (cx, cy) = cells.cell(cell);
            out.walk_cells.push([pi as u32, cx | (cy << 16)]);
        }
    }
}

/// Keeps a piece's whole beams in `out` for the next frame, if `ctx` says so.
fn keep_beams(ctx: &ListInputs<'_>, out: &mut OccluderLists, beams: PieceBeams) {
    if ctx.keep {
        out.piece_beams.push(beams);
    }
}

/// The blockers of a cell's `beam` (from face `f` to light `light`): the piece's candidates
/// filtered where the piece's beam was walked with a margin at least the cell's, else a BVH walk
/// of its own; `None` where more than [`MAX_LIST`] may block it. `is_whole`: the beam is the
/// piece's own, so its candidates need no filtering (they passed the same test).
fn cell_blockers(
    ctx: &ListInputs<'_>,
    beam: &ShadowPyramid,
    f: u32,
    light: usize,
    whole: &Option<(f64, Vec<u32>)>,
    is_whole: bool,
) -> Option<Blockers> {
    let (scene, exits) = (ctx.scene, &ctx.exits[light]);
    let found = match whole {
        Some((_, found)) if is_whole => (found.len() <= LONGEST_LIST).then(|| found.clone())?,
        Some((margin, found)) if *margin >= beam.margin => {
            let found: Vec<u32> = found
                .iter()
                .copied()
                .filter(|&g| {
                    let face = &scene.faces[g as usize];
                    !skipped_exit(face, beam, exits) && beam.may_meet(face)
                })
                .collect();
            (found.len() <= LONGEST_LIST).then_some(found)?
        }
        _ => candidates(scene, ctx.bvh, ctx.origin, beam, f, exits, LONGEST_LIST)?,
    };
    let walked = || walk_cost(ctx.bvh, ctx.origin, beam, f);
    if found.len() > MAX_LIST && found.len() as f64 * ENTRY_COST > walked() {
        return None;
    }
    Some(blockers(scene, beam, found))
}

/// GPU cost of the reference's BVH shadow walk for a beam's rays (from face `from`), estimated
/// from the rays of its base's vertices and centre, each walked to the light without stopping
/// at a blocker (a lit pixel's walk): box tests plus face tests, in list entries (a box test
/// loads two rows against an entry's five; a face, its three vertices).
fn walk_cost(bvh: &Bvh, origin: DVec3, beam: &ShadowPyramid, from: u32) -> f64 {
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

/// The shadow beams of one screen polygon whose rays follow `path`: for every shaded depth k and
/// shadow-casting light, `(k * light_count + light, the face at depth k, the beam)`, the beam
/// `None` where no margin can be trusted.
fn beams(ctx: &ListInputs<'_>, path: &[u32], polygon: &[DVec2]) -> Vec<(usize, u32, Option<ShadowPyramid>)> {
    let ListInputs { scene, view, origin, effects, scale, .. } = *ctx;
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
            out.push((k * light_count + i, f, beam));
        }
    }
    out
}
