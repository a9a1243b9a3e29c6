//! Host-visible storage/uniform buffers, persistently mapped.

use super::device::DeviceShared;
use super::error::{GpuError, VkContext};
use super::image::TexelImage;
use super::pool::{free_allocation, Allocation, POOL_MIN_SIZE};
use ash::vk;
use std::sync::Arc;

/// Smallest allocation: larger than any element of a shader's runtime array.
pub const MIN_BUFFER_SIZE: u64 = 256;

/// A buffer with its own memory allocation, mapped for the CPU for its whole life.
pub struct Buffer {
    device: Arc<DeviceShared>,
    pub(crate) raw: vk::Buffer,
    memory: vk::DeviceMemory,
    ptr: *mut u8,
    size: u64,
    name: String,
    /// The same table as a storage image, for shaders that read it with `imageLoad` (see
    /// `gpu::image`); such a buffer holds no data of its own.
    pub(crate) texels: Option<TexelImage>,
}

impl Buffer {
    pub(crate) fn new(device: Arc<DeviceShared>, name: &str, size: u64) -> Result<Self, GpuError> {
        // Vulkan forbids zero-sized buffers, and an empty table must still cover one element of
        // the shader's runtime array to be bindable.
        let alloc_size = size.max(MIN_BUFFER_SIZE);
        let limit = device.max_buffer_size;
        if alloc_size > limit {
            return Err(GpuError::BufferTooLarge { name: name.to_owned(), size: alloc_size, limit });
        }
        let recycled = if alloc_size >= POOL_MIN_SIZE {
            device.pool.lock().ok().and_then(|mut p| p.take(alloc_size))
        } else {
            None
        };
        if let Some(a) = recycled {
            device.set_name(a.raw, name);
            let buffer = Self {
                device,
                raw: a.raw,
                memory: a.memory,
                ptr: a.ptr as *mut u8,
                size,
                name: name.to_owned(),
                texels: None,
            };
            return Ok(buffer);
        }
        let info = vk::BufferCreateInfo::default()
            .size(alloc_size)
            .usage(
                vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::UNIFORM_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_SRC
                    | vk::BufferUsageFlags::TRANSFER_DST,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let d = &device.device;
        // SAFETY: valid device and create info; every object is destroyed on the error paths.
        unsafe {
            let raw = d.create_buffer(&info, None).vk("vkCreateBuffer")?;
            let req = d.get_buffer_memory_requirements(raw);
            let Some(type_index) = device.host_memory_type(req.memory_type_bits) else {
                d.destroy_buffer(raw, None);
                return Err(GpuError::NoMemoryType(alloc_size));
            };
            let alloc =
                vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(type_index);
            let memory = match d.allocate_memory(&alloc, None) {
                Ok(m) => m,
                Err(result) => {
                    d.destroy_buffer(raw, None);
                    return Err(GpuError::Vulkan { call: "vkAllocateMemory", result });
                }
            };
            let mapped = d
                .bind_buffer_memory(raw, memory, 0)
                .and_then(|_| d.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()));
            let ptr = match mapped {
                Ok(p) => p as *mut u8,
                Err(result) => {
                    d.destroy_buffer(raw, None);
                    d.free_memory(memory, None);
                    return Err(GpuError::Vulkan { call: "vkBindBufferMemory/vkMapMemory", result });
                }
            };
            device.set_name(raw, name);
            Ok(Self { device, raw, memory, ptr, size, name: name.to_owned(), texels: None })
        }
    }

    /// Size in bytes as requested.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Size actually bound (at least [`MIN_BUFFER_SIZE`]).
    pub(crate) fn bound_size(&self) -> u64 {
        self.size.max(MIN_BUFFER_SIZE)
    }

    /// Debug name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Copies `data` to the start of the buffer (a recycled allocation's bytes past it are
    /// whatever its last buffer left there: [`Self::clear`] first where that matters).
    ///
    /// # Panics
    /// If `data` is larger than the buffer (a programming error, not an input error).
    pub fn write<T: bytemuck::Pod>(&self, data: &[T]) {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        assert!(
            bytes.len() as u64 <= self.size,
            "write of {} bytes into buffer {:?} of {}",
            bytes.len(),
            self.name,
            self.size
        );
        // SAFETY: the mapping covers `size` bytes and no GPU work runs while the CPU writes
        // (every submission is waited for).
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), self.ptr, bytes.len()) };
    }

    /// Fills the buffer with zero bytes.
    pub fn clear(&self) {
        // SAFETY: as in `write`.
        unsafe { std::ptr::write_bytes(self.ptr, 0, self.bound_size() as usize) };
    }

    /// Reads the whole buffer as elements of `T` (trailing bytes that do not fill a `T` are ignored).
    pub fn read<T: bytemuck::Pod>(&self) -> Vec<T> {
        self.read_first(usize::MAX)
    }

    /// Reads at most the first `n` elements of `T`.
    pub fn read_first<T: bytemuck::Pod>(&self, n: usize) -> Vec<T> {
        let n = n.min(self.size as usize / std::mem::size_of::<T>().max(1));
        let mut out: Vec<T> = Vec::with_capacity(n);
        // SAFETY: as in `write`; the copy fills exactly the `n` elements reserved, which are Pod
        // (any bytes are a valid value), before the length is set.
        unsafe {
            std::ptr::copy_nonoverlapping(
                self.ptr,
                out.as_mut_ptr().cast::<u8>(),
                n * std::mem::size_of::<T>(),
            );
            out.set_len(n);
        }
        out
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // All submissions are waited for before `run` returns, so the GPU no longer uses it.
        let a = Allocation {
            raw: self.raw,
            memory: self.memory,
            ptr: self.ptr as usize,
            size: self.bound_size(),
        };
        let dropped = match self.device.pool.lock() {
            Ok(mut pool) if a.size >= POOL_MIN_SIZE => pool.give(a),
            _ => vec![a],
        };
        for a in &dropped {
            free_allocation(&self.device.device, a);
        }
    }
}
