// The store of a pixel's final colour, for the passes that write one (shade_spans,
// shade_spans_listed, shade_exact, shade_exact_walk, trace_leaves, raster_interp): linear f32 in
// `colors` (EXR outputs, the tests, exact-aa's edge pass), or packed 8-bit sRGB in `rgba8` where
// the output is 8-bit. Packed, a pixel stores one 32-bit value instead of four (llvmpipe scatters a
// store lane by lane, component by component), reads back a quarter of the bytes, and needs no
// encoding on the CPU. The includer declares `colors` and `rgba8` first.
#ifndef STORE_GLSL
#define STORE_GLSL

#include "color.glsl"

// Set through render::SPEC_STORE_RGBA8 where the render's output is 8-bit.
layout(constant_id = 20) const bool STORE_RGBA8 = false;
// Off through render::SPEC_WRITE_IDS where no one reads the leaf slots: exact's span passes then
// store the colour alone, one scattered store a pixel fewer.
layout(constant_id = 21) const bool WRITE_IDS = true;

void store_color(uint index, vec3 c) {
    if (STORE_RGBA8) {
        rgba8[index] = pack_srgb8(c);
    } else {
        colors[index] = vec4(c, 1.0);
    }
}

#endif
