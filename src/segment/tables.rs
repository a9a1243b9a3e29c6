//! The leaves of a [`RegionTree`] packed into flat GPU-ready tables (std430, `#[repr(C)]`, Pod,
//! only 4-byte scalars so that the layout needs no padding rules beyond the explicit fields).
//! The upload itself belongs to the renderer.
//!
//! * `lines[i]`: the cut lines (`a, b, c`), uploaded as `geometry::CutLine` itself.
//! * `nodes[i]`: the 2D BSP of cuts, for settling a pixel that a piece's boundary test leaves
//!   ambiguous (`child_false`, `child_true`: a node index, or [`LEAF`]` | piece`).
//! * `pieces[i]`: leaf piece → its leaf slot, its constraint range and its bounding box (widened
//!   by [`BBOX_MARGIN`] and rounded outwards to `f32`, for span rasterisation: every point that the
//!   side function puts in the piece lies inside it).
//! * `constraints[k]`: `line << 1 | side`.
//! * `leaves[s]`: leaf slot → region index, path range in `paths`, level, terminal face, path hash,
//!   interior point (`f32`, confirmed inside by the side function where possible).

use super::tree::{RegionTree, LEAF};
use crate::geometry::CutLine;
use crate::path::{path_hash, BACKGROUND, TRACED};
use glam::DVec2;

/// An inner node of the BSP of cuts.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuNode {
    /// Line index.
    pub line: u32,
    /// Child on the `false` side.
    pub child_false: u32,
    /// Child on the `true` side.
    pub child_true: u32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// A leaf piece.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuPiece {
    /// Index into the leaves table.
    pub leaf: u32,
    /// First entry in `constraints`.
    pub first_constraint: u32,
    /// Number of constraints.
    pub constraint_count: u32,
    /// Padding.
    pub _pad: u32,
    /// Bounding box min x, min y, max x, max y (rounded outwards).
    pub bbox: [f32; 4],
}

/// A leaf region.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLeaf {
    /// Index into `RegionTree::regions`.
    pub region: u32,
    /// First entry of its path in `paths`.
    pub path_offset: u32,
    /// Path length (= level).
    pub path_len: u32,
    /// Terminal face, or `BACKGROUND`, or `TRACED` for a traced leaf.
    pub face: u32,
    /// `crate::path::path_hash` of the path.
    pub path_hash: u32,
    /// Padding.
    pub _pad: u32,
    /// Interior point in NDC.
    pub interior: [f32; 2],
}

/// All tables.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GpuTables {
    /// Cut lines.
    pub lines: Vec<CutLine>,
    /// BSP root (`LEAF | piece` or node index).
    pub root: u32,
    /// BSP nodes.
    pub nodes: Vec<GpuNode>,
    /// Leaf pieces.
    pub pieces: Vec<GpuPiece>,
    /// `line << 1 | side` per constraint.
    pub constraints: Vec<u32>,
    /// Leaf regions.
    pub leaves: Vec<GpuLeaf>,
    /// Concatenated paths.
    pub paths: Vec<u32>,
}

/// Widening of the uploaded piece boxes in NDC. The `f64` polygon follows the exact `f32` lines,
/// but `side` evaluates `a*x + b*y + c` with three `f32` roundings, an error below
/// `3 * 2^-24 * (|a x| + |b y| + |c|)`, about 6e-7 for points of the screen and lines within
/// `FAR_LINE` of it in practice (|c| <= 1.5 for lines through the screen), so a point can be in a
/// piece by `side` while up to that far outside its polygon.
pub const BBOX_MARGIN: f64 = 1e-6;

/// How far (NDC) beyond its uploaded box a span pass looks for a piece's pixels: at most a pixel
/// and a half, and never more than this (`SPAN_WINDOW` in `shaders/include/spans.glsl`). A piece
/// lists only the cuts that cross its box widened by twice this ([`keeps_constraint`]); the
/// others hold on the whole window, so dropping them changes no pixel. On a mesh a piece lies
/// ~90 cuts deep in the BSP but only a handful pass near it: the tables shrink tenfold and every
/// span pass tests that many fewer lines per row.
pub const SPAN_WINDOW: f64 = 1.0 / 256.0;

/// Whether the cut `(l, s)` must stay in the constraint list of a piece with box `bbox`: `false`
/// when every point of the box widened by `2 * SPAN_WINDOW` is on side `s` of `l` by more than
/// `side`'s `f32` rounding error, so that `side` says `s` everywhere a span pass looks.
pub fn keeps_constraint(l: &CutLine, s: bool, bbox: &(DVec2, DVec2)) -> bool {
    KeepTest::new(bbox).keeps(l, s)
}

/// [`keeps_constraint`] for one box and many cuts: the box's part of the test computed once.
#[derive(Clone, Copy, Debug)]
pub struct KeepTest {
    /// Centre of the widened box.
    centre: DVec2,
    /// Its half extent.
    half: DVec2,
    /// Largest |x| and |y| on it.
    reach: DVec2,
}

impl KeepTest {
    /// The test for pieces with box `bbox`.
    pub fn new(bbox: &(DVec2, DVec2)) -> KeepTest {
        let w = 2.0 * SPAN_WINDOW + BBOX_MARGIN;
        let (lo, hi) = (bbox.0 - DVec2::splat(w), bbox.1 + DVec2::splat(w));
        KeepTest {
            centre: (lo + hi) * 0.5,
            half: (hi - lo) * 0.5,
            reach: DVec2::new(lo.x.abs().max(hi.x.abs()), lo.y.abs().max(hi.y.abs())),
        }
    }

    /// Whether the cut `(l, s)` must stay in the list (see [`keeps_constraint`]).
    pub fn keeps(&self, l: &CutLine, s: bool) -> bool {
        let (a, b, c) = (l.a as f64, l.b as f64, l.c as f64);
        // On the box the line's value lies within `reach` of its value at the centre.
        let v = a * self.centre.x + b * self.centre.y + c;
        let reach = a.abs() * self.half.x + b.abs() * self.half.y;
        // Three f32 roundings of terms bounded on the box: a generous multiple of 2^-24 of their sum.
        let scale = a.abs() * self.reach.x + b.abs() * self.reach.y + c.abs();
        let err = 1e-6 * scale;
        let clear = if s { v - reach > err } else { v + reach < -err };
        !(clear && err.is_finite())
    }
}

/// `v` rounded to an `f32` not above it.
fn f32_down(v: f64) -> f32 {
    let f = v as f32;
    if f as f64 > v {
        f.next_down()
    } else {
        f
    }
}

/// `v` rounded to an `f32` not below it.
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if (f as f64) < v {
        f.next_up()
    } else {
        f
    }
}

/// The uploaded box of a piece whose polygon has bounding box `bbox`: widened by [`BBOX_MARGIN`]
/// and rounded outwards to `f32` (min x, min y, max x, max y).
pub fn piece_box(bbox: &(DVec2, DVec2)) -> [f32; 4] {
    [
        f32_down(bbox.0.x - BBOX_MARGIN),
        f32_down(bbox.0.y - BBOX_MARGIN),
        f32_up(bbox.1.x + BBOX_MARGIN),
        f32_up(bbox.1.y + BBOX_MARGIN),
    ]
}

/// Packs the leaves of `tree`.
pub fn pack(tree: &RegionTree) -> GpuTables {
    let mut t = GpuTables {
        lines: tree.lines.clone(),
        root: tree.cut_root,
        nodes: tree
            .cut_nodes
            .iter()
            .map(|n| GpuNode { line: n.line, child_false: n.children[0], child_true: n.children[1], _pad: 0 })
            .collect(),
        ..Default::default()
    };
    let mut slot_of_region = vec![u32::MAX; tree.regions.len()];
    for (s, &r) in tree.leaves.iter().enumerate() {
        slot_of_region[r] = s as u32;
        let reg = &tree.regions[r];
        t.leaves.push(GpuLeaf {
            region: r as u32,
            path_offset: t.paths.len() as u32,
            path_len: reg.path.len() as u32,
            face: if reg.is_traced() { TRACED } else { reg.face.unwrap_or(BACKGROUND) },
            path_hash: path_hash(&reg.path),
            _pad: 0,
            interior: [reg.interior.x as f32, reg.interior.y as f32],
        });
        t.paths.extend_from_slice(&reg.path);
    }
    for p in &tree.pieces {
        t.pieces.push(GpuPiece {
            leaf: slot_of_region[p.region],
            first_constraint: t.constraints.len() as u32,
            constraint_count: p.constraints.len() as u32,
            _pad: 0,
            bbox: piece_box(&p.bbox),
        });
        t.constraints.extend(p.constraints.iter().map(|&(l, s)| (l << 1) | s as u32));
    }
    debug_assert!(t.root & LEAF != 0 || (t.root as usize) < t.nodes.len());
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_span_shaders_use_the_same_window() {
        let glsl = include_str!("../../shaders/include/spans.glsl");
        let want = format!("const float SPAN_WINDOW = {};", SPAN_WINDOW);
        assert!(glsl.contains(&want), "spans.glsl must declare `{want}`");
    }

    #[test]
    fn a_cut_is_dropped_only_where_it_holds_on_the_whole_window() {
        let bbox = (DVec2::new(0.1, 0.1), DVec2::new(0.2, 0.2));
        let x = |c: f32| CutLine { a: 1.0, b: 0.0, c: -c };
        // The piece lies on the `true` side of x = 0.05 (by 0.05, beyond twice the window).
        assert!(!keeps_constraint(&x(0.05), true, &bbox));
        // Within twice the window of the box: kept, on either side.
        let near = (0.1 - 1.5 * SPAN_WINDOW) as f32;
        assert!(keeps_constraint(&x(near), true, &bbox));
        // A line through the box, and the wrong side of a far line, are always kept.
        assert!(keeps_constraint(&x(0.15), true, &bbox));
        assert!(keeps_constraint(&x(0.05), false, &bbox));
        assert!(keeps_constraint(&CutLine { a: f32::NAN, b: 0.0, c: 0.0 }, true, &bbox));
    }
}
