#version 450
#extension GL_GOOGLE_include_directive : require
#include "counters.glsl"
// `exact` in closed form for the pieces whose lights are decided as a whole (every pixel of the
// piece sees the same lights at every level of its path: the CPU's `PieceMasks`): one invocation
// per (piece, pixel row) finds the piece's exact span on its row (spans.glsl), as the flat raster
// does, loads its leaf's constants (src/closed_form.rs) and its light mask once, and shades every
// pixel of the span with no shadow test and no storage load. One dispatch shades the leaves of
// one path length (HITS), so a pixel runs only its path's levels and the scene's lights.
// The per-level and per-light constants are named variables, not arrays: on llvmpipe (lanes are
// invocations) a dynamically indexed local array lives in memory, with a load per lane at every
// use (docs/lavapipe.md). The macros below unroll levels and lights by hand for that reason.
// IDS_ONLY writes only the leaf slots: traced leaves and the pieces the walk pass shades.
// Pieces whose lights differ from pixel to pixel are shaded by shade_spans_listed.comp.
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
layout(std430, set = 0, binding = 13) readonly buffer PieceMasks { uint piece_masks[]; };
layout(std430, set = 0, binding = 18) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 30) writeonly buffer Rgba8 { uint rgba8[]; };
#include "store.glsl"
layout(std430, set = 0, binding = 19) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = 20) buffer Counters { RayCounters counters; };
layout(std430, set = 0, binding = 21) writeonly buffer Masks { uint masks[]; };

layout(push_constant) uniform Push {
    uint first_job;     // this dispatch's jobs: jobs[first_job .. first_job + job_count]
    uint job_count;
    uint jobs_per_row;
} pc;

#include "spans.glsl"

// Faces on the path of every leaf this dispatch shades (0: the background alone, up to 6).
layout(constant_id = 15) const uint HITS = 1u;
// Writes only the leaf slots: for traced leaves and the pieces the walk pass shades.
layout(constant_id = 17) const bool IDS_ONLY = false;
// Columns per job (render::exact::LEAN_CHUNK): llvmpipe ends an invocation's loops after 65,535
// iterations, so very wide images split a row into jobs of this many columns.
layout(constant_id = 16) const int CHUNK = 4096;
// Writes the shadow masks (for exact-aa, whose edge pass reads them), as shade_local sets them.
layout(constant_id = 13) const bool WRITE_MASKS = false;
const uint ENDS_IN_BACKGROUND = 1u;  // closed_form::ENDS_IN_BACKGROUND
const uint MASK_LIGHTS = 4u;         // closed_form::MAX_LIGHTS: bit k * 4 + j of a piece mask

// The constants of level K (0-based) of the job's leaf, and per light J its unfolded position,
// its colour and whether the piece is in its shadow at that level.
#define LOAD_LIGHT(K, J)                                                                    \
    vec3 light_pos##K##J = vec3(0.0);                                                       \
    vec3 light_rgb##K##J = vec3(0.0);                                                       \
    bool blocked##K##J = ((mask >> (uint(K) * MASK_LIGHTS + uint(J))) & 1u) != 0u;                \
    if (hits > uint(K) && lights > uint(J)) {                                                     \
        light_pos##K##J = forms[at##K + 6u + 2u * uint(J)].xyz;                                \
        light_rgb##K##J = forms[at##K + 7u + 2u * uint(J)].rgb;                                \
    }
#define LOAD_LEVEL(K)                                                                       \
    uint at##K = form.x + uint(K) * stride;                                                    \
    vec4 plane##K = vec4(0.0, 0.0, -1.0, 1.0);                                              \
    vec4 ambient##K = vec4(0.0);                                                            \
    vec4 tint##K = vec4(0.0);                                                               \
    if (hits > uint(K)) {                                                                      \
        plane##K = forms[at##K];                                                            \
        ambient##K = forms[at##K + 4u];                                                     \
        tint##K = forms[at##K + 5u];                                                        \
    }                                                                                       \
    bool lambert##K = ambient##K.w == 1.0 || ambient##K.w == 3.0;                           \
    bool fresnel##K = ambient##K.w >= 2.0;                                                  \
    bool reflects##K = uint(K) + 1u < hits || background;                                      \
    reflections += (hits > uint(K) && reflects##K) ? 1u : 0u;                                  \
    LOAD_LIGHT(K, 0) LOAD_LIGHT(K, 1) LOAD_LIGHT(K, 2) LOAD_LIGHT(K, 3)

// Lambert from light J at level K's hit h, unless the piece is in its shadow there.
#define SHADE_LIGHT(K, J)                                                                   \
    if (lights > uint(J)) {                                                                    \
        vec3 l = light_pos##K##J - h;                                                       \
        float dist2 = dot(l, l);                                                            \
        float cosine = dot(plane##K.xyz, l) * inversesqrt(dist2);                           \
        if (cosine > 0.0) {                                                                 \
            if (blocked##K##J) {                                                            \
                shadow_mask |= 1u << ((uint(J) + (uint(K) + 1u) * 5u) & 31u);                     \
            } else {                                                                        \
                c += light_rgb##K##J * (cosine / dist2);                                    \
            }                                                                               \
        }                                                                                   \
    }
// Level K of the pixel with unit primary direction d: its hit in the path's unfolded space, its
// light, and the weight of the reflection that goes on.
#define SHADE_LEVEL(K)                                                                      \
    if (hits > uint(K)) {                                                                      \
        float den = dot(plane##K.xyz, d);                                                   \
        vec3 h = d * (plane##K.w / den);                                                    \
        vec3 c = ambient##K.rgb;                                                            \
        if (EFFECT_LAMBERT && lambert##K) {                                                 \
            SHADE_LIGHT(K, 0) SHADE_LIGHT(K, 1) SHADE_LIGHT(K, 2) SHADE_LIGHT(K, 3)         \
        }                                                                                   \
        color += weight * c;                                                                \
        if (reflects##K) {                                                                  \
            float ks = tint##K.w;                                                           \
            if (EFFECT_FRESNEL && fresnel##K) {                                             \
                float cs = clamp(-den, 0.0, 1.0);                                           \
                float x = 1.0 - cs;                                                         \
                ks = ks + (1.0 - ks) * (x * x) * (x * x) * x;                               \
            }                                                                               \
            weight *= tint##K.rgb * ks;                                                     \
        }                                                                                   \
    }

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uvec2 entry = jobs[pc.first_job + job];
    uint p = entry.x;
    int row = int(entry.y & 0xffffu);
    int chunk = int(entry.y >> 16);
    Piece piece = pieces[p];
    int width = int(frame.width);
    int lo;
    int hi;
    span_window(piece, width, lo, hi);
    lo = max(lo, max(chunk * CHUNK, int(frame.tile_x)));
    hi = min(hi, min((chunk + 1) * CHUNK, int(frame.tile_x + frame.tile_w)));
    narrow_span(piece, width, frame.inv_width, span_pixel_y(row, int(frame.height), frame.inv_height), lo, hi);
    if (lo >= hi) {
        return;
    }
    uint base = tile_index(0, row);
    uint slot = piece.leaf;
    // Copies of the spec constants: naga reads no spec-constant arithmetic, and after
    // specialisation these are constants again, so the unused levels and lights fold away.
    uint hits = HITS;
    uint lights = LIGHT_COUNT;
    if (IDS_ONLY) {
        for (int i = lo; i < hi; ++i) {
            ids[base + uint(i)] = slot;
        }
        return;
    }
    uvec4 form = leaf_forms[slot];
    bool background = (form.z & ENDS_IN_BACKGROUND) != 0u;
    uint mask = piece_masks[p];
    // From the frame, not LIGHT_COUNT: naga reads no spec-constant arithmetic.
    uint stride = 6u + 2u * frame.light_count;
    uint reflections = 0u;
    LOAD_LEVEL(0) LOAD_LEVEL(1) LOAD_LEVEL(2) LOAD_LEVEL(3) LOAD_LEVEL(4) LOAD_LEVEL(5)
    vec3 back = frame.background.rgb;
    for (int i = lo; i < hi; ++i) {
        vec3 d = primary_dir(pixel_ndc(uvec2(uint(i), uint(row))));
        vec3 color = vec3(0.0);
        vec3 weight = vec3(1.0);
        uint shadow_mask = 0u;
        SHADE_LEVEL(0) SHADE_LEVEL(1) SHADE_LEVEL(2) SHADE_LEVEL(3) SHADE_LEVEL(4) SHADE_LEVEL(5)
        if (background) {
            color += weight * back;
        }
        store_color(base + uint(i), color);
        ids[base + uint(i)] = slot;
        if (WRITE_MASKS) {
            masks[base + uint(i)] = shadow_mask;
        }
    }
    if (reflections > 0u) {
        atomicAdd(counters.reflection, reflections * uint(hi - lo));
    }
}
