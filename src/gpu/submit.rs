//! Running passes: descriptor sets bound by block name, one command buffer per batch with
//! barriers between passes, timestamps, one fence wait.

use super::buffer::Buffer;
use super::context::{Gpu, Pass, PassTiming, MAX_TIMED_PASSES};
use super::device::DeviceInfo;
use super::error::{GpuError, VkContext};
use super::image::TexelImage;
use super::pipeline::descriptor_type;
use super::shader::BindingKind;
use ash::vk;
use std::time::Instant;

impl Gpu {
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

    /// A table of `texels` (four 32-bit words each) that shaders read as a storage image with
    /// `imageLoad` at `(k % TEXEL_ROW, k / TEXEL_ROW)`; bound by name like any buffer, to a block
    /// declared as an image (see `gpu::image`).
    pub fn upload_texels(&self, name: &str, texels: &[[u32; 4]]) -> Result<Buffer, GpuError> {
        let image = TexelImage::new(self.shared.clone(), name, texels.len())?;
        // The staging buffer holds whole rows: the copy reads the image's full extent.
        let staging = Buffer::new(self.shared.clone(), name, 16 * image.capacity() as u64)?;
        staging.clear();
        staging.write(texels);
        let d = &self.shared.device;
        self.submit_commands(vk::DescriptorPool::null(), |cmd| {
            let begin =
                vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            // SAFETY: a fresh command buffer; the image and `staging` outlive the submission.
            unsafe { d.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
            image.fill_commands(cmd, staging.raw);
            // SAFETY: as above.
            unsafe { d.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")
        })?;
        let mut b = Buffer::new(self.shared.clone(), name, 0)?;
        b.texels = Some(image);
        Ok(b)
    }

    fn submit(&self, passes: &[Pass<'_>], queries: Option<vk::QueryPool>) -> Result<Vec<u64>, GpuError> {
        let d = &self.shared.device;
        let pool = descriptor_pool(d, passes)?;
        self.submit_commands(pool, |cmd| record(d, cmd, passes, &write_sets(d, pool, passes)?, queries))?;
        let mut ticks = vec![0u64; 2 * passes.len()];
        if let Some(q) = queries {
            // SAFETY: the submission that wrote these queries was waited for.
            unsafe {
                d.get_query_pool_results(
                    q,
                    0,
                    &mut ticks,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
            }
            .vk("vkGetQueryPoolResults")?;
        }
        Ok(ticks)
    }

    /// Allocates a command buffer, has `record` record it (begin to end), submits it and waits
    /// for it; the command buffer, the fence and `pool` (this submission's descriptor pool, or
    /// null) are freed on every path out, after the wait.
    fn submit_commands(
        &self,
        pool: vk::DescriptorPool,
        record: impl FnOnce(vk::CommandBuffer) -> Result<(), GpuError>,
    ) -> Result<(), GpuError> {
        let d = &self.shared.device;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: valid device and pool.
        let cmd = match unsafe { d.allocate_command_buffers(&alloc) } {
            Ok(c) => c[0],
            Err(result) => {
                // SAFETY: created by the caller for this submission, unused (null is nothing).
                unsafe { d.destroy_descriptor_pool(pool, None) };
                return Err(GpuError::Vulkan { call: "vkAllocateCommandBuffers", result });
            }
        };
        let mut guard =
            Guard { device: d, pool, command_pool: self.command_pool, cmd, fence: vk::Fence::null() };
        record(cmd)?;
        // SAFETY: the command buffer was recorded above, and everything it references is
        // borrowed by the caller until after the fence wait.
        unsafe {
            guard.fence = d.create_fence(&vk::FenceCreateInfo::default(), None).vk("vkCreateFence")?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            d.queue_submit(self.shared.queue, &submit, guard.fence).vk("vkQueueSubmit")?;
            d.wait_for_fences(&[guard.fence], true, u64::MAX).vk("vkWaitForFences")?;
        }
        Ok(())
    }
}

/// Frees the per-submission objects on every path out of `submit_commands`.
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
        let image = b.kind == BindingKind::TexelImage;
        if image != buf.texels.is_some() {
            let (want, has) = if image { ("an image", "a buffer") } else { ("a buffer", "an image") };
            return Err(err(format!(
                "shader `{}` binding {} (`{}`) reads {want}, and {:?} is {has}",
                si.name,
                b.binding,
                b.name,
                buf.name()
            )));
        }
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

/// A descriptor pool for every set of `passes`: one per submission, freed with it, since the
/// batch is waited for.
fn descriptor_pool(d: &ash::Device, passes: &[Pass<'_>]) -> Result<vk::DescriptorPool, GpuError> {
    let (mut storage, mut uniform, mut images) = (0u32, 0u32, 0u32);
    for p in passes {
        for b in &p.pipeline.info.bindings {
            match b.kind {
                BindingKind::Uniform => uniform += 1,
                BindingKind::Storage { .. } => storage += 1,
                BindingKind::TexelImage => images += 1,
            }
        }
    }
    let mut sizes = Vec::new();
    if images > 0 {
        sizes
            .push(vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_IMAGE, descriptor_count: images });
    }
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
    let pool_info =
        vk::DescriptorPoolCreateInfo::default().max_sets(passes.len().max(1) as u32).pool_sizes(&sizes);
    // SAFETY: valid device; the caller's guard destroys the pool.
    unsafe { d.create_descriptor_pool(&pool_info, None) }.vk("vkCreateDescriptorPool")
}

/// One descriptor set per pass from `pool`, its buffers bound by block name.
fn write_sets(
    d: &ash::Device,
    pool: vk::DescriptorPool,
    passes: &[Pass<'_>],
) -> Result<Vec<vk::DescriptorSet>, GpuError> {
    let mut sets = Vec::with_capacity(passes.len());
    for p in passes {
        let layouts = [p.pipeline.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: the pool was sized for every set of the batch.
        let set = unsafe { d.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets")?[0];
        let bound = bound_in_order(p)?;
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = bound
            .iter()
            .map(|b| [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range: b.bound_size() }])
            .collect();
        let images: Vec<[vk::DescriptorImageInfo; 1]> = bound
            .iter()
            .map(|b| {
                [vk::DescriptorImageInfo {
                    sampler: vk::Sampler::null(),
                    image_view: b.texels.as_ref().map_or(vk::ImageView::null(), |t| t.view),
                    image_layout: vk::ImageLayout::GENERAL,
                }]
            })
            .collect();
        let writes: Vec<_> = p
            .pipeline
            .info
            .bindings
            .iter()
            .zip(infos.iter().zip(&images))
            .map(|(b, (info, image))| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(b.binding)
                    .descriptor_type(descriptor_type(b.kind));
                if b.kind == BindingKind::TexelImage {
                    w.image_info(image)
                } else {
                    w.buffer_info(info)
                }
            })
            .collect();
        // SAFETY: the set and the buffers are valid; `infos` lives until the call returns.
        unsafe { d.update_descriptor_sets(&writes, &[]) };
        sets.push(set);
    }
    Ok(sets)
}

/// Records the passes into `cmd`: a barrier between consecutive passes, timestamps around each
/// where `queries` is given, and a barrier that makes the shaders' writes visible to the host.
fn record(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    passes: &[Pass<'_>],
    sets: &[vk::DescriptorSet],
    queries: Option<vk::QueryPool>,
) -> Result<(), GpuError> {
    let barrier = |src: vk::AccessFlags, dst: vk::AccessFlags, to: vk::PipelineStageFlags| {
        let b = vk::MemoryBarrier::default().src_access_mask(src).dst_access_mask(dst);
        let from = vk::PipelineStageFlags::COMPUTE_SHADER;
        // SAFETY: `cmd` is in the recording state.
        unsafe { d.cmd_pipeline_barrier(cmd, from, to, vk::DependencyFlags::empty(), &[b], &[], &[]) };
    };
    let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    // SAFETY: a fresh command buffer of this device; every handle recorded below is valid and
    // outlives the submission (the caller waits for it).
    unsafe {
        d.begin_command_buffer(cmd, &begin).vk("vkBeginCommandBuffer")?;
        if let Some(q) = queries {
            d.cmd_reset_query_pool(cmd, q, 0, 2 * passes.len() as u32);
        }
    }
    for (i, (p, set)) in passes.iter().zip(sets).enumerate() {
        if i > 0 {
            barrier(
                vk::AccessFlags::SHADER_WRITE,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
            );
        }
        // SAFETY: as above.
        unsafe {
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
    }
    // Make shader writes visible to the host reads that follow the fence wait.
    barrier(vk::AccessFlags::SHADER_WRITE, vk::AccessFlags::HOST_READ, vk::PipelineStageFlags::HOST);
    // SAFETY: as above.
    unsafe { d.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")
}
