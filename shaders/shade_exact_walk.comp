#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact` mode, second pass, only for the pieces whose occluder lists left some shadow test to
// the BVH (occluders::WALK_BVH: the lists would be long, or no margin could be trusted): one
// invocation per (piece, pixel row, chunk of WALK_CHUNK columns) reshades its part of the piece's
// span with the reference's BVH shadow walk, overwriting what shade_exact wrote there. With
// TRACE_TAIL the jobs are those of the traced leaves (segment::Region::is_traced), whose pixels are
// traced from where their known path ends (also for `flat` and `interp`).
layout(local_size_x = 64) in;

const int WALK_CHUNK = 16;  // render::walk::WALK_CHUNK

#include "cut.glsl"
#include "scene.glsl"

layout(std430, set = 0, binding = 7) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 8) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 9) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 10) readonly buffer Jobs { uvec2 jobs[]; };  // piece, row
layout(std430, set = 0, binding = 11) readonly buffer Leaves { Leaf leaves[]; };
layout(std430, set = 0, binding = 12) readonly buffer Paths { uint paths[]; };
layout(std430, set = 0, binding = 13) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 30) writeonly buffer Rgba8 { uint rgba8[]; };
#include "store.glsl"
layout(std430, set = 0, binding = 14) writeonly buffer Masks { uint masks[]; };
layout(std430, set = 0, binding = 15) buffer Counters { RayCounters counters; };

layout(push_constant) uniform Push {
    uint job_count;
    uint jobs_per_row;
} pc;

#include "spans.glsl"
#include "exact_packet.glsl"

// The jobs are traced leaves' (render::traced).
layout(constant_id = 14) const bool TRACE_TAIL = false;

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uint p = jobs[job].x;
    int row = int(jobs[job].y & 0xffffu);
    // Only the job's chunk of WALK_CHUNK columns (render::walk::WALK_CHUNK): long loops of BVH
    // walks lose their tail on lavapipe.
    int chunk = int(jobs[job].y >> 16);
    Piece piece = pieces[p];
    int lo;
    int hi;
    find_span(piece, row, int(frame.width), frame.inv_width, int(frame.height), frame.inv_height,
              int(frame.tile_x), int(frame.tile_x + frame.tile_w), lo, hi);
    lo = max(lo, chunk * WALK_CHUNK);
    hi = min(hi, (chunk + 1) * WALK_CHUNK);
    Leaf leaf = leaves[piece.leaf];
    uint base = tile_index(0, row);
    uint reflection_rays = 0u;
    uint shadow_rays = 0u;
    if (TRACE_TAIL) {
        // A traced leaf is below the segmentation's floor, so its spans are a pixel or two:
        // one ray at a time (a packet's tests would cost four rays for one).
        for (int i = lo; i < hi; ++i) {
            vec3 d = primary_dir(pixel_ndc(uvec2(uint(i), uint(row))));
            PathResult r = shade_or_trace(frame.eye.xyz, d, leaf.path_offset, leaf.path_len);
            store_color(base + uint(i), r.color);
            // The mask also carries the path: the ID buffer holds one slot for the whole traced
            // leaf, so exact-aa finds the edges inside it from these masks.
            masks[base + uint(i)] = r.shadow_mask ^ r.hash;
            reflection_rays += r.reflection_rays;
            shadow_rays += r.shadow_rays;
        }
    } else {
        // PACKET neighbouring pixels of the row at a time: they share the piece's path, so its
        // faces are loaded once for them, and their shadow rays walk the BVH as one packet.
        for (int i = lo; i < hi; i += PACKET) {
            vec3 d[PACKET];
            uint live = 0u;
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                d[r] = primary_dir(pixel_ndc(uvec2(uint(i + r), uint(row))));
                if (i + r < hi) {
                    live |= 1u << r;
                }
            }
            PathResult res[PACKET];
            shade_along_path_packet(frame.eye.xyz, d, live, leaf.path_offset, leaf.path_len, res);
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                if ((live & (1u << r)) != 0u) {
                    store_color(base + uint(i + r), res[r].color);
                    masks[base + uint(i + r)] = res[r].shadow_mask;
                    reflection_rays += res[r].reflection_rays;
                    shadow_rays += res[r].shadow_rays;
                }
            }
        }
    }
    if (hi > lo) {
        atomicAdd(counters.reflection, reflection_rays);
        atomicAdd(counters.shadow, shadow_rays);
    }
}
