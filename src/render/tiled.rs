//! What a tiled render hands out per tile, and how tiles add up: into a whole image in memory
//! ([`Output::place`]), and into one set of ray counts and pass times (`Shaded::add`).

use super::pixels::Pixels;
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
    /// Its pixels.
    pub pixels: Pixels,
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
    /// Its pixels.
    pub pixels: Pixels,
}

impl TileImage {
    /// The output pixels (`ctx.core`) of what the passes made of `ctx.tile`, taken out of
    /// `shaded` (moved, not copied, when the tile has no halo).
    pub(crate) fn cut(ctx: &FrameContext<'_>, index: usize, count: usize, shaded: &mut Shaded) -> TileImage {
        TileImage { tile: ctx.core, index, count, pixels: shaded.pixels.take_core(&ctx.tile, &ctx.core) }
    }
}

impl Output {
    /// An image of no pixels yet, with blank statistics, to [`place`](Self::place) tiles in.
    pub fn blank(width: u32, height: u32) -> Output {
        Output { width, height, pixels: Pixels::default(), stats: Default::default() }
    }

    /// Puts `t`'s pixels into place (a buffer the tile carries is allocated for the whole image
    /// on the first tile that has it; a tile that is the whole image is moved in).
    pub fn place(&mut self, t: TileImage) {
        self.pixels.place(t.pixels, &t.tile, self.width, self.height);
    }
}

impl Shaded {
    /// Adds `other`'s rays and pass times to these (passes of one name summed into one).
    pub(crate) fn add(&mut self, other: Shaded) {
        self.rays += other.rays;
        self.traced += other.traced;
        self.sample_bands = self.sample_bands.max(other.sample_bands);
        for p in other.passes {
            match self.passes.iter_mut().find(|q| q.name == p.name) {
                Some(q) => q.ms += p.ms,
                None => self.passes.push(PassTiming { name: p.name, ms: p.ms }),
            }
        }
    }
}
