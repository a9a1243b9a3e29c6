//! Path agreement (docs/architecture.md §4): at 256 x 256, the leaf region of each pixel centre has the path the
//! CPU reference tracer follows through that pixel for at least 99.9% of the pixels, and every
//! disagreeing pixel lies within one pixel of a region boundary; on every scene, at every level up
//! to 4.

use crate::common;

use beamseg::segment::{segment, testing, SegmentParams};

const W: u32 = 256;
const H: u32 = 256;

/// Checks levels 1..=4 of `scene` against one trace at level 4 (a lower level's path is a prefix).
fn check_scene(name: &str, scene: &beamseg::scene::Scene, w: u32, h: u32) {
    let aspect = w as f64 / h as f64;
    let traced = common::traced_paths(scene, aspect, w, h, 4);
    for level in 1..=4 {
        let tree = segment(scene, &SegmentParams::new(aspect, level));
        let a = common::check_paths(&tree, &traced, w, h);
        println!(
            "{name} level {level}: {} leaves, {} pieces, {} of {} pixels disagree (all near a boundary: {})",
            tree.leaves.len(),
            tree.pieces.len(),
            a.disagree,
            a.pixels,
            a.far_from_boundary.is_empty()
        );
        assert!(
            a.rate() >= 0.999,
            "{name} level {level}: only {:.4}% of pixels agree ({} of {} differ)",
            100.0 * a.rate(),
            a.disagree,
            a.pixels
        );
        assert!(
            a.far_from_boundary.is_empty(),
            "{name} level {level}: {} disagreeing pixels are not near a region boundary, e.g. (i, j, segmentation, tracer) {:?}",
            a.far_from_boundary.len(),
            &a.far_from_boundary[..a.far_from_boundary.len().min(5)]
        );
    }
}

#[test]
fn leaf_paths_agree_with_the_reference_tracer_on_every_shipped_scene() {
    let scenes = common::shipped_scenes();
    assert!(!scenes.is_empty(), "scenes/ has no scene files");
    for (name, scene) in &scenes {
        check_scene(name, scene, W, H);
    }
}

#[test]
fn leaf_paths_agree_with_the_reference_tracer_on_programmatic_scenes() {
    check_scene("cube-mirror (programmatic)", &testing::cube_mirror(), W, H);
    check_scene("two-mirrors (programmatic)", &testing::two_mirrors(), 200, 150);
}

#[test]
fn leaf_paths_agree_on_random_scenes() {
    for seed in 0..24u64 {
        let scene = testing::boxes_scene(1000 + seed, 2 + (seed % 6) as usize, (seed % 4) as usize);
        check_scene(&format!("random scene {}", 1000 + seed), &scene, 96, 96);
    }
}
