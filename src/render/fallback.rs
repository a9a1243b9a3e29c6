//! When a segmented mode traces every pixel instead: the trace fallback's rule, and the piece
//! limit's refusal of a scene too large to segment.

use super::mode::Mode;

/// Fewest leaf pieces (or predicted pieces) for which a segmented mode falls back to tracing: below
/// this the segmentation costs tens of milliseconds at most, whatever the image size.
pub const FALLBACK_MIN_PIECES: usize = 8192;

/// Leaf pieces predicted per scene face before segmenting (measured: 2.4-3.0 on generated
/// spheres, tori and box grids with a mirror, at level 3).
pub const PIECES_PER_FACE: usize = 3;

/// Why a scene of `faces` faces is refused for segmentation under a limit of `max_pieces`: the
/// predicted pieces (3 a face at the first level alone, which the limit cannot cut short) exceed
/// it. `None` when it may be segmented.
pub fn too_large_to_segment(faces: usize, max_pieces: usize) -> Option<String> {
    let predicted = PIECES_PER_FACE.saturating_mul(faces);
    (predicted > max_pieces).then(|| {
        format!(
            "{faces} faces would make about {predicted} pieces (about {} MiB) at the first level alone, more \
             than the limit of {max_pieces} pieces (--max-pieces)",
            predicted.saturating_mul(2600) >> 20
        )
    })
}

/// Why `mode` should trace every pixel instead of segmenting, if it should: when the leaf pieces
/// (`pieces`, or `3 x faces` before segmenting) are at least [`FALLBACK_MIN_PIECES`] and more than
/// a mode-specific share of the pixels. Measured on lavapipe (Mesa 25.0) against the packet
/// reference tracer, as whole render times (generated spheres of 2.5k-20k triangles beside a
/// mirror and the shipped torus, 1024x1024 and 512x512, medians of 5; docs/meshes.md): `exact`
/// took 0.93-0.99x the reference's time at 41-56 pixels per piece and 1.2-1.4x at 12-30, so it
/// traces from one piece per 40 pixels; `flat` took 0.95-0.97x at 22, 1.03x at 16 and 1.18x at
/// 18 (the torus), so `flat` and `interp` trace from one piece per 20.
pub fn trace_fallback(mode: Mode, pieces: usize, pixels: u64, predicted: bool) -> Option<String> {
    let per_piece: u64 = match mode {
        Mode::Exact | Mode::ExactAa => 40,
        Mode::Flat | Mode::Interp => 20,
        Mode::Regions | Mode::Reference | Mode::ReferenceAa => return None,
    };
    if pieces < FALLBACK_MIN_PIECES || (pieces as u64) * per_piece <= pixels {
        return None;
    }
    let count = if predicted {
        format!("about {pieces} leaf pieces (predicted)")
    } else {
        format!("{pieces} leaf pieces")
    };
    Some(format!(
        "{count} for {pixels} pixels, more than one per {per_piece}: segmenting would cost more than tracing, \
         so every pixel is traced as in {} mode",
        mode.ground_truth().name()
    ))
}
