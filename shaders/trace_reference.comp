#version 450
#extension GL_GOOGLE_include_directive : require
// The reference tracer for scenes without glass (include/reference.glsl). Its module holds no
// glass path: the one-ray tracer that glass takes would be translated with it by the driver,
// which does so for every pipeline in every process (docs/lavapipe.md, pipeline creation).
#include "reference.glsl"
