//! Memory stays bounded on input that would explode: a closed mirror box with the eye inside at
//! level 64 (which took 5.2 GB before the segmentation had a memory limit) under a limit of
//! 64 MiB, with this process's peak resident memory read from /proc. Alone in its test binary,
//! so that no other test's memory is counted.

use beamseg::scene::load_scene;
use beamseg::segment::{segment, SegmentParams};

/// Peak resident memory of this process (`VmHWM`) in KiB.
fn peak_rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = s.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM");
    line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("a number")
}

#[test]
fn a_deep_mirror_box_segments_within_its_memory_limit() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/stab-mirror-box.toml");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let limit = 64usize << 20;
    let params = SegmentParams { max_bytes: limit, ..SegmentParams::new(1.0, 64) };
    let tree = segment(&scene, &params);
    let peak = peak_rss_kib();
    let why = tree.stats.truncated.as_deref().expect("level 64 needs more than 64 MiB");
    eprintln!("{why}; {} pieces, {} regions, peak {} MiB", tree.pieces.len(), tree.regions.len(), peak >> 10);
    assert!(
        tree.stats.piece_bytes < 2 * limit,
        "counted {} bytes for a limit of {limit}",
        tree.stats.piece_bytes
    );
    assert!(peak < 384 << 10, "peak resident memory {} MiB for a 64 MiB limit", peak >> 10);
    assert!(
        tree.stats.max_level_reached >= 10,
        "the limit cut too early: level {}",
        tree.stats.max_level_reached
    );
}
