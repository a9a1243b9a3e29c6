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

// The box margin is the segmentation's rule (`window`); the boxes are widened by it here.
use super::window::BBOX_MARGIN;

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
    /// Terminal face, or `BACKGROUND`, or `TRACED` for a leaf traced per pixel (a traced leaf,
    /// or one whose path reflects off glass: `Region::is_per_pixel`).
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
            face: if reg.is_per_pixel() { TRACED } else { reg.face.unwrap_or(BACKGROUND) },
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
