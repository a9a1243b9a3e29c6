//! 2D cut lines and the one side function that decides which piece a point belongs to.
//!
//! Every cut of the segmentation is a line `a*x + b*y + c = 0` in NDC with `f32` coefficients,
//! stored once in a [`LineTable`]. Membership is decided by [`side`] alone, on the CPU here and in
//! GLSL (`precise`) on the GPU, by the same expression on the same `f32` values, so that the two
//! agree bit for bit (docs/architecture.md §4):
//!
//! * `side(l, x, y)` is `((l.a * x) + (l.b * y)) + l.c >= 0.0` in `f32`, in exactly that order.
//!   Rust never contracts `a * x + b` into a fused multiply-add (LLVM only does so under fast-math
//!   flags, which rustc does not set), and the GLSL twin marks the result `precise`, which forbids
//!   the contraction there. Each of the three operations is then a correctly rounded IEEE
//!   operation on both sides.
//! * Ties (`== 0`, including `-0.0`) go to the `true` side.
//! * No division: pixel centres come from [`pixel_centre_f32`], which needs only int→float
//!   conversions and one multiply by a reciprocal that the CPU computes once and hands over.
//!
//! Lines are built in `f64` and rounded to `f32` once ([`screen_line`]); the `f64` piece polygons are
//! clipped by the `f32` line promoted to `f64` ([`CutLine::eval_f64`]), so the polygons are the
//! regions the `f32` side function defines, up to `f64` rounding.

use glam::{DVec2, DVec3};
use rustc_hash::FxHashMap as HashMap;

/// A cut line `a*x + b*y + c = 0` in NDC; `(a, b)` has unit length up to `f32` rounding, so the
/// value `a*x + b*y + c` is the signed distance from the line in NDC units.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable, serde::Serialize)]
pub struct CutLine {
    /// Coefficient of x.
    pub a: f32,
    /// Coefficient of y.
    pub b: f32,
    /// Constant term.
    pub c: f32,
}

/// Which side of `l` the point `(x, y)` is on: `((a*x) + (b*y)) + c >= 0` in `f32`, ties to `true`.
///
/// This is the single membership test of the segmentation; `shaders/include/cut.glsl` evaluates the
/// identical expression with `precise`. Do not rewrite it (no `mul_add`, no reordering).
#[inline]
pub fn side(l: &CutLine, x: f32, y: f32) -> bool {
    l.a * x + l.b * y + l.c >= 0.0
}

/// NDC centre of pixel `(i, j)` of a `w` x `h` image in `f32`, bit-identical on CPU and GPU.
///
/// `x = ((2i + 1) - w) * (1 / w)` and `y = (h - (2j + 1)) * (1 / h)`: the integer differences are
/// exact, each conversion to `f32` is correctly rounded, the reciprocal is one correctly rounded `f32`
/// division done on the CPU (the GPU receives it as a push constant), and the product is one
/// correctly rounded multiply. Mathematically this is docs/architecture.md §2's `(i + 0.5) / w * 2 - 1`.
/// NDC of the centre of pixel (i, j) in a `w` x `h` image (docs/architecture.md §2).
pub fn pixel_ndc(i: u32, j: u32, w: u32, h: u32) -> DVec2 {
    DVec2::new((i as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (j as f64 + 0.5) / h as f64 * 2.0)
}

#[inline]
pub fn pixel_centre_f32(i: u32, j: u32, w: u32, h: u32) -> (f32, f32) {
    let x = ((2 * i as i64 + 1) - w as i64) as f32 * (1.0f32 / w as f32);
    let y = (h as i64 - (2 * j as i64 + 1)) as f32 * (1.0f32 / h as f32);
    (x, y)
}

impl CutLine {
    /// The `f32` coefficients promoted to `f64`, evaluated in `f64`: the clipping uses this so that
    /// polygons follow the `f32` line exactly (up to `f64` rounding of the evaluation).
    #[inline]
    pub fn eval_f64(&self, p: DVec2) -> f64 {
        self.a as f64 * p.x + self.b as f64 * p.y + self.c as f64
    }

    /// The line with the sides swapped (`-a, -b, -c`). Not used for stored cuts (a stored line has
    /// one orientation and pieces record the side), but handy in tests.
    pub fn flipped(&self) -> CutLine {
        CutLine { a: -self.a, b: -self.b, c: -self.c }
    }

    /// Bit pattern with `-0.0` folded into `+0.0`, the key of the dedup table.
    fn key(&self) -> [u32; 3] {
        let k = |v: f32| if v == 0.0 { 0u32 } else { v.to_bits() };
        [k(self.a), k(self.b), k(self.c)]
    }
}

/// What a plane through the eye looks like on the screen plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScreenLine {
    /// A proper line crossing (or passing near) the screen.
    Cut(CutLine),
    /// The plane meets the screen plane only far outside the screen (or not at all): the whole
    /// screen is on one side, `true` meaning the side where the plane function is `>= 0`.
    Constant(bool),
    /// The plane is undefined (zero or non-finite normal): the edge it came from is degenerate.
    Degenerate,
}

/// Lines farther than this from the NDC origin never cross the screen `[-1, 1]²` (nor any piece):
/// they are treated as [`ScreenLine::Constant`] instead of being rounded to `f32`.
pub const FAR_LINE: f64 = 1.0e4;

/// The screen trace of the plane through the eye with camera-space normal `n`: a screen point
/// `(x, y)` is the camera direction `(x * half_w, y * half_h, -1)`, so the plane function is
/// `n.x*half_w*x + n.y*half_h*y - n.z`. Normalised in `f64` to unit `(a, b)`, then rounded to `f32`.
///
/// Division-free classification: the line is [`ScreenLine::Constant`] when `|c| > FAR_LINE * |(a, b)|`.
pub fn screen_line(n: DVec3, half_w: f64, half_h: f64) -> ScreenLine {
    let a = n.x * half_w;
    let b = n.y * half_h;
    let c = -n.z;
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return ScreenLine::Degenerate;
    }
    // hypot avoids overflow and underflow of the squares for extreme scales.
    let len = a.hypot(b);
    if c.abs() > FAR_LINE * len || len == 0.0 {
        // Far away or at infinity; with c == 0 as well the normal is zero: no plane at all.
        if c == 0.0 {
            return ScreenLine::Degenerate;
        }
        return ScreenLine::Constant(c > 0.0);
    }
    let z = |v: f64| {
        let r = (v / len) as f32;
        if r == 0.0 {
            0.0
        } else {
            r
        }
    };
    ScreenLine::Cut(CutLine { a: z(a), b: z(b), c: z(c) })
}

/// The line through two NDC points, in `f64` from the endpoints in the order given, normalised and
/// rounded to `f32`; `true` is the left side of `p -> q`. `None` when the points coincide.
/// (The segmentation builds its lines from 3D edges with [`screen_line`]; this is for tests and tools.)
pub fn line_through(p: DVec2, q: DVec2) -> Option<CutLine> {
    let d = q - p;
    let len = d.x.hypot(d.y);
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    // Left of p -> q: cross(d, s - p) > 0  <=>  -d.y*x + d.x*y + (d.y*p.x - d.x*p.y) > 0.
    let (a, b, c) = (-d.y / len, d.x / len, (d.y * p.x - d.x * p.y) / len);
    Some(CutLine { a: a as f32, b: b as f32, c: c as f32 })
}

/// The table of cut lines: each distinct `f32` line stored once, the same line (by bit pattern,
/// `-0.0 == 0.0`) always getting the same index.
#[derive(Clone, Debug, Default)]
pub struct LineTable {
    /// Lines by index.
    pub lines: Vec<CutLine>,
    /// Bit pattern → index.
    index: HashMap<[u32; 3], u32>,
}

impl LineTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Index of `l`, inserting it if new.
    pub fn insert(&mut self, l: CutLine) -> u32 {
        let next = self.lines.len() as u32;
        let idx = *self.index.entry(l.key()).or_insert(next);
        if idx == next {
            self.lines.push(l);
        }
        idx
    }

    /// Number of distinct lines.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_to_the_true_side_and_sides_are_complementary_when_flipped_off_the_line() {
        let l = CutLine { a: 1.0, b: 0.0, c: -0.5 };
        assert!(side(&l, 0.5, 0.3), "a point on the line belongs to the true side");
        assert!(side(&l, 0.75, 0.0));
        assert!(!side(&l, 0.25, 0.0));
        let z = CutLine { a: -0.0, b: 0.0, c: -0.0 };
        assert!(side(&z, 1.0, 1.0), "-0.0 >= 0.0 must hold");
    }

    #[test]
    fn side_is_the_unfused_f32_expression() {
        // Pick values where an FMA would round differently from two roundings.
        let l = CutLine { a: 1.0 + f32::EPSILON, b: 0.0, c: -(1.0 + 2.0 * f32::EPSILON) };
        let x = 1.0 + f32::EPSILON;
        let unfused = l.a * x + l.c; // rounded product: 1 + 2eps exactly (eps² lost) -> 0
        assert_eq!(unfused, 0.0);
        let fused = l.a.mul_add(x, l.c);
        assert!(fused > 0.0, "the fused value keeps eps²: {fused}");
        assert!(side(&l, x, 0.0), "side must see the unfused 0.0 (tie -> true)");
        // A case where the two disagree on the side itself: a = 1 + eps, x = 1 - eps, c = -1.
        // Unfused, a * x = 1 - eps² rounds to 1 and the sum is 0 (a tie: true); fused, the sum
        // is -eps² (false). So a contracted `side` fails here.
        let l = CutLine { a: 1.0 + f32::EPSILON, b: 0.0, c: -1.0 };
        let x = 1.0 - f32::EPSILON;
        assert!(l.a.mul_add(x, l.c) < 0.0, "fused gives -eps²");
        assert!(side(&l, x, 0.0), "side must evaluate unfused: 0.0, a tie, true");
        assert!(side(&l, x, 0.5) && side(&l, x, -0.5), "b * y = 0 must not change that");
    }

    #[test]
    fn pixel_centres_match_design_formula_and_are_symmetric() {
        for &(w, h) in &[(256u32, 256u32), (640, 480), (3, 7), (1, 1)] {
            for j in 0..h.min(9) {
                for i in 0..w.min(9) {
                    let (x, y) = pixel_centre_f32(i, j, w, h);
                    let d = super::pixel_ndc(i, j, w, h);
                    assert!((x as f64 - d.x).abs() <= 2.0 * f32::EPSILON as f64, "x {x} vs {}", d.x);
                    assert!((y as f64 - d.y).abs() <= 2.0 * f32::EPSILON as f64, "y {y} vs {}", d.y);
                    let (xm, ym) = pixel_centre_f32(w - 1 - i, h - 1 - j, w, h);
                    assert_eq!((x, y), (-xm, -ym), "centres are exactly symmetric");
                }
            }
        }
    }

    #[test]
    fn table_dedups_by_bit_pattern_and_folds_negative_zero() {
        let mut t = LineTable::new();
        let a = t.insert(CutLine { a: 1.0, b: 0.0, c: 0.25 });
        let b = t.insert(CutLine { a: 0.0, b: 1.0, c: 0.25 });
        let c = t.insert(CutLine { a: 1.0, b: -0.0, c: 0.25 });
        assert_eq!((a, b, c), (0, 1, 0));
        assert_eq!(t.len(), 2);
    }

    #[test]
    fn screen_line_of_a_plane_through_the_eye() {
        // The plane x = 0 in camera space (normal +x): the screen line x = 0, true side x >= 0.
        match screen_line(DVec3::X, 2.0, 1.0) {
            ScreenLine::Cut(l) => {
                assert_eq!((l.a, l.b, l.c), (1.0, 0.0, 0.0));
            }
            other => panic!("expected a cut, got {other:?}"),
        }
        // The plane z = 0 (normal +z) never meets the screen z = -1: constant, value -n.z < 0.
        assert_eq!(screen_line(DVec3::Z, 1.0, 1.0), ScreenLine::Constant(false));
        assert_eq!(screen_line(DVec3::ZERO, 1.0, 1.0), ScreenLine::Degenerate);
        assert_eq!(screen_line(DVec3::new(f64::NAN, 0.0, 1.0), 1.0, 1.0), ScreenLine::Degenerate);
    }

    #[test]
    fn line_through_two_points_has_left_as_true_side() {
        let l = line_through(DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0)).unwrap();
        assert!(side(&l, 0.5, 0.5));
        assert!(!side(&l, 0.5, -0.5));
        assert!(line_through(DVec2::ONE, DVec2::ONE).is_none());
    }
}
