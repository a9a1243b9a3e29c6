#version 450
#extension GL_GOOGLE_include_directive : require
// `exact`'s walk pass: the pieces whose occluder lists left a shadow test to the BVH, reshaded
// with the reference's BVH shadow walk (include/walk_pass.glsl).
#include "walk_pass.glsl"
