//! The [`Gpu`]: the device in use with its command and timestamp pools and its pipeline cache,
//! and the buffers and pipelines made on it (`device.rs` chooses and opens the device,
//! `submit.rs` runs the passes).

use super::buffer::Buffer;
use super::device::{DeviceInfo, DeviceShared};
use super::error::{GpuError, VkContext};
use super::instance::{Instance, MessageLog};
use super::pipeline::{ComputePipeline, Spec};
use ash::vk;
use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;

/// How to create the [`Gpu`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GpuOptions {
    /// Enable the Khronos validation layer and collect its messages.
    pub validation: bool,
    /// Pick the first device whose name contains this substring (case-insensitive).
    pub device: Option<String>,
}

impl GpuOptions {
    /// Options from the environment: `BEAMSEG_VALIDATION=1` and `BEAMSEG_DEVICE=SUBSTRING`.
    pub fn from_env() -> Self {
        Self {
            validation: std::env::var("BEAMSEG_VALIDATION").is_ok_and(|v| v == "1"),
            device: std::env::var("BEAMSEG_DEVICE").ok().filter(|s| !s.is_empty()),
        }
    }
}

/// One compute dispatch in a batch.
pub struct Pass<'a> {
    /// Name for timings.
    pub name: &'a str,
    /// The pipeline to run.
    pub pipeline: &'a ComputePipeline,
    /// Buffers by the names of the shader's blocks (`buffer Lines { … }` is `"Lines"`), in any
    /// order: every block of the shader needs exactly one, and every name must be one of them.
    pub buffers: &'a [Binding<'a>],
    /// Push-constant bytes (exactly the reflected size).
    pub push: &'a [u8],
    /// Invocations in each dimension (divided by the workgroup size, rounding up).
    pub threads: [u32; 3],
}

/// A buffer and the name of the shader block it is bound to.
pub type Binding<'a> = (&'a str, &'a Buffer);

/// GPU time of one pass.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PassTiming {
    /// Pass name.
    pub name: String,
    /// Milliseconds between the timestamps around the dispatch (or submit-to-fence wall time
    /// of the pass alone when the queue has no timestamps).
    pub ms: f64,
}

/// The Vulkan device, its compute queue and a cache of pipelines.
pub struct Gpu {
    pub(super) shared: Arc<DeviceShared>,
    pub(super) command_pool: vk::CommandPool,
    pub(super) query_pool: Option<vk::QueryPool>,
    pub(super) timestamp_period_ns: Option<f32>,
    pub(super) info: DeviceInfo,
    pipelines: RefCell<HashMap<PipelineKey, Arc<ComputePipeline>>>,
}

/// Pipeline cache key: shader name and its specialisation constants (a value of the wrong type
/// must not find the pipeline of the right one).
type PipelineKey = (String, Vec<Spec>);

/// Most passes one batch can time.
pub(crate) const MAX_TIMED_PASSES: u32 = 64;

impl Gpu {
    /// Creates the instance and device: a discrete or integrated GPU if present, else any other
    /// (lavapipe); `options.device` picks by name instead.
    pub fn new(options: &GpuOptions) -> Result<Self, GpuError> {
        let instance = Instance::new(options.validation)?;
        let (shared, info, family) =
            DeviceShared::open(instance, options.device.as_deref(), options.validation)?;
        let timestamp_period_ns = info.timestamp_period_ns;
        let d = &shared.device;
        // SAFETY: valid device; the pools are destroyed in Drop.
        let command_pool = unsafe {
            d.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .vk("vkCreateCommandPool")?;
        let query_pool = match timestamp_period_ns {
            Some(_) => {
                let info = vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(2 * MAX_TIMED_PASSES);
                // SAFETY: valid device.
                match unsafe { d.create_query_pool(&info, None) } {
                    Ok(q) => Some(q),
                    Err(result) => {
                        // SAFETY: created just above, unused.
                        unsafe { d.destroy_command_pool(command_pool, None) };
                        return Err(GpuError::Vulkan { call: "vkCreateQueryPool", result });
                    }
                }
            }
            None => None,
        };
        Ok(Self {
            shared,
            command_pool,
            query_pool,
            timestamp_period_ns,
            info,
            pipelines: RefCell::default(),
        })
    }

    /// Facts about the device in use.
    pub fn info(&self) -> &DeviceInfo {
        &self.info
    }

    /// The shared log of validation warnings and errors (empty unless validating). It stays
    /// readable after the `Gpu` is dropped, so teardown messages (leaks) can be checked too.
    pub fn message_log(&self) -> MessageLog {
        self.shared.instance.log.clone()
    }

    /// Takes the validation warnings and errors collected so far.
    pub fn take_messages(&self) -> Vec<String> {
        self.shared.instance.log.lock().map(|mut v| std::mem::take(&mut *v)).unwrap_or_default()
    }

    /// Bytes of dropped buffers' allocations kept for reuse by the next buffers of their sizes.
    pub fn pooled_bytes(&self) -> u64 {
        self.shared.pool.lock().map(|p| p.bytes()).unwrap_or(0)
    }

    /// Creates a zero-filled buffer of `size` bytes.
    pub fn buffer(&self, name: &str, size: u64) -> Result<Buffer, GpuError> {
        let b = Buffer::new(self.shared.clone(), name, size)?;
        b.clear();
        Ok(b)
    }

    /// Creates a buffer holding `data`.
    pub fn upload<T: bytemuck::Pod>(&self, name: &str, data: &[T]) -> Result<Buffer, GpuError> {
        let b = Buffer::new(self.shared.clone(), name, std::mem::size_of_val(data) as u64)?;
        b.write(data);
        Ok(b)
    }

    /// Creates the pipelines of `requests` (shader name, specialisation constants) that are not
    /// cached yet, on as many threads as there are requests, and caches them: a driver that
    /// compiles at creation (lavapipe compiles each variant with LLVM, 6-30 ms) then uses every
    /// core, and the [`Gpu::pipeline`] calls that follow find them made.
    pub fn prepare(&self, requests: &[(&'static str, Vec<Spec>)]) -> Result<(), GpuError> {
        let mut missing: Vec<&(&'static str, Vec<Spec>)> = Vec::new();
        {
            let cached = self.pipelines.borrow();
            for r in requests {
                let key = (r.0.to_owned(), r.1.clone());
                if !cached.contains_key(&key) && !missing.iter().any(|m| m.0 == r.0 && m.1 == r.1) {
                    missing.push(r);
                }
            }
        }
        if missing.len() < 2 {
            return missing.iter().try_for_each(|(name, spec)| self.pipeline(name, spec).map(|_| ()));
        }
        let made: Vec<Result<ComputePipeline, GpuError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = missing
                .iter()
                .map(|&(name, spec)| {
                    let shared = self.shared.clone();
                    scope.spawn(move || ComputePipeline::new(shared, name, spec))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                .collect()
        });
        let mut cached = self.pipelines.borrow_mut();
        for (&(name, spec), p) in missing.iter().zip(made) {
            cached.insert(((*name).to_owned(), spec.clone()), Arc::new(p?));
        }
        Ok(())
    }

    /// The pipeline of a compute shader that is not one of beamseg's: `spirv` is its SPIR-V
    /// module (one compute entry point `main`, descriptor set 0, as glslang writes it for
    /// `--target-env vulkan1.1`), `name` names it in messages and timings. It is reflected with
    /// naga like the embedded shaders, its specialisation constants are set by their GLSL names,
    /// and a [`Pass`] binds its buffers by block name. Not cached: the caller keeps it.
    pub fn pipeline_from_spirv(
        &self,
        name: &str,
        spirv: &[u8],
        spec: &[Spec],
    ) -> Result<ComputePipeline, GpuError> {
        let info = super::shader::ShaderInfo::reflect(name, spirv)?.interface;
        ComputePipeline::from_modules(self.shared.clone(), info, spirv, spec)
    }

    /// The pipeline of shader `name` with the given specialisation constants (cached by both).
    pub fn pipeline(&self, name: &str, spec: &[Spec]) -> Result<Arc<ComputePipeline>, GpuError> {
        let key = (name.to_owned(), spec.to_vec());
        if let Some(p) = self.pipelines.borrow().get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(ComputePipeline::new(self.shared.clone(), name, spec)?);
        self.pipelines.borrow_mut().insert(key, p.clone());
        Ok(p)
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        self.pipelines.borrow_mut().clear();
        // SAFETY: all submissions were waited for.
        unsafe {
            let d = &self.shared.device;
            let _ = d.device_wait_idle();
            if let Some(q) = self.query_pool {
                d.destroy_query_pool(q, None);
            }
            d.destroy_command_pool(self.command_pool, None);
        }
    }
}
