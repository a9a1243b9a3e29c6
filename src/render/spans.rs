//! The (piece, row) jobs of the span raster pass, computed on the CPU per image size.

use crate::segment::tables::GpuPiece;

/// One job per pixel row that each piece's bounding box can touch, plus a row of margin on either
/// side (the span pass's exact side tests drop rows the piece does not really cover).
pub fn span_jobs(pieces: &[GpuPiece], height: u32) -> Vec<[u32; 2]> {
    let h = f64::from(height);
    let mut jobs = Vec::new();
    for (p, piece) in pieces.iter().enumerate() {
        // Row j has its centre at y = 1 - (2j + 1) / h, so y in [y0, y1] means
        // j in [(1 - y1) h / 2 - 1/2, (1 - y0) h / 2 - 1/2].
        let (y0, y1) = (f64::from(piece.bbox[1]), f64::from(piece.bbox[3]));
        let first = ((1.0 - y1) * h * 0.5 - 0.5).floor() - 1.0;
        let last = ((1.0 - y0) * h * 0.5 - 0.5).ceil() + 1.0;
        let first = first.clamp(0.0, h - 1.0) as u32;
        let last = last.clamp(0.0, h - 1.0) as u32;
        jobs.extend((first..=last).map(|row| [p as u32, row]));
    }
    jobs
}
