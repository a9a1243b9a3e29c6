#version 450
#extension GL_GOOGLE_include_directive : require
// `interp` mode, second pass: the span pass, writing per pixel the colour interpolated from the
// piece's samples: the fan of triangles (interior point, pulled vertex i, pulled vertex i+1) covers
// the piece; a pixel takes the barycentric blend of the triangle whose wedge holds it (slightly
// extrapolated between the pulled vertices and the true edges).
layout(local_size_x = 64) in;

#include "cut.glsl"

struct Sample {
    vec2 ndc;
    uint leaf;
    uint pad;
};

layout(std430, set = 0, binding = 0) readonly buffer Lines { CutLine lines[]; };
layout(std430, set = 0, binding = 1) readonly buffer Pieces { Piece pieces[]; };
layout(std430, set = 0, binding = 2) readonly buffer Constraints { uint constraints[]; };
layout(std430, set = 0, binding = 3) readonly buffer Jobs { uvec2 jobs[]; };
layout(std430, set = 0, binding = 4) readonly buffer PieceSamples { uvec2 piece_samples[]; };  // first, count
layout(std430, set = 0, binding = 5) readonly buffer Samples { Sample samples[]; };
layout(std430, set = 0, binding = 6) readonly buffer SampleColors { vec4 sample_colors[]; };
layout(std430, set = 0, binding = 7) writeonly buffer Colors { vec4 colors[]; };
layout(std430, set = 0, binding = 30) writeonly buffer Rgba8 { uint rgba8[]; };
#include "store.glsl"
layout(std430, set = 0, binding = 8) writeonly buffer Ids { uint ids[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    float inv_width;
    float inv_height;
    uint job_count;
    uint jobs_per_row;
    uint tile_x;        // the tile the buffers hold, as in raster_regions.comp
    uint tile_y;
    uint tile_w;
    uint tile_h;
} pc;

#include "spans.glsl"

const uint MAX_FAN = 16u;

float cross2(vec2 a, vec2 b) {
    return a.x * b.y - a.y * b.x;
}

void main() {
    uint job = gl_GlobalInvocationID.y * pc.jobs_per_row + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.jobs_per_row || job >= pc.job_count) {
        return;
    }
    uint p = jobs[job].x;
    int row = int(jobs[job].y);
    Piece piece = pieces[p];
    int lo;
    int hi;
    find_span(piece, row, int(pc.width), pc.inv_width, int(pc.height), pc.inv_height,
              int(pc.tile_x), int(pc.tile_x + pc.tile_w), lo, hi);
    if (lo >= hi) {
        return;
    }
    // The fan is loaded once per span (LAVAPIPE.md: no per-pixel storage-buffer loops).
    uvec2 ps = piece_samples[p];
    uint m = min(ps.y - 1u, MAX_FAN);
    vec2 c = samples[ps.x].ndc;
    vec3 cc = sample_colors[ps.x].rgb;
    vec2 v[MAX_FAN];
    vec3 vc[MAX_FAN];
    for (uint k = 0u; k < m; ++k) {
        v[k] = samples[ps.x + 1u + k].ndc - c;
        vc[k] = sample_colors[ps.x + 1u + k].rgb;
    }
    float y = span_pixel_y(row, int(pc.height), pc.inv_height);
    uint base = uint((row - int(pc.tile_y)) * int(pc.tile_w) - int(pc.tile_x));
    for (int i = lo; i < hi; ++i) {
        vec2 q = vec2(span_pixel_x(i, int(pc.width), pc.inv_width), y) - c;
        vec3 color = cc;
        for (uint k = 0u; k < m; ++k) {
            vec2 a = v[k];
            vec2 b = v[(k + 1u) % m];
            // q in the wedge between a and b (counter-clockwise), then barycentric weights.
            if (cross2(a, q) >= 0.0 && cross2(q, b) >= 0.0) {
                float area = cross2(a, b);
                if (area > 0.0) {
                    float wa = cross2(q, b) / area;
                    float wb = cross2(a, q) / area;
                    color = cc * (1.0 - wa - wb) + vc[k] * wa + vc[(k + 1u) % m] * wb;
                }
                break;
            }
        }
        store_color(base + uint(i), max(color, vec3(0.0)));
        ids[base + uint(i)] = piece.leaf;
    }
}
