//! The only module that touches Vulkan (`ash`): `instance.rs` (instance, validation messages),
//! `device.rs` (which device, what it can do, the open device that buffers and pipelines keep),
//! `context.rs` (the `Gpu`: the device with its pools and pipeline cache), `submit.rs` (running
//! passes), `buffer.rs`, `pool.rs` (dropped buffers' allocations kept for reuse), `pipeline.rs`,
//! `shader.rs` (the embedded SPIR-V and its interfaces), `reflect.rs` (naga's reflection of a
//! module, run by build.rs for the embedded shaders), `image.rs` (tables read as storage images).
//!
//! Design choices:
//! - Compute only, one queue, one submission per batch of passes, waited on with a fence: the
//!   renderer is windowless and synchronous, so there is nothing to overlap.
//! - Every buffer is host-visible and coherent (device-local too where the device offers it):
//!   uploads and readbacks are plain memcpy, and on lavapipe all memory is host memory anyway.
//! - Descriptor set layouts and push-constant ranges come from the SPIR-V via naga reflection
//!   ([`shader::ShaderInterface`]; for the embedded shaders made at build time), never from
//!   hand-written lists.
//! - Objects hold an `Arc` of the device, so drop order is enforced by ownership: every buffer and
//!   pipeline is destroyed before the device, the device before the instance.
//! - Validation (`BEAMSEG_VALIDATION=1`, always on in tests) routes every layer message through
//!   `log` and collects warnings and errors so tests can fail on them.

mod buffer;
mod context;
mod device;
mod error;
mod image;
mod instance;
mod pipeline;
mod pool;
mod reflect;
pub mod shader;
mod submit;

pub use buffer::Buffer;
pub use context::{Binding, Gpu, GpuOptions, Pass, PassTiming};
pub use device::DeviceInfo;
pub use error::GpuError;
pub use pipeline::{ComputePipeline, Spec, SpecValue};
pub use shader::{
    shader_code, shader_interface, shader_spirv, BindingInfo, BindingKind, ShaderInfo, ShaderInterface,
    SpecConstant, INTERFACES, SHADERS,
};

/// Runs a single compute shader once on the given buffers and returns the GPU time in
/// milliseconds: the shader test harness, for comparing shader functions with their CPU twins.
///
/// `buffers` are bound by block name; `threads` is divided by the reflected workgroup size,
/// rounding up, so shaders must bound-check their invocation ids. A shader that is not one of
/// beamseg's runs through [`Gpu::pipeline_from_spirv`] and [`Gpu::run`] (see
/// `examples/shader_check.rs`).
pub fn run_shader(
    gpu: &Gpu,
    shader: &str,
    buffers: &[Binding<'_>],
    push: &[u8],
    threads: [u32; 3],
) -> Result<f64, GpuError> {
    let pipeline = gpu.pipeline(shader, &[])?;
    let timings = gpu.run(&[Pass { name: shader, pipeline: &pipeline, buffers, push, threads }])?;
    Ok(timings[0].ms)
}
