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

// Ray parameter of the hit of ray (o, d) with the convex polygon of vertices first .. first+count
// in plane (n, w) (n·x = w), or -1.0 for a miss. one_sided rejects rays arriving from behind.
float intersect_face(vec3 o, vec3 d, uint first, uint count, vec4 plane, bool one_sided) {
    precise float denom = dot(plane.xyz, d);
    if (!faces_ray(denom, one_sided)) {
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
    if (has_pos && has_neg) {
        return -1.0;
    }
    float t = plane_hit(plane, o, denom);
    return t > 0.0 ? t : -1.0;
}

#endif
