//! The occluder grid: the screen cells a piece's lists are made per, and how a piece's cells
//! are packed in [`OccluderLists::pieces`](super::OccluderLists::pieces).

/// Cells per screen axis of the occluder grid. Each piece gets its lists per grid cell it covers:
/// the beams from a cell-sized part of a piece are narrow, so most lists are empty or short.
/// The grid is in NDC, so the lists do not depend on the image size.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::GRID;

/// Finest grid of a piece's cells: `GRID << MAX_GRID_SHIFT` per axis. A cell whose list would be
/// too long (its pixels walk the BVH: behind a fine mesh's silhouette, where shadow rays pass
/// near many small faces) is split into four of the next finer grid, each with its own list, a
/// shorter one; the piece's other cells keep their lists in each of their quarters.
pub const MAX_GRID_SHIFT: u32 = 2;

/// Bits of an [`OccluderLists::pieces`](super::OccluderLists::pieces) entry's last word that hold the stride (the top byte
/// holds the grid shift).
const STRIDE_BITS: u32 = 0x00ff_ffff;

/// An entry of [`OccluderLists::pieces`](super::OccluderLists::pieces), unpacked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PieceCells {
    /// Index of its first pair.
    pub first: u32,
    /// Its first cell's column.
    pub x0: u32,
    /// Its first cell's row.
    pub y0: u32,
    /// Its cells per row.
    pub across: u32,
    /// Its rows of cells.
    pub down: u32,
    /// Pairs per cell: path length x light count.
    pub stride: u32,
    /// Cells per screen axis of its grid: `GRID << shift`.
    pub grid: u32,
}

impl PieceCells {
    /// The entry `e` unpacked.
    pub fn of(e: [u32; 4]) -> PieceCells {
        PieceCells {
            first: e[0],
            x0: e[1] & 0xffff,
            y0: e[1] >> 16,
            across: e[2] & 0xffff,
            down: e[2] >> 16,
            stride: e[3] & STRIDE_BITS,
            grid: GRID << (e[3] >> 24),
        }
    }

    /// Its grid's shift from [`GRID`].
    pub fn shift(&self) -> u32 {
        (self.grid / GRID).trailing_zeros()
    }

    /// The packed entry.
    pub(super) fn entry(&self) -> [u32; 4] {
        [
            self.first,
            self.x0 | (self.y0 << 16),
            self.across | (self.down << 16),
            self.stride | (self.shift() << 24),
        ]
    }

    /// How many cells it covers.
    pub fn cells(&self) -> u32 {
        self.across * self.down
    }

    /// Column and row of its `i`-th cell (row by row from `(x0, y0)`).
    pub fn cell(&self, i: u32) -> (u32, u32) {
        (self.x0 + i % self.across, self.y0 + i / self.across)
    }

    /// Index of the first pair of cell `(cx, cy)` of its grid, if it covers that cell.
    pub fn pairs_of(&self, cx: u32, cy: u32) -> Option<usize> {
        let (dx, dy) = (cx.checked_sub(self.x0)?, cy.checked_sub(self.y0)?);
        (dx < self.across && dy < self.down)
            .then(|| self.first as usize + ((dy * self.across + dx) * self.stride) as usize)
    }
}

/// Slack (NDC) around a cell: the GPU's `f32` cell index may round across a cell's edge.
pub(super) const CELL_SLACK: f64 = 1e-5;

/// Growth (NDC) of a piece's polygon: a pixel can be given to a piece up to about 1e-6 outside it
/// (see `segment::window::BBOX_MARGIN`).
pub(super) const PIECE_SLACK: f64 = 2e-6;

/// The cell of NDC coordinate `x` in a grid of `grid` cells per axis (as the shader computes it).
pub fn cell_of(x: f64, grid: u32) -> u32 {
    ((x + 1.0) * 0.5 * f64::from(grid)).floor().clamp(0.0, f64::from(grid - 1)) as u32
}

/// NDC range of cell `c` of a grid of `grid` cells, with slack; the outer cells reach past the
/// screen edge.
pub(super) fn cell_range(c: u32, grid: u32) -> (f64, f64) {
    let lo = if c == 0 { -2.0 } else { f64::from(c) * 2.0 / f64::from(grid) - 1.0 };
    let hi = if c + 1 == grid { 2.0 } else { f64::from(c + 1) * 2.0 / f64::from(grid) - 1.0 };
    (lo - CELL_SLACK, hi + CELL_SLACK)
}
