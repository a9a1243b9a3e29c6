//! beamseg: recursive region segmentation for beam tracing (Koyama, Okada, Uchikawa), rendered
//! windowless with Vulkan compute shaders. See `docs/architecture.md` §3 for the data flow:
//! scene → segmentation (CPU) → GPU upload → compute passes → image and statistics; and
//! scene → BVH → reference tracer, against which every faster mode is measured.

pub mod bench;
pub mod bvh;
pub mod closed_form;
/// The CPU twins of the shaders, for the tests and benches that check the GPU against them.
#[cfg(any(test, feature = "testing"))]
pub mod cpu;
pub mod geometry;
pub mod glsl_constants;
pub mod gpu;
pub mod meshgen;
pub mod occluders;
pub mod output;
pub mod path;
pub mod render;
pub mod scene;
pub mod segment;
pub mod shadow;
pub mod shard;
pub mod trace;
