//! The span window: how far beyond a piece's box a span pass looks for its pixels, and so which
//! cuts of its path a piece must list (the others hold wherever a pass looks).

use crate::geometry::CutLine;
use glam::DVec2;

/// Widening of the uploaded piece boxes in NDC. The `f64` polygon follows the exact `f32` lines,
/// but `side` evaluates `a*x + b*y + c` with three `f32` roundings, an error below
/// `3 * 2^-24 * (|a x| + |b y| + |c|)`, about 6e-7 for points of the screen and lines within
/// `FAR_LINE` of it in practice (|c| <= 1.5 for lines through the screen), so a point can be in a
/// piece by `side` while up to that far outside its polygon.
pub const BBOX_MARGIN: f64 = 1e-6;

/// How far (NDC) beyond its uploaded box a span pass looks for a piece's pixels: at most a pixel
/// and a half, and never more than this (`SPAN_WINDOW` in `shaders/include/spans.glsl`). A piece
/// lists only the cuts that cross its box widened by twice this ([`keeps_constraint`]); the
/// others hold on the whole window, so dropping them changes no pixel. On a mesh a piece lies
/// ~90 cuts deep in the BSP but only a handful pass near it: the tables shrink tenfold and every
/// span pass tests that many fewer lines per row.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::SPAN_WINDOW;

/// Whether the cut `(l, s)` must stay in the constraint list of a piece with box `bbox`: `false`
/// when every point of the box widened by `2 * SPAN_WINDOW` is on side `s` of `l` by more than
/// `side`'s `f32` rounding error, so that `side` says `s` everywhere a span pass looks.
pub fn keeps_constraint(l: &CutLine, s: bool, bbox: &(DVec2, DVec2)) -> bool {
    KeepTest::new(bbox).keeps(l, s)
}

/// [`keeps_constraint`] for one box and many cuts: the box's part of the test computed once.
#[derive(Clone, Copy, Debug)]
pub struct KeepTest {
    /// Centre of the widened box.
    centre: DVec2,
    /// Its half extent.
    half: DVec2,
    /// Largest |x| and |y| on it.
    reach: DVec2,
}

impl KeepTest {
    /// The test for pieces with box `bbox`.
    pub fn new(bbox: &(DVec2, DVec2)) -> KeepTest {
        let w = 2.0 * SPAN_WINDOW + BBOX_MARGIN;
        let (lo, hi) = (bbox.0 - DVec2::splat(w), bbox.1 + DVec2::splat(w));
        KeepTest {
            centre: (lo + hi) * 0.5,
            half: (hi - lo) * 0.5,
            reach: DVec2::new(lo.x.abs().max(hi.x.abs()), lo.y.abs().max(hi.y.abs())),
        }
    }

    /// Whether the cut `(l, s)` must stay in the list (see [`keeps_constraint`]).
    pub fn keeps(&self, l: &CutLine, s: bool) -> bool {
        let (a, b, c) = (l.a as f64, l.b as f64, l.c as f64);
        // On the box the line's value lies within `reach` of its value at the centre.
        let v = a * self.centre.x + b * self.centre.y + c;
        let reach = a.abs() * self.half.x + b.abs() * self.half.y;
        // Three f32 roundings of terms bounded on the box: a generous multiple of 2^-24 of their sum.
        let scale = a.abs() * self.reach.x + b.abs() * self.reach.y + c.abs();
        let err = 1e-6 * scale;
        let clear = if s { v - reach > err } else { v + reach < -err };
        !(clear && err.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cut_is_dropped_only_where_it_holds_on_the_whole_window() {
        let bbox = (DVec2::new(0.1, 0.1), DVec2::new(0.2, 0.2));
        let x = |c: f32| CutLine { a: 1.0, b: 0.0, c: -c };
        // The piece lies on the `true` side of x = 0.05 (by 0.05, beyond twice the window).
        assert!(!keeps_constraint(&x(0.05), true, &bbox));
        // Within twice the window of the box: kept, on either side.
        let near = (0.1 - 1.5 * SPAN_WINDOW) as f32;
        assert!(keeps_constraint(&x(near), true, &bbox));
        // A line through the box, and the wrong side of a far line, are always kept.
        assert!(keeps_constraint(&x(0.15), true, &bbox));
        assert!(keeps_constraint(&x(0.05), false, &bbox));
        assert!(keeps_constraint(&CutLine { a: f32::NAN, b: 0.0, c: 0.0 }, true, &bbox));
    }
}
