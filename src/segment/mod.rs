//! The recursive region segmentation (docs/architecture.md §1, §4): the screen is cut into convex pieces, each
//! belonging to one leaf region of the ray tree, on the CPU, once per scene and view.
//!
//! * [`beam`]: the (virtual) eye, camera and near plane of one visibility step.
//! * [`visibility`]: front-to-back clipping of the open set by the faces, through the world BSP.
//! * [`recursion`]: levels, mirror beams, building the [`RegionTree`].
//! * [`tree`]: the result types; [`stats`]: counts and timings; [`export`]: SVG and region maps;
//!   [`tables`]: the leaves packed into GPU-ready tables.
//!
//! **Area threshold.** [`SegmentParams::area_threshold`] is a fraction of the screen area (the NDC
//! square `[-1, 1]²`, area 4). The default, `1e-8`, is about a twelfth of a pixel at 4K (one pixel
//! of 3840 x 2160 is 1.2e-7 of the screen) and a four-hundredth of a pixel at 512². It is chosen
//! an order of magnitude above the slivers that a 1e-9 relative perturbation of the scene opens
//! between faces that meet without sharing an edge (a box on a floor seen in a mirror: widths of
//! ~1e-9 of the scene extent projected, areas up to ~2e-9 of the screen), so that region counts do
//! not flicker with rounding-level changes of the input; with `1e-9` they did. A cut that would
//! leave a part below the threshold is not made: the part goes with the rest of its piece, and a
//! face overlapping a piece by less than the threshold does not cut it; such refused overlaps are
//! kept with the piece and decide it by majority later, so that many faces each below the
//! threshold still hide what lies behind them (see [`visibility`]). Nothing is ever dropped, so
//! the pieces always tile the screen; the misassigned area is reported in
//! [`SegmentStats::refused_split_area`] (as a fraction of the screen). In 3D, the mirror-plane and
//! BSP tests use `bsp::REL_TOL_3D` (1e-8) of `Scene::extent()`; back-face culling uses
//! none (an eye a hair above a floor sees it below the horizon, as the tracer does).
//!
//! **Traced leaves.** Below a floor ([`SegmentParams::min_piece_area`], set by renderers from
//! `--min-piece-px`, default [`DEFAULT_MIN_PIECE_PX`] pixel of the largest image size asked for)
//! cutting stops paying: a piece of a fraction of a pixel costs a region, lines and constraints and
//! still shades at most a pixel or two. An *open* piece (one whose visible face is not known yet)
//! smaller than the floor is therefore not cut by the faces behind it. It joins its beam's *traced
//! leaf*: a leaf region whose path is the beam's mirrors followed by [`TRACED`](crate::path::TRACED).
//! Renderers trace its pixels per pixel from that level on (the BVH search of the reference,
//! starting from the last mirror), so the picture there is the reference's. Pieces a face has
//! claimed are final at their level and keep their face however small; at the next level, seen
//! in a mirror, they start open and so are traced if below the floor. Faces of a fine mesh thus
//! cost cuts only down to about a pixel, and the segmentation stays independent of the image size
//! above the floor. The floor is tied to the largest size: at a smaller size a traced piece covers
//! fewer pixels still, and a larger size than the one asked for would see traced leaves of more
//! than one of its pixels, which are still right, only traced.
//!
//! **No near-plane clipping.** A face's screen region is the intersection of the half-planes of
//! the planes through the eye and each of its edges (see [`beam`]): the cone over a convex polygon
//! is pointed, so this is exactly the set of screen points whose rays hit the face, also for faces
//! that reach behind the eye. Edge lines therefore always come from the original edge endpoints
//! (bit-identical for the two faces of an edge), and nothing is ever projected through `z = 0`. The
//! only 3D clip is the last mirror's plane, the near plane of a reflected level.
//!
//! **Exact cuts.** Every cut is a [`CutLine`](crate::geometry::CutLine) in the line table; pieces
//! record `(line, side)` for each cut from the root; [`side`](crate::geometry::side) is the only
//! membership test (see `geometry::line` for its `f32` evaluation order and tie rule).

pub mod beam;
pub mod bsp;
mod cuts;
pub mod export;
mod open_set;
mod parallel;
pub mod recursion;
pub mod stats;
pub mod tables;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod tree;
pub mod visibility;
pub mod window;

pub use stats::SegmentStats;
pub use tree::{CutNode, Piece, Region, RegionTree, Unfold, LEAF};

use crate::scene::Scene;
use bsp::WorldBsp;
use serde::Serialize;

/// Area of the screen in NDC units (`[-1, 1]²`).
pub const SCREEN_AREA: f64 = 4.0;

/// Default [`SegmentParams::area_threshold`]: `1e-8` of the screen (see the module docs).
pub const DEFAULT_AREA_THRESHOLD: f64 = 1e-8;

/// Default floor of renderers, in pixels of the largest image size (see "Traced leaves").
pub const DEFAULT_MIN_PIECE_PX: f64 = 1.0;

/// Smallest threshold used whatever is asked for, so that no zero-area piece can be made.
pub const MIN_AREA_THRESHOLD: f64 = 1e-15;

/// What to segment for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentParams {
    /// Image aspect ratio (width / height), as passed to `Camera::view`.
    pub aspect: f64,
    /// Deepest ray-tree level (1 = primary rays only); mirror regions at this level are leaves.
    pub max_level: u32,
    /// Smallest piece a cut may leave, as a fraction of the screen area (see the module docs).
    pub area_threshold: f64,
    /// The floor of the segmentation, as a fraction of the screen area (0: none; see the module
    /// docs, "Traced leaves"): an open piece smaller than this is not cut further but becomes part
    /// of its beam's traced leaf, whose pixels are traced per pixel from that level on.
    pub min_piece_area: f64,
    /// Most work pieces the segmentation makes (a bound on its memory, about 3 KB a piece at
    /// most): past it, no further mirror beam is opened; the mirror regions left unexpanded stay
    /// leaves and [`SegmentStats::truncated`] says so (renderers then trace per pixel).
    pub max_pieces: usize,
    /// Most bytes the pieces' polygons and constraint lists and the regions may hold (the bulk of
    /// a segmentation's memory; the process peaks at about 2 to 3 times this): past it, as past
    /// `max_pieces`, no further mirror beam is opened.
    pub max_bytes: usize,
    /// World BSP fragments from which a level's visibility steps run on all cores, large open
    /// sets cut into strips first (see `segment::parallel`). The pieces then differ, never what
    /// they show; the result never depends on the number of cores.
    pub parallel_from: usize,
}

/// Default [`SegmentParams::parallel_from`]: below it a scene segments in a few milliseconds.
pub const DEFAULT_PARALLEL_FROM: usize = 2048;

/// Default [`SegmentParams::max_bytes`]: 512 MiB.
pub const DEFAULT_MAX_BYTES: usize = 512 << 20;

/// Default [`SegmentParams::max_pieces`]: 1,000,000 (about 1 to 3 GB at most).
pub const DEFAULT_MAX_PIECES: usize = 1_000_000;

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            aspect: 1.0,
            max_level: 3,
            area_threshold: DEFAULT_AREA_THRESHOLD,
            min_piece_area: 0.0,
            max_pieces: DEFAULT_MAX_PIECES,
            max_bytes: DEFAULT_MAX_BYTES,
            parallel_from: DEFAULT_PARALLEL_FROM,
        }
    }
}

impl SegmentParams {
    /// Parameters with the default area threshold.
    pub fn new(aspect: f64, max_level: u32) -> Self {
        SegmentParams {
            aspect,
            max_level,
            area_threshold: DEFAULT_AREA_THRESHOLD,
            min_piece_area: 0.0,
            max_pieces: DEFAULT_MAX_PIECES,
            max_bytes: DEFAULT_MAX_BYTES,
            parallel_from: DEFAULT_PARALLEL_FROM,
        }
    }

    /// These parameters with the floor of `min_piece_px` pixels of a `width` x `height` image (the
    /// largest size the segmentation will be drawn at: smaller ones then see pieces of at least
    /// that many of their own, smaller, pixels below the floor only where they are traced anyway).
    pub fn with_floor(self, min_piece_px: f64, width: u32, height: u32) -> Self {
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        SegmentParams { min_piece_area: min_piece_px / pixels, ..self }
    }

    /// For a scene at its own `max_level`.
    pub fn for_scene(scene: &Scene, aspect: f64) -> Self {
        Self::new(aspect, scene.settings.max_level)
    }

    /// The parameters actually used: a non-positive or non-finite aspect becomes 1, `max_level` at
    /// least 1, and the threshold clamped to `[MIN_AREA_THRESHOLD, 1]` (the default if not finite).
    pub fn sanitized(&self) -> SegmentParams {
        let aspect = if self.aspect.is_finite() && self.aspect > 0.0 { self.aspect } else { 1.0 };
        let area_threshold = if self.area_threshold.is_finite() {
            self.area_threshold.clamp(MIN_AREA_THRESHOLD, 1.0)
        } else {
            DEFAULT_AREA_THRESHOLD
        };
        let min_piece_area =
            if self.min_piece_area.is_finite() { self.min_piece_area.clamp(0.0, 1.0) } else { 0.0 };
        SegmentParams {
            aspect,
            max_level: self.max_level.max(1),
            area_threshold,
            min_piece_area,
            max_pieces: self.max_pieces.max(1),
            max_bytes: self.max_bytes,
            parallel_from: self.parallel_from,
        }
    }
}

/// Segments the screen of `scene` (its camera at `params.aspect`) into leaf regions down to
/// `params.max_level`. Infallible: any scene the loader accepts gives a tree whose pieces tile the
/// screen, with no NaN. Builds the world BSP first; see [`segment_with_bsp`] to reuse one.
pub fn segment(scene: &Scene, params: &SegmentParams) -> RegionTree {
    let t0 = std::time::Instant::now();
    let bsp = WorldBsp::build(scene);
    let bsp_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut tree = recursion::build(scene, &bsp, params);
    free_aside(bsp);
    tree.stats.bsp_ms = bsp_ms;
    tree.stats.total_ms += bsp_ms;
    tree
}

/// A BSP of at least this many fragments is freed on the thread pool, not by the caller.
const FREE_ASIDE_FRAGMENTS: usize = 100_000;

/// Drops `bsp`, on the thread pool if it is large: freeing 1.4M fragments (a 1M-face mesh) takes
/// 0.2 s, which need not hold up the caller.
pub fn free_aside(bsp: WorldBsp) {
    if bsp.fragments.len() >= FREE_ASIDE_FRAGMENTS {
        rayon::spawn(move || drop(bsp));
    }
}

/// [`segment`] with a world BSP built beforehand by `WorldBsp::build(scene)` (the BSP depends on
/// the faces only, not on the camera: build it once per scene and segment any number of views).
pub fn segment_with_bsp(scene: &Scene, bsp: &WorldBsp, params: &SegmentParams) -> RegionTree {
    recursion::build(scene, bsp, params)
}
