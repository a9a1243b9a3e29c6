#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// Reference tracer: one ray per pixel centre, full BVH search at every level. Ground truth for
// every faster mode. Writes linear colour, the path hash, and ray counts (per workgroup, then one
// global atomic, since per-ray global atomics would serialise on lavapipe).
layout(local_size_x = 8, local_size_y = 8) in;

#include "trace.glsl"

layout(std430, set = 0, binding = 7) buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 8) writeonly buffer PathIds { uint path_ids[]; };
layout(std430, set = 0, binding = 9) buffer Counters { RayCounters counters; };

// n x n stratified samples per pixel (1: one ray through the centre). With n > 1 (`reference-aa`)
// the colour is their mean and the path id that of the first sample. One dispatch traces the
// samples [first, first + count) in row-major order and adds their sum to the pixel's colour (the
// first band writes it, the last divides by n x n): on lavapipe an invocation's loops stop after
// 65,535 iterations in all, so a band holds only as many samples as their levels' BVH walks allow
// (render::reference::samples_per_band).
layout(push_constant) uniform Push {
    uint samples;
    uint first;
    uint count;
} pc;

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
        uint n = pc.samples;
        vec3 sum = vec3(0.0);
        uint first_hash = 0u;
        uint reflection_rays = 0u;
        uint shadow_rays = 0u;
        uint end = min(n * n, pc.first + pc.count);
        for (uint k = pc.first; k < end; ++k) {
            PathResult r = trace_path(frame.eye.xyz, primary_dir(sample_ndc(px, k % n, k / n, n)), frame.max_level);
            sum += r.color;
            if (k == 0u) {
                first_hash = r.hash;
            }
            reflection_rays += r.reflection_rays;
            shadow_rays += r.shadow_rays;
        }
        uint index = tile_index(int(px.x), int(px.y));
        if (pc.first > 0u) {
            sum += colors[index].rgb;
        } else {
            path_ids[index] = first_hash;
        }
        colors[index] = vec4(end == n * n ? sum / float(n * n) : sum, 1.0);
        atomicAdd(wg_reflection, reflection_rays);
        atomicAdd(wg_shadow, shadow_rays);
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        atomicAdd(counters.reflection, wg_reflection);
        atomicAdd(counters.shadow, wg_shadow);
    }
}
