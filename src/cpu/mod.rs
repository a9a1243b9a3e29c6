//! CPU twins of the compute shaders: the same algorithms in plain Rust (`f64` unless the shader's
//! exact `f32` arithmetic is the point), so that each GPU stage can be tested against an
//! implementation that is simple enough to be obviously right.

pub mod raster_regions;
pub mod trace_reference;

pub use trace_reference::{trace_image, trace_ray, CpuImage, TraceResult};
