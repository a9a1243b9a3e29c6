//! The options of a render call.

use super::exact::ExactRoute;

/// Options of a render call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderOptions {
    /// Count the span pass's writes per pixel (segmented modes).
    pub check_coverage: bool,
    /// n for the n x n supersampling of the `-aa` modes.
    pub aa: u32,
    /// Let a segmented mode trace every pixel instead where segmenting would cost more than it
    /// saves (see `renderer::trace_fallback`); off in tests that check the segmented passes themselves.
    pub allow_fallback: bool,
    /// How `exact` and `exact-aa` shade (see [`ExactRoute`]).
    pub exact_route: ExactRoute,
    /// The tile size (`None`: chosen from the device's limits, see `render::tile::default_size`).
    pub tile: Option<(u32, u32)>,
    /// Only rows `first..end` of the image (a shard's band, see `crate::shard`); `None`: all.
    pub rows: Option<(u32, u32)>,
    /// Only 8-bit sRGB colours are wanted (the output is a PNG or a JPEG): `exact` and `interp`
    /// store packed 8-bit colours from their passes and `flat` resolves no linear ones, so their
    /// tiles' `rgba8` hold the image and `colors` stay empty. The ground truths, `exact-aa` and
    /// `regions` are as without it. Off: every mode gives linear colours (EXR, comparisons).
    pub rgba8: bool,
    /// Each pixel's id is wanted: its path hash or leaf slot (`--path-ids`, the region map,
    /// checks of paths). Off, `exact` stores none, so its tiles' `ids` stay empty: its span
    /// passes skip that per-pixel store, which lavapipe scatters lane by lane (a plain `exact`
    /// render to a file needs no ids). `exact-aa` keeps them for its edge pass; the other modes
    /// make theirs regardless.
    pub ids: bool,
    /// At most this many of a pixel's `-aa` samples in one dispatch (`None`: as many as the
    /// level allows, see `render::reference::samples_per_band`). The image is the same bits for
    /// any value: a band goes on from the sum the bands before it left.
    pub sample_band: Option<u32>,
    /// Traced renders without glass (the ground truths, and the trace fallback) take their first
    /// level from the bins of projected faces (`render::visible`), the same image bit for bit; off
    /// (`--no-bins`), every ray walks the BVH, as the tests that check the bins compare.
    pub bins: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            check_coverage: false,
            aa: 4,
            allow_fallback: true,
            exact_route: ExactRoute::Auto,
            tile: None,
            rows: None,
            rgba8: false,
            ids: true,
            sample_band: None,
            bins: true,
        }
    }
}
