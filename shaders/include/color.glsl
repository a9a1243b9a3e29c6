// Linear radiance to 8-bit sRGB, twin of render::image::to_srgb8.
#ifndef COLOR_GLSL
#define COLOR_GLSL

float linear_to_srgb(float x) {
    x = clamp(x, 0.0, 1.0);
    // 1.055 x^(1/2.4) - 0.055 as a degree-6 polynomial in x^(1/4): two square roots instead of
    // pow's log and exp, which cost llvmpipe more than the rest of a packed store. Fitted for the
    // least largest error on [0.0031308, 1]: over every f32 there it is within 0.0005 of an 8-bit
    // level of the exact curve, so a byte differs from the CPU's only where the exact value is that
    // close to a rounding edge (test: gpu_harness::packed_srgb_is_the_exact_encoding_off_rounding_edges).
    // Both segments are computed and one selected: on llvmpipe the branch cost more than the
    // linear segment's one multiply.
    float t = sqrt(sqrt(x));
    float curve = (((((0.06820587 * t - 0.3184062) * t + 0.6571706) * t - 0.85294145) * t + 1.3659134) * t
                   + 0.13960597) * t - 0.05954678;
    return x <= 0.0031308 ? 12.92 * x : curve;
}

uint pack_srgb8(vec3 c) {
    // Signed conversion: the values lie in [0.5, 255.5], and x86 has no vector f32-to-u32 one.
    ivec3 q = ivec3(vec3(linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b)) * 255.0 + 0.5);
    return uint(q.r | (q.g << 8) | (q.b << 16)) | (255u << 24);
}

#endif
