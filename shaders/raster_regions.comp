#version 450
#extension GL_GOOGLE_include_directive : require
// Rasterizes the leaf pieces as spans: one invocation per (piece, pixel row). Each constraint
// (line, side) of the piece is monotone along the row, even in f32 (rounding is monotone), so its
// pixels form a prefix or suffix of the row, found exactly by binary search with the same side
// function the CPU uses; the intersection is the piece's span, written in one loop. Siblings that
// share a cut therefore split every row exactly: each pixel centre is written exactly once.
// Flat shading writes the leaf's colour in the same loop (no separate resolve pass).
// CPU twin: src/cpu/raster_regions.rs.
layout(local_size_x = 64) in;

#include "cut.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 1) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 2) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 3) readonly buffer Jobs { uvec2 jobs[]; };        // (piece, row)
layout(std430, set = 0, binding = 4) readonly buffer LeafColors { uint leaf_rgba8[]; };
layout(std430, set = 0, binding = 5) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 6) writeonly buffer Rgba { uint rgba[]; };
layout(std430, set = 0, binding = 7) buffer Coverage { uint coverage[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    float inv_width;    // 1/width rounded on the CPU, as in geometry::pixel_centre_f32
    float inv_height;
    uint job_count;
    uint jobs_per_row;  // dispatch width in invocations (jobs are laid out in rows of this many)
} pc;

// Counts writes per pixel when on: the `--check-coverage` build of this pass.
layout(constant_id = 10) const bool CHECK_COVERAGE = false;
// Writes the flat colour next to the id when on (off for `--mode regions`).
layout(constant_id = 11) const bool WRITE_COLOR = true;

float pixel_x(int i) {
    precise float x = float(2 * i + 1 - int(pc.width)) * pc.inv_width;
    return x;
}

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uint p = jobs[job].x;
    int row = int(jobs[job].y);
    Piece piece = pieces[p];
    precise float y = float(int(pc.height) - (2 * row + 1)) * pc.inv_height;
    int w = int(pc.width);
    // Search window: the bounding box plus a pixel of margin; the constraints decide exactly.
    int lo = clamp(int(floor((piece.bbox.x + 1.0) * 0.5 * float(w) - 0.5)) - 1, 0, w);
    int hi = clamp(int(ceil((piece.bbox.z + 1.0) * 0.5 * float(w) - 0.5)) + 2, 0, w);
    uint end = piece.first_constraint + piece.constraint_count;
    for (uint k = piece.first_constraint; k < end && lo < hi; ++k) {
        uint c = constraints[k];
        CutLine l = lines[c >> 1];
        bool s = (c & 1u) != 0u;
        if (l.a == 0.0) {
            // Constant along the row.
            if (cut_side(l, pixel_x(lo), y) != s) {
                hi = lo;
            }
            continue;
        }
        // side() is non-decreasing in x when a > 0, non-increasing when a < 0. The wanted pixels
        // are a suffix when they are the `true` side of an increasing line or the `false` side of
        // a decreasing one, else a prefix. Find the first index where "in the suffix" holds.
        bool suffix = (l.a > 0.0) == s;
        int a = lo;
        int b = hi;
        while (a < b) {
            int m = (a + b) >> 1;
            bool in_suffix = (cut_side(l, pixel_x(m), y) == s) == suffix;
            if (in_suffix) {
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
    uint base = uint(row) * pc.width;
    uint color = 0u;
    if (WRITE_COLOR) {
        color = leaf_rgba8[piece.leaf];
    }
    for (int i = lo; i < hi; ++i) {
        ids[base + uint(i)] = piece.leaf;
        if (WRITE_COLOR) {
            rgba[base + uint(i)] = color;
        }
        if (CHECK_COVERAGE) {
            atomicAdd(coverage[base + uint(i)], 1u);
        }
    }
}
