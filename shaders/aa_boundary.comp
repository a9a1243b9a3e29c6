#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact-aa` mode, second pass: pixels whose 4-neighbours have another leaf id (region edges,
// known exactly from the ID buffer) or another shadow mask (shadow edges) are supersampled on an
// n x n grid; each sample finds its leaf by walking the BSP of cuts and is shaded along that
// leaf's path, with its piece's occluder lists (occluders.glsl). Other pixels keep their exact
// colour.
layout(local_size_x = 8, local_size_y = 8) in;

#include "cut.glsl"
#include "scene.glsl"

struct CutNode {
    uint line;
    uint child_false;
    uint child_true;
    uint pad;
};

layout(std430, set = 0, binding = 7) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 8) readonly buffer Nodes { CutNode nodes_2d[]; };
layout(std430, set = 0, binding = 9) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 10) readonly buffer Leaves { Leaf leaves[]; };
layout(std430, set = 0, binding = 11) readonly buffer Paths { uint paths[]; };
layout(std430, set = 0, binding = 12) readonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 13) readonly buffer Masks { uint masks[]; };
layout(std430, set = 0, binding = 14) buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 15) buffer Counters { RayCounters counters; };
layout(std430, set = 0, binding = 16) readonly buffer OccluderPieces { uvec4 occluder_pieces[]; };
layout(std430, set = 0, binding = 17) readonly buffer OccluderPairs { uvec2 occluder_pairs[]; };
layout(std430, set = 0, binding = 18) readonly buffer OccluderTestAt { uint occluder_test_at[]; };
layout(std430, set = 0, binding = 19) readonly buffer OccluderTests { vec4 occluder_tests[]; };
layout(std430, set = 0, binding = 20) buffer Partial { vec4 partial[]; };  // sums of earlier bands

// One dispatch shades the samples [first, first + count) (row-major) of every edge pixel: on
// lavapipe an invocation's loops stop after 65,535 iterations in all, so deep levels (and traced
// leaves, whose samples may walk the BVH) go in bands (render::reference::samples_per_band) whose
// sums meet in `partial`; the last band writes the mean.
layout(push_constant) uniform Push {
    uint root;      // node index, or LEAF_BIT | piece
    uint samples;   // n: n x n samples per boundary pixel
    uint first;
    uint count;
    uvec2 core_lo;  // the pixels this tile outputs, [core_lo, core_hi) of the image: the tile
    uvec2 core_hi;  // holds a pixel of halo beyond them where the image goes on (render::tile)
} pc;

const uint LEAF_BIT = 0x80000000u;

#define LIGHT_OCCLUDED piece_light_occluded
#define OCCLUDERS_WALK_BVH
bool piece_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays);
#include "exact.glsl"
#include "occluders.glsl"

// The segmentation has traced leaves: samples in them are traced from where their path ends
// (their pieces have no occluder cells, so their shadow rays walk the BVH).
layout(constant_id = 14) const bool TRACE_TAIL = false;

// The piece holding NDC point q.
uint classify(vec2 q) {
    uint r = pc.root;
    while ((r & LEAF_BIT) == 0u) {
        CutNode n = nodes_2d[r];
        r = cut_side(lines[n.line], q.x, q.y) ? n.child_true : n.child_false;
    }
    return r & ~LEAF_BIT;
}

shared uint wg_reflection;
shared uint wg_shadow;
shared uint wg_pixels;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        wg_reflection = 0u;
        wg_shadow = 0u;
        wg_pixels = 0u;
    }
    barrier();
    uvec2 px;
    bool in_tile = tile_pixel(gl_GlobalInvocationID.xy, px);
    if (in_tile && all(greaterThanEqual(px, pc.core_lo)) && all(lessThan(px, pc.core_hi))) {
        // The neighbours within the tile: a core pixel's are all there, but at the image's border.
        uvec2 t = gl_GlobalInvocationID.xy;
        uint w = frame.tile_w;
        uint index = t.y * w + t.x;
        uint id = ids[index];
        uint mask = masks[index];
        bool edge = false;
        if (t.x > 0u) { edge = edge || ids[index - 1u] != id || masks[index - 1u] != mask; }
        if (t.x + 1u < w) { edge = edge || ids[index + 1u] != id || masks[index + 1u] != mask; }
        if (t.y > 0u) { edge = edge || ids[index - w] != id || masks[index - w] != mask; }
        if (t.y + 1u < frame.tile_h) { edge = edge || ids[index + w] != id || masks[index + w] != mask; }
        if (edge) {
            uint n = pc.samples;
            // A later band goes on from the sum the bands before it left, adding its samples in
            // their order (as trace_reference does): the same bits however the samples are banded.
            vec3 sum = pc.first > 0u ? partial[index].rgb : vec3(0.0);
            uint reflection_rays = 0u;
            uint shadow_rays = 0u;
            uint end = min(n * n, pc.first + pc.count);
            for (uint k = pc.first; k < end; ++k) {
                vec2 q = sample_ndc(px, k % n, k / n, n);
                uint piece = classify(q);
                shading_at(piece, q);
                Leaf leaf = leaves[pieces[piece].leaf];
                PathResult r;
                if (TRACE_TAIL) {
                    r = shade_or_trace(frame.eye.xyz, primary_dir(q), leaf.path_offset, leaf.path_len);
                } else {
                    r = shade_along_path(frame.eye.xyz, primary_dir(q), leaf.path_offset, leaf.path_len);
                }
                sum += r.color;
                reflection_rays += r.reflection_rays;
                shadow_rays += r.shadow_rays;
            }
            if (end == n * n) {
                colors[index] = vec4(sum / float(n * n), 1.0);
            } else {
                partial[index] = vec4(sum, 1.0);
            }
            atomicAdd(wg_reflection, reflection_rays);
            atomicAdd(wg_shadow, shadow_rays);
            if (pc.first == 0u) {
                atomicAdd(wg_pixels, 1u);
            }
        }
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        atomicAdd(counters.reflection, wg_reflection);
        atomicAdd(counters.shadow, wg_shadow);
        atomicAdd(counters.supersampled, wg_pixels);
    }
}
