//! Traced leaves: open pieces below the segmentation's floor (`--min-piece-px`) are not cut
//! further; their pixels are traced per pixel from where their known mirror path ends. The tree
//! keeps every invariant, and every segmented mode shows the reference's picture there.

use crate::common;
use crate::gpu_common;

use beamseg::bench::image_error;
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::render::walk::is_traced_slot;
use beamseg::scene::{Effects, Scene};
use beamseg::segment::{segment, SegmentParams};
use common::{check_coverage, check_invariants, check_paths, shipped_scene, traced_paths};
use gpu_common::with_gpu;

/// Scenes with mirrors down to level 3, so that traced leaves occur behind mirrors too.
fn mirror_scenes() -> Vec<(&'static str, Scene)> {
    ["two-mirrors", "boxes-40", "corner-reflector"].into_iter().map(|n| (n, shipped_scene(n))).collect()
}

/// Every mirror scene at 96x96 with a floor of 60 pixels (0.65% of the screen). Claim: the tree
/// has traced leaves, tiles the screen exactly once, keeps the structural invariants, and its
/// paths agree with the reference tracer's on 99.5% of the pixels, a traced leaf agreeing where
/// the ray takes its mirrors.
#[test]
fn a_tree_with_a_floor_keeps_every_invariant() {
    let (w, h) = (96, 96);
    for (name, scene) in mirror_scenes() {
        let params = SegmentParams::for_scene(&scene, 1.0).with_floor(60.0, w, h);
        let tree = segment(&scene, &params);
        let st = &tree.stats;
        assert!(
            st.traced_leaves > 0,
            "{name}: no traced leaf at a floor of 60 px ({} pieces)",
            st.leaf_pieces
        );
        check_invariants(&scene, &tree).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_coverage(&tree, w, h, 2_000, 7).unwrap_or_else(|e| panic!("{name}: {e}"));
        let paths = traced_paths(&scene, 1.0, w, h, tree.params.max_level);
        let a = check_paths(&tree, &paths, w, h);
        assert!(
            a.rate() >= 0.995,
            "{name}: path agreement {:.4} ({} of {} pixels)",
            a.rate(),
            a.disagree,
            a.pixels
        );
        let floor = params.min_piece_area * 4.0;
        for &r in &tree.leaves {
            let reg = &tree.regions[r];
            if reg.is_traced() {
                for &p in &reg.pieces {
                    let area = tree.pieces[p].area;
                    assert!(
                        area < floor,
                        "{name}: traced piece {p} of area {area} is not below the floor {floor}"
                    );
                }
            }
        }
        // Without a floor nothing is traced, and the floor only ever removes pieces.
        let none = segment(&scene, &SegmentParams::for_scene(&scene, 1.0));
        assert_eq!(none.stats.traced_leaves, 0, "{name}: traced leaves without a floor");
        assert!(
            tree.pieces.len() <= none.pieces.len(),
            "{name}: {} pieces with the floor, {} without",
            tree.pieces.len(),
            none.pieces.len()
        );
    }
}

/// The same scenes at 96x96, floor 60 px. Claim: `exact`, `flat` and `interp` give the
/// reference's colour, bit for bit, on at least 99% of the traced pixels (the rest sit on region
/// boundaries, where the f32 ray may take another path); `exact` equals the reference within
/// 1/255 on 99.9% of all pixels and `exact-aa` is as close to `reference-aa` as without a floor.
/// The stats report the traced leaves, their pixels and their rays.
#[test]
fn every_segmented_mode_shows_the_reference_in_traced_leaves() {
    let (w, h) = (96u32, 96u32);
    with_gpu(|gpu| {
        for (name, scene) in mirror_scenes() {
            let effects = Effects::of(&scene, scene.settings.max_level);
            let opts = RenderOptions { aa: 2, allow_fallback: false, ..RenderOptions::default() };
            let mut plain = Renderer::new(gpu, &scene, effects.clone()).expect("renderer");
            plain.set_floor(0.0, None);
            let mut r = Renderer::new(gpu, &scene, effects).expect("renderer");
            r.set_floor(60.0, None);
            let reference = r.render(Mode::Reference, w, h, &opts).expect("reference");
            let truth_aa = r.render(Mode::ReferenceAa, w, h, &opts).expect("reference-aa");
            for mode in [Mode::Exact, Mode::Flat, Mode::Interp] {
                let out = r.render(mode, w, h, &opts).expect("render");
                let st = &out.stats;
                let tables = &r.tree(1.0).expect("segmented").stats;
                assert_eq!(st.traced_leaves, tables.traced_leaves);
                assert!(
                    st.traced_leaves > 0 && st.traced_pixels > 0,
                    "{name} {mode:?}: nothing traced: {st:?}"
                );
                assert!((st.traced_share - st.traced_pixels as f64 / f64::from(w * h)).abs() < 1e-12);
                assert_eq!(
                    st.traced_rays.primary, st.traced_pixels,
                    "{name} {mode:?}: one primary ray per traced pixel"
                );
                assert!(
                    st.traced_rays.reflection <= st.rays.reflection
                        && st.traced_rays.shadow <= st.rays.shadow
                );
                let slots: Vec<bool> = {
                    // The leaf slots of the tables this render used, as uploaded.
                    let tree = r.tree(1.0).expect("segmented");
                    let tables = beamseg::segment::tables::pack(tree);
                    out.pixels.ids.iter().map(|&s| is_traced_slot(&tables, s)).collect()
                };
                let traced: Vec<usize> = (0..slots.len()).filter(|&i| slots[i]).collect();
                assert_eq!(traced.len() as u64, st.traced_pixels, "{name} {mode:?}: traced pixel count");
                let same =
                    traced.iter().filter(|&&i| out.pixels.colors[i] == reference.pixels.colors[i]).count();
                assert!(
                    same as f64 >= 0.99 * traced.len() as f64,
                    "{name} {mode:?}: {same} of {} traced pixels equal the reference",
                    traced.len()
                );
                if mode == Mode::Exact {
                    let e = image_error(&out.pixels.colors, &reference.pixels.colors);
                    assert!(e.frac_off <= 0.001, "{name}: exact vs reference {e:?}");
                }
            }
            let aa = r.render(Mode::ExactAa, w, h, &opts).expect("exact-aa");
            let aa_plain = plain.render(Mode::ExactAa, w, h, &opts).expect("exact-aa without a floor");
            assert_eq!(aa_plain.stats.traced_leaves, 0);
            let (e, e0) = (
                image_error(&aa.pixels.colors, &truth_aa.pixels.colors),
                image_error(&aa_plain.pixels.colors, &truth_aa.pixels.colors),
            );
            assert!(
                e.frac_off <= e0.frac_off + 0.001 && e.mean_abs <= e0.mean_abs + 0.05,
                "{name}: exact-aa with traced leaves {e:?}, without {e0:?}"
            );
        }
    });
}

/// A quad in the middle of the screen at 64x64 with the default floor of one pixel: its region
/// and the four background pieces around it are far larger. Claim: no traced leaf, and the render
/// reports none.
#[test]
fn regions_above_the_floor_make_no_traced_leaf() {
    use beamseg::segment::testing::{add_quad, empty_scene, RED};
    use glam::DVec3;
    let camera = beamseg::scene::Camera {
        eye: DVec3::new(0.0, 0.0, 5.0),
        look_at: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 90.0,
    };
    let mut scene = empty_scene(camera);
    add_quad(&mut scene, DVec3::ZERO, DVec3::X, DVec3::Y, RED);
    let tree = segment(&scene, &SegmentParams::for_scene(&scene, 1.0).with_floor(1.0, 64, 64));
    assert_eq!(tree.stats.traced_leaves, 0, "{:?}", tree.stats);
    assert_eq!(tree.pieces.len(), 5);
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 1)).expect("renderer");
        let out = r.render(Mode::Exact, 64, 64, &RenderOptions::default()).expect("exact");
        assert_eq!((out.stats.traced_leaves, out.stats.traced_pixels), (0, 0));
        assert_eq!(out.stats.min_piece_px, beamseg::segment::DEFAULT_MIN_PIECE_PX);
    });
}
