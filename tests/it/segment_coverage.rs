//! Exactly-once coverage (docs/architecture.md §4): every pixel centre of a 256 x 256 grid and 100,000 random
//! points of the screen lie in exactly one leaf piece, found alike by brute force over the
//! constraint lists and by walking the BSP of cuts; on every scene in `scenes/` and on 200 random
//! scenes (random boxes, random mirrors, random camera, random level and aspect).

use crate::common;

use beamseg::segment::{segment, testing, SegmentParams};
use proptest::prelude::*;

/// Levels to check a scene at: 1 and its own `max_level` (capped at 6 to bound the test time).
fn levels(scene_max: u32) -> Vec<u32> {
    let top = scene_max.clamp(1, 6);
    if top == 1 {
        vec![1]
    } else {
        vec![1, top]
    }
}

#[test]
fn every_point_is_in_exactly_one_leaf_on_every_scene() {
    let scenes = common::all_scenes();
    let shipped = common::shipped_scenes().len();
    assert!(shipped >= 6, "only {shipped} shipped scenes found: the list must not be empty or partial");
    assert_eq!(scenes.len(), shipped + 4, "all_scenes = the shipped ones and the 4 programmatic ones");
    for (name, scene) in &scenes {
        for level in levels(scene.settings.max_level) {
            let tree = segment(scene, &SegmentParams::new(1.0, level));
            if let Err(e) = common::check_coverage(&tree, 256, 256, 100_000, 7 + level as u64) {
                panic!("{name} at level {level} ({} pieces): {e}", tree.pieces.len());
            }
        }
    }
}

#[test]
fn coverage_holds_for_a_wide_and_a_tall_aspect() {
    let scene = testing::cube_mirror();
    for aspect in [16.0 / 9.0, 0.5] {
        let tree = segment(&scene, &SegmentParams::new(aspect, 3));
        if let Err(e) = common::check_coverage(&tree, 320, 180, 20_000, 3) {
            panic!("cube-mirror at aspect {aspect}: {e}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, max_shrink_iters: 20, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn every_point_is_in_exactly_one_leaf_on_random_scenes(
        seed in any::<u64>(),
        n_boxes in 1usize..8,
        n_mirrors in 0usize..4,
        level in 1u32..=4,
        aspect in prop_oneof![Just(1.0), Just(4.0 / 3.0), Just(0.75)],
    ) {
        let scene = testing::boxes_scene(seed, n_boxes, n_mirrors);
        let tree = segment(&scene, &SegmentParams::new(aspect, level));
        let r = common::check_coverage(&tree, 256, 256, 100_000, seed);
        prop_assert!(r.is_ok(), "seed {seed}, {n_boxes} boxes, {n_mirrors} mirrors, level {level}, aspect {aspect}: {}", r.unwrap_err());
    }
}
