// The reference tracer's pass, for trace_reference.comp (scenes without glass),
// trace_visible.comp (the same, its first level from bins: PACKET_LIST defined) and
// trace_reference_glass.comp (with glass: PACKET_GLASS defined): one ray per pixel centre (or
// n x n samples), a full search at every level, the ground truth of every faster mode. Each
// invocation traces the 4 x 2 pixels of its block as one packet (packet.glsl), which gives every
// ray the answer of its own walk. Writes linear colour, the path hash, and ray counts (per workgroup, then one global
// atomic, since per-ray global atomics would serialise on lavapipe).
#ifndef REFERENCE_GLSL
#define REFERENCE_GLSL
#include "counters.glsl"
layout(local_size_x = 8, local_size_y = 8) in;

// The 4 x 2 pixels of a block (render::reference::REFERENCE_PACKET).
#define PACKET REFERENCE_PACKET_RAYS
#include "packet.glsl"

layout(std430, set = 0, binding = 7) buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 8) writeonly buffer PathIds { uint path_ids[]; };
layout(std430, set = 0, binding = 9) buffer Counters { RayCounters counters; };

// n x n stratified samples per pixel (1: one ray through the centre). With n > 1 (`reference-aa`)
// the colour is their mean and the path id that of the first sample. One dispatch traces the
// samples [first, first + count) in row-major order and adds them to the pixel's colour (the
// first band writes it, the last divides by n x n): on lavapipe an invocation's loops stop after
// 65,535 iterations in all, so a band holds only as many samples as their levels' BVH walks allow
// (render::reference::samples_per_band).
layout(push_constant) uniform Push {
    uint samples;
    uint first;
    uint count;
#ifdef PACKET_LIST
    uint bins_per_row;  // render::visible::FaceBins: bins of 4 x 2 pixels, row-major
#endif
} pc;

#ifdef PACKET_LIST
// Each block's bin of faces, (first, count) in face_order (trace_visible.comp).
layout(std430, set = 0, binding = 10) readonly buffer Bins { uvec2 bins[]; };
#endif

// The block of the workgroup's 8 x 8 that invocation `i` traces: invocations 8g .. 8g + 7 take
// the 2 x 4 blocks at ((g % 4) * 2, (g / 4) * 4), row by row; every block once.
uvec2 simd_footprint_block(uint i) {
    uint g = i / 8u;
    uint lane = i % 8u;
    return uvec2((g % 4u) * 2u + lane % 2u, (g / 4u) * 4u + lane / 2u);
}

shared uint wg_reflection;
shared uint wg_shadow;
shared uint wg_refraction;
shared uint wg_glass;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        wg_reflection = 0u;
        wg_shadow = 0u;
        wg_refraction = 0u;
        wg_glass = 0u;
    }
    barrier();
    // The workgroup's 8 x 8 blocks, dealt out so that each run of eight invocations (a SIMD
    // group on llvmpipe, whose lanes walk in lockstep until the last is done) holds 2 x 4 blocks,
    // 8 x 8 pixels, rather than a row of 8 x 1 blocks, 32 x 2 pixels: the lanes of a squarer
    // footprint meet the same nodes and leave the walk together more often.
    uvec2 block = gl_WorkGroupID.xy * gl_WorkGroupSize.xy + simd_footprint_block(gl_LocalInvocationIndex);
    // Ray r of the packet is pixel (W, H) * block + (r % W, r / W) of the tile, W x H =
    // REFERENCE_PACKET_WIDTH x (PACKET / W); ray 0 is in the tile whenever the block is.
    uvec2 px[PACKET];
    uint inside = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        const uint w = REFERENCE_PACKET_WIDTH;
        if (tile_pixel(block * uvec2(w, uint(PACKET) / w) + uvec2(uint(r) % w, uint(r) / w), px[r])) {
            inside |= 1u << r;
        }
    }
    if (inside != 0u) {
        uint n = pc.samples;
        vec3 sum[PACKET];
        uint first_hash[PACKET];
        uint reflection_rays = 0u;
        uint shadow_rays = 0u;
        uint refraction_rays = 0u;
        uint glass_pixels = 0u;
        // A later band goes on from the sum the bands before it left, adding its samples in their
        // order: the colour is the same bits however the samples are banded.
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            sum[r] = vec3(0.0);
            first_hash[r] = 0u;
            if (pc.first > 0u && (inside & (1u << r)) != 0u) {
                sum[r] = colors[tile_index(int(px[r].x), int(px[r].y))].rgb;
            }
        }
        uint end = min(n * n, pc.first + pc.count);
        for (uint k = pc.first; k < end; ++k) {
            vec3 o[PACKET];
            vec3 d[PACKET];
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                o[r] = frame.eye.xyz;
                d[r] = primary_dir(sample_ndc(px[r], k % n, k / n, n));
            }
            PathResult res[PACKET];
#ifdef PACKET_LIST
            uvec2 bin = bins[block.y * pc.bins_per_row + block.x];
            walk_list_first = bin.x;
            walk_list_count = bin.y;
#endif
            trace_packet(o, d, inside, frame.max_level, res);
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                sum[r] += res[r].color;
                if (k == 0u) {
                    first_hash[r] = res[r].hash;
                }
                reflection_rays += res[r].reflection_rays;
                shadow_rays += res[r].shadow_rays;
                refraction_rays += res[r].refraction_rays;
                glass_pixels += res[r].glass_hits > 0u ? 1u : 0u;
            }
        }
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            if ((inside & (1u << r)) != 0u) {
                uint index = tile_index(int(px[r].x), int(px[r].y));
                vec3 s = sum[r];
                if (pc.first == 0u) {
                    path_ids[index] = first_hash[r];
                }
                colors[index] = vec4(end == n * n ? s / float(n * n) : s, 1.0);
            }
        }
        atomicAdd(wg_reflection, reflection_rays);
        atomicAdd(wg_shadow, shadow_rays);
        if (EFFECT_REFRACTION) {
            atomicAdd(wg_refraction, refraction_rays);
            atomicAdd(wg_glass, glass_pixels);
        }
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        atomicAdd(counters.reflection, wg_reflection);
        atomicAdd(counters.shadow, wg_shadow);
        if (EFFECT_REFRACTION) {
            atomicAdd(counters.refraction, wg_refraction);
            atomicAdd(counters.glass_pixels, wg_glass);
        }
    }
}

#endif
