//! The per-pixel buffers of a render in one type, [`Pixels`]: what a mode's passes make
//! (`Shaded`), what a tile hands out (`TileImage`) and the finished image (`Output`) each carry
//! one, and a tile's part moves into the whole image by [`Pixels::place`].

use super::tile::Tile;

/// Per-pixel buffers, row-major from the top of their tile or image. A buffer the mode does not
/// make is empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pixels {
    /// Linear RGBA per pixel (empty for `regions`, and where only `rgba8` was asked for).
    pub colors: Vec<[f32; 4]>,
    /// 8-bit sRGB RGBA per pixel as the GPU wrote it (flat and regions; exact and interp with
    /// `RenderOptions::rgba8`), else empty.
    pub rgba8: Vec<u8>,
    /// Per pixel: the path hash (reference modes) or the leaf slot (segmented modes).
    pub ids: Vec<u32>,
    /// Writes per pixel of the span pass, when the coverage check was asked for.
    pub coverage: Option<Vec<u32>>,
}

impl Pixels {
    /// The pixels of `core` out of these pixels of `tile` (which holds `core`), taken out:
    /// moved, not copied, when the two are the same.
    pub(crate) fn take_core(&mut self, tile: &Tile, core: &Tile) -> Pixels {
        let n = tile.pixels() as usize;
        fn take<T: Copy>(v: &mut Vec<T>, per: usize, n: usize, tile: &Tile, core: &Tile) -> Vec<T> {
            if v.len() < n * per || v.is_empty() {
                return Vec::new();
            }
            let mut v = std::mem::take(v);
            if tile == core {
                v.truncate(n * per);
                v
            } else {
                tile.crop(core, &v, per)
            }
        }
        Pixels {
            colors: take(&mut self.colors, 1, n, tile, core),
            rgba8: take(&mut self.rgba8, 4, n, tile, core),
            ids: take(&mut self.ids, 1, n, tile, core),
            coverage: self.coverage.as_mut().map(|c| take(c, 1, n, tile, core)),
        }
    }

    /// Puts `part`, the pixels of `at`, into place in these pixels of a `width` x `height` image
    /// (a buffer the part carries is allocated for the whole image on the first part that has
    /// it; a part that is the whole image is moved in).
    pub(crate) fn place(&mut self, part: Pixels, at: &Tile, width: u32, height: u32) {
        if *at == Tile::whole(width, height) {
            *self = part;
            return;
        }
        let pixels = width as usize * height as usize;
        fn put<T: Copy + Default>(whole: &mut Vec<T>, part: &[T], per: usize, w: u32, n: usize, t: &Tile) {
            if part.is_empty() {
                return;
            }
            whole.resize(n * per, T::default());
            t.paste(part, whole, w, 0, per);
        }
        put(&mut self.colors, &part.colors, 1, width, pixels, at);
        put(&mut self.rgba8, &part.rgba8, 4, width, pixels, at);
        put(&mut self.ids, &part.ids, 1, width, pixels, at);
        if let Some(c) = &part.coverage {
            put(self.coverage.get_or_insert_with(Vec::new), c, 1, width, pixels, at);
        }
    }
}
