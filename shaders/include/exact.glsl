// Shading along a known path: the planes of the path's faces are intersected in order, with no
// BVH search. The arithmetic of each hit is that of intersect_face, so on a pixel whose ray really
// follows the path the result equals the reference tracer's bit for bit.
// The includer declares `paths` (uint[]: the concatenated leaf paths).
#ifndef EXACT_GLSL
#define EXACT_GLSL

#include "trace.glsl"

PathResult shade_along_path(vec3 o, vec3 d, uint offset, uint len) {
    PathResult r = empty_result();
    vec3 weight = vec3(1.0);
    for (uint k = 0u; k < len; ++k) {
        uint f = paths[offset + k];
        r.hash = path_hash_push(r.hash, f);
        if (f == BACKGROUND) {
            r.color += weight * frame.background.rgb;
            break;
        }
        Face face = faces[f];
        precise float denom = dot(face.plane.xyz, d);
        precise float t = (face.plane.w - dot(face.plane.xyz, o)) / denom;
        vec3 p = o + d * t;
        r.color += weight * shade_local(f, p, k + 1u, r.shadow_rays, r.shadow_mask);
        if (k + 1u < len) {
            weight *= reflection_weight(f, d);
            d = reflect(d, face.plane.xyz);
            o = p;
            r.reflection_rays += 1u;
        }
    }
    return r;
}

#endif
