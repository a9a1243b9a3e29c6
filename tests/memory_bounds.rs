//! Memory stays bounded on input that would explode, with this process's peak resident memory
//! (`VmHWM`) read from /proc and reset between the tests, which take turns: alone in their test
//! binary, so that no other test's memory is counted. Where /proc cannot be read or reset, the
//! tests fail: they do not pass unchecked.

use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::meshgen::{self, Shape};
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::scene::{load_scene, Effects};
use beamseg::segment::{segment, SegmentParams};
use std::sync::Mutex;

/// One test at a time: they share the process's peak.
static TURN: Mutex<()> = Mutex::new(());

#[path = "support/peak_memory.rs"]
mod peak_memory;
use peak_memory::{peak_rss_kib, reset_peak};

/// A closed mirror box with the eye inside at level 64 (which took 5.2 GB before the
/// segmentation had a memory limit) under a limit of 64 MiB. Claim: the segmentation stops once
/// the pieces' counted bytes pass the limit (by at most one piece: measured 360 bytes over), the
/// process's peak grows by under twice the limit (measured 1.5x: the regions and the cut lines
/// are not counted), and it does not stop too early.
#[test]
fn a_deep_mirror_box_segments_within_its_memory_limit() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/stab-mirror-box.toml");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let limit = 64usize << 20;
    let params = SegmentParams { max_bytes: limit, ..SegmentParams::new(1.0, 64) };
    let before = reset_peak();
    let tree = segment(&scene, &params);
    let growth = peak_rss_kib().saturating_sub(before) << 10;
    let why = tree.stats.truncated.as_deref().expect("level 64 needs more than 64 MiB");
    eprintln!(
        "{why}; {} pieces, {} regions, {} bytes counted, peak grew by {} MiB",
        tree.pieces.len(),
        tree.regions.len(),
        tree.stats.piece_bytes,
        growth >> 20
    );
    assert!(
        tree.stats.piece_bytes >= limit && tree.stats.piece_bytes < limit + (64 << 10),
        "counted {} bytes for a limit of {limit}: it should stop just past it",
        tree.stats.piece_bytes
    );
    assert!(
        growth < 2 * limit as u64,
        "peak resident memory grew by {} MiB for a 64 MiB limit",
        growth >> 20
    );
    assert!(
        tree.stats.max_level_reached >= 10,
        "the limit cut too early: level {}",
        tree.stats.max_level_reached
    );
}

/// A 10,000-triangle torus beside a mirror (the mesh-scale scene), segmented at level 3 and
/// rendered `flat` with the coverage check at 256x256. Claim: the whole of it (scene, BVH,
/// segmentation, GPU tables and buffers, pipelines) grows the peak by under 256 MiB (measured
/// about 100 MiB), every pixel is written exactly once.
#[test]
fn a_ten_thousand_face_mesh_segments_and_renders_in_bounded_memory() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let path = meshgen::write_scene(dir.path(), Shape::Torus, 10_000).expect("write the mesh scene");
    let before = reset_peak();
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new(&GpuOptions { validation: true, ..GpuOptions::from_env() }).expect("a device");
    let mut r = Renderer::new(&gpu, &scene, Effects::of(&scene, 3)).expect("upload");
    let opts = RenderOptions { check_coverage: true, allow_fallback: false, ..RenderOptions::default() };
    let flat = r.render(Mode::Flat, 256, 256, &opts).unwrap_or_else(|e| panic!("{e}"));
    let growth = peak_rss_kib().saturating_sub(before) << 10;
    let pieces = flat.stats.pieces;
    eprintln!("{} faces, {pieces} pieces: peak grew by {} MiB", scene.faces.len(), growth >> 20);
    assert!(pieces > 5_000, "only {pieces} pieces: the mesh was not segmented");
    let cov = flat.pixels.coverage.as_ref().expect("coverage");
    let off = cov.iter().filter(|&&c| c != 1).count();
    assert_eq!(off, 0, "{off} pixels not written exactly once");
    assert!(growth < 256 << 20, "peak resident memory grew by {} MiB", growth >> 20);
}
