// Scene tables shared by every tracing shader, bindings 0..6 of set 0. The Rust twins of these
// structs are in src/render/layout.rs; a test checks them against naga's reflection of this file.
#ifndef SCENE_GLSL
#define SCENE_GLSL

// Per-render constants. std140 and std430 agree: the vectors are 16-byte ones, and the twelve
// scalars after them fill three 16-byte rows.
struct Frame {
    vec4 eye;         // xyz: eye position
    vec4 right;       // xyz: camera right scaled by the screen half-width tan(fov/2)*aspect
    vec4 up;          // xyz: camera up scaled by the screen half-height tan(fov/2)
    vec4 forward;     // xyz: unit view direction
    vec4 ambient;     // rgb: ambient intensity
    vec4 background;  // rgb: colour of rays that hit nothing
    uint width;       // image size in pixels
    uint height;
    uint max_level;   // deepest level a path may reach
    uint light_count; // = LIGHT_COUNT
    float inv_width;  // 1/width and 1/height (f32, rounded on the CPU)
    float inv_height;
    float shadow_eps; // shadow rays start this far along (SHADOW_EPS)
    float leave_tolerance; // a ray leaving a mirror hits only past this relative rise (LEAVE_TOLERANCE)
    uint tile_x;      // the pass's tile: pixels [tile_x, tile_x + tile_w) x [tile_y, tile_y + tile_h)
    uint tile_y;      // of the image, stored row-major from its corner in the per-pixel buffers
    uint tile_w;      // (render::tile); pixel centres stay the whole image's
    uint tile_h;
};

// A convex face: plane (xyz normal, w offset: n·x = w) and its vertex range; flags: FACE_*.
struct Face {
    vec4 plane;
    uint first_vertex;
    uint vertex_count;
    uint material;
    uint flags;
};

const uint FACE_MIRROR = 1u;
const uint FACE_FRESNEL = 2u;

struct Material {
    vec4 color_kd;    // rgb: base colour, a: kd
    vec4 tint_ks;     // rgb: reflection tint, a: ks
};

struct Light {
    vec3 position;
    uint shadows;
    vec4 intensity;   // rgb
};

// Inner node: count = INNER_NODE + split axis, left child (the lower side) = this + 1, right
// child = right_or_first.
// Leaf: faces face_order[right_or_first .. right_or_first + count].
const uint INNER_NODE = 0x80000000u;

struct BvhNode {
    vec3 lo;
    uint right_or_first;
    vec3 hi;
    uint count;
};

layout(std140, set = 0, binding = 0) uniform FrameBlock { Frame frame; };
layout(std430, set = 0, binding = 1) readonly buffer Faces { Face faces[]; };
layout(std430, set = 0, binding = 2) readonly buffer Vertices { vec4 vertices[]; };
layout(std430, set = 0, binding = 3) readonly buffer Materials { Material materials[]; };
layout(std430, set = 0, binding = 4) readonly buffer Lights { Light lights[]; };
layout(std430, set = 0, binding = 5) readonly buffer BvhNodes { BvhNode nodes[]; };
layout(std430, set = 0, binding = 6) readonly buffer FaceOrder { uint face_order[]; };

// Effects the scene calls for, as specialisation constants so disabled work is compiled out.
layout(constant_id = 0) const bool EFFECT_LAMBERT = true;
layout(constant_id = 1) const bool EFFECT_SHADOWS = true;
layout(constant_id = 2) const bool EFFECT_REFLECTION = true;
layout(constant_id = 3) const bool EFFECT_FRESNEL = true;
// The scene's light count (= frame.light_count), constant so that light loops unroll.
layout(constant_id = 4) const uint LIGHT_COUNT = 1u;

// NDC of the centre of pixel (i, j): integer arithmetic, then one multiply by the CPU-rounded
// reciprocal, so the CPU (geometry::pixel_centre_f32) gets bit-identical coordinates.
vec2 pixel_ndc(uvec2 px) {
    precise float x = float(int(2u * px.x + 1u) - int(frame.width)) * frame.inv_width;
    precise float y = float(int(frame.height) - int(2u * px.y + 1u)) * frame.inv_height;
    return vec2(x, y);
}

// NDC of sub-sample (sx, sy) of an n x n stratified grid in pixel px; for n = 1 it is exactly
// pixel_ndc(px).
vec2 sample_ndc(uvec2 px, uint sx, uint sy, uint n) {
    float ox = float(int(2u * sx + 1u) - int(n)) / float(n);
    float oy = float(int(2u * sy + 1u) - int(n)) / float(n);
    precise float x = (float(int(2u * px.x + 1u) - int(frame.width)) + ox) * frame.inv_width;
    precise float y = (float(int(frame.height) - int(2u * px.y + 1u)) - oy) * frame.inv_height;
    return vec2(x, y);
}

// The image pixel of invocation `id` of a per-pixel pass over the tile, and whether it is one.
bool tile_pixel(uvec2 id, out uvec2 px) {
    px = id + uvec2(frame.tile_x, frame.tile_y);
    return id.x < frame.tile_w && id.y < frame.tile_h;
}

// Where image pixel (i, row) is stored in the tile's per-pixel buffers.
uint tile_index(int i, int row) {
    return uint((row - int(frame.tile_y)) * int(frame.tile_w) + (i - int(frame.tile_x)));
}

vec3 primary_dir(vec2 ndc) {
    return normalize(frame.forward.xyz + frame.right.xyz * ndc.x + frame.up.xyz * ndc.y);
}

#endif
