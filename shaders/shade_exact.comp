#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact` mode: every pixel shaded along its leaf's known path. One invocation per pixel, in rows
// of 64, so that neighbouring lanes almost always share a piece and its path (their loads hit the
// same addresses and their loops run alike); the piece comes from the span pass's ID buffer.
// Shadow rays test only the piece's occluder list (occluders.glsl). Writes colour, leaf id and
// the shadow mask that the anti-aliasing pass uses to find shadow edges.
layout(local_size_x = 64) in;

#include "cut.glsl"
#include "scene.glsl"

layout(std430, set = 0, binding = 7) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 8) readonly buffer Leaves { Leaf leaves[]; };
layout(std430, set = 0, binding = 9) readonly buffer Paths { uint paths[]; };
layout(std430, set = 0, binding = 10) readonly buffer PieceIds { uint piece_ids[]; };
layout(std430, set = 0, binding = 11) readonly buffer OccluderPieces { uvec4 occluder_pieces[]; };
layout(std430, set = 0, binding = 12) readonly buffer OccluderPairs { uvec2 occluder_pairs[]; };
layout(std430, set = 0, binding = 13) readonly buffer OccluderTestAt { uint occluder_test_at[]; };
layout(std430, set = 0, binding = 14) readonly buffer OccluderTests { vec4 occluder_tests[]; };
layout(std430, set = 0, binding = 15) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 16) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 17) writeonly buffer Masks { uint masks[]; };
layout(std430, set = 0, binding = 18) buffer Counters { RayCounters counters; };

#define LIGHT_OCCLUDED piece_light_occluded
bool piece_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays);
#include "exact.glsl"
#include "occluders.glsl"

// Writes the shadow masks (only the anti-aliasing pass reads them).
layout(constant_id = 13) const bool WRITE_MASKS = true;

shared uint wg_reflection;
shared uint wg_shadow;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        wg_reflection = 0u;
        wg_shadow = 0u;
    }
    barrier();
    uvec2 px;
    if (tile_pixel(gl_GlobalInvocationID.xy, px)) {
        uint index = tile_index(int(px.x), int(px.y));
        uint piece = piece_ids[index];
        uint slot = pieces[piece].leaf;
        Leaf leaf = leaves[slot];
        vec2 q = pixel_ndc(px);
        shading_at(piece, q);
        PathResult r = shade_along_path(frame.eye.xyz, primary_dir(q), leaf.path_offset, leaf.path_len);
        colors[index] = vec4(r.color, 1.0);
        ids[index] = slot;
        if (WRITE_MASKS) {
            masks[index] = r.shadow_mask;
        }
        if (r.reflection_rays > 0u) {
            atomicAdd(wg_reflection, r.reflection_rays);
        }
        if (r.shadow_rays > 0u) {
            atomicAdd(wg_shadow, r.shadow_rays);
        }
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        if (wg_reflection > 0u) {
            atomicAdd(counters.reflection, wg_reflection);
        }
        if (wg_shadow > 0u) {
            atomicAdd(counters.shadow, wg_shadow);
        }
    }
}
