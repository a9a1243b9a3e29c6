// The shadow test of `exact` and `exact-aa` (LIGHT_OCCLUDED = piece_light_occluded): the pixel's
// piece has, per grid cell it covers, face of its path and light, the list of faces that can
// block its shadow rays (src/occluders.rs, built on the CPU with margins for f32 rounding). The
// list is tested with the reference's own any-hit arithmetic, so the answer is the reference's:
// an empty list is lit with no ray, and a pair marked WALK_BVH walks the BVH as the reference does.
// The includer declares the buffers `occluder_pieces` (uvec4 per piece), `occluder_pairs` (uvec2:
// first, count) and `occluder_faces` (uint), and calls shading_at before shading a pixel.
#ifndef OCCLUDERS_GLSL
#define OCCLUDERS_GLSL

const uint WALK_BVH = 0xffffffffu;  // occluders::WALK_BVH
const float OCCLUDER_GRID = 32.0;    // occluders::GRID

// The first pair of the cell of the sample being shaded, or WALK_BVH (set by shading_at).
uint shading_pairs;

// Selects the lists of piece `piece` at NDC point q for the shading that follows.
void shading_at(uint piece, vec2 q) {
    uvec4 info = occluder_pieces[piece];
    ivec2 cell = clamp(ivec2(floor((q + 1.0) * (0.5 * OCCLUDER_GRID))), ivec2(0), ivec2(int(OCCLUDER_GRID) - 1));
    ivec2 c = cell - ivec2(info.y & 0xffffu, info.y >> 16);
    ivec2 n = ivec2(info.z & 0xffffu, info.z >> 16);
    // Outside the piece's cells cannot happen for a sample of the piece; walking the BVH stays
    // right even so.
    bool inside = all(greaterThanEqual(c, ivec2(0))) && all(lessThan(c, n));
    shading_pairs = inside ? info.x + uint(c.y * n.x + c.x) * info.w : WALK_BVH;
}

bool piece_light_occluded(vec3 p, vec3 l, uint from, uint level, uint light, inout uint shadow_rays) {
    uvec2 pair = uvec2(0u, WALK_BVH);
    if (shading_pairs != WALK_BVH) {
        pair = occluder_pairs[shading_pairs + (level - 1u) * frame.size.w + light];
    }
    if (pair.y == WALK_BVH) {
        shadow_rays += 1u;
        return occluded(p, l, from);
    }
    if (pair.y == 0u) {
        return false;
    }
    shadow_rays += 1u;
    float eps = frame.inv_size.z;
    for (uint k = 0u; k < pair.y; ++k) {
        Face face = faces[occluder_faces[pair.x + k]];
        float t = intersect_face(p, l, face.first_vertex, face.vertex_count, face.plane, false);
        if (t > eps && t < 1.0 - eps) {
            return true;
        }
    }
    return false;
}

#endif
