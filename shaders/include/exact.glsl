// Shading along a known path: the planes of the path's faces are intersected in order, with no
// BVH search. The arithmetic of each hit is that of intersect_face, so on a pixel whose ray really
// follows the path the result equals the reference tracer's bit for bit.
// The includer declares `paths` (uint[]: the concatenated leaf paths).
#ifndef EXACT_GLSL
#define EXACT_GLSL

#include "trace.glsl"

// Where a traced leaf's known path ends: the ray arriving at level `level` (from 1) after the
// path's mirrors, their weight, and the last of them (NO_FACE at level 1); and which of the
// path's glass faces (bit k of glass_lo, glass_hi: the face at index k) leave a refracted ray.
struct Tail {
    bool traced;
    vec3 o;
    vec3 d;
    vec3 weight;
    uint exclude;
    uint level;
    uint glass_lo;  // bits 0..31
    uint glass_hi;  // bits 32..63
};

// Where the ray (o, d) meets the plane of `face`, with intersect_face's arithmetic.
vec3 path_point(Face face, vec3 o, vec3 d) {
    precise float denom = dot(face.plane.xyz, d);
    return o + d * plane_hit(face.plane, o, denom);
}

// Shades along the path at `offset` (length `len`); a path ending in TRACED stops there, with
// the ray to trace on in `tail` (the hash then holds only the known mirrors). At a glass face the
// path goes on reflected (weight * R), as the reference's tree does first, and ends where that
// weight falls below the cut; the face's refracted ray is marked in tail.glass_lo / glass_hi.
PathResult follow_path(vec3 o, vec3 d, uint offset, uint len, out Tail tail) {
    PathResult r = empty_result();
    vec3 weight = vec3(1.0);
    tail.traced = false;
    tail.exclude = NO_FACE;
    tail.level = 0u;
    tail.glass_lo = 0u;
    tail.glass_hi = 0u;
    uint waiting = 0u;
    for (uint k = 0u; k < len; ++k) {
        uint f = paths[offset + k];
        if (f == TRACED) {
            tail.traced = true;
            tail.level = k + 1u;
            break;
        }
        r.hash = path_hash_push(r.hash, f);
        if (f == BACKGROUND) {
            r.color += weight * frame.background.rgb;
            break;
        }
        Face face = load_face(f);
        vec3 p = path_point(face, o, d);
        r.color += weight * shade_local(f, p, k + 1u, r.shadow_rays, r.shadow_mask);
        if (k + 1u < len) {
            if (is_glass(face)) {
                vec3 td;
                vec3 wt;
                float R = glass_weights(face, d, weight, td, wt);
                r.glass_hits += 1u;
                if (refracted_kept(R, wt, waiting)) {
                    waiting += 1u;
                    if (k < 32u) {
                        tail.glass_lo |= 1u << k;
                    } else {
                        tail.glass_hi |= 1u << (k - 32u);
                    }
                }
                weight *= R;
                if (weight_max(weight) < GLASS_CUTOFF) {
                    // The reference drops the rest of the reflected path.
                    break;
                }
                d = reflect(d, face.plane.xyz);
                o = p;
            } else {
                reflect_step(face, load_material(face.material), p, o, d, weight);
            }
            tail.exclude = f;
            r.reflection_rays += 1u;
        }
    }
    tail.o = o;
    tail.d = d;
    tail.weight = weight;
    return r;
}

// Shades along a known path; a traced leaf's pixel gets only its mirrors' part (a pass that
// traces the tail overwrites it).
PathResult shade_along_path(vec3 o, vec3 d, uint offset, uint len) {
    Tail tail;
    return follow_path(o, d, offset, len, tail);
}

// The refracted ray of the glass face at index `g` of the path at `offset`: the path followed
// again (geometry and weights only, with follow_path's arithmetic) to that face, then its split.
void refracted_at(vec3 o, vec3 d, uint offset, uint g, out vec3 p, out vec3 td, out vec3 wt) {
    vec3 weight = vec3(1.0);
    for (uint k = 0u; k < g; ++k) {
        Face face = load_face(paths[offset + k]);
        vec3 q = path_point(face, o, d);
        if (is_glass(face)) {
            vec3 t_unused;
            vec3 w_unused;
            weight *= glass_weights(face, d, weight, t_unused, w_unused);
            d = reflect(d, face.plane.xyz);
            o = q;
        } else {
            reflect_step(face, load_material(face.material), q, o, d, weight);
        }
    }
    Face face = load_face(paths[offset + g]);
    p = path_point(face, o, d);
    glass_weights(face, d, weight, td, wt);
}

// Shades along a known path and, for a traced leaf, traces the rest as the reference does: the
// tail ray first, then the refracted rays of the path's glass faces, deepest first (the order in
// which the reference's stack gives them back).
PathResult shade_or_trace(vec3 o, vec3 d, uint offset, uint len) {
    Tail tail;
    PathResult r = follow_path(o, d, offset, len, tail);
    // One call of trace_on for all of them, since each call site is a copy of the whole tracer.
    bool tail_left = tail.traced;
    uint glass_hi = tail.glass_hi;
    uint glass_lo = tail.glass_lo;
    while (true) {
        vec3 ro = tail.o;
        vec3 rd = tail.d;
        vec3 rw = tail.weight;
        uint exclude = tail.exclude;
        uint level = tail.level;
        if (tail_left) {
            tail_left = false;
        } else if (EFFECT_REFRACTION && (glass_hi | glass_lo) != 0u) {
            uint g;
            if (glass_hi != 0u) {
                uint b = uint(findMSB(glass_hi));
                glass_hi &= ~(1u << b);
                g = 32u + b;
            } else {
                uint b = uint(findMSB(glass_lo));
                glass_lo &= ~(1u << b);
                g = b;
            }
            refracted_at(o, d, offset, g, ro, rd, rw);
            exclude = paths[offset + g];
            level = g + 2u;
            r.refraction_rays += 1u;
        } else {
            break;
        }
        trace_on(r, ro, rd, rw, exclude, level, frame.max_level);
    }
    return r;
}

#endif
