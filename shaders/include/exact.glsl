// Shading along a known path: the planes of the path's faces are intersected in order, with no
// BVH search. The arithmetic of each hit is that of intersect_face, so on a pixel whose ray really
// follows the path the result equals the reference tracer's bit for bit.
// The includer declares `paths` (uint[]: the concatenated leaf paths).
#ifndef EXACT_GLSL
#define EXACT_GLSL

#include "trace.glsl"

// Where a traced leaf's known path ends: the ray arriving at level `level` (from 1) after the
// path's mirrors, their weight, and the last of them (NO_FACE at level 1); and the refracted
// rays of the glass faces on the path, still to be traced (`sp` of them on `pending`).
struct Tail {
    bool traced;
    vec3 o;
    vec3 d;
    vec3 weight;
    uint exclude;
    uint level;
    Branch pending[GLASS_STACK];
    uint sp;
};

// Where the ray (o, d) meets the plane of `face`, with intersect_face's arithmetic.
vec3 path_point(Face face, vec3 o, vec3 d) {
    precise float denom = dot(face.plane.xyz, d);
    return o + d * plane_hit(face.plane, o, denom);
}

// Shades along the path at `offset` (length `len`); a path ending in TRACED stops there, with
// the ray to trace on in `tail` (the hash then holds only the known mirrors).
PathResult follow_path(vec3 o, vec3 d, uint offset, uint len, out Tail tail) {
    PathResult r = empty_result();
    vec3 weight = vec3(1.0);
    tail.traced = false;
    tail.exclude = NO_FACE;
    tail.sp = 0u;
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
        Face face = faces[f];
        vec3 p = path_point(face, o, d);
        r.color += weight * shade_local(f, p, k + 1u, r.shadow_rays, r.shadow_mask);
        if (k + 1u < len) {
            if (is_glass(face)) {
                // The reflected branch is the known path; the refracted one waits in the tail.
                if (!glass_step(face, p, f, k + 1u, o, d, weight, tail.exclude, tail.pending, tail.sp, r)) {
                    // Its weight fell below the cut: the reference drops the rest of the path.
                    break;
                }
            } else {
                reflect_step(face, materials[face.material], p, o, d, weight);
                tail.exclude = f;
                r.reflection_rays += 1u;
            }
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

// Shades along a known path and, for a traced leaf, traces the rest as the reference does.
PathResult shade_or_trace(vec3 o, vec3 d, uint offset, uint len) {
    Tail tail;
    PathResult r = follow_path(o, d, offset, len, tail);
    if (tail.traced || (EFFECT_REFRACTION && tail.sp > 0u)) {
        // The rest of the tree, as the reference traces it: the tail ray first, then the
        // refracted rays of the path's glass faces, deepest first.
        trace_tree(r, tail.o, tail.d, tail.weight, tail.exclude, tail.level, frame.max_level, tail.pending,
                   tail.sp, tail.traced);
    }
    return r;
}

#endif
