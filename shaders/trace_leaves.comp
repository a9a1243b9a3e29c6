#version 450
#extension GL_GOOGLE_include_directive : require
// The traced leaves of every segmented mode, traced per pixel from where their known path ends
// (include/walk_pass.glsl).
#define TRACE_TAIL_PASS
#include "walk_pass.glsl"
