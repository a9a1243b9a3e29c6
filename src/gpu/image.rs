//! Tables read as storage images: rows of [`TEXEL_ROW`] texels of four 32-bit words each, loaded
//! by `imageLoad`. On llvmpipe an image load at a per-invocation coordinate is a gather without
//! a branch per lane, where a storage-buffer load is a loop over the lanes with a bounds check
//! and a branch each; measured about 4x cheaper per `uvec4` (docs/lavapipe.md).

use super::device::DeviceShared;
use super::error::{GpuError, VkContext};
use ash::vk;
use std::sync::Arc;

/// Texels per image row: texel `k` is at `(k % TEXEL_ROW, k / TEXEL_ROW)`.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::TEXEL_ROW;

/// The format: four 32-bit words a texel, their bits as written (no conversion).
const FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

/// An image of texels in host-visible memory (linear tiling), in the `GENERAL` layout once
/// [`TexelImage::layout_commands`] ran.
pub struct TexelImage {
    device: Arc<DeviceShared>,
    image: vk::Image,
    memory: vk::DeviceMemory,
    pub(crate) view: vk::ImageView,
}

impl TexelImage {
    /// An image holding `texels` in order, in rows of [`TEXEL_ROW`] (the last row padded).
    pub(crate) fn new(device: Arc<DeviceShared>, name: &str, texels: &[[u32; 4]]) -> Result<Self, GpuError> {
        let width = TEXEL_ROW;
        let height = (texels.len() as u64).div_ceil(u64::from(width)).max(1);
        if height > u64::from(device.max_image_rows) {
            return Err(GpuError::BufferTooLarge {
                name: name.to_owned(),
                size: 16 * texels.len() as u64,
                limit: 16 * u64::from(width) * u64::from(device.max_image_rows),
            });
        }
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(FORMAT)
            .extent(vk::Extent3D { width, height: height as u32, depth: 1 })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::LINEAR)
            .usage(vk::ImageUsageFlags::STORAGE)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::PREINITIALIZED);
        let d = &device.device;
        // SAFETY: valid device and create infos; every object made here is destroyed on the error
        // paths (by `Drop` once `out` exists), and the mapping is written within its row pitch.
        unsafe {
            let image = d.create_image(&info, None).vk("vkCreateImage")?;
            let req = d.get_image_memory_requirements(image);
            let Some(type_index) = device.host_memory_type(req.memory_type_bits) else {
                d.destroy_image(image, None);
                return Err(GpuError::NoMemoryType(req.size));
            };
            let alloc =
                vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(type_index);
            let memory = match d.allocate_memory(&alloc, None) {
                Ok(m) => m,
                Err(result) => {
                    d.destroy_image(image, None);
                    return Err(GpuError::Vulkan { call: "vkAllocateMemory", result });
                }
            };
            let mut out = TexelImage { device: device.clone(), image, memory, view: vk::ImageView::null() };
            d.bind_image_memory(image, memory, 0).vk("vkBindImageMemory")?;
            let layout = d.get_image_subresource_layout(
                image,
                vk::ImageSubresource {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    array_layer: 0,
                },
            );
            let ptr =
                d.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()).vk("vkMapMemory")?;
            let base = ptr.cast::<u8>().add(layout.offset as usize);
            for (row, chunk) in texels.chunks(width as usize).enumerate() {
                let bytes: &[u8] = bytemuck::cast_slice(chunk);
                let dst = base.add(row * layout.row_pitch as usize);
                std::ptr::copy_nonoverlapping(bytes.as_ptr(), dst, bytes.len());
            }
            d.unmap_memory(memory);
            let range = vk::ImageSubresourceRange {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                base_mip_level: 0,
                level_count: 1,
                base_array_layer: 0,
                layer_count: 1,
            };
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(FORMAT)
                .subresource_range(range);
            out.view = d.create_image_view(&view_info, None).vk("vkCreateImageView")?;
            device.set_name(image, name);
            Ok(out)
        }
    }

    /// Records the move of the image from its host-written `PREINITIALIZED` layout to `GENERAL`,
    /// where the shaders read it, making the host writes visible to them.
    pub(crate) fn layout_commands(&self, cmd: vk::CommandBuffer) {
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        let barrier = vk::ImageMemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::HOST_WRITE)
            .dst_access_mask(vk::AccessFlags::SHADER_READ)
            .old_layout(vk::ImageLayout::PREINITIALIZED)
            .new_layout(vk::ImageLayout::GENERAL)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(self.image)
            .subresource_range(range);
        // SAFETY: `cmd` is recording; the image is valid.
        unsafe {
            self.device.device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::HOST,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[barrier],
            );
        }
    }
}

impl Drop for TexelImage {
    fn drop(&mut self) {
        // SAFETY: every submission is waited for, so the GPU no longer uses these.
        unsafe {
            let d = &self.device.device;
            if self.view != vk::ImageView::null() {
                d.destroy_image_view(self.view, None);
            }
            d.destroy_image(self.image, None);
            d.free_memory(self.memory, None);
        }
    }
}
