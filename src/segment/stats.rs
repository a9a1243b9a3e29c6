//! Counts, refused areas and timings of one segmentation.

use serde::Serialize;

/// What a segmentation produced and how long it took.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SegmentStats {
    /// Regions created at each level (index 0 = level 1); a region is one path, possibly several pieces.
    pub regions_per_level: Vec<usize>,
    /// Pieces of the regions of each level, as they were when the level was done.
    pub pieces_per_level: Vec<usize>,
    /// Leaf regions.
    pub leaves: usize,
    /// Leaf pieces (the tiles of the screen).
    pub leaf_pieces: usize,
    /// Traced leaf regions (see `SegmentParams::min_piece_area`): at most one per beam.
    pub traced_leaves: usize,
    /// Regions of glass faces (all levels): each reflects a beam, and its pixels also trace
    /// their refracted rays.
    pub glass_regions: usize,
    /// Screen area of the glass regions, as a fraction of the screen.
    pub glass_area: f64,
    /// Pieces of the traced leaves.
    pub traced_pieces: usize,
    /// Screen area of the traced leaves, as a fraction of the screen.
    pub traced_area: f64,
    /// Deepest level that has a region.
    pub max_level_reached: u32,
    /// Screen area (as a fraction of the screen) given to another region than its own because the
    /// area threshold refused a split: slivers kept with their piece, overlaps of faces below the
    /// threshold, and the uncovered rest of pieces given to such faces by majority. An estimate
    /// (overlaps of refused faces with each other count twice).
    pub refused_split_area: f64,
    /// Number of refused splits.
    pub refused_splits: usize,
    /// Milliseconds spent on each level.
    pub ms_per_level: Vec<f64>,
    /// Milliseconds in total: the levels, packing the tree and, for `segment`, building the BSP.
    pub total_ms: f64,
    /// Milliseconds spent building the world BSP (0 when a prebuilt one was passed in).
    pub bsp_ms: f64,
    /// Distinct cut lines.
    pub lines: usize,
    /// Constraints the leaf pieces list (the cuts near each piece; see `window::SPAN_WINDOW`).
    pub leaf_constraints: usize,
    /// Cuts above the leaf pieces in the BSP, summed (what the lists would hold without the window).
    pub leaf_depth: usize,
    /// Fragments in the world BSP (faces after BSP splits).
    pub bsp_fragments: usize,
    /// Regions whose interior point could not be confirmed inside its piece by `side` in `f32`
    /// (pieces thinner than the `f32` spacing); the centroid is used for them.
    pub unconfirmed_interiors: usize,
    /// Bytes the pieces' polygons and constraint lists and the regions held (see
    /// `SegmentParams::max_bytes`).
    pub piece_bytes: usize,
    /// Why the segmentation stopped short of `max_level` (the piece limit was reached), if it did.
    pub truncated: Option<String>,
}
