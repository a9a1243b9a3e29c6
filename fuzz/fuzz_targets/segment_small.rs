//! A small scene decoded from the bytes (boxes, rotated boxes, quads, prisms and bipyramids, some
//! mirrors, a camera, `max_level` 1..=4, an aspect ratio and a floor; see `small_scene.rs`),
//! segmented: no panic, everything finite, and every pixel centre of a 32 x 32 grid in exactly one
//! leaf piece.
#![no_main]

use libfuzzer_sys::fuzz_target;

mod small_scene;

fuzz_target!(|data: &[u8]| {
    let Some((scene, level)) = small_scene::decode(data) else { return };
    let params = beamseg::segment::SegmentParams {
        min_piece_area: small_scene::min_piece_area(data),
        ..beamseg::segment::SegmentParams::new(small_scene::aspect(data), level)
    };
    let tree = beamseg::segment::segment(&scene, &params);
    if let Err(e) = small_scene::check_tree(&tree) {
        panic!("segment_small invariant broken at level {level}: {e}\nscene: {scene:#?}");
    }
});
