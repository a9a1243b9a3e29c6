#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// Representative rays: one ray per leaf region through its interior point, traced by the same
// trace_path as the reference tracer. Writes the leaf's linear colour, its 8-bit sRGB colour for
// the span pass, and the hash of the path the ray actually took (to count mismatches).
layout(local_size_x = 64) in;

#include "trace.glsl"
#include "cut.glsl"
#include "color.glsl"

layout(std430, set = 0, binding = 7) readonly buffer Leaves { Leaf leaves[]; };
layout(std430, set = 0, binding = 8) writeonly buffer LeafColor { vec4 leaf_color[]; };
layout(std430, set = 0, binding = 9) writeonly buffer LeafRgba { uint leaf_rgba8[]; };
layout(std430, set = 0, binding = 10) writeonly buffer LeafHash { uint leaf_hash[]; };
layout(std430, set = 0, binding = 11) buffer Counters { RayCounters counters; };

layout(push_constant) uniform Push { uint leaf_count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.leaf_count) {
        return;
    }
    Leaf leaf = leaves[i];
    PathResult r = trace_path(frame.eye.xyz, primary_dir(leaf.interior), frame.max_level);
    leaf_color[i] = vec4(r.color, 1.0);
    leaf_rgba8[i] = pack_srgb8(r.color);
    leaf_hash[i] = r.hash;
    atomicAdd(counters.reflection, r.reflection_rays);
    atomicAdd(counters.shadow, r.shadow_rays);
}
