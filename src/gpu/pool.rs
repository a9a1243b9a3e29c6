//! The allocations of dropped buffers, kept for the next buffers of their sizes.

use ash::vk;

/// Smallest allocation kept for reuse when its buffer is dropped (smaller ones cost little to
/// make).
pub(super) const POOL_MIN_SIZE: u64 = 64 << 10;

/// Most bytes the pool of dropped allocations holds (the oldest go first past it).
const POOL_MAX_BYTES: u64 = 256 << 20;

/// One buffer with its memory, bound and mapped.
pub(super) struct Allocation {
    pub(super) raw: vk::Buffer,
    pub(super) memory: vk::DeviceMemory,
    /// The mapping's address (an integer, so that the pool may be shared between threads).
    pub(super) ptr: usize,
    /// Bytes bound.
    pub(super) size: u64,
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
    pub(super) fn take(&mut self, size: u64) -> Option<Allocation> {
        let i = self.free.iter().rposition(|a| a.size == size)?;
        self.bytes -= size;
        Some(self.free.remove(i))
    }

    /// Keeps `a`; returns the allocations to free to stay within [`POOL_MAX_BYTES`], oldest first
    /// (`a` itself if it alone is larger).
    pub(super) fn give(&mut self, a: Allocation) -> Vec<Allocation> {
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
pub(super) fn free_allocation(device: &ash::Device, a: &Allocation) {
    // SAFETY: all submissions are waited for, so the GPU no longer uses it; it is freed once.
    unsafe {
        device.unmap_memory(a.memory);
        device.destroy_buffer(a.raw, None);
        device.free_memory(a.memory, None);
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
