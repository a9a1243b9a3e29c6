#version 450
#extension GL_GOOGLE_include_directive : require
// Harness kernel: the BVH nearest-hit search of trace.glsl for arbitrary rays; writes the face id
// (or NO_FACE). Used by the watertightness tests.
layout(local_size_x = 64) in;

#include "trace.glsl"

struct TestRay {
    vec4 origin;
    vec4 dir;
};

layout(std430, set = 0, binding = 7) readonly buffer Rays { TestRay rays[]; };
layout(std430, set = 0, binding = 8) writeonly buffer Hits { uint hits[]; };

layout(push_constant) uniform Push { uint ray_count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.ray_count) {
        return;
    }
    float t;
    hits[i] = nearest_hit(rays[i].origin.xyz, rays[i].dir.xyz, NO_FACE, t);
}
