//! Shared setup for GPU tests: a validated device, and a check that the layer said nothing.

#![allow(dead_code)]

use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::scene::{load_scene, Scene};
use std::path::{Path, PathBuf};

/// Runs `f` with a fresh validated GPU (device from `BEAMSEG_DEVICE`, default lavapipe or the
/// best GPU) and fails if the validation layer reported any warning or error, teardown included.
pub fn with_gpu<R>(f: impl FnOnce(&Gpu) -> R) -> R {
    let options = GpuOptions { validation: true, ..GpuOptions::from_env() };
    let gpu = Gpu::new(&options).unwrap_or_else(|e| panic!("cannot create the Vulkan device: {e}"));
    let log = gpu.message_log();
    let out = f(&gpu);
    drop(gpu);
    let messages = log.lock().expect("validation log lock").clone();
    assert!(
        messages.is_empty(),
        "validation layer reported {} message(s):\n{}",
        messages.len(),
        messages.join("\n")
    );
    out
}

/// Every scene in `scenes/`, loaded, with its file stem, in name order.
pub fn shipped_scenes() -> Vec<(String, Scene)> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"))
        .expect("scenes/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no scenes in scenes/");
    paths
        .into_iter()
        .map(|p| {
            let scene = load_scene(&p).unwrap_or_else(|e| panic!("{e}"));
            (p.file_stem().expect("a file name").to_string_lossy().into_owned(), scene)
        })
        .collect()
}
