#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact`'s closed form for the *listed* pieces, whose pixels do not all see the same lights (the
// others are shaded by shade_spans.comp with one light mask each, or cut into shadow pieces that
// are: src/shadow.rs). One invocation per (piece, pixel row, chunk of CF_CHUNK columns)
// finds the piece's exact span on its row (spans.glsl), writes the leaf slot of every pixel and
// shades it in closed form from its leaf's constants (src/closed_form.rs), which it loads once:
// per level a dot product and a division give the hit in the path's unfolded space, Lambert and
// Schlick are dot products there, and the shadow tests use the piece's occluder lists with the
// world point. On llvmpipe loads from per-lane addresses are what a pass pays for, so per pixel
// this loads only the occluder pairs of shadow-casting lights (docs/lavapipe.md).
// With WRITE_MASKS it also writes the shadow masks that exact-aa's edge pass reads.
layout(local_size_x = 64) in;

#include "cut.glsl"
#include "scene.glsl"

layout(std430, set = 0, binding = 7) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 8) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 9) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 10) readonly buffer Jobs { uvec2 jobs[]; };  // piece, row | chunk << 16
layout(std430, set = 0, binding = 11) readonly buffer LeafForms { uvec4 leaf_forms[]; };
layout(std430, set = 0, binding = 12) readonly buffer Forms { vec4 forms[]; };
layout(std430, set = 0, binding = 14) readonly buffer OccluderPieces { uvec4 occluder_pieces[]; };
layout(std430, set = 0, binding = 15) readonly buffer OccluderPairs { uvec2 occluder_pairs[]; };
layout(std430, set = 0, binding = 16) readonly buffer OccluderTestAt { uint occluder_test_at[]; };
layout(std430, set = 0, binding = 17) readonly buffer OccluderTests { vec4 occluder_tests[]; };
layout(std430, set = 0, binding = 18) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 30) writeonly buffer Rgba8 { uint rgba8[]; };
#include "store.glsl"
layout(std430, set = 0, binding = 19) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 20) buffer Counters { RayCounters counters; };
layout(std430, set = 0, binding = 21) writeonly buffer Masks { uint masks[]; };

layout(push_constant) uniform Push {
    uint job_count;
    uint jobs_per_row;
} pc;

#include "spans.glsl"
#include "occluders.glsl"

// Columns per job (render::exact::cf_chunk): llvmpipe ends an invocation's loops after 65,535
// iterations of all its loops together, so a job must not loop over a whole row of pixels times
// their occluder lists and edges: 16 columns with shadow lists, 64 without.
layout(constant_id = 16) const int CF_CHUNK = 16;
// Longest run of pixels whose shadow answers are kept as the bits of one uint.
const int CF_RUN = 32;
const uint CF_MAX_LEVELS = 6u;  // closed_form::MAX_LEVELS
const uint CF_MAX_LIGHTS = 4u;  // closed_form::MAX_LIGHTS
const uint CF_SLOTS = 6u + 2u * CF_MAX_LIGHTS;
const uint ENDS_IN_BACKGROUND = 1u;  // closed_form::ENDS_IN_BACKGROUND
// Levels unrolled: min(max level, CF_MAX_LEVELS), so shallow scenes pay for their own depth.
layout(constant_id = 15) const uint CF_LEVELS = 6u;
// Writes the shadow masks (for exact-aa, whose edge pass reads them), as shade_local sets them.
layout(constant_id = 13) const bool WRITE_MASKS = false;

// The world point (GPU coordinates) of pixel column i of `row` on level k's face.
#define WORLD_AT(k, d) vec3(dot(cf[(k) * CF_SLOTS + 1u], vec4((d) * (cf[(k) * CF_SLOTS].w / dot(cf[(k) * CF_SLOTS].xyz, (d))), 1.0)), \
                            dot(cf[(k) * CF_SLOTS + 2u], vec4((d) * (cf[(k) * CF_SLOTS].w / dot(cf[(k) * CF_SLOTS].xyz, (d))), 1.0)), \
                            dot(cf[(k) * CF_SLOTS + 3u], vec4((d) * (cf[(k) * CF_SLOTS].w / dot(cf[(k) * CF_SLOTS].xyz, (d))), 1.0)))

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uint reflection_rays = 0u;
    uint shadow_rays = 0u;
    uint p = jobs[job].x;
    int row = int(jobs[job].y & 0xffffu);
    int chunk = int(jobs[job].y >> 16);
    Piece piece = pieces[p];
    int width = int(frame.width);
    int lo;
    int hi;
    span_window(piece, width, lo, hi);
    lo = max(lo, max(chunk * CF_CHUNK, int(frame.tile_x)));
    hi = min(hi, min((chunk + 1) * CF_CHUNK, int(frame.tile_x + frame.tile_w)));
    narrow_span(piece, width, frame.inv_width, span_pixel_y(row, int(frame.height), frame.inv_height), lo, hi);
    if (lo >= hi) {
        // Most jobs of a piece whose box it fills badly: nothing to load.
        return;
    }
    uint base = tile_index(0, row);
    uint slot = piece.leaf;
    // Its jobs are of listed pieces only: traced leaves, the leaves the closed form does not suit
    // and the pieces of the walk pass get their ids from shade_spans.comp (IDS_ONLY).
    uvec4 form = leaf_forms[slot];
    uint hits = form.y;
    bool background = (form.z & ENDS_IN_BACKGROUND) != 0u;
    // From the frame, not LIGHT_COUNT: naga reads no spec-constant arithmetic.
    uint stride = 6u + 2u * frame.light_count;
    // The leaf's constants, loaded once for the job (the loops unroll: constant indices keep
    // them in registers).
    vec4 cf[CF_MAX_LEVELS * CF_SLOTS];
    for (uint k = 0u; k < CF_LEVELS; ++k) {
        uint at = form.x + k * stride;
        bool used = k < hits;
        for (uint s = 0u; s < 6u; ++s) {
            cf[k * CF_SLOTS + s] = used ? forms[at + s] : vec4(0.0);
        }
        // Only the scene's lights (a loop over LIGHT_COUNT unrolls to it).
        for (uint j = 0u; j < LIGHT_COUNT; ++j) {
            cf[k * CF_SLOTS + 6u + 2u * j] = used ? forms[at + 6u + 2u * j] : vec4(0.0);
            cf[k * CF_SLOTS + 7u + 2u * j] = used ? forms[at + 7u + 2u * j] : vec4(0.0);
        }
    }
    uvec4 occ = occluder_pieces[p];
    float eps = frame.shadow_eps;
    // Runs of pixels that share one occluder cell: per run and (level, light), the list is walked
    // once, each test's planes loaded once for all the run's pixels, and the answers kept as bits.
    int a = lo;
    while (a < hi) {
        shading_at_info(occ, pixel_ndc(uvec2(uint(a), uint(row))));
        uint cell = shading_pairs;
        int b = a + 1;
        while (b < hi && b - a < CF_RUN) {
            shading_at_info(occ, pixel_ndc(uvec2(uint(b), uint(row))));
            if (shading_pairs != cell) {
                break;
            }
            ++b;
        }
        uint blocked[CF_MAX_LEVELS * CF_MAX_LIGHTS];
        uint tested = 0u;
        for (uint k = 0u; k < CF_LEVELS; ++k) {
            for (uint j = 0u; j < LIGHT_COUNT; ++j) {
                uint bits = 0u;
                float flags = cf[k * CF_SLOTS + 4u].w;
                bool lambert = flags == 1.0 || flags == 3.0;
                // Spec constants are tested on their own: naga reads no OpSpecConstantOp.
                bool shadows = false;
                if (EFFECT_SHADOWS) {
                    shadows = k < hits && lambert && cf[k * CF_SLOTS + 6u + 2u * j].w != 0.0 && cell != WALK_BVH;
                }
                if (EFFECT_LAMBERT && shadows) {
                    uvec2 pair = occluder_pairs[cell + k * LIGHT_COUNT + j];
                    if (pair.y == SHADOWED) {
                        bits = 0xffffffffu;
                    } else if (pair.y != 0u && pair.y != WALK_BVH) {
                        tested |= 1u << (k * CF_MAX_LIGHTS + j);
                        // The run's world points on this level's face, once for all its tests.
                        vec3 wp[CF_RUN];
                        for (int i = a; i < b; ++i) {
                            vec3 d = primary_dir(pixel_ndc(uvec2(uint(i), uint(row))));
                            wp[i - a] = WORLD_AT(k, d);
                        }
                        for (uint o = 0u; o < pair.y; ++o) {
                            uint at = occluder_test_at[pair.x + o];
                            vec4 plane = occluder_tests[at];
                            vec4 info = occluder_tests[at + 1u];
                            uint hit = 0u;
                            for (int i = a; i < b; ++i) {
                                vec3 w = wp[i - a];
                                precise float dp = dot(plane.xyz, w) - plane.w;
                                precise float t = dp / (dp - info.x);
                                if (t > eps && t < 1.0 - eps) {
                                    hit |= 1u << uint(i - a);
                                }
                            }
                            uint edges = floatBitsToUint(info.y);
                            for (uint e = 0u; e < edges && hit != 0u; ++e) {
                                vec4 m = occluder_tests[at + 2u + e];
                                for (int i = a; i < b; ++i) {
                                    vec3 w = wp[i - a];
                                    precise float sd = dot(m.xyz, w) - m.w;
                                    if (sd > 0.0) {
                                        hit &= ~(1u << uint(i - a));
                                    }
                                }
                            }
                            bits |= hit;
                        }
                    }
                }
                blocked[k * CF_MAX_LIGHTS + j] = bits;
            }
        }
        for (int i = a; i < b; ++i) {
            vec2 q = pixel_ndc(uvec2(uint(i), uint(row)));
            vec3 d = primary_dir(q);
            uint bit = 1u << uint(i - a);
            vec3 color = vec3(0.0);
            vec3 weight = vec3(1.0);
            uint shadow_mask = 0u;
            for (uint k = 0u; k < CF_LEVELS; ++k) {
                if (k < hits) {
                    vec4 plane = cf[k * CF_SLOTS];
                    float den = dot(plane.xyz, d);
                    vec3 h = d * (plane.w / den);
                    vec4 amb = cf[k * CF_SLOTS + 4u];
                    vec3 c = amb.rgb;
                    bool lambert = amb.w == 1.0 || amb.w == 3.0;
                    bool fresnel = amb.w >= 2.0;
                    if (EFFECT_LAMBERT && lambert) {
                        for (uint j = 0u; j < LIGHT_COUNT; ++j) {
                            vec4 light = cf[k * CF_SLOTS + 6u + 2u * j];
                            vec3 l = light.xyz - h;
                            float dist2 = dot(l, l);
                            float cosine = dot(plane.xyz, l) * inversesqrt(dist2);
                            if (cosine <= 0.0) {
                                continue;
                            }
                            if ((tested & (1u << (k * CF_MAX_LIGHTS + j))) != 0u) {
                                shadow_rays += 1u;
                            }
                            if ((blocked[k * CF_MAX_LIGHTS + j] & bit) != 0u) {
                                shadow_mask |= 1u << ((j + (k + 1u) * 5u) & 31u);
                                continue;
                            }
                            c += cf[k * CF_SLOTS + 7u + 2u * j].rgb * (cosine / dist2);
                        }
                    }
                    color += weight * c;
                    if (k + 1u < hits || background) {
                        vec4 tint_ks = cf[k * CF_SLOTS + 5u];
                        float ks = tint_ks.w;
                        if (EFFECT_FRESNEL && fresnel) {
                            float cs = clamp(-den, 0.0, 1.0);
                            float x = 1.0 - cs;
                            ks = ks + (1.0 - ks) * (x * x) * (x * x) * x;
                        }
                        weight *= tint_ks.rgb * ks;
                        reflection_rays += 1u;
                    }
                }
            }
            if (background) {
                color += weight * frame.background.rgb;
            }
            store_color(base + uint(i), color);
            ids[base + uint(i)] = slot;
            if (WRITE_MASKS) {
                masks[base + uint(i)] = shadow_mask;
            }
        }
        a = b;
    }
    if (reflection_rays > 0u) {
        atomicAdd(counters.reflection, reflection_rays);
    }
    if (shadow_rays > 0u) {
        atomicAdd(counters.shadow, shadow_rays);
    }
}
