// Linear radiance to 8-bit sRGB, twin of render::image::to_srgb8.
#ifndef COLOR_GLSL
#define COLOR_GLSL

float linear_to_srgb(float x) {
    x = clamp(x, 0.0, 1.0);
    return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

uint pack_srgb8(vec3 c) {
    uvec3 q = uvec3(vec3(linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b)) * 255.0 + 0.5);
    return q.r | (q.g << 8) | (q.b << 16) | (255u << 24);
}

#endif
