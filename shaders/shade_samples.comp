#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `interp` mode, first pass: the colour at each sample point of each leaf piece (its interior
// point and its vertices pulled slightly inside), shaded along the leaf's known path so a sample
// near an edge still shows the leaf's surfaces.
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

#include "exact.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.sample_count) {
        return;
    }
    Sample s = samples[i];
    Leaf leaf = leaves[s.leaf];
    PathResult r = shade_along_path(frame.eye.xyz, primary_dir(s.ndc), leaf.path_offset, leaf.path_len);
    sample_colors[i] = vec4(r.color, 1.0);
    atomicAdd(counters.reflection, r.reflection_rays);
    atomicAdd(counters.shadow, r.shadow_rays);
}
