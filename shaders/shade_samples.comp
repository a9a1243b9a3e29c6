#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `interp` mode, first pass: the colour at each sample point of each leaf piece (its interior
// point and its vertices pulled slightly inside), shaded along the leaf's known path so a sample
// near an edge still shows the leaf's surfaces. One invocation per PACKET consecutive samples:
// those of one leaf (a piece's samples are consecutive) are shaded as one packet
// (exact_packet.glsl), the path's faces loaded once and their shadow rays walked together.
layout(local_size_x = 64) in;

#include "cut.glsl"
#include "scene.glsl"

struct Sample {
    vec2 ndc;
    uint leaf;
    uint pad;
};

layout(std430, set = 0, binding = 7) readonly buffer Leaves { Leaf leaves[]; };
layout(std430, set = 0, binding = 8) readonly buffer Paths { uint paths[]; };
layout(std430, set = 0, binding = 9) readonly buffer Samples { Sample samples[]; };
layout(std430, set = 0, binding = 10) writeonly buffer SampleColors { vec4 sample_colors[]; };
layout(std430, set = 0, binding = 11) buffer Counters { RayCounters counters; };

layout(push_constant) uniform Push { uint sample_count; } pc;

#include "exact_packet.glsl"

void main() {
    uint first = gl_GlobalInvocationID.x * uint(PACKET);
    uint leaf_of[PACKET];
    vec3 d[PACKET];
    uint remaining = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        uint i = first + uint(r);
        Sample s = samples[min(i, max(pc.sample_count, 1u) - 1u)];
        leaf_of[r] = s.leaf;
        d[r] = primary_dir(s.ndc);
        if (i < pc.sample_count) {
            remaining |= 1u << r;
        }
    }
    uint reflection_rays = 0u;
    uint shadow_rays = 0u;
    while (remaining != 0u) {
        // The first remaining sample's leaf (one key, given twice), and every sample of it.
        uint lead_leaf;
        uint same;
        uint live = packet_group(remaining, leaf_of, leaf_of, lead_leaf, same);
        remaining &= ~live;
        Leaf leaf = leaves[lead_leaf];
        PathResult res[PACKET];
        shade_along_path_packet(frame.eye.xyz, d, live, leaf.path_offset, leaf.path_len, res);
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            if ((live & (1u << r)) != 0u) {
                sample_colors[first + uint(r)] = vec4(res[r].color, 1.0);
                reflection_rays += res[r].reflection_rays;
                shadow_rays += res[r].shadow_rays;
            }
        }
    }
    if (reflection_rays > 0u) {
        atomicAdd(counters.reflection, reflection_rays);
    }
    if (shadow_rays > 0u) {
        atomicAdd(counters.shadow, shadow_rays);
    }
}
