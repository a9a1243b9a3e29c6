//! Host-visible storage/uniform buffers, persistently mapped.

use super::context::DeviceShared;
use super::error::{GpuError, VkContext};
use ash::vk;
use std::sync::Arc;

/// Smallest allocation: larger than any element of a shader's runtime array.
pub const MIN_BUFFER_SIZE: u64 = 256;

/// Smallest allocation kept for reuse when its buffer is dropped (smaller ones cost little to
/// make).
const POOL_MIN_SIZE: u64 = 64 << 10;

/// Most bytes the pool of dropped allocations holds (the oldest go first past it).
const POOL_MAX_BYTES: u64 = 256 << 20;

/// One buffer with its memory, bound and mapped.
struct Allocation {
    raw: vk::Buffer,
    memory: vk::DeviceMemory,
    /// The mapping's address (an integer, so that the pool may be shared between threads).
    ptr: usize,
    /// Bytes bound.
    size: u64,
}

/// Allocations of dropped buffers, kept for the next buffer of the same size: a render's targets
/// and work lists are made again for every frame and tile at the same sizes, and a fresh host
/// allocation costs its page faults and the kernel's zeroing on top of our own clearing
/// (4.7 ms of a 22 ms 512 x 512 `exact` frame on lavapipe).
#[derive(Default)]
pub(crate) struct BufferPool {
    /// Oldest first.
    free: Vec<Allocation>,
    /// Their bytes.
    bytes: u64,
}

impl BufferPool {
    /// Takes an allocation of exactly `size` bytes, the latest given back.
    fn take(&mut self, size: u64) -> Option<Allocation> {
        let i = self.free.iter().rposition(|a| a.size == size)?;
        self.bytes -= size;
        Some(self.free.remove(i))
    }

    /// Keeps `a`; returns the allocations to free to stay within [`POOL_MAX_BYTES`], oldest first
    /// (`a` itself if it alone is larger).
    fn give(&mut self, a: Allocation) -> Vec<Allocation> {
        if a.size > POOL_MAX_BYTES {
            return vec![a];
        }
        self.bytes += a.size;
        self.free.push(a);
        let mut dropped = Vec::new();
        while self.bytes > POOL_MAX_BYTES {
            let old = self.free.remove(0);
            self.bytes -= old.size;
            dropped.push(old);
        }
        dropped
    }

    /// Bytes kept.
    pub(crate) fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Frees every allocation kept (before the device is destroyed).
    pub(crate) fn free_all(&mut self, device: &ash::Device) {
        for a in self.free.drain(..) {
            free_allocation(device, &a);
        }
        self.bytes = 0;
    }
}

/// Unmaps and frees `a`.
fn free_allocation(device: &ash::Device, a: &Allocation) {
    // SAFETY: all submissions are waited for, so the GPU no longer uses it; it is freed once.
    unsafe {
        device.unmap_memory(a.memory);
        device.destroy_buffer(a.raw, None);
        device.free_memory(a.memory, None);
    }
}

/// A buffer with its own memory allocation, mapped for the CPU for its whole life.
pub struct Buffer {
    device: Arc<DeviceShared>,
    pub(crate) raw: vk::Buffer,
    memory: vk::DeviceMemory,
    ptr: *mut u8,
    size: u64,
    name: String,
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
            Ok(Self { device, raw, memory, ptr, size, name: name.to_owned() })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn allocation(size: u64) -> Allocation {
        Allocation { raw: vk::Buffer::null(), memory: vk::DeviceMemory::null(), ptr: 0, size }
    }

    /// The pool hands back an allocation of exactly the size asked for, the latest given first,
    /// and past its byte bound gives up the oldest.
    #[test]
    fn the_pool_reuses_exact_sizes_and_stays_within_its_bound() {
        let mut pool = BufferPool::default();
        let mb = 1 << 20;
        assert!(pool.give(Allocation { ptr: 1, ..allocation(mb) }).is_empty());
        assert!(pool.give(Allocation { ptr: 2, ..allocation(mb) }).is_empty());
        assert!(pool.give(allocation(2 * mb)).is_empty());
        assert_eq!(pool.bytes(), 4 * mb);
        assert!(pool.take(3 * mb).is_none(), "no allocation of another size is handed out");
        assert_eq!(pool.take(mb).map(|a| a.ptr), Some(2), "the latest of a size comes first");
        assert_eq!(pool.bytes(), 3 * mb);
        let dropped = pool.give(allocation(POOL_MAX_BYTES - 2 * mb));
        let sizes: Vec<u64> = dropped.iter().map(|a| a.size).collect();
        assert_eq!(sizes, vec![mb], "the oldest goes when the bound is passed");
        assert!(pool.bytes() <= POOL_MAX_BYTES, "{} bytes kept", pool.bytes());
        let huge = pool.give(allocation(POOL_MAX_BYTES + 1));
        assert_eq!(huge.len(), 1, "an allocation past the bound alone is not kept");
        // Null handles: nothing to free.
        pool.free.clear();
    }
}
