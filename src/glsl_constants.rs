//! The constants that the shaders share with the Rust side, from one source. `build.rs` includes
//! this file and writes [`GLSL`] as the header `constants.glsl` that the shaders include, so no
//! shader states a value the Rust side owns (`tests/it/shader_constants.rs` fails if one does).
//! Each constant is re-exported by the module that uses it (`path::TRACED`, …).
//!
//! This file is compiled twice, as part of the crate and by the build script, so it uses nothing
//! outside itself.

/// Path entry of a ray that leaves the scene (`path::BACKGROUND`).
pub const BACKGROUND: u32 = u32::MAX;

/// Last entry of the path of a *traced* leaf region (see `segment::SegmentParams::min_piece_area`):
/// the mirrors before it are known, and from this level on every pixel is traced. Never the
/// entry of a ray's own path.
pub const TRACED: u32 = u32::MAX - 1;

/// FNV-1a offset basis: the hash of the empty path.
pub const FNV_OFFSET: u32 = 2_166_136_261;

/// FNV-1a prime: a path hash grows one face id at a time by `(h ^ face) * FNV_PRIME`.
pub const FNV_PRIME: u32 = 16_777_619;

/// Most faces on a path shaded in closed form.
pub const MAX_LEVELS: usize = 6;

/// Most lights the closed-form pass takes.
pub const MAX_LIGHTS: usize = 4;

/// `LeafForm` flag: the path ends in the background after its last hit.
pub const ENDS_IN_BACKGROUND: u32 = 1;

/// Occluder-list `count` of a pair whose pixels walk the BVH instead of testing a list.
pub const WALK_BVH: u32 = u32::MAX;

/// Occluder-list `count` of a pair whose pixels are all in one face's shadow: occluded, no ray
/// needed.
pub const SHADOWED: u32 = u32::MAX - 1;

/// Cells per screen axis of the occluder grid. Each piece gets its lists per grid cell it covers:
/// the beams from a cell-sized part of a piece are narrow, so most lists are empty or short.
/// The grid is in NDC, so the lists do not depend on the image size.
pub const GRID: u32 = 32;

/// Pixel columns per job of the walk passes. On lavapipe a span loop whose pixels each walk the
/// BVH lost the tail of long spans (the pixels kept the lit placeholder of the first pass: 2,118
/// wrong pixels of the shipped torus scene's shadow at 1024x1024), as the first exact pass did
/// before it went per pixel; short chunks keep every loop short.
pub const WALK_CHUNK: u32 = 16;

/// Deepest BVH the GPU traversal stack can walk without loss.
pub const MAX_BVH_DEPTH: u32 = 64;

/// Face flag: the material reflects.
pub const FACE_MIRROR: u32 = 1;

/// Face flag: the reflection uses Schlick's Fresnel.
pub const FACE_FRESNEL: u32 = 2;

/// Face flag: the material is glass (two-sided; rays split into reflected and refracted ones).
pub const FACE_GLASS: u32 = 4;

/// Most refracted branches of one ray tree waiting to be traced at once (`trace_on`'s stack in
/// trace.glsl, `cpu::trace_reference`): a split that finds them all taken drops its refracted
/// branch (docs/glass.md).
pub const GLASS_STACK: u32 = 8;

/// Weight (largest component, of the pixel's 1) below which a glass split's branch is dropped:
/// under half of an 8-bit step of a linear channel (docs/glass.md says what it can cost next to
/// black, where the sRGB curve is steep).
pub const GLASS_CUTOFF: f64 = 1.0 / 512.0;

/// A child reference of a GPU BVH node (`GpuBvhNode` in src/render/layout.rs) with this bit is
/// a leaf: its face count above [`BVH_LEAF_SHIFT`], its first face slot below. Without it, the
/// reference is the child's own node. The top bits stay free for a packet walk's ray mask.
pub const BVH_LEAF: u32 = 1 << 27;

/// Where a leaf reference keeps its face count (four bits: leaves hold at most 8 faces).
pub const BVH_LEAF_SHIFT: u32 = 23;

/// The face count of a bin of a traced render's first level (the ground truths', the trace
/// fallback's) whose pixel block walks the BVH instead (`render::visible`; `walk_list_count` in
/// packet.glsl).
pub const NO_LIST: u32 = u32::MAX;

/// Most vertex samples per piece the interpolation pass uses.
pub const MAX_FAN: usize = 16;

/// How far (NDC) beyond its uploaded box a span pass looks for a piece's pixels (see
/// `segment::window::SPAN_WINDOW`, which says why).
pub const SPAN_WINDOW: f64 = 1.0 / 256.0;

/// Side of the square of pixels (or of samples: 4 in a row) one invocation of `exact`'s packet
/// passes shades as a packet (`shade_exact`, `shade_samples`): on lavapipe, loading a BVH node or
/// a face once for four coherent rays made the tracer 1.9–3.1x faster at 1024², with the same
/// images.
pub const PACKET_SIDE: u32 = 2;

/// Width and height of the block of pixels one invocation of the reference tracer traces as a
/// packet (`trace_reference`): eight rays share each node and face they load, 10–25% faster than
/// 2 x 2 at 1024² on lavapipe, the same images; its pipeline takes what the 2 x 2 one took to
/// create, as the tracer walks from one call site (`packet.glsl`, `trace_packet_on`).
pub const REFERENCE_PACKET: [u32; 2] = [4, 2];

/// Rays in a packet of the reference tracer: the pixels of [`REFERENCE_PACKET`].
pub const REFERENCE_PACKET_RAYS: u32 = REFERENCE_PACKET[0] * REFERENCE_PACKET[1];

/// Texels per row of the tables read as storage images (`gpu::image`): texel `k` lies at
/// `(k % TEXEL_ROW, k / TEXEL_ROW)`.
pub const TEXEL_ROW: u32 = 4096;

/// A constant's value as GLSL states it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GlslValue {
    /// `uint`, written in hex.
    Uint(u32),
    /// `int`.
    Int(i32),
    /// `float`, written so that it reads back as the same `f32`.
    Float(f32),
}

/// Every shared constant by its GLSL name: some carry a shader-side name or type that says how
/// the shaders use them (`STACK_SIZE` is the depth a traversal stack holds).
pub const GLSL: &[(&str, GlslValue)] = &[
    ("BACKGROUND", GlslValue::Uint(BACKGROUND)),
    ("TRACED", GlslValue::Uint(TRACED)),
    ("PATH_HASH_START", GlslValue::Uint(FNV_OFFSET)),
    ("PATH_HASH_PRIME", GlslValue::Uint(FNV_PRIME)),
    ("CF_MAX_LEVELS", GlslValue::Uint(MAX_LEVELS as u32)),
    ("CF_MAX_LIGHTS", GlslValue::Uint(MAX_LIGHTS as u32)),
    ("ENDS_IN_BACKGROUND", GlslValue::Uint(ENDS_IN_BACKGROUND)),
    ("WALK_BVH", GlslValue::Uint(WALK_BVH)),
    ("SHADOWED", GlslValue::Uint(SHADOWED)),
    ("OCCLUDER_GRID", GlslValue::Float(GRID as f32)),
    ("WALK_CHUNK", GlslValue::Int(WALK_CHUNK as i32)),
    ("STACK_SIZE", GlslValue::Int(MAX_BVH_DEPTH as i32)),
    ("FACE_MIRROR", GlslValue::Uint(FACE_MIRROR)),
    ("FACE_FRESNEL", GlslValue::Uint(FACE_FRESNEL)),
    ("FACE_GLASS", GlslValue::Uint(FACE_GLASS)),
    ("GLASS_STACK", GlslValue::Int(GLASS_STACK as i32)),
    ("GLASS_CUTOFF", GlslValue::Float(GLASS_CUTOFF as f32)),
    ("BVH_LEAF", GlslValue::Uint(BVH_LEAF)),
    ("BVH_LEAF_SHIFT", GlslValue::Uint(BVH_LEAF_SHIFT)),
    ("NO_LIST", GlslValue::Uint(NO_LIST)),
    ("MAX_FAN", GlslValue::Uint(MAX_FAN as u32)),
    ("SPAN_WINDOW", GlslValue::Float(SPAN_WINDOW as f32)),
    ("PACKET_RAYS", GlslValue::Int((PACKET_SIDE * PACKET_SIDE) as i32)),
    ("REFERENCE_PACKET_RAYS", GlslValue::Int(REFERENCE_PACKET_RAYS as i32)),
    ("REFERENCE_PACKET_WIDTH", GlslValue::Uint(REFERENCE_PACKET[0])),
    ("TEXEL_ROW", GlslValue::Uint(TEXEL_ROW)),
];

/// The text of `constants.glsl`: one `const` per entry of [`GLSL`].
pub fn glsl_header() -> String {
    let mut s = String::from(
        "// Generated by build.rs from src/glsl_constants.rs: the values the shaders share with the\n\
         // Rust side. Do not edit; change the Rust constant.\n\
         #ifndef CONSTANTS_GLSL\n#define CONSTANTS_GLSL\n",
    );
    for (name, value) in GLSL {
        let line = match value {
            GlslValue::Uint(v) if *v < 0x1_0000 => format!("const uint {name} = {v}u;\n"),
            GlslValue::Uint(v) => format!("const uint {name} = 0x{v:08x}u;\n"),
            GlslValue::Int(v) => format!("const int {name} = {v};\n"),
            GlslValue::Float(v) => format!("const float {name} = {v:?};\n"),
        };
        s.push_str(&line);
    }
    s.push_str("#endif\n");
    s
}
