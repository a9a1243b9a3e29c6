#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact` mode: every pixel shaded along its leaf's known path. One invocation per 2 x 2 pixels,
// in rows of 64, so that neighbouring lanes almost always share a piece and its path (their loads
// hit the same addresses and their loops run alike); the piece comes from the span pass's ID
// buffer. The pixels of a block that share a piece and an occluder cell are shaded as one packet
// (exact_packet.glsl), each face of the path and each shadow test loaded once for them; a block
// on a boundary takes one packet per piece. Shadow rays test only the piece's occluder list
// (occluders_packet.glsl). Writes colour, leaf id and the shadow mask that the anti-aliasing pass
// uses to find shadow edges.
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
layout(std430, set = 0, binding = 30) writeonly buffer Rgba8 { uint rgba8[]; };
#include "store.glsl"
layout(std430, set = 0, binding = 16) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 17) writeonly buffer Masks { uint masks[]; };
layout(std430, set = 0, binding = 18) buffer Counters { RayCounters counters; };

#define LIGHT_OCCLUDED piece_light_occluded
bool piece_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays);
#define PACKET_OCCLUDED packet_list_occluded
#include "exact_packet.glsl"
#include "occluders.glsl"
#include "occluders_packet.glsl"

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
    // Pixel r of the block is 2 * block + (r & 1, r >> 1) of the tile (as in trace_reference).
    uvec2 block = gl_GlobalInvocationID.xy;
    uvec2 px[PACKET];
    uint index[PACKET];
    uint piece[PACKET];
    uint pairs[PACKET];
    vec3 d[PACKET];
    uint remaining = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        bool inside = tile_pixel(block * 2u + uvec2(r & 1, r >> 1), px[r]);
        index[r] = inside ? tile_index(int(px[r].x), int(px[r].y)) : 0u;
        piece[r] = inside ? piece_ids[index[r]] : 0u;
        vec2 q = pixel_ndc(px[r]);
        shading_at(piece[r], q);
        pairs[r] = shading_pairs;
        d[r] = primary_dir(q);
        if (inside) {
            remaining |= 1u << r;
        }
    }
    uint reflection_rays = 0u;
    uint shadow_rays = 0u;
    while (remaining != 0u) {
        // The first remaining pixel's piece and cell, and every remaining pixel that shares them.
        uint lead_piece;
        uint lead_pairs;
        uint live = packet_group(remaining, piece, pairs, lead_piece, lead_pairs);
        remaining &= ~live;
        shading_pairs = lead_pairs;
        uint slot = pieces[lead_piece].leaf;
        Leaf leaf = leaves[slot];
        PathResult res[PACKET];
        shade_along_path_packet(frame.eye.xyz, d, live, leaf.path_offset, leaf.path_len, res);
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            if ((live & (1u << r)) != 0u) {
                store_color(index[r], res[r].color);
                if (WRITE_IDS) {
                    ids[index[r]] = slot;
                }
                if (WRITE_MASKS) {
                    masks[index[r]] = res[r].shadow_mask;
                }
                reflection_rays += res[r].reflection_rays;
                shadow_rays += res[r].shadow_rays;
            }
        }
    }
    if (reflection_rays > 0u) {
        atomicAdd(wg_reflection, reflection_rays);
    }
    if (shadow_rays > 0u) {
        atomicAdd(wg_shadow, shadow_rays);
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
