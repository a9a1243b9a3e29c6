//! What a tiled render hands out per tile, and how tiles add up: into a whole image in memory
//! ([`Output::place`]), and into one set of ray counts and pass times (`Shaded::add`).

use super::stats::RenderStats;
use super::tile::Tile;
use super::{FrameContext, Shaded};
use crate::gpu::PassTiming;

/// A finished image.
pub struct Output {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear colour per pixel (reference and flat).
    pub colors: Vec<[f32; 4]>,
    /// 8-bit sRGB RGBA per pixel as the GPU wrote it (flat and regions; exact and interp with
    /// `RenderOptions::rgba8`), else empty.
    pub rgba8: Vec<u8>,
    /// Path hash per pixel (reference) or leaf slot per pixel (segmented modes).
    pub ids: Vec<u32>,
    /// Writes per pixel of the span pass, with `RasterOptions::check_coverage`.
    pub coverage: Option<Vec<u32>>,
    /// Statistics.
    pub stats: RenderStats,
}

/// One finished tile of a render: the pixels of `tile`, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct TileImage {
    /// Where the pixels are in the image.
    pub tile: Tile,
    /// Its place among the render's tiles (row-major), from 0.
    pub index: usize,
    /// The render's number of tiles.
    pub count: usize,
    /// Linear RGBA per pixel (empty for `regions`).
    pub colors: Vec<[f32; 4]>,
    /// 8-bit sRGB RGBA per pixel as the GPU wrote it (flat and regions; exact and interp with
    /// `RenderOptions::rgba8`), else empty.
    pub rgba8: Vec<u8>,
    /// Path hash (reference modes) or leaf slot (segmented modes) per pixel.
    pub ids: Vec<u32>,
    /// Writes per pixel of the span pass, when the coverage check was asked for.
    pub coverage: Option<Vec<u32>>,
}

impl TileImage {
    /// The output pixels (`ctx.core`) of what the passes made of `ctx.tile`, taken out of
    /// `shaded` (moved, not copied, when the tile has no halo).
    pub(crate) fn cut(ctx: &FrameContext<'_>, index: usize, count: usize, shaded: &mut Shaded) -> TileImage {
        let (tile, core) = (&ctx.tile, &ctx.core);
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
        TileImage {
            tile: *core,
            index,
            count,
            colors: take(&mut shaded.colors, 1, n, tile, core),
            rgba8: take(&mut shaded.rgba8, 4, n, tile, core),
            ids: take(&mut shaded.ids, 1, n, tile, core),
            coverage: shaded.coverage.as_mut().map(|c| take(c, 1, n, tile, core)),
        }
    }
}

impl Output {
    /// An image of no pixels yet, with blank statistics, to [`place`](Self::place) tiles in.
    pub fn blank(width: u32, height: u32) -> Output {
        Output {
            width,
            height,
            colors: Vec::new(),
            rgba8: Vec::new(),
            ids: Vec::new(),
            coverage: None,
            stats: Default::default(),
        }
    }

    /// Puts `t`'s pixels into place (a buffer the tile carries is allocated for the whole image
    /// on the first tile that has it; a tile that is the whole image is moved in).
    pub fn place(&mut self, t: TileImage) {
        if t.tile == Tile::whole(self.width, self.height) {
            (self.colors, self.rgba8, self.ids, self.coverage) = (t.colors, t.rgba8, t.ids, t.coverage);
            return;
        }
        let (w, pixels) = (self.width, self.width as usize * self.height as usize);
        fn put<T: Copy + Default>(whole: &mut Vec<T>, part: &[T], per: usize, w: u32, n: usize, t: &Tile) {
            if part.is_empty() {
                return;
            }
            whole.resize(n * per, T::default());
            t.paste(part, whole, w, 0, per);
        }
        put(&mut self.colors, &t.colors, 1, w, pixels, &t.tile);
        put(&mut self.rgba8, &t.rgba8, 4, w, pixels, &t.tile);
        put(&mut self.ids, &t.ids, 1, w, pixels, &t.tile);
        if let Some(c) = &t.coverage {
            put(self.coverage.get_or_insert_with(Vec::new), c, 1, w, pixels, &t.tile);
        }
    }
}

impl Shaded {
    /// Adds `other`'s rays and pass times to these (passes of one name summed into one).
    pub(crate) fn add(&mut self, other: Shaded) {
        self.rays += other.rays;
        self.traced += other.traced;
        for p in other.passes {
            match self.passes.iter_mut().find(|q| q.name == p.name) {
                Some(q) => q.ms += p.ms,
                None => self.passes.push(PassTiming { name: p.name, ms: p.ms }),
            }
        }
    }
}
