#version 450
#extension GL_GOOGLE_include_directive : require
// The trace fallback's tracer (render::visible): the reference tracer of include/reference.glsl
// whose first level tests each block's bin of projected faces instead of walking the BVH, with
// the walk's own face test and tie rule, so every pixel gets the reference's answer bit for bit.
// One sample per pixel, scenes without glass.
#define PACKET_LIST
#include "reference.glsl"
