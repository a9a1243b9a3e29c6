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
// sample rows [row_first, row_first + row_count) and adds their sum to the pixel's colour (the
// first band writes it, the last divides by n x n): on lavapipe a loop of more than about 64
// traced samples per invocation lost its tail (render::reference::SAMPLES_PER_BAND).
layout(push_constant) uniform Push {
    uint samples;
    uint row_first;
    uint row_count;
} pc;

shared uint wg_reflection;
shared uint wg_shadow;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        wg_reflection = 0u;
        wg_shadow = 0u;
    }
    barrier();
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x < frame.width && px.y < frame.height) {
        uint n = pc.samples;
        vec3 sum = vec3(0.0);
        uint first_hash = 0u;
        uint reflection_rays = 0u;
        uint shadow_rays = 0u;
        uint row_end = min(n, pc.row_first + pc.row_count);
        for (uint sy = pc.row_first; sy < row_end; ++sy) {
            for (uint sx = 0u; sx < n; ++sx) {
                PathResult r = trace_path(frame.eye.xyz, primary_dir(sample_ndc(px, sx, sy, n)), frame.max_level);
                sum += r.color;
                if (sx == 0u && sy == 0u) {
                    first_hash = r.hash;
                }
                reflection_rays += r.reflection_rays;
                shadow_rays += r.shadow_rays;
            }
        }
        uint index = px.y * frame.width + px.x;
        if (pc.row_first > 0u) {
            sum += colors[index].rgb;
        } else {
            path_ids[index] = first_hash;
        }
        colors[index] = vec4(row_end == n ? sum / float(n * n) : sum, 1.0);
        atomicAdd(wg_reflection, reflection_rays);
        atomicAdd(wg_shadow, shadow_rays);
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        atomicAdd(counters.reflection, wg_reflection);
        atomicAdd(counters.shadow, wg_shadow);
    }
}
