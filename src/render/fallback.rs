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
/// a mode-specific share of the pixels. Measured on lavapipe (Mesa 25.0) as whole `render`
/// processes, segmented against the fallback (generated spheres of 1k-10k triangles beside a
/// mirror, 1024x1024 and 512x512, medians of 4; docs/meshes.md): `exact`, whose fallback takes its
/// first level from projected faces, took 1.15-1.34x the fallback's time at 44-81 pixels per
/// piece and 0.77-1.01x at 115-388 at 1024², and crossed near 45-60 at 512², so it traces from one
/// piece per 100 pixels; `flat` crossed below 44 at 1024² and near 25 at 512², so `flat` and
/// `interp` trace from one piece per 40. `exact-aa`, whose fallback's samples take their first
/// level from projected faces too, crossed at 44-56 pixels per piece at 1024² and 22-41 at 512²,
/// so it traces from one piece per 40.
pub fn trace_fallback(mode: Mode, pieces: usize, pixels: u64, predicted: bool) -> Option<String> {
    let per_piece: u64 = match mode {
        Mode::Exact => 100,
        Mode::ExactAa | Mode::Flat | Mode::Interp => 40,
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
