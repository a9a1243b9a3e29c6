// BVH traversal, shadow tests and the iterative shading loop shared by the reference tracer and
// the representative rays, so both run the very same code. Twin: src/cpu/trace_reference.rs.
#ifndef TRACE_GLSL
#define TRACE_GLSL

#include "scene.glsl"
#include "intersect.glsl"
#include "path.glsl"

const uint NO_FACE = 0xffffffffu;
const int STACK_SIZE = 64;

bool box_hit(BvhNode n, vec3 o, vec3 inv_d, float t_max) {
    vec3 t0 = (n.lo - o) * inv_d;
    vec3 t1 = (n.hi - o) * inv_d;
    vec3 tn = min(t0, t1);
    vec3 tf = max(t0, t1);
    float t_near = max(max(tn.x, tn.y), max(tn.z, 0.0));
    float t_far = min(min(tf.x, tf.y), tf.z);
    // A few ulps of slack (Ize, "Robust BVH ray traversal"): the slab products round, and a box
    // whose face holds a hit at exactly t_max (a coplanar tie) must still be visited.
    const float slack = 1.0 + 8.0 * 1.2e-7;
    return t_near <= t_far * slack && t_near <= t_max * slack;
}

// Reciprocal direction with zero components replaced by a tiny value of the same sign, so that
// the slab test never computes 0 * inf.
vec3 safe_inverse(vec3 d) {
    const float tiny = 1e-30;
    vec3 s = mix(d, sign(d + vec3(tiny * 0.5)) * tiny, lessThan(abs(d), vec3(tiny)));
    return 1.0 / s;
}

// The tie rule of the nearest-hit walks: a hit at t by face f is nearer than the best so far
// (best_t, by face best) when it is closer, or as close by a lower face id, so that exact ties
// (coplanar overlapping faces) go to the lowest id whatever the BVH's order, as in the
// segmentation and the CPU twin.
bool nearer(float t, uint f, float best_t, uint best) {
    return t < best_t || (t == best_t && f < best);
}

// How far along a ray that leaves mirror `exclude` (from o, on its plane) a hit must be: past
// the point where the ray has risen frame.leave_tolerance times the size of o's coordinates above
// the mirror's plane. The segmentation clips a reflected beam to the open half-space in front of
// the mirror; this is that rule with room for f32 rounding, so a face lying in the mirror's plane
// (the reversed twin of a double-sided face, which faces the reflected ray) is not hit at t ~ 0.
// 0 for a ray that leaves no face.
float leave_t_min(vec3 o, vec3 d, uint exclude) {
    if (exclude == NO_FACE) {
        return 0.0;
    }
    vec4 plane = faces[exclude].plane;
    float rise = dot(d, plane.xyz);
    float size = max(max(abs(o.x), abs(o.y)), max(abs(o.z), abs(plane.w)));
    return rise > 0.0 ? frame.leave_tolerance * size / rise : 0.0;
}

// The one BVH walk of both ray queries, ignoring face `exclude`. With any_hit: the first face
// found that blocks the open segment (eps, 1 - eps) of o + t * d (two-sided: solids block both
// ways), children in stored order. Without: the nearest front-facing hit below best_t and past
// leave_t_min, the
// nearer child first so that best_t shrinks early and culls the farther one, exact ties to the
// lowest face id. NO_FACE when there is none. Every call passes a constant any_hit, so each
// inlined copy keeps only its own branch.
uint bvh_walk(vec3 o, vec3 d, uint exclude, bool any_hit, float eps, inout float best_t) {
    vec3 inv_d = safe_inverse(d);
    float lo = any_hit ? eps : leave_t_min(o, d, exclude);
    uint best = NO_FACE;
    uint stack[STACK_SIZE];
    int sp = 0;
    uint node = 0u;
    while (true) {
        BvhNode n = nodes[node];
        if (box_hit(n, o, inv_d, best_t)) {
            if (n.count >= INNER_NODE) {
                bool right_first = !any_hit && d[n.count & 3u] < 0.0;
                uint left = node + 1u;
                if (sp < STACK_SIZE) {
                    stack[sp++] = right_first ? left : n.right_or_first;
                }
                node = right_first ? n.right_or_first : left;
                continue;
            }
            for (uint k = 0u; k < n.count; ++k) {
                uint f = face_order[n.right_or_first + k];
                if (f == exclude) {
                    continue;
                }
                Face face = faces[f];
                float t = intersect_face(o, d, face.first_vertex, face.vertex_count, face.plane, !any_hit);
                if (any_hit) {
                    if (t > lo && t < 1.0 - eps) {
                        return f;
                    }
                } else if (t > lo && nearer(t, f, best_t, best)) {
                    best_t = t;
                    best = f;
                }
            }
        }
        if (sp == 0) {
            break;
        }
        node = stack[--sp];
    }
    return best;
}

// Nearest front-facing face along (o, d), ignoring `exclude`; NO_FACE on a miss.
uint nearest_hit(vec3 o, vec3 d, uint exclude, out float t_hit) {
    float best_t = 3.0e38;
    uint f = bvh_walk(o, d, exclude, false, 0.0, best_t);
    t_hit = best_t;
    return f;
}

// Whether any face but `from` blocks the segment p -> p + l (two-sided: solids block both ways).
bool occluded(vec3 p, vec3 l, uint from) {
    float t_max = 1.0;
    return bvh_walk(p, l, from, true, frame.shadow_eps, t_max) != NO_FACE;
}

// The shadow test of shade_local: the BVH any-hit walk, one ray. An includer may define
// LIGHT_OCCLUDED to a function with this signature that answers the same question faster from
// what it knows (exact modes: the occluder list of the pixel's piece, occluders.glsl), with the
// same answer up to rounding.
bool bvh_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays) {
    shadow_rays += 1u;
    return occluded(p, l, from);
}

// The shadow_mask bit of light i at the level-th face of a path.
uint shadow_bit(uint i, uint level) {
    return 1u << ((i + level * 5u) & 31u);
}

#ifndef LIGHT_OCCLUDED
#define LIGHT_OCCLUDED bvh_light_occluded
#endif

// The Lambert cosine at point p (normal n) towards `light`, with the segment l from p to the light
// and its squared length; not positive where the face turns away from the light.
float light_cosine(vec3 n, vec3 p, Light light, out vec3 l, out float dist2) {
    l = light.position - p;
    dist2 = dot(l, l);
    return dot(n, l) * inversesqrt(dist2);
}

// What an unshadowed light adds to a point of base colour `base` (material kd), at the given
// cosine and squared distance.
vec3 light_term(vec3 base, float kd, Light light, float cosine, float dist2) {
    return base * light.intensity.rgb * (kd * cosine / dist2);
}

// Ambient plus Lambert from every light (shadow-tested where the light asks) at point p of face f,
// the level-th face of the path (from 1). Sets bit (light index + 5 * level) of shadow_mask for
// each light found occluded, so that a later pass can tell shadow edges from the ID buffer and
// these masks alone.
vec3 shade_local(uint f, vec3 p, uint level, inout uint shadow_rays, inout uint shadow_mask) {
    Face face = faces[f];
    Material m = materials[face.material];
    vec3 base = m.color_kd.rgb;
    vec3 c = frame.ambient.rgb * base;
    if (EFFECT_LAMBERT && m.color_kd.a > 0.0) {
        for (uint i = 0u; i < LIGHT_COUNT; ++i) {
            Light light = lights[i];
            vec3 l;
            float dist2;
            float cosine = light_cosine(face.plane.xyz, p, light, l, dist2);
            if (cosine <= 0.0) {
                continue;
            }
            if (EFFECT_SHADOWS && light.shadows != 0u) {
                if (LIGHT_OCCLUDED(p, l, f, level, i, shadow_rays)) {
                    shadow_mask |= shadow_bit(i, level);
                    continue;
                }
            }
            c += light_term(base, m.color_kd.a, light, cosine, dist2);
        }
    }
    return c;
}

// Reflection weight of a face (material m) for a ray arriving along d: ks * tint, with Schlick's
// Fresnel (F0 = ks) where the material asks for it.
vec3 reflection_weight_of(Face face, Material m, vec3 d) {
    float k = m.tint_ks.a;
    if (EFFECT_FRESNEL && (face.flags & FACE_FRESNEL) != 0u) {
        float c = clamp(-dot(face.plane.xyz, d), 0.0, 1.0);
        float x = 1.0 - c;
        k = k + (1.0 - k) * (x * x) * (x * x) * x;
    }
    return m.tint_ks.rgb * k;
}

// reflection_weight_of face f.
vec3 reflection_weight(uint f, vec3 d) {
    Face face = faces[f];
    return reflection_weight_of(face, materials[face.material], d);
}

// The reflection step of every path loop (the one-ray tracer's, the packets', the known paths'):
// at mirror `face` (material m), hit at p, the ray's weight takes the reflectance, its direction
// the mirror law and its origin the hit. The one-ray and packet loops stay twins around it, since
// GLSL has no generics over a ray and an array of rays.
void reflect_step(Face face, Material m, vec3 p, inout vec3 o, inout vec3 d, inout vec3 weight) {
    weight *= reflection_weight_of(face, m, d);
    d = reflect(d, face.plane.xyz);
    o = p;
}


// Whether a path that reaches `face` at `level` goes on by reflection.
bool reflects_on(Face face, uint level, uint max_level) {
    // Spec constants are tested on their own: naga cannot read OpSpecConstantOp (e.g. a `!`).
    bool reflects = false;
    if (EFFECT_REFLECTION) {
        reflects = (face.flags & FACE_MIRROR) != 0u && level < max_level;
    }
    return reflects;
}

struct PathResult {
    vec3 color;
    uint hash;
    uint reflection_rays;
    uint shadow_rays;
    uint shadow_mask;
};

PathResult empty_result() {
    PathResult r;
    r.color = vec3(0.0);
    r.hash = PATH_HASH_START;
    r.reflection_rays = 0u;
    r.shadow_rays = 0u;
    r.shadow_mask = 0u;
    return r;
}

// Traces a ray from o along unit d, arriving at level first_level with the weight `weight` of
// the mirrors before it (exclude: the last of them, or NO_FACE), down to max_level, adding to r:
// ambient + Lambert at every hit, plus the reflected ray's radiance weighted by reflection_weight
// at mirrors (a loop carrying the weight). trace_path starts it at level 1; the traced leaves of
// the segmented modes start it where their known path ends.
void trace_on(inout PathResult r, vec3 o, vec3 d, vec3 weight, uint exclude, uint first_level, uint max_level) {
    for (uint level = first_level; level <= max_level; ++level) {
        float t;
        uint f = nearest_hit(o, d, exclude, t);
        if (f == NO_FACE) {
            r.color += weight * frame.background.rgb;
            r.hash = path_hash_push(r.hash, BACKGROUND);
            break;
        }
        r.hash = path_hash_push(r.hash, f);
        vec3 p = o + d * t;
        r.color += weight * shade_local(f, p, level, r.shadow_rays, r.shadow_mask);
        Face face = faces[f];
        if (!reflects_on(face, level, max_level)) {
            break;
        }
        reflect_step(face, materials[face.material], p, o, d, weight);
        exclude = f;
        r.reflection_rays += 1u;
    }
}

// Traces a ray from o along unit d down to max_level (see trace_on).
PathResult trace_path(vec3 o, vec3 d, uint max_level) {
    PathResult r = empty_result();
    trace_on(r, o, d, vec3(1.0), NO_FACE, 1u, max_level);
    return r;
}

#endif
