#version 450
#extension GL_GOOGLE_include_directive : require
// Harness kernel: find_span (spans.glsl) of arbitrary pieces on arbitrary rows; writes each job's
// pixel range [lo, hi) over the whole row. Used by the test of the span search against a
// pixel-by-pixel evaluation of the side function.
layout(local_size_x = 64) in;

#include "cut.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 1) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 2) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 3) readonly buffer Jobs { uvec2 jobs[]; };  // piece, row
layout(std430, set = 0, binding = 4) writeonly buffer Spans { ivec2 spans[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    float inv_width;
    float inv_height;
    uint job_count;
} pc;

#include "spans.glsl"

void main() {
    uint job = gl_GlobalInvocationID.x;
    if (job >= pc.job_count) {
        return;
    }
    int lo;
    int hi;
    find_span(pieces[jobs[job].x], int(jobs[job].y), int(pc.width), pc.inv_width, int(pc.height),
              pc.inv_height, 0, int(pc.width), lo, hi);
    spans[job] = ivec2(lo, hi);
}
