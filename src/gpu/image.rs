//! Tables read as storage images: rows of [`TEXEL_ROW`] texels of four 32-bit words each, loaded
//! by `imageLoad`, filled once by a copy from a staging buffer. On llvmpipe an image load at a per-invocation coordinate is a gather without
//! a branch per lane, where a storage-buffer load is a loop over the lanes with a bounds check
//! and a branch each; measured about 4x cheaper per `uvec4` (docs/lavapipe.md).

use super::device::DeviceShared;
use super::error::{GpuError, VkContext};
use ash::vk;
use std::sync::Arc;

/// Texels per image row: texel `k` is at `(k % TEXEL_ROW, k / TEXEL_ROW)`.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::TEXEL_ROW;

/// The format: four 32-bit words a texel, their bits as written (no conversion). Vulkan requires
/// every device to support it as a storage image with optimal tiling.
const FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

/// An image of texels (optimal tiling), in the `GENERAL` layout once the commands of
/// [`TexelImage::fill_commands`] ran.
pub struct TexelImage {
    device: Arc<DeviceShared>,
    image: vk::Image,
    memory: vk::DeviceMemory,
    pub(crate) view: vk::ImageView,
    extent: vk::Extent3D,
}

/// The image's one mip level and layer.
const RANGE: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::COLOR,
    base_mip_level: 0,
    level_count: 1,
    base_array_layer: 0,
    layer_count: 1,
};

impl TexelImage {
    /// An image for `count` texels in rows of [`TEXEL_ROW`] (the last row padded).
    pub(crate) fn new(device: Arc<DeviceShared>, name: &str, count: usize) -> Result<Self, GpuError> {
        let width = TEXEL_ROW;
        let rows = (count as u64).div_ceil(u64::from(width)).max(1);
        if rows > u64::from(device.max_image_rows) {
            return Err(GpuError::BufferTooLarge {
                name: name.to_owned(),
                size: 16 * count as u64,
                limit: 16 * u64::from(width) * u64::from(device.max_image_rows),
            });
        }
        let extent = vk::Extent3D { width, height: rows as u32, depth: 1 };
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(FORMAT)
            .extent(extent)
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let d = &device.device;
        // SAFETY: valid device and create infos; every object made here is destroyed on the error
        // paths (by `Drop` once `out` exists).
        unsafe {
            let image = d.create_image(&info, None).vk("vkCreateImage")?;
            let req = d.get_image_memory_requirements(image);
            let Some(type_index) = device.image_memory_type(req.memory_type_bits) else {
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
            let mut out =
                TexelImage { device: device.clone(), image, memory, view: vk::ImageView::null(), extent };
            d.bind_image_memory(image, memory, 0).vk("vkBindImageMemory")?;
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(FORMAT)
                .subresource_range(RANGE);
            out.view = d.create_image_view(&view_info, None).vk("vkCreateImageView")?;
            device.set_name(image, name);
            Ok(out)
        }
    }

    /// Records the image's filling from `staging` (its texels, row after row, tightly packed and
    /// padded to whole rows): the move to the transfer layout, the copy, and the move to
    /// `GENERAL`, where the shaders read it, with the copy made visible to them.
    pub(crate) fn fill_commands(&self, cmd: vk::CommandBuffer, staging: vk::Buffer) {
        let d = &self.device.device;
        let barrier =
            |from: vk::ImageLayout, to: vk::ImageLayout, src: vk::AccessFlags, dst: vk::AccessFlags| {
                vk::ImageMemoryBarrier::default()
                    .src_access_mask(src)
                    .dst_access_mask(dst)
                    .old_layout(from)
                    .new_layout(to)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .image(self.image)
                    .subresource_range(RANGE)
            };
        let copy = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(self.extent);
        let none = vk::DependencyFlags::empty();
        // SAFETY: `cmd` is recording; the image and the staging buffer (of at least the image's
        // texels) are valid until the submission is waited for.
        unsafe {
            let to_copy = barrier(
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::TRANSFER_WRITE,
            );
            let (top, transfer) = (vk::PipelineStageFlags::TOP_OF_PIPE, vk::PipelineStageFlags::TRANSFER);
            d.cmd_pipeline_barrier(cmd, top, transfer, none, &[], &[], &[to_copy]);
            d.cmd_copy_buffer_to_image(
                cmd,
                staging,
                self.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[copy],
            );
            let to_read = barrier(
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::GENERAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::SHADER_READ,
            );
            d.cmd_pipeline_barrier(
                cmd,
                transfer,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                none,
                &[],
                &[],
                &[to_read],
            );
        }
    }

    /// Texels the image holds (whole rows).
    pub(crate) fn capacity(&self) -> usize {
        (self.extent.width * self.extent.height) as usize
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
