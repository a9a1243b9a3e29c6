// Linear radiance to 8-bit sRGB, twin of render::image::to_srgb8.
#ifndef COLOR_GLSL
#define COLOR_GLSL

float linear_to_srgb(float x) {
    x = clamp(x, 0.0, 1.0);
    if (x <= 0.0031308) {
        return 12.92 * x;
    }
    // 1.055 x^(1/2.4) - 0.055 as a degree-5 polynomial in x^(1/4): two square roots instead of
    // pow's log and exp, which cost llvmpipe more than the rest of a packed store. Fitted on
    // [0.0031308, 1], it is within 0.005 of an 8-bit level of the exact curve (so a byte differs
    // from the CPU's only where the exact value is that close to a rounding edge).
    float t = sqrt(sqrt(x));
    return ((((-0.0685472935 * t + 0.2897062) * t - 0.576224566) * t + 1.25370955) * t + 0.162801325) * t
        - 0.0614586174;
}

uint pack_srgb8(vec3 c) {
    uvec3 q = uvec3(vec3(linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b)) * 255.0 + 0.5);
    return q.r | (q.g << 8) | (q.b << 16) | (255u << 24);
}

#endif
