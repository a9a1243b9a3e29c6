//! Physical-device choice, the logical device and queue, and the submission of compute passes.

use super::buffer::Buffer;
use super::error::{GpuError, VkContext};
use super::instance::{Instance, MessageLog};
use super::pipeline::{descriptor_type, ComputePipeline, Spec};
use super::shader::{shader_spirv, BindingKind};
use ash::vk;
use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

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

/// What `beamseg info` reports about the device in use.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DeviceInfo {
    /// Device name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Device type: discrete, integrated, virtual, cpu or other.
    pub device_type: String,
    /// Driver name and info string.
    pub driver: String,
    /// Vulkan API version the device supports.
    pub api_version: String,
    /// maxStorageBufferRange.
    pub max_storage_buffer_range: u32,
    /// maxMemoryAllocationSize (Vulkan 1.1).
    pub max_memory_allocation_size: u64,
    /// maxComputeWorkGroupCount.
    pub max_compute_work_group_count: [u32; 3],
    /// maxPushConstantsSize.
    pub max_push_constants_size: u32,
    /// Nanoseconds per timestamp tick; `None` when the queue has no timestamps.
    pub timestamp_period_ns: Option<f32>,
    /// Whether the validation layer is on.
    pub validation: bool,
}

/// The device and everything that must outlive every buffer and pipeline.
pub(crate) struct DeviceShared {
    pub device: ash::Device,
    pub queue: vk::Queue,
    memory: vk::PhysicalDeviceMemoryProperties,
    pub max_buffer_size: u64,
    debug: Option<ash::ext::debug_utils::Device>,
    // Dropped after `device` is destroyed in `Drop`, so the instance outlives the device.
    instance: Instance,
}

impl DeviceShared {
    /// A host-visible, coherent memory type allowed by `bits`, device-local if there is one.
    pub fn host_memory_type(&self, bits: u32) -> Option<u32> {
        let want = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let types = &self.memory.memory_types[..self.memory.memory_type_count as usize];
        let ok = |i: usize, flags: vk::MemoryPropertyFlags| {
            bits & (1 << i) != 0 && types[i].property_flags.contains(flags)
        };
        (0..types.len())
            .find(|&i| ok(i, want | vk::MemoryPropertyFlags::DEVICE_LOCAL))
            .or_else(|| (0..types.len()).find(|&i| ok(i, want)))
            .map(|i| i as u32)
    }

    /// Gives a Vulkan object a debug name (only when validating; names show up in messages).
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let (Some(debug), Ok(cname)) = (&self.debug, std::ffi::CString::new(name)) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&cname);
        // SAFETY: valid handle of this device; naming failure is harmless.
        let _ = unsafe { debug.set_debug_utils_object_name(&info) };
    }
}

impl Drop for DeviceShared {
    fn drop(&mut self) {
        // SAFETY: every buffer and pipeline holds an Arc of this, so none is left.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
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
    shared: Arc<DeviceShared>,
    command_pool: vk::CommandPool,
    query_pool: Option<vk::QueryPool>,
    timestamp_period_ns: Option<f32>,
    info: DeviceInfo,
    pipelines: RefCell<HashMap<PipelineKey, Arc<ComputePipeline>>>,
}

/// Pipeline cache key: shader name and its specialisation constants (a value of the wrong type
/// must not find the pipeline of the right one).
type PipelineKey = (String, Vec<Spec>);

/// Most passes one batch can time.
const MAX_TIMED_PASSES: u32 = 64;

impl Gpu {
    /// Creates the instance and device: a discrete or integrated GPU if present, else any other
    /// (lavapipe); `options.device` picks by name instead.
    pub fn new(options: &GpuOptions) -> Result<Self, GpuError> {
        let instance = Instance::new(options.validation)?;
        let inst = &instance.raw;
        // SAFETY: valid instance.
        let physicals = unsafe { inst.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
        let mut candidates = Vec::new();
        for &pd in &physicals {
            // SAFETY: `pd` comes from this instance.
            let props = unsafe { inst.get_physical_device_properties(pd) };
            let name =
                props.device_name_as_c_str().map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
            // SAFETY: as above.
            let families = unsafe { inst.get_physical_device_queue_family_properties(pd) };
            let family = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE));
            if props.api_version < vk::API_VERSION_1_1 {
                continue;
            }
            if let Some(family) = family {
                candidates.push((pd, props, name, family as u32, families[family].timestamp_valid_bits));
            }
        }
        let names = || candidates.iter().map(|c| c.2.clone()).collect::<Vec<_>>().join(", ");
        let chosen = match &options.device {
            Some(want) => {
                let w = want.to_lowercase();
                candidates
                    .iter()
                    .position(|c| c.2.to_lowercase().contains(&w))
                    .ok_or_else(|| GpuError::DeviceNotFound { wanted: want.clone(), available: names() })?
            }
            None => {
                if candidates.is_empty() {
                    return Err(GpuError::NoDevice(String::new()));
                }
                let rank = |t: vk::PhysicalDeviceType| match t {
                    vk::PhysicalDeviceType::DISCRETE_GPU => 0,
                    vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
                    vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
                    vk::PhysicalDeviceType::CPU => 3,
                    _ => 4,
                };
                (0..candidates.len()).min_by_key(|&i| rank(candidates[i].1.device_type)).unwrap_or(0)
            }
        };
        let (pd, props, name, family, ts_bits) = candidates.swap_remove(chosen);
        let mut maint3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 =
            vk::PhysicalDeviceProperties2::default().push_next(&mut maint3).push_next(&mut driver);
        // SAFETY: valid physical device, chained structs live on the stack.
        unsafe { inst.get_physical_device_properties2(pd, &mut props2) };
        let max_alloc = maint3.max_memory_allocation_size;
        let driver_text = format!(
            "{} {}",
            driver.driver_name_as_c_str().map(|c| c.to_string_lossy().into_owned()).unwrap_or_default(),
            driver.driver_info_as_c_str().map(|c| c.to_string_lossy().into_owned()).unwrap_or_default()
        );
        // SAFETY: valid physical device.
        let memory = unsafe { inst.get_physical_device_memory_properties(pd) };
        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_info);
        // SAFETY: valid physical device and create info.
        let device = unsafe { inst.create_device(pd, &device_info, None) }.vk("vkCreateDevice")?;
        // SAFETY: family 0 queue 0 was requested above.
        let queue = unsafe { device.get_device_queue(family, 0) };
        let debug = options.validation.then(|| ash::ext::debug_utils::Device::new(inst, &device));
        let limits = props.limits;
        let max_buffer_size = u64::from(limits.max_storage_buffer_range).min(max_alloc);
        let shared = Arc::new(DeviceShared { device, queue, memory, max_buffer_size, debug, instance });
        let timestamp_period_ns =
            (ts_bits > 0 && limits.timestamp_period > 0.0).then_some(limits.timestamp_period);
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
        let v = props.api_version;
        let info = DeviceInfo {
            name,
            device_type: match props.device_type {
                vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
                vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
                vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
                vk::PhysicalDeviceType::CPU => "cpu",
                _ => "other",
            }
            .into(),
            driver: driver_text.trim().to_owned(),
            api_version: format!(
                "{}.{}.{}",
                vk::api_version_major(v),
                vk::api_version_minor(v),
                vk::api_version_patch(v)
            ),
            max_storage_buffer_range: limits.max_storage_buffer_range,
            max_memory_allocation_size: max_alloc,
            max_compute_work_group_count: limits.max_compute_work_group_count,
            max_push_constants_size: limits.max_push_constants_size,
            timestamp_period_ns,
            validation: options.validation,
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

    /// The pipeline of shader `name` with the given specialisation constants (cached by both).
    pub fn pipeline(&self, name: &str, spec: &[Spec]) -> Result<Arc<ComputePipeline>, GpuError> {
        let key = (name.to_owned(), spec.to_vec());
        if let Some(p) = self.pipelines.borrow().get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(ComputePipeline::new(self.shared.clone(), name, shader_spirv(name)?, spec)?);
        self.pipelines.borrow_mut().insert(key, p.clone());
        Ok(p)
    }

    /// Records the passes into one command buffer with a barrier between consecutive passes,
    /// submits it and waits; returns the GPU time of each pass.
    pub fn run(&self, passes: &[Pass<'_>]) -> Result<Vec<PassTiming>, GpuError> {
        for p in passes {
            check_interface(p, &self.info)?;
        }
        match (self.query_pool, self.timestamp_period_ns) {
            (Some(pool), Some(period)) if passes.len() as u32 <= MAX_TIMED_PASSES => {
                let ticks = self.submit(passes, Some(pool))?;
                Ok(passes
                    .iter()
                    .zip(ticks.chunks(2))
                    .map(|(p, t)| PassTiming {
                        name: p.name.to_owned(),
                        ms: t[1].saturating_sub(t[0]) as f64 * f64::from(period) * 1e-6,
                    })
                    .collect())
            }
            _ => passes
                .iter()
                .map(|p| {
                    let start = Instant::now();
                    self.submit(std::slice::from_ref(p), None)?;
                    Ok(PassTiming { name: p.name.to_owned(), ms: start.elapsed().as_secs_f64() * 1e3 })
                })
                .collect(),
        }
    }

    fn submit(&self, passes: &[Pass<'_>], queries: Option<vk::QueryPool>) -> Result<Vec<u64>, GpuError> {
        let d = &self.shared.device;
        let (mut storage, mut uniform) = (0u32, 0u32);
        for p in passes {
            for b in &p.pipeline.info.bindings {
                match b.kind {
                    BindingKind::Uniform => uniform += 1,
                    BindingKind::Storage { .. } => storage += 1,
                }
            }
        }
        let mut sizes = Vec::new();
        if storage > 0 {
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: storage,
            });
        }
        if uniform > 0 {
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: uniform,
            });
        }
        // One pool per submission: the batch is waited for, so it can all go at once afterwards.
        let pool_info =
            vk::DescriptorPoolCreateInfo::default().max_sets(passes.len().max(1) as u32).pool_sizes(&sizes);
        // SAFETY: everything created here is destroyed by `Guard` before returning.
        let pool = unsafe { d.create_descriptor_pool(&pool_info, None) }.vk("vkCreateDescriptorPool")?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = match unsafe { d.allocate_command_buffers(&alloc) } {
            Ok(c) => c[0],
            Err(result) => {
                // SAFETY: created above, unused.
                unsafe { d.destroy_descriptor_pool(pool, None) };
                return Err(GpuError::Vulkan { call: "vkAllocateCommandBuffers", result });
            }
        };
        let guard = Guard { device: d, pool, command_pool: self.command_pool, cmd, fence: vk::Fence::null() };
        // SAFETY: the command buffer is recorded, submitted and waited for within this function,
        // and every buffer and pipeline it references is borrowed for that long.
        unsafe {
            let mut sets = Vec::with_capacity(passes.len());
            for p in passes {
                let layouts = [p.pipeline.set_layout];
                let set = d
                    .allocate_descriptor_sets(
                        &vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts),
                    )
                    .vk("vkAllocateDescriptorSets")?[0];
                let infos: Vec<[vk::DescriptorBufferInfo; 1]> = bound_in_order(p)?
                    .into_iter()
                    .map(|b| [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range: b.bound_size() }])
                    .collect();
                let writes: Vec<_> = p
                    .pipeline
                    .info
                    .bindings
                    .iter()
                    .zip(&infos)
                    .map(|(b, info)| {
                        vk::WriteDescriptorSet::default()
                            .dst_set(set)
                            .dst_binding(b.binding)
                            .descriptor_type(descriptor_type(b.kind))
                            .buffer_info(info)
                    })
                    .collect();
                d.update_descriptor_sets(&writes, &[]);
                sets.push(set);
            }
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
            if let Some(q) = queries {
                d.cmd_reset_query_pool(cmd, q, 0, 2 * passes.len() as u32);
            }
            for (i, (p, set)) in passes.iter().zip(&sets).enumerate() {
                if i > 0 {
                    let barrier = vk::MemoryBarrier::default()
                        .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                        .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE);
                    d.cmd_pipeline_barrier(
                        cmd,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::DependencyFlags::empty(),
                        &[barrier],
                        &[],
                        &[],
                    );
                }
                if let Some(q) = queries {
                    d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q, 2 * i as u32);
                }
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, p.pipeline.raw);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    p.pipeline.layout,
                    0,
                    &[*set],
                    &[],
                );
                if !p.push.is_empty() {
                    d.cmd_push_constants(cmd, p.pipeline.layout, vk::ShaderStageFlags::COMPUTE, 0, p.push);
                }
                let g = p.pipeline.groups_for(p.threads);
                if g.iter().all(|&n| n > 0) {
                    d.cmd_dispatch(cmd, g[0], g[1], g[2]);
                }
                if let Some(q) = queries {
                    d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q, 2 * i as u32 + 1);
                }
            }
            // Make shader writes visible to the host reads that follow the fence wait.
            let to_host = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ);
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &[to_host],
                &[],
                &[],
            );
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
            let mut guard = guard;
            guard.fence = d.create_fence(&vk::FenceCreateInfo::default(), None).vk("vkCreateFence")?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            d.queue_submit(self.shared.queue, &submit, guard.fence).vk("vkQueueSubmit")?;
            d.wait_for_fences(&[guard.fence], true, u64::MAX).vk("vkWaitForFences")?;
            let mut ticks = vec![0u64; 2 * passes.len()];
            if let Some(q) = queries {
                d.get_query_pool_results(
                    q,
                    0,
                    &mut ticks,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
                .vk("vkGetQueryPoolResults")?;
            }
            Ok(ticks)
        }
    }
}

/// Frees the per-submission objects on every path out of `submit`.
struct Guard<'a> {
    device: &'a ash::Device,
    pool: vk::DescriptorPool,
    command_pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        // SAFETY: the fence was waited for (or the work never submitted) before this runs.
        unsafe {
            if self.fence != vk::Fence::null() {
                let _ = self.device.wait_for_fences(&[self.fence], true, u64::MAX);
                self.device.destroy_fence(self.fence, None);
            }
            self.device.free_command_buffers(self.command_pool, &[self.cmd]);
            self.device.destroy_descriptor_pool(self.pool, None);
        }
    }
}

/// The pass's buffers in the order of its shader's reflected bindings, matched by block name;
/// an error names the shader, the block and the binding of whatever does not match.
fn bound_in_order<'a>(p: &Pass<'a>) -> Result<Vec<&'a Buffer>, GpuError> {
    let si = &p.pipeline.info;
    let err = |message: String| GpuError::Interface { pass: p.name.to_owned(), message };
    for (k, (name, _)) in p.buffers.iter().enumerate() {
        if !si.bindings.iter().any(|b| b.name == *name) {
            let names: Vec<&str> = si.bindings.iter().map(|b| b.name.as_str()).collect();
            return Err(err(format!(
                "shader `{}` has no block named `{name}` (its blocks: {})",
                si.name,
                names.join(", ")
            )));
        }
        if p.buffers[..k].iter().any(|(n, _)| n == name) {
            return Err(err(format!("block `{name}` of shader `{}` is given two buffers", si.name)));
        }
    }
    si.bindings
        .iter()
        .map(|b| {
            p.buffers.iter().find(|(n, _)| *n == b.name).map(|(_, buf)| *buf).ok_or_else(|| {
                err(format!(
                    "shader `{}` binding {} (block `{}`) is given no buffer",
                    si.name, b.binding, b.name
                ))
            })
        })
        .collect()
}

/// Checks a pass against its shader's reflected interface before anything is recorded.
fn check_interface(p: &Pass<'_>, info: &DeviceInfo) -> Result<(), GpuError> {
    let err = |message: String| GpuError::Interface { pass: p.name.to_owned(), message };
    let si = &p.pipeline.info;
    for (b, buf) in si.bindings.iter().zip(bound_in_order(p)?) {
        if buf.bound_size() < b.min_size {
            return Err(err(format!(
                "shader `{}` binding {} (block `{}`) needs at least {} bytes, buffer {:?} has {}",
                si.name,
                b.binding,
                b.name,
                b.min_size,
                buf.name(),
                buf.size()
            )));
        }
    }
    if p.push.len() as u32 != si.push_constant_size {
        return Err(err(format!(
            "push constants are {} bytes, shader expects {}",
            p.push.len(),
            si.push_constant_size
        )));
    }
    let g = p.pipeline.groups_for(p.threads);
    for (i, (&n, &limit)) in g.iter().zip(&info.max_compute_work_group_count).enumerate() {
        if n > limit {
            return Err(err(format!("{n} workgroups in dimension {i} exceed the device limit {limit}")));
        }
    }
    Ok(())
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
