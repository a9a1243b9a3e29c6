// Region tables of the segmentation and the one side function, twin of src/geometry/line.rs.
// The Rust twins of the structs are in src/segment/tables.rs (checked against naga by a test).
#ifndef CUT_GLSL
#define CUT_GLSL

// std430 gives this struct a 12-byte stride: the very bytes of geometry::CutLine, uploaded as
// they are.
struct CutLine {
    float a;
    float b;
    float c;
};

struct Piece {
    uint leaf;
    uint first_constraint;
    uint constraint_count;
    uint pad;
    vec4 bbox;        // min x, min y, max x, max y in NDC, rounded outwards
};

struct Leaf {
    uint region;
    uint path_offset;
    uint path_len;
    uint face;
    uint path_hash;
    uint pad;
    vec2 interior;    // NDC point inside the leaf: where its representative ray goes
};

// ((a*x) + (b*y)) + c >= 0 in f32, ties to true. `precise` forbids fusing into an FMA, so this is
// bit-identical to geometry::side on the CPU. Do not reorder.
bool cut_side(CutLine l, float x, float y) {
    precise float v = l.a * x + l.b * y + l.c;
    return v >= 0.0;
}

#endif
