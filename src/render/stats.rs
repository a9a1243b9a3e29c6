//! The statistics of a render (`stats.json`), and how a render's tiles add up to them.

use super::mode::Mode;
use super::segmented::SPAN_PASS;
use super::{RayCounts, Shaded};
use crate::gpu::PassTiming;
use crate::occluders::OccluderStats;
use crate::scene::Effects;
use serde::Serialize;
use std::time::Instant;

/// Statistics of one render, as written to `stats.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RenderStats {
    /// Mode name.
    pub mode: &'static str,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Level asked for.
    pub level: u32,
    /// Level actually simulated (the reachable one, unless all effects are forced).
    pub level_used: u32,
    /// Effects that ran.
    pub effects: Vec<&'static str>,
    /// Device name.
    pub device: String,
    /// Rays traced for this image (for segmented modes: the representative rays, counted once
    /// per segmentation, on the render that shaded them).
    pub rays: RayCounts,
    /// GPU time per pass.
    pub passes: Vec<PassTiming>,
    /// The dispatches a pixel's samples were traced in: the ground truths' bands, and
    /// `exact-aa`'s edge pass's (`RenderOptions::sample_band` caps a band); 0 in the other modes.
    pub sample_bands: usize,
    /// CPU segmentation milliseconds spent for this render (0 when an earlier render's
    /// segmentation was reused).
    pub segment_ms: f64,
    /// CPU milliseconds spent on occluder lists for this render (`exact` modes; 0 when reused).
    pub occluders_ms: f64,
    /// [`Self::segment_ms`] as CPU time, summed over the cores.
    pub segment_cpu_ms: f64,
    /// [`Self::occluders_ms`] as CPU time, summed over the cores.
    pub occluders_cpu_ms: f64,
    /// CPU milliseconds spent binning the faces of a traced render's first level (the
    /// reference's or the trace fallback's, `render::visible`; 0 where nothing was binned).
    pub bin_ms: f64,
    /// The occluder lists used (`exact` modes).
    pub occluders: Option<OccluderStats>,
    /// `exact` modes: leaf pieces whose pixels do not all see the same lights, and so test
    /// occluder lists per pixel (the others are shaded with one light mask each).
    pub listed_pieces: usize,
    /// `exact` modes on the closed-form route: the shadow pieces that listed pieces were cut into
    /// (each sees the same lights at every pixel; see `shadow`).
    pub shadow_pieces: usize,
    /// GPU milliseconds of the span pass.
    pub raster_ms: f64,
    /// GPU milliseconds of shading (representative rays, or the whole reference trace).
    pub shade_ms: f64,
    /// GPU milliseconds of the resolve: 0, the span pass writes the colour itself.
    pub resolve_ms: f64,
    /// Regions of the segmentation (all levels), leaves and leaf pieces.
    pub regions: usize,
    /// Leaf regions.
    pub leaves: usize,
    /// Leaf pieces.
    pub pieces: usize,
    /// Leaves whose representative ray took a different path than the leaf's; `None` where no
    /// representative ray was traced (the modes that shade every pixel themselves).
    pub representative_mismatches: Option<usize>,
    /// Wall milliseconds of this render call (segmentation, upload, passes, readback), less
    /// `output_ms`.
    pub total_ms: f64,
    /// Wall milliseconds the caller spent on the finished tiles (encoding and writing the image).
    pub output_ms: f64,
    /// Why this segmented mode traced every pixel instead (see [`trace_fallback`]), if it did.
    pub fallback: Option<String>,
    /// Traced leaves of the segmentation (pieces below its floor, see `--min-piece-px`).
    pub traced_leaves: usize,
    /// Pixels of this image traced per pixel: in traced leaves, from where their path ends, and
    /// below glass, along their known path with its refracted rays traced.
    pub traced_pixels: u64,
    /// Their share of the image's pixels.
    pub traced_share: f64,
    /// The rays of the traced pixels (primary: one per pixel), part of `rays`.
    pub traced_rays: RayCounts,
    /// Share of the image's pixels whose ray tree met glass, as the per-pixel tracers counted
    /// them (`rays.glass_pixels` over the pixels).
    pub glass_share: f64,
    /// The segmentation's floor in pixels of its largest size (0: none).
    pub min_piece_px: f64,
    /// Size of the tiles (the first; those at the right and bottom edges may be smaller).
    pub tile: [u32; 2],
    /// Number of tiles.
    pub tiles: usize,
}

impl RenderStats {
    /// The statistics of a render not yet made: what was asked for, every figure zero.
    pub(super) fn new(mode: Mode, width: u32, height: u32, effects: &Effects, device: String) -> Self {
        RenderStats {
            mode: mode.name(),
            width,
            height,
            level: effects.requested_level,
            level_used: effects.level,
            effects: effects.enabled(),
            device,
            tile: [width, height],
            tiles: 1,
            ..RenderStats::default()
        }
    }
}

/// The statistics of a render whose tiles' rays and pass times add up to `total` (the span pass
/// is rasterization; every other pass is shading).
pub(super) fn finish(total: Shaded, mut stats: RenderStats, start: Instant) -> RenderStats {
    let Shaded { rays, traced, passes, sample_bands, .. } = total;
    stats.rays = rays;
    stats.sample_bands = sample_bands;
    let is_raster = |p: &&PassTiming| p.name == SPAN_PASS;
    stats.raster_ms = passes.iter().filter(is_raster).map(|p| p.ms).sum();
    stats.shade_ms = passes.iter().filter(|p| !is_raster(p)).map(|p| p.ms).sum();
    stats.passes = passes;
    stats.traced_rays = traced;
    stats.traced_pixels = traced.primary;
    stats.traced_share =
        traced.primary as f64 / (u64::from(stats.width) * u64::from(stats.height)).max(1) as f64;
    stats.glass_share =
        rays.glass_pixels as f64 / (u64::from(stats.width) * u64::from(stats.height)).max(1) as f64;
    stats.total_ms = start.elapsed().as_secs_f64() * 1e3 - stats.output_ms;
    stats
}
