#version 450
#extension GL_GOOGLE_include_directive : require
// The ground truths' and the trace fallback's tracer in scenes without glass (render::visible):
// the reference tracer of include/reference.glsl whose first level tests each block's bin of
// projected faces instead of walking the BVH, with the walk's own face test and tie rule, so
// every sample gets the BVH walk's answer bit for bit.
#define PACKET_LIST
#include "reference.glsl"
