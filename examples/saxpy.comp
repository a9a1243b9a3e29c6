#version 450
// The kernel of examples/shader_check.rs, compiled by it at run time (not one of beamseg's
// shaders): y = a * x + y over the first N elements, or y = a * x without ACCUMULATE.

layout(local_size_x = 64) in;

// Set by name from Rust (`("N", SpecValue::U32(n))`, `("ACCUMULATE", SpecValue::Bool(true))`).
layout(constant_id = 0) const uint N = 1;
layout(constant_id = 1) const bool ACCUMULATE = true;

layout(push_constant) uniform Push {
    float a;
} push;

// Bound by block name from Rust (`("Xs", &x)`, `("Ys", &y)`).
layout(std430, binding = 0) readonly buffer Xs {
    float x[];
};
layout(std430, binding = 1) buffer Ys {
    float y[];
};

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= N) {
        return;
    }
    y[i] = push.a * x[i] + (ACCUMULATE ? y[i] : 0.0);
}
