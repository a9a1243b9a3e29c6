#version 450
#extension GL_GOOGLE_include_directive : require
// Harness kernel: each BVH walk of trace.glsl and packet.glsl against a loop over every face with
// the same tests, for arbitrary rays. Invocation i takes rays 8i .. 8i + 7, as one packet of the
// reference tracer's size for packet_walk and one by one for bvh_walk and the loop, and writes
// per ray (face, t bits) of the nearest hit for each of the three (NO_FACE and 0 for none), then
// whether the segment from the origin to origin + dir is blocked for each of the three. The loop
// takes the faces [face_first, face_end) per dispatch and goes on from what the last one wrote
// (llvmpipe ends an invocation's loops after 65,535 iterations), so a scene's faces take several
// dispatches.
layout(local_size_x = 64) in;

#define PACKET REFERENCE_PACKET_RAYS
#include "packet.glsl"

// origin.w: the face the ray leaves (as uint bits; NO_FACE for none).
struct TestRay {
    vec4 origin;
    vec4 dir;
};

layout(std430, set = 0, binding = 7) readonly buffer Rays { TestRay rays[]; };
layout(std430, set = 0, binding = 8) buffer Out { uint results[]; };

layout(push_constant) uniform Push {
    uint ray_count;
    uint face_first;
    uint face_end;
} pc;

// The faces [face_first, face_end) in id order, as bvh_walk tests a leaf's faces, going on from
// ray i's results so far: its nearest hit (words 4, 5) and whether its segment is blocked (8).
void every_face(uint i) {
    uint at = 9u * i;
    vec3 o = rays[i].origin.xyz;
    vec3 d = rays[i].dir.xyz;
    uint exclude = floatBitsToUint(rays[i].origin.w);
    uint best = results[at + 4u];
    float best_t = best == NO_FACE ? 3.0e38 : uintBitsToFloat(results[at + 5u]);
    bool blocked = results[at + 8u] != 0u;
    float lo = leave_t_min(o, d, exclude);
    float eps = frame.shadow_eps;
    for (uint f = pc.face_first; f < pc.face_end; ++f) {
        if (f == exclude) {
            continue;
        }
        Face face = load_face(f);
        // Both queries from one intersection where they ask the same (two-sided faces).
        bool glass = is_glass(face);
        float t2 = intersect_face(o, d, face.first_vertex, face.vertex_count, face.plane, false);
        float t1 = glass ? t2 : intersect_face(o, d, face.first_vertex, face.vertex_count, face.plane, true);
        blocked = blocked || (t2 > eps && t2 < 1.0 - eps);
        if (t1 > lo && nearer(t1, f, best_t, best)) {
            best_t = t1;
            best = f;
        }
    }
    results[at + 4u] = best;
    results[at + 5u] = best == NO_FACE ? 0u : floatBitsToUint(best_t);
    results[at + 8u] = blocked ? 1u : 0u;
}

void main() {
    uint first = gl_GlobalInvocationID.x * uint(PACKET);
    if (first >= pc.ray_count) {
        return;
    }
    uint end = min(first + uint(PACKET), pc.ray_count);
    if (pc.face_first == 0u) {
        vec3 o[PACKET];
        vec3 d[PACKET];
        uint exclude[PACKET];
        uint live = 0u;
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            uint i = min(first + uint(r), pc.ray_count - 1u);
            o[r] = rays[i].origin.xyz;
            d[r] = rays[i].dir.xyz;
            exclude[r] = floatBitsToUint(rays[i].origin.w);
            if (first + uint(r) < pc.ray_count) {
                live |= 1u << r;
            }
        }
        // Nearest hits (q = 0), then blocked segments (q = 1), from one call site of each walk:
        // inlined twice, the walks would make the optimised module larger than the plain one.
        [[dont_unroll]] for (int q = 0; q < 2; ++q) {
            bool shadow = q == 1;
            float eps = shadow ? frame.shadow_eps : 0.0;
            float packet_t[PACKET];
            uint packet_f[PACKET];
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                packet_t[r] = shadow ? 1.0 : 3.0e38;
            }
            uint found = packet_walk(o, d, exclude, live, shadow, eps, packet_t, packet_f);
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                uint at = 9u * (first + uint(r));
                bool packet_hit = (found & (1u << r)) != 0u;
                if (first + uint(r) < pc.ray_count && shadow) {
                    results[at + 7u] = packet_hit ? 1u : 0u;
                } else if (first + uint(r) < pc.ray_count) {
                    results[at + 2u] = packet_hit ? packet_f[r] : NO_FACE;
                    results[at + 3u] = packet_hit ? floatBitsToUint(packet_t[r]) : 0u;
                }
            }
        }
        for (uint i = first; i < end; ++i) {
            uint at = 9u * i;
            vec3 oi = rays[i].origin.xyz;
            vec3 di = rays[i].dir.xyz;
            uint ex = floatBitsToUint(rays[i].origin.w);
            [[dont_unroll]] for (int q = 0; q < 2; ++q) {
                bool shadow = q == 1;
                float walk_t = shadow ? 1.0 : 3.0e38;
                uint walk_f = bvh_walk(oi, di, ex, shadow, shadow ? frame.shadow_eps : 0.0, walk_t);
                if (shadow) {
                    results[at + 6u] = walk_f != NO_FACE ? 1u : 0u;
                } else {
                    results[at] = walk_f;
                    results[at + 1u] = walk_f == NO_FACE ? 0u : floatBitsToUint(walk_t);
                }
            }
            results[at + 4u] = NO_FACE;
            results[at + 5u] = 0u;
            results[at + 8u] = 0u;
        }
    }
    for (uint i = first; i < end; ++i) {
        every_face(i);
    }
}
