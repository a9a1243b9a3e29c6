//! Tiles: an image is rendered as a grid of rectangles, each one round of the mode's passes, so
//! that no per-pixel buffer outgrows the device's limit per buffer and memory stays bounded
//! whatever the image size. The segmentation is the whole image's (it does not depend on the
//! size), and pixel centres are the whole image's f32 centres: a tile's pixels are bit for bit
//! those of an untiled render. Passes that compare a pixel with its neighbours (`exact-aa`'s edge
//! test, `regions`' boundary shading) render their tile with a pixel of halo.

use std::ops::Range;

/// Widest and tallest image any mode renders: the span passes pack a row (and a column chunk)
/// into 16 bits of a job.
pub const MAX_SIDE: u32 = 65536;

/// Pixels of a tile when the size is not forced: 4 Mi (a 2048 x 2048 image is one tile); larger
/// images are cut into bands of the full width (at most `MAX_TILE_WIDTH` wide) of about this many
/// pixels, so that the host keeps one band of the output at a time.
pub const TILE_PIXELS: u64 = 1 << 22;

/// Widest default tile: wider images are cut into columns too.
pub const MAX_TILE_WIDTH: u32 = 8192;

/// A rectangle of an image's pixels: columns `x..x + width`, rows `y..y + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Tile {
    /// First column.
    pub x: u32,
    /// First row.
    pub y: u32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl Tile {
    /// The whole of a `width` x `height` image.
    pub fn whole(width: u32, height: u32) -> Tile {
        Tile { x: 0, y: 0, width, height }
    }

    /// Its pixel count.
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// Its columns.
    pub fn columns(&self) -> Range<u32> {
        self.x..self.x + self.width
    }

    /// Its rows.
    pub fn rows(&self) -> Range<u32> {
        self.y..self.y + self.height
    }

    /// The tile grown by `by` pixels on every side, but not beyond a `width` x `height` image.
    pub fn grown(&self, by: u32, width: u32, height: u32) -> Tile {
        let (x, y) = (self.x.saturating_sub(by), self.y.saturating_sub(by));
        let x1 = (self.x + self.width + by).min(width);
        let y1 = (self.y + self.height + by).min(height);
        Tile { x, y, width: x1 - x, height: y1 - y }
    }

    /// The values of `inner` (a rectangle within this tile) out of this tile's row-major
    /// `data`, `per` values a pixel.
    pub fn crop<T: Copy>(&self, inner: &Tile, data: &[T], per: usize) -> Vec<T> {
        if inner == self {
            return data[..self.pixels() as usize * per].to_vec();
        }
        let (dx, dy) = ((inner.x - self.x) as usize, (inner.y - self.y) as usize);
        let (w, iw) = (self.width as usize, inner.width as usize);
        let mut out = Vec::with_capacity(inner.pixels() as usize * per);
        for row in 0..inner.height as usize {
            let start = ((dy + row) * w + dx) * per;
            out.extend_from_slice(&data[start..start + iw * per]);
        }
        out
    }
    /// Copies this tile's row-major `part` (`per` values a pixel) into `whole`, the row-major
    /// values of rows `first_row..` of an image `width` pixels wide: the inverse of
    /// [`Tile::crop`].
    pub fn paste<T: Copy>(&self, part: &[T], whole: &mut [T], width: u32, first_row: u32, per: usize) {
        let (tw, w) = (self.width as usize * per, width as usize * per);
        for (row, src) in part.chunks_exact(tw).enumerate() {
            let at = ((self.y - first_row) as usize + row) * w + self.x as usize * per;
            whole[at..at + tw].copy_from_slice(src);
        }
    }
}

/// The tiles of a `width` x `height` image, `tile_w` x `tile_h` each (smaller at the right and
/// bottom edges), in row-major order: the tiles of one band of rows come one after another.
pub fn grid(width: u32, height: u32, size: (u32, u32)) -> Vec<Tile> {
    grid_rows(width, 0..height, size)
}

/// The tiles of rows `rows` of an image `width` pixels wide (a shard's band), cut as [`grid`]
/// cuts the whole image, from the band's first row.
pub fn grid_rows(width: u32, rows: Range<u32>, (tile_w, tile_h): (u32, u32)) -> Vec<Tile> {
    let height = rows.end.saturating_sub(rows.start);
    let (tw, th) = (tile_w.clamp(1, width.max(1)), tile_h.clamp(1, height.max(1)));
    let mut tiles = Vec::new();
    for y in rows.clone().step_by(th as usize) {
        for x in (0..width).step_by(tw as usize) {
            tiles.push(Tile { x, y, width: tw.min(width - x), height: th.min(rows.end - y) });
        }
    }
    tiles
}

/// The tile size for a `width` x `height` image when none is forced: the whole image if it has
/// at most `max_pixels` pixels and `max_rows` rows, else bands of the full width (or of
/// `MAX_TILE_WIDTH` columns) and as many rows as keep a tile, with its halo, within `max_pixels`
/// and `max_rows` (the device's dispatch limit: a pass dispatches a workgroup row per pixel row).
pub fn default_size(width: u32, height: u32, max_pixels: u64, max_rows: u32) -> (u32, u32) {
    if u64::from(width) * u64::from(height) <= max_pixels && height <= max_rows {
        return (width, height);
    }
    let w =
        if u64::from(width) * u64::from(height) <= max_pixels { width } else { width.min(MAX_TILE_WIDTH) };
    let rows = (max_pixels / u64::from(w + 2)).saturating_sub(2).max(1);
    let rows = rows.min(u64::from(max_rows.saturating_sub(2).max(1)));
    (w, rows.min(u64::from(height)) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_covers_every_pixel_once_in_bands() {
        let tiles = grid(100, 70, (37, 29));
        let mut hits = vec![0u32; 100 * 70];
        for t in &tiles {
            for y in t.rows() {
                for x in t.columns() {
                    hits[(y * 100 + x) as usize] += 1;
                }
            }
        }
        assert!(hits.iter().all(|&h| h == 1), "a pixel is covered other than once");
        assert_eq!(tiles.len(), 3 * 3);
        assert!(tiles.windows(2).all(|p| (p[0].y, p[0].x) < (p[1].y, p[1].x)), "not row-major: {tiles:?}");
    }

    #[test]
    fn a_grown_tile_stops_at_the_image_border_and_crops_back() {
        let t = Tile { x: 0, y: 10, width: 5, height: 4 };
        let g = t.grown(1, 8, 14);
        assert_eq!(g, Tile { x: 0, y: 9, width: 6, height: 5 });
        let data: Vec<u32> = (0..g.pixels() as u32).collect();
        let c = g.crop(&t, &data, 1);
        assert_eq!(c.len(), 20);
        assert_eq!(&c[..5], &[6, 7, 8, 9, 10], "the first row of the core is the grown tile's second");
        let mut back = vec![u32::MAX; g.pixels() as usize];
        t.paste(&c, &mut back, g.width, g.y, 1);
        let kept: Vec<u32> = back.iter().copied().filter(|&v| v != u32::MAX).collect();
        assert_eq!(kept, c, "paste puts back what crop took");
        assert_eq!(back[6], 6, "at the same place");
    }

    #[test]
    fn default_tiles_keep_small_images_whole_and_bound_large_ones() {
        assert_eq!(default_size(2048, 2048, TILE_PIXELS, 65535), (2048, 2048));
        let (w, h) = default_size(16384, 16384, TILE_PIXELS, 65535);
        assert_eq!(w, MAX_TILE_WIDTH);
        assert!(u64::from(w + 2) * u64::from(h + 2) <= TILE_PIXELS, "{w}x{h} with its halo");
        assert_eq!(default_size(65536, 3, 1000, 65535), (8192, 1));
        // A tall image within the pixel budget but past the dispatch limit's rows: bands of
        // the full width, each (with its halo) within the rows the device can dispatch.
        assert_eq!(default_size(16, 65536, TILE_PIXELS, 65535), (16, 65533));
    }
}
