//! The (piece, row) jobs of the span raster pass, computed on the CPU per image size and tile.

use super::tile::Tile;
use crate::segment::tables::GpuPiece;
use crate::segment::window::SPAN_WINDOW;

/// One job per pixel row of `tile` that each piece's bounding box can touch, plus a row of margin
/// on either side (but not past `SPAN_WINDOW`) (the span pass's exact side tests drop rows the
/// piece does not really cover); none for a piece whose box misses the tile's columns.
pub fn span_jobs(pieces: &[GpuPiece], (width, height): (u32, u32), tile: &Tile) -> Vec<[u32; 2]> {
    span_jobs_of(pieces, 0..pieces.len() as u32, (width, height), tile)
}

/// The columns `[first, last]` of a `width`-pixel row that `piece`'s box meets, with a pixel of
/// margin (possibly outside the image).
pub fn piece_columns(piece: &GpuPiece, width: u32) -> (i64, i64) {
    let w = f64::from(width);
    // Column i has its centre at x = (2i + 1) / w - 1.
    let (x0, x1) = (f64::from(piece.bbox[0]), f64::from(piece.bbox[2]));
    let first = ((x0 + 1.0) * w * 0.5 - 0.5).floor() - 1.0;
    let last = ((x1 + 1.0) * w * 0.5 - 0.5).ceil() + 1.0;
    (first as i64, last as i64)
}

/// [`span_jobs`] for the pieces `which` only.
pub fn span_jobs_of(
    pieces: &[GpuPiece],
    which: impl IntoIterator<Item = u32>,
    (width, height): (u32, u32),
    tile: &Tile,
) -> Vec<[u32; 2]> {
    let h = f64::from(height);
    let (rows, columns) = (tile.rows(), tile.columns());
    let whole = *tile == Tile::whole(width, height);
    let mut jobs = Vec::new();
    for p in which {
        let piece = &pieces[p as usize];
        if !whole {
            let (first, last) = piece_columns(piece, width);
            if last < i64::from(columns.start) || first >= i64::from(columns.end) {
                continue;
            }
        }
        // Row j has its centre at y = 1 - (2j + 1) / h, so y in [y0, y1] means
        // j in [(1 - y1) h / 2 - 1/2, (1 - y0) h / 2 - 1/2].
        let (y0, y1) = (f64::from(piece.bbox[1]), f64::from(piece.bbox[3]));
        // No further than SPAN_WINDOW beyond the box (a piece lists only the cuts near it).
        let w = SPAN_WINDOW;
        let first = (((1.0 - y1) * h * 0.5 - 0.5).floor() - 1.0).max(((1.0 - y1 - w) * h * 0.5 - 0.5).ceil());
        let last = (((1.0 - y0) * h * 0.5 - 0.5).ceil() + 1.0).min(((1.0 - y0 + w) * h * 0.5 - 0.5).floor());
        if whole {
            // As before tiles: a piece beyond the image still gets its clamped row (no pixel).
            let first = first.clamp(0.0, h - 1.0) as u32;
            let last = last.clamp(0.0, h - 1.0) as u32;
            jobs.extend((first..=last).map(|row| [p, row]));
        } else {
            let first = (first.max(0.0) as u32).max(rows.start);
            let last = last.min(f64::from(rows.end) - 1.0);
            if last >= 0.0 {
                jobs.extend((first..=last as u32).map(|row| [p, row]));
            }
        }
    }
    jobs
}

/// Invocations per row of a span dispatch: jobs are laid out in rows of this many, so that
/// millions of jobs stay within the device's workgroup-count limit.
pub const JOBS_PER_ROW: u32 = 64 * 1024;

/// Push constants of the span passes (`width, height, 1/width, 1/height, job_count,
/// jobs_per_row`, then the tile: `x, y, columns, rows`): the reciprocals rounded on the CPU, as
/// `geometry::pixel_centre_f32` does.
pub fn span_push(width: u32, height: u32, tile: &Tile, job_count: u32) -> [u32; 10] {
    [
        width,
        height,
        (1.0f32 / width as f32).to_bits(),
        (1.0f32 / height as f32).to_bits(),
        job_count,
        JOBS_PER_ROW,
        tile.x,
        tile.y,
        tile.width,
        tile.height,
    ]
}

/// Dispatch size (invocations) for `job_count` span jobs.
pub fn span_threads(job_count: u32) -> [u32; 3] {
    [job_count.min(JOBS_PER_ROW), job_count.div_ceil(JOBS_PER_ROW).max(1), 1]
}
