//! Occluder lists for `exact` shading: for every leaf piece, every cell of a screen grid it covers
//! ([`GRID`], finer where a list would be long: [`MAX_GRID_SHIFT`]), every face on its path and
//! every shadow-casting light in front of that face (one behind it lights no pixel of it, so no
//! pixel asks), the faces that can block a shadow ray from that part of the face to the light.
//! They are found once per segmentation, on the CPU (all cores), by walking the BVH with the
//! shadow beam: the pyramid from the light through the polygon where the part's rays hit the face
//! (its vertex rays traced along the path; the hits of a convex screen polygon on a plane are the
//! convex hull of its vertices' hits, and reflection keeps that true at every depth). The beam
//! starts where the shadow rays start counting ([`SHADOW_EPS`](crate::trace::SHADOW_EPS) of the
//! way to the light; see `StartCap`), so the faces next to a mesh face are not in its lists.
//!
//! Every test is conservative by a margin that bounds the GPU's `f32` error (its hit points and
//! the pixels the side function gives the piece), so the per-pixel shadow test against a list
//! gives the reference tracer's answer: an empty list means lit with no ray at all, a face that
//! covers the whole beam with room to spare means in shadow with no ray at all ([`SHADOWED`]), a
//! short list replaces the BVH walk (each face with its [`shadow_test`]), and where no margin can
//! be trusted (grazing hits, a light in the face's plane) or the list would be long (beyond
//! [`MAX_LIST`] where the BVH walk is estimated cheaper, beyond [`LONGEST_LIST`] always), the
//! pair says [`WALK_BVH`] and the pixel walks the BVH.
//!
//! This file holds the lists' format and counts; `pyramid` the shadow beams and what they may
//! meet, `grid` the screen cells, `reuse` the copy from the previous frame, `build` the lists,
//! `refine` the finer cells where a list would be long.

mod build;
mod grid;
mod pyramid;
mod refine;
mod reuse;

pub use build::{build, build_reusing, complete, Cells};
pub use grid::{cell_of, PieceCells, GRID, MAX_GRID_SHIFT};
pub use reuse::CarriedLists;

use crate::scene::{Effects, Scene};
use glam::DVec3;
use pyramid::ShadowPyramid;
use serde::Serialize;

/// `count` of a pair whose pixels walk the BVH instead of testing a list.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::WALK_BVH;

/// `count` of a pair whose pixels are all in one face's shadow: occluded, no ray needed.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::SHADOWED;

/// Longest list always kept: a list this short costs less per pixel than any BVH walk.
pub const MAX_LIST: usize = 32;

/// Longest list ever kept. One between [`MAX_LIST`] and this is kept only where it costs less
/// than the BVH walk it replaces (`walk_cost`): behind a fine mesh's silhouette a shadow ray
/// passes near many small faces, and the walk then costs more than a long list, while inside
/// a concave mesh's self-shadow the walk stops at its first blocker.
pub const LONGEST_LIST: usize = 160;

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
    /// Per piece: whether its entry is one cell standing for all of its pixels, with the lists of
    /// the whole piece ([`Cells::Decided`]): read by the shadow cuts, never by a pass.
    pub whole: Vec<bool>,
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
    /// Index of the first pair of the cell of piece `p` that holds NDC point `q`, if the piece
    /// covers that cell.
    pub fn pairs_at(&self, p: usize, q: glam::DVec2) -> Option<usize> {
        let cells = PieceCells::of(*self.pieces.get(p)?);
        if self.whole.get(p) == Some(&true) {
            return Some(cells.first as usize);
        }
        cells.pairs_of(cell_of(q.x, cells.grid), cell_of(q.y, cells.grid))
    }

    /// Whether some piece's lists are its whole piece's (see [`Self::whole`]), read by no pass.
    pub fn has_whole(&self) -> bool {
        self.whole.contains(&true)
    }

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

/// The shadow beams of one whole piece, as the lists trace them: one `Slot` per shaded depth
/// and shadow-casting light. Shared, so that a frame copying a piece's lists keeps them for the
/// next at no cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PieceBeams(std::sync::Arc<[Slot]>);

/// Most pieces whose beams are kept in [`OccluderLists::piece_beams`] (about 0.5 KB a piece): a
/// larger segmentation is a mesh's, where a still image is the likely use, and a next frame
/// traces them again.
pub const KEEP_BEAMS: usize = 1 << 16;

/// One shadow beam of a piece: that of the face at one depth of its path, to one light.
#[derive(Clone, Debug, PartialEq)]
struct Slot {
    /// Its pair's place among a cell's pairs: depth x light count + light.
    pair: usize,
    /// The light.
    light: usize,
    /// The face at that depth.
    face: u32,
    /// The beam, `None` where no margin can be trusted.
    beam: Option<ShadowPyramid>,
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
    /// Pairs whose pixels are all in one face's shadow: no ray needed.
    pub shadowed: usize,
    /// Faces in all lists together.
    pub faces: usize,
    /// Lists (of those counted in `lists`) copied from the previous frame's (see [`CarriedLists`])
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
