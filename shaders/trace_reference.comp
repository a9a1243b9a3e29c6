#version 450
#extension GL_GOOGLE_include_directive : require
// Reference tracer: one ray per pixel centre, full BVH search at every level. Ground truth for
// every faster mode. Writes linear colour, the path hash, and ray counts (per workgroup, then one
// global atomic, since per-ray global atomics would serialise on lavapipe).
layout(local_size_x = 8, local_size_y = 8) in;

#include "trace.glsl"

layout(std430, set = 0, binding = 7) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 8) writeonly buffer PathIds { uint path_ids[]; };
layout(std430, set = 0, binding = 9) buffer Counters { uint counters[]; };  // reflection, shadow

shared uint wg_reflection;
shared uint wg_shadow;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        wg_reflection = 0u;
        wg_shadow = 0u;
    }
    barrier();
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x < frame.size.x && px.y < frame.size.y) {
        PathResult r = trace_path(frame.eye.xyz, primary_dir(pixel_ndc(px)), frame.size.z);
        uint index = px.y * frame.size.x + px.x;
        colors[index] = vec4(r.color, 1.0);
        path_ids[index] = r.hash;
        atomicAdd(wg_reflection, r.reflection_rays);
        atomicAdd(wg_shadow, r.shadow_rays);
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        atomicAdd(counters[0], wg_reflection);
        atomicAdd(counters[1], wg_shadow);
    }
}
