#version 450
#extension GL_GOOGLE_include_directive : require
// Rasterizes the leaf pieces as spans: one invocation per (piece, pixel row); find_span
// (spans.glsl) gives the exact pixel range with the CPU's side function, so siblings that share a
// cut split every row exactly and each pixel centre is written exactly once.
// It writes one 32-bit value per pixel: llvmpipe scatters every stored component lane by lane, so
// a second per-pixel store (the flat colour, even interleaved with the id) cost 2-5x the id
// pass; `flat` resolves its colours from the ids on the CPU instead (render/segmented.rs).
// CPU twin: src/cpu/raster_regions.rs.
layout(local_size_x = 64) in;

#include "cut.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 1) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 2) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 3) readonly buffer Jobs { uvec2 jobs[]; };        // (piece, row)
layout(std430, set = 0, binding = 4) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 5) buffer Coverage { uint coverage[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    float inv_width;    // 1/width rounded on the CPU, as in geometry::pixel_centre_f32
    float inv_height;
    uint job_count;
    uint jobs_per_row;  // dispatch width in invocations (jobs are laid out in rows of this many)
    uint tile_x;        // the tile the buffers hold (render::tile): columns [tile_x, tile_x + tile_w)
    uint tile_y;        // and rows [tile_y, ...), row-major from (tile_x, tile_y)
    uint tile_w;
    uint tile_h;
} pc;

#include "spans.glsl"

// Counts writes per pixel when on: the `--check-coverage` build of this pass.
layout(constant_id = 10) const bool CHECK_COVERAGE = false;
// Writes the piece index instead of the leaf slot (for `exact`, whose shading needs the piece).
layout(constant_id = 12) const bool WRITE_PIECE = false;

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uint p = jobs[job].x;
    int row = int(jobs[job].y);
    Piece piece = pieces[p];
    int lo;
    int hi;
    find_span(piece, row, int(pc.width), pc.inv_width, int(pc.height), pc.inv_height,
              int(pc.tile_x), int(pc.tile_x + pc.tile_w), lo, hi);
    uint base = uint((row - int(pc.tile_y)) * int(pc.tile_w) - int(pc.tile_x));
    uint id = piece.leaf;
    if (WRITE_PIECE) {
        id = p;
    }
    for (int i = lo; i < hi; ++i) {
        ids[base + uint(i)] = id;
        if (CHECK_COVERAGE) {
            atomicAdd(coverage[base + uint(i)], 1u);
        }
    }
}
