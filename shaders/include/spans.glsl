// The exact span of a piece on a pixel row, shared by every span pass. Each constraint
// (line, side) is monotone along a row even in f32 (rounding is monotone), so its pixels are a
// prefix or a suffix of the row, found by binary search with the CPU's side function.
// The includer declares `lines` (CutLine[]) and `constraints` (uint[]).
// CPU twin: src/cpu/raster_regions.rs.
#ifndef SPANS_GLSL
#define SPANS_GLSL

#include "cut.glsl"

float span_pixel_x(int i, int width, float inv_width) {
    precise float x = float(2 * i + 1 - width) * inv_width;
    return x;
}

float span_pixel_y(int row, int height, float inv_height) {
    precise float y = float(height - (2 * row + 1)) * inv_height;
    return y;
}

// How far beyond its box a piece's pixels are looked for, at most (NDC): a piece lists only the
// cuts that cross its box widened by twice this. Rust: segment::window::SPAN_WINDOW.
const float SPAN_WINDOW = 0.00390625;

// Narrows the pixel range [lo, hi) of `row` (at NDC height y) to the centres that lie in
// `piece`. Each constraint keeps a prefix or a suffix of the row, so narrowing any sub-range of
// find_span's window gives that sub-range's part of the span.
void narrow_span(Piece piece, int width, float inv_width, float y, inout int lo, inout int hi) {
    uint end = piece.first_constraint + piece.constraint_count;
    for (uint k = piece.first_constraint; k < end && lo < hi; ++k) {
        uint c = constraints[k];
        CutLine l = lines[c >> 1];
        bool s = (c & 1u) != 0u;
        if (l.a == 0.0) {
            if (cut_side(l, span_pixel_x(lo, width, inv_width), y) != s) {
                hi = lo;
            }
            continue;
        }
        // side() is non-decreasing in x when a > 0, non-increasing when a < 0: the wanted pixels
        // are a suffix for the `true` side of an increasing line or the `false` side of a
        // decreasing one, else a prefix. Binary search for the first index of the suffix.
        bool suffix = (l.a > 0.0) == s;
        int a = lo;
        int b = hi;
        while (a < b) {
            int m = (a + b) >> 1;
            if ((cut_side(l, span_pixel_x(m, width, inv_width), y) == s) == suffix) {
                b = m;
            } else {
                a = m + 1;
            }
        }
        if (suffix) {
            lo = a;
        } else {
            hi = a;
        }
    }
}

// The columns [lo, hi) where `row`'s span of `piece` is looked for: the bounding box plus a pixel
// of margin, but no more than SPAN_WINDOW; the constraints decide exactly.
void span_window(Piece piece, int width, out int lo, out int hi) {
    float fw = float(width);
    lo = clamp(max(int(floor((piece.bbox.x + 1.0) * 0.5 * fw - 0.5)) - 1,
                   int(ceil((piece.bbox.x - SPAN_WINDOW + 1.0) * 0.5 * fw - 0.5))), 0, width);
    hi = clamp(min(int(ceil((piece.bbox.z + 1.0) * 0.5 * fw - 0.5)) + 2,
                   int(floor((piece.bbox.z + SPAN_WINDOW + 1.0) * 0.5 * fw - 0.5)) + 1), 0, width);
}

// Pixel range [lo, hi) of `row` whose centres lie in `piece`, within the columns
// [first, end) (a tile's; narrowing a sub-range of the window gives its part of the span).
void find_span(Piece piece, int row, int width, float inv_width, int height, float inv_height,
               int first, int end, out int lo, out int hi) {
    span_window(piece, width, lo, hi);
    lo = max(lo, first);
    hi = min(hi, end);
    narrow_span(piece, width, inv_width, span_pixel_y(row, height, inv_height), lo, hi);
}

#endif
