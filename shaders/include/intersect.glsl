// Ray / convex-face intersection, twin of src/cpu/intersect.rs (see there for why it is watertight).
// Needs, before inclusion: a readonly buffer array `vertices` of vec4 (xyz used).
#ifndef INTERSECT_GLSL
#define INTERSECT_GLSL

// Index of the largest component of |d|.
int max_dim(vec3 a) {
    return (a.x >= a.y) ? ((a.x >= a.z) ? 0 : 2) : ((a.y >= a.z) ? 1 : 2);
}

// Ray parameter of the hit of ray (o, d) with the convex polygon vertices[first .. first+count)
// in plane (n, w) (n·x = w), or -1.0 for a miss. one_sided rejects rays arriving from behind.
// `precise` keeps the edge functions free of fused multiply-adds, so that the two faces sharing an
// edge compute exactly opposite values.
float intersect_face(vec3 o, vec3 d, uint first, uint count, vec4 plane, bool one_sided) {
    precise float denom = dot(plane.xyz, d);
    if (denom == 0.0 || (one_sided && denom > 0.0)) {
        return -1.0;
    }
    int kz = max_dim(abs(d));
    int kx = (kz + 1) % 3;
    int ky = (kx + 1) % 3;
    precise float sx = d[kx] / d[kz];
    precise float sy = d[ky] / d[kz];
    vec3 a = vertices[first + count - 1u].xyz - o;
    precise float px = a[kx] - sx * a[kz];
    precise float py = a[ky] - sy * a[kz];
    bool has_pos = false;
    bool has_neg = false;
    for (uint i = 0u; i < count; ++i) {
        vec3 b = vertices[first + i].xyz - o;
        precise float qx = b[kx] - sx * b[kz];
        precise float qy = b[ky] - sy * b[kz];
        precise float e = qx * py - qy * px;
        has_pos = has_pos || e > 0.0;
        has_neg = has_neg || e < 0.0;
        px = qx;
        py = qy;
    }
    if (has_pos && has_neg) {
        return -1.0;
    }
    precise float t = (plane.w - dot(plane.xyz, o)) / denom;
    return t > 0.0 ? t : -1.0;
}

#endif
