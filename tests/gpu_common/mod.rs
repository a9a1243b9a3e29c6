//! Shared setup for GPU tests: a validated device, and a check that the layer said nothing.

#![allow(dead_code)]

use beamseg::gpu::{Gpu, GpuOptions};

/// Runs `f` with a fresh validated GPU (device from `BEAMSEG_DEVICE`, default lavapipe or the
/// best GPU) and fails if the validation layer reported any warning or error, teardown included.
pub fn with_gpu<R>(f: impl FnOnce(&Gpu) -> R) -> R {
    let options = GpuOptions { validation: true, ..GpuOptions::from_env() };
    let gpu = Gpu::new(&options).unwrap_or_else(|e| panic!("cannot create the Vulkan device: {e}"));
    let log = gpu.message_log();
    let out = f(&gpu);
    drop(gpu);
    let messages = log.lock().expect("validation log lock").clone();
    assert!(messages.is_empty(), "validation layer reported {} message(s):\n{}", messages.len(), messages.join("\n"));
    out
}
