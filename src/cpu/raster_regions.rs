//! CPU twin of `shaders/raster_regions.comp`: the same span search over the same jobs, with the
//! same side function, so the GPU ID buffer can be checked bit for bit.

use crate::geometry::{side, CutLine};
use crate::render::spans::span_jobs;
use crate::render::tile::Tile;
use crate::segment::tables::GpuTables;
use crate::segment::window::SPAN_WINDOW;

/// Leaf id per pixel (row-major from the top) and the number of writes each pixel received.
pub fn raster_regions(t: &GpuTables, width: u32, height: u32) -> (Vec<u32>, Vec<u32>) {
    let n = width as usize * height as usize;
    let mut ids = vec![u32::MAX; n];
    let mut writes = vec![0u32; n];
    let inv_w = 1.0f32 / width as f32;
    let inv_h = 1.0f32 / height as f32;
    let w = width as i32;
    let pixel_x = |i: i32| (2 * i + 1 - w) as f32 * inv_w;
    for [p, row] in span_jobs(&t.pieces, (width, height), &Tile::whole(width, height)) {
        let piece = &t.pieces[p as usize];
        let y = (height as i32 - (2 * row as i32 + 1)) as f32 * inv_h;
        let (fw, win) = (w as f32, SPAN_WINDOW as f32);
        let mut lo = ((((piece.bbox[0] + 1.0) * 0.5 * fw - 0.5).floor() as i32 - 1)
            .max(((piece.bbox[0] - win + 1.0) * 0.5 * fw - 0.5).ceil() as i32))
        .clamp(0, w);
        let mut hi = ((((piece.bbox[2] + 1.0) * 0.5 * fw - 0.5).ceil() as i32 + 2)
            .min(((piece.bbox[2] + win + 1.0) * 0.5 * fw - 0.5).floor() as i32 + 1))
        .clamp(0, w);
        let first = piece.first_constraint as usize;
        for &c in &t.constraints[first..first + piece.constraint_count as usize] {
            if lo >= hi {
                break;
            }
            let gl = t.lines[(c >> 1) as usize];
            let l = CutLine { a: gl.a, b: gl.b, c: gl.c };
            let s = c & 1 != 0;
            if l.a == 0.0 {
                if side(&l, pixel_x(lo), y) != s {
                    hi = lo;
                }
                continue;
            }
            let suffix = (l.a > 0.0) == s;
            let (mut a, mut b) = (lo, hi);
            while a < b {
                let m = (a + b) >> 1;
                if (side(&l, pixel_x(m), y) == s) == suffix {
                    b = m;
                } else {
                    a = m + 1;
                }
            }
            if suffix {
                lo = a;
            } else {
                hi = a;
            }
        }
        let base = row as usize * width as usize;
        for i in lo..hi {
            ids[base + i as usize] = piece.leaf;
            writes[base + i as usize] += 1;
        }
    }
    (ids, writes)
}
