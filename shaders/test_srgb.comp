#version 450
#extension GL_GOOGLE_include_directive : require
// Harness kernel: pack_srgb8 (color.glsl) of arbitrary linear values, the red channel from
// `values[i]`, green and blue from the values half and a quarter of the way on. Used by the test
// of the packed encoding's accuracy.
layout(local_size_x = 64) in;

#include "color.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Values { float values[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Packed { uint packed[]; };

layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    vec3 c = vec3(values[i], values[(i + pc.count / 2u) % pc.count], values[(i + pc.count / 4u) % pc.count]);
    packed[i] = pack_srgb8(c);
}
