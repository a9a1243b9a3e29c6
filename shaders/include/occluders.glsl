// The shadow test of `exact` and `exact-aa` (LIGHT_OCCLUDED = piece_light_occluded): the pixel's
// piece has, per grid cell it covers, face of its path and light, the list of faces that can
// block its shadow rays (src/occluders/, built on the CPU with margins for f32 rounding), each
// with its shadow test: the face's plane and the planes through the light and its edges, built so
// that faces sharing an edge get exactly opposite planes (watertight, like the reference's edge
// functions). It decides what the reference's intersect_face decides, up to rounding for
// segments that graze an edge. An empty list is lit with no ray at all, and a pair whose whole
// part lies well inside one face's shadow (SHADOWED) is occluded with no ray at all.
// Pairs marked WALK_BVH (lists that would be long, or margins that cannot be trusted) are
// answered by the reference's BVH walk where OCCLUDERS_WALK_BVH is defined; shade_exact leaves
// them out of its hot loop (on llvmpipe every branch is executed, taken or not, and the walk
// would cost every pixel) and reshades those pieces' pixels in a second pass instead.
// The includer declares the buffers `occluder_pieces` (uvec4 per piece), `occluder_pairs` (uvec2:
// first, count), `occluder_test_at` (uint) and `occluder_tests` (vec4), and calls shading_at
// before shading a pixel.
#ifndef OCCLUDERS_GLSL
#define OCCLUDERS_GLSL

const uint WALK_BVH = 0xffffffffu;  // occluders::WALK_BVH
const uint SHADOWED = 0xfffffffeu;  // occluders::SHADOWED: in one face's shadow, no ray needed
const float OCCLUDER_GRID = 32.0;    // occluders::GRID, cells per axis of a piece of grid shift 0

// The first pair of the cell of the sample being shaded, or WALK_BVH (set by shading_at).
uint shading_pairs;

// Selects the lists of the piece whose `occluder_pieces` entry is `info` at NDC point q (for
// passes that load the entry once for many pixels). The entry's last word is the stride and, in
// its top byte, the piece's grid shift: its cells are those of a grid of OCCLUDER_GRID << shift
// per axis (a power of two, so `0.5 * grid` is exact, as in occluders::cell_of).
void shading_at_info(uvec4 info, vec2 q) {
    float grid = OCCLUDER_GRID * float(1u << (info.w >> 24));
    ivec2 cell = clamp(ivec2(floor((q + 1.0) * (0.5 * grid))), ivec2(0), ivec2(int(grid) - 1));
    ivec2 c = cell - ivec2(info.y & 0xffffu, info.y >> 16);
    ivec2 n = ivec2(info.z & 0xffffu, info.z >> 16);
    // A sample of the piece is always in one of its cells; walking the BVH would stay right even
    // if it were not.
    bool inside = all(greaterThanEqual(c, ivec2(0))) && all(lessThan(c, n));
    shading_pairs = inside ? info.x + uint(c.y * n.x + c.x) * (info.w & 0xffffffu) : WALK_BVH;
}

// Selects the lists of piece `piece` at NDC point q for the shading that follows.
void shading_at(uint piece, vec2 q) {
    shading_at_info(occluder_pieces[piece], q);
}

// Whether the segment from p to the light crosses the plane of a shadow test (plane, info: its
// first two rows) strictly between the shadow epsilons of its ends.
bool crosses_occluder_plane(vec4 plane, vec4 info, vec3 p, float eps) {
    precise float dp = dot(plane.xyz, p) - plane.w;
    precise float t = dp / (dp - info.x);
    return t > eps && t < 1.0 - eps;
}

// Whether p is on the inner side of an edge plane m of a shadow test.
bool inside_occluder_edge(vec4 m, vec3 p) {
    precise float s = dot(m.xyz, p) - m.w;
    return s <= 0.0;
}

// Whether the segment p -> p + l (l = light - p) crosses the face of the shadow test at `at`
// strictly between the shadow epsilons of its ends (see occluders::shadow_test).
bool shadow_test_blocks(uint at, vec3 p, float eps) {
    vec4 plane = occluder_tests[at];
    vec4 info = occluder_tests[at + 1u];
    bool hit = crosses_occluder_plane(plane, info, p, eps);
    uint edges = floatBitsToUint(info.y);
    for (uint e = 0u; e < edges; ++e) {
        hit = hit && inside_occluder_edge(occluder_tests[at + 2u + e], p);
    }
    return hit;
}

bool piece_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays) {
    uvec2 pair = uvec2(0u, WALK_BVH);
    if (shading_pairs != WALK_BVH) {
        pair = occluder_pairs[shading_pairs + (level - 1u) * LIGHT_COUNT + light];
    }
    if (pair.y == WALK_BVH) {
#ifdef OCCLUDERS_WALK_BVH
        shadow_rays += 1u;
        return occluded(p, l, from);
#else
        return false;
#endif
    }
    if (pair.y == 0u || pair.y == SHADOWED) {
        return pair.y == SHADOWED;
    }
    shadow_rays += 1u;
    float eps = frame.shadow_eps;
    bool blocked = false;
    for (uint k = 0u; k < pair.y && !blocked; ++k) {
        blocked = shadow_test_blocks(occluder_test_at[pair.x + k], p, eps);
    }
    return blocked;
}

#endif
