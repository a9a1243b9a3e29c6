#version 450
#extension GL_GOOGLE_include_directive : require
// The reference tracer for scenes with glass (include/reference.glsl): a ray tree that branches
// at glass is traced ray by ray (trace_path), the rest as without glass.
#define PACKET_GLASS
#include "reference.glsl"
