#version 450
#extension GL_GOOGLE_include_directive : require
// Harness kernel: intersects each ray of `rays` with one convex face and writes t (or -1).
// Used by tests to compare intersect.glsl with its CPU twin.
layout(local_size_x = 64) in;

struct TestRay {
    vec4 origin;    // w: 1 for a one-sided test, 0 for two-sided
    vec4 dir;
};

layout(std430, set = 0, binding = 0) readonly buffer Vertices { vec4 vertices[]; };
layout(std430, set = 0, binding = 1) readonly buffer Rays { TestRay rays[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Results { float results[]; };

layout(push_constant) uniform Push {
    vec4 plane;
    uint vertex_count;
    uint ray_count;
} pc;

vec3 load_vertex(uint i) {
    return vertices[i].xyz;
}

#include "intersect.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.ray_count) {
        return;
    }
    TestRay r = rays[i];
    results[i] = intersect_face(r.origin.xyz, r.dir.xyz, 0u, pc.vertex_count, pc.plane, r.origin.w != 0.0);
}
