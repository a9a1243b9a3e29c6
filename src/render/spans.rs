//! The (piece, row) jobs of the span raster pass, computed on the CPU per image size.

use crate::segment::tables::{GpuPiece, SPAN_WINDOW};

/// One job per pixel row that each piece's bounding box can touch, plus a row of margin on either
/// side (but not past `SPAN_WINDOW`) (the span pass's exact side tests drop rows the piece does not really cover).
pub fn span_jobs(pieces: &[GpuPiece], height: u32) -> Vec<[u32; 2]> {
    span_jobs_of(pieces, 0..pieces.len() as u32, height)
}

/// [`span_jobs`] for the pieces `which` only.
pub fn span_jobs_of(pieces: &[GpuPiece], which: impl IntoIterator<Item = u32>, height: u32) -> Vec<[u32; 2]> {
    let h = f64::from(height);
    let mut jobs = Vec::new();
    for p in which {
        let piece = &pieces[p as usize];
        // Row j has its centre at y = 1 - (2j + 1) / h, so y in [y0, y1] means
        // j in [(1 - y1) h / 2 - 1/2, (1 - y0) h / 2 - 1/2].
        let (y0, y1) = (f64::from(piece.bbox[1]), f64::from(piece.bbox[3]));
        // No further than SPAN_WINDOW beyond the box (a piece lists only the cuts near it).
        let w = SPAN_WINDOW;
        let first = (((1.0 - y1) * h * 0.5 - 0.5).floor() - 1.0).max(((1.0 - y1 - w) * h * 0.5 - 0.5).ceil());
        let last = (((1.0 - y0) * h * 0.5 - 0.5).ceil() + 1.0).min(((1.0 - y0 + w) * h * 0.5 - 0.5).floor());
        let first = first.clamp(0.0, h - 1.0) as u32;
        let last = last.clamp(0.0, h - 1.0) as u32;
        jobs.extend((first..=last).map(|row| [p, row]));
    }
    jobs
}

/// Invocations per row of a span dispatch: jobs are laid out in rows of this many, so that
/// millions of jobs stay within the device's workgroup-count limit.
pub const JOBS_PER_ROW: u32 = 64 * 1024;

/// Push constants of the span passes (`width, height, 1/width, 1/height, job_count,
/// jobs_per_row`): the reciprocals rounded on the CPU, as `geometry::pixel_centre_f32` does.
pub fn span_push(width: u32, height: u32, job_count: u32) -> [u32; 6] {
    [
        width,
        height,
        (1.0f32 / width as f32).to_bits(),
        (1.0f32 / height as f32).to_bits(),
        job_count,
        JOBS_PER_ROW,
    ]
}

/// Dispatch size (invocations) for `job_count` span jobs.
pub fn span_threads(job_count: u32) -> [u32; 3] {
    [job_count.min(JOBS_PER_ROW), job_count.div_ceil(JOBS_PER_ROW).max(1), 1]
}
