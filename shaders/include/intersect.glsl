// Ray / convex-face intersection, twin of `intersect_face` in src/trace.rs (see there for why it is watertight).
// Needs, before inclusion: a readonly buffer array `vertices` of vec4 (xyz used).
#ifndef INTERSECT_GLSL
#define INTERSECT_GLSL

// Index of the largest component of |d|.
int max_dim(vec3 a) {
    return (a.x >= a.y) ? ((a.x >= a.z) ? 0 : 2) : ((a.y >= a.z) ? 1 : 2);
}

// The shear of ray direction d that the edge functions use: the dominant axis kz, the two others
// kx and ky, and the slopes s = (d[kx], d[ky]) / d[kz].
struct Shear {
    int kx;
    int ky;
    int kz;
    float sx;
    float sy;
};

Shear ray_shear(vec3 d) {
    Shear s;
    s.kz = max_dim(abs(d));
    s.kx = (s.kz + 1) % 3;
    s.ky = (s.kx + 1) % 3;
    precise float sx = d[s.kx] / d[s.kz];
    precise float sy = d[s.ky] / d[s.kz];
    s.sx = sx;
    s.sy = sy;
    return s;
}

// Vertex v seen from ray origin o, projected along the sheared ray onto the (kx, ky) plane.
vec2 sheared(Shear s, vec3 v, vec3 o) {
    vec3 b = v - o;
    precise float qx = b[s.kx] - s.sx * b[s.kz];
    precise float qy = b[s.ky] - s.sy * b[s.kz];
    return vec2(qx, qy);
}

// The edge function of the projected edge p -> q: its sign says on which side of the edge the
// ray passes. `precise` keeps it free of fused multiply-adds, so that the two faces sharing an
// edge compute exactly opposite values.
float edge_function(vec2 p, vec2 q) {
    precise float e = q.x * p.y - q.y * p.x;
    return e;
}

// The includer defines `vec3 load_vertex(uint i)`.
// Ray parameter of the hit with plane (n, w) of ray (o, d), given denom = n·d (not 0).
float plane_hit(vec4 plane, vec3 o, float denom) {
    precise float t = (plane.w - dot(plane.xyz, o)) / denom;
    return t;
}

// Whether a face in `plane` can be hit by a ray with denom = n·d: not parallel, and (one_sided)
// not arriving from behind.
bool faces_ray(float denom, bool one_sided) {
    return !(denom == 0.0 || (one_sided && denom > 0.0));
}

// The tie rule of the nearest-hit walks: a hit at t by face f is nearer than the best so far
// (best_t, by face best) when it is closer, or as close by a lower face id, so that exact ties
// (coplanar overlapping faces) go to the lowest id whatever the BVH's order, as in the
// segmentation and the CPU twin.
bool nearer(float t, uint f, float best_t, uint best) {
    return t < best_t || (t == best_t && f < best);
}

// Whether a walk counts a hit at t of face f: past lo, and with any_hit before hi, else nearer
// than the best so far (hi, by face best). Always where not `windowed`.
bool hit_counts(float t, bool windowed, bool any_hit, float lo, float hi, uint f, uint best) {
    return !windowed || (t > lo && (any_hit ? t < hi : nearer(t, f, hi, best)));
}

// Ray parameter of the hit of ray (o, d) with the convex polygon of vertices first .. first+count
// in plane (n, w) (n·x = w), or -1.0 for a miss. one_sided rejects rays arriving from behind. A
// walk passes its window (hit_counts): a plane hit it would not count is a miss with no edge
// tests, the same answer, and where every lane of a SIMD group rejects the face its edge loop
// runs no further than its first, masked, iteration.
float intersect_face_in(vec3 o, vec3 d, uint first, uint count, vec4 plane, bool one_sided, bool windowed,
                        bool any_hit, float lo, float hi, uint f, uint best) {
    precise float denom = dot(plane.xyz, d);
    float t = plane_hit(plane, o, denom);
    if (!faces_ray(denom, one_sided) || !(t > 0.0) || !hit_counts(t, windowed, any_hit, lo, hi, f, best)) {
        return -1.0;
    }
    Shear s = ray_shear(d);
    vec2 p = sheared(s, load_vertex(first + count - 1u), o);
    bool has_pos = false;
    bool has_neg = false;
    for (uint i = 0u; i < count; ++i) {
        vec2 q = sheared(s, load_vertex(first + i), o);
        float e = edge_function(p, q);
        has_pos = has_pos || e > 0.0;
        has_neg = has_neg || e < 0.0;
        p = q;
    }
    return has_pos && has_neg ? -1.0 : t;
}

// Ray parameter of the hit of ray (o, d) with the convex polygon of vertices first .. first+count
// in plane (n, w) (n·x = w), or -1.0 for a miss. one_sided rejects rays arriving from behind.
float intersect_face(vec3 o, vec3 d, uint first, uint count, vec4 plane, bool one_sided) {
    return intersect_face_in(o, d, first, count, plane, one_sided, false, false, 0.0, 0.0, 0u, 0u);
}

#endif
