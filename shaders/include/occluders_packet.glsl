// piece_light_occluded for packets (PACKET_OCCLUDED = packet_list_occluded): the rays of a packet
// that share a piece and an occluder cell (shading_pairs) share its lists, so each shadow test's
// planes are loaded once and tested against every ray's point, with the arithmetic of
// shadow_test_blocks. Included after occluders.glsl and packet.glsl.
#ifndef OCCLUDERS_PACKET_GLSL
#define OCCLUDERS_PACKET_GLSL

// The rays of mask m whose segment to the light the shadow test at `at` blocks.
uint shadow_test_blocks_packet(uint at, vec3 p[PACKET], uint m, float eps) {
    vec4 plane = occluder_tests[at];
    vec4 info = occluder_tests[at + 1u];
    bool hit[PACKET];
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        hit[r] = crosses_occluder_plane(plane, info, p[r], eps);
    }
    uint edges = floatBitsToUint(info.y);
    for (uint e = 0u; e < edges; ++e) {
        vec4 edge = occluder_tests[at + 2u + e];
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            hit[r] = hit[r] && inside_occluder_edge(edge, p[r]);
        }
    }
    uint blocks = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        if (hit[r]) {
            blocks |= 1u << r;
        }
    }
    return blocks & m;
}

uint packet_list_occluded(vec3 p[PACKET], vec3 l[PACKET], uint from[PACKET], uint need, uint level, uint light,
                          out uint traced) {
    traced = 0u;
    if (need == 0u) {
        return 0u;
    }
    uvec2 pair = uvec2(0u, WALK_BVH);
    if (shading_pairs != WALK_BVH) {
        pair = occluder_pairs[shading_pairs + (level - 1u) * LIGHT_COUNT + light];
    }
    // Pairs left to the BVH are reshaded by the walk pass (shade_exact_walk.comp).
    if (pair.y == WALK_BVH || pair.y == 0u) {
        return 0u;
    }
    if (pair.y == SHADOWED) {
        return need;
    }
    traced = need;
    float eps = frame.shadow_eps;
    uint blocked = 0u;
    for (uint k = 0u; k < pair.y && blocked != need; ++k) {
        blocked |= shadow_test_blocks_packet(occluder_test_at[pair.x + k], p, need & ~blocked, eps);
    }
    return blocked;
}

#endif
