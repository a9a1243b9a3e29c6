//! No panic, no NaN, exactly-once coverage and path agreement on the numerically hard cases:
//! the eye inside a box, grazing views, faces through the eye's plane, vertices on mirror planes,
//! a hall of mirrors to level 12, scales 1e-4 and 1e4, a translation by 1e5, nothing in view.

use crate::common;

use beamseg::scene::{Camera, Scene};
use beamseg::segment::{segment, testing, SegmentParams};
use glam::{DMat3, DVec3};

/// Coverage on a 128 x 128 grid and 5,000 random points, invariants, and path agreement at
/// 96 x 96 for levels 1..=`max_level`.
fn check_hard(name: &str, scene: &Scene, max_level: u32) {
    let traced = common::traced_paths(scene, 1.0, 96, 96, max_level.min(4));
    for level in 1..=max_level {
        let tree = segment(scene, &SegmentParams::new(1.0, level));
        common::check_coverage(&tree, 128, 128, 5_000, level as u64)
            .unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
        common::check_invariants(scene, &tree).unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
        if level <= 4 {
            let a = common::check_paths(&tree, &traced, 96, 96);
            assert!(
                a.rate() >= 0.999 && a.far_from_boundary.is_empty(),
                "{name} level {level}: agreement {:.4}, {} far from a boundary, e.g. {:?}",
                a.rate(),
                a.far_from_boundary.len(),
                a.far_from_boundary.first()
            );
        }
    }
}

#[test]
fn the_eye_inside_a_box_sees_only_background() {
    let mut s =
        testing::empty_scene(Camera { eye: DVec3::ZERO, look_at: DVec3::X, up: DVec3::Y, fov_y_deg: 60.0 });
    testing::add_box(&mut s, DVec3::ZERO, DVec3::splat(2.0), DMat3::IDENTITY, [testing::GREY; 6]);
    let tree = segment(&s, &SegmentParams::new(1.0, 3));
    assert_eq!(tree.regions.len(), 1, "outward faces seen from inside are back faces");
    assert_eq!(tree.regions[0].face, None);
    check_hard("eye inside a box", &s, 2);
}

#[test]
fn nothing_in_view_is_one_background_piece() {
    let mut s =
        testing::empty_scene(Camera { eye: DVec3::ZERO, look_at: -DVec3::Z, up: DVec3::Y, fov_y_deg: 60.0 });
    testing::add_box(&mut s, DVec3::new(0.0, 0.0, 10.0), DVec3::ONE, DMat3::IDENTITY, [testing::GREY; 6]);
    let tree = segment(&s, &SegmentParams::new(1.0, 3));
    assert_eq!((tree.regions.len(), tree.pieces.len(), tree.lines.len()), (1, 1, 0));
    assert_eq!(tree.classify(0.3, -0.9), 0);
}

#[test]
fn grazing_views_and_faces_through_the_eye_plane() {
    // The eye in the plane of the floor's top face, and a huge wall reaching behind the eye.
    let mut s = testing::empty_scene(Camera {
        eye: DVec3::new(0.0, 0.0, 6.0),
        look_at: DVec3::new(0.0, 0.0, 0.0),
        up: DVec3::Y,
        fov_y_deg: 60.0,
    });
    testing::add_box(
        &mut s,
        DVec3::new(0.0, -1.0, 0.0),
        DVec3::new(3.0, 1.0, 3.0),
        DMat3::IDENTITY,
        [testing::GREY; 6],
    );
    testing::add_quad(
        &mut s,
        DVec3::new(-2.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, -50.0),
        DVec3::new(0.0, 3.0, 0.0),
        testing::MIRROR,
    );
    testing::add_box(
        &mut s,
        DVec3::new(0.5, 0.7, 0.0),
        DVec3::splat(0.7),
        testing::rot_y(0.4),
        [testing::RED; 6],
    );
    check_hard("grazing floor, wall through the eye plane", &s, 3);
    // Looking exactly along a face's plane from slightly above.
    let mut g = s.clone();
    g.camera.eye = DVec3::new(0.0, 1e-7, 6.0);
    check_hard("eye 1e-7 above the floor", &g, 2);
}

#[test]
fn an_eye_a_hair_above_a_floor_sees_it_below_the_horizon() {
    // A floor reaching far behind and ahead of an eye that looks along it: from 1e-9 above, the
    // floor covers the lower half of the screen (up to its far edge, a hair below the horizon);
    // from exactly in its plane or below, it is not seen at all. No tolerance may cull it.
    for (dy, want_half) in [(1e-9, true), (0.0, false), (-1e-9, false)] {
        let mut s = testing::empty_scene(Camera {
            eye: DVec3::new(0.0, dy, 0.0),
            look_at: DVec3::new(0.0, dy, -1.0),
            up: DVec3::Y,
            fov_y_deg: 60.0,
        });
        testing::add_quad(
            &mut s,
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 20.0),
            DVec3::new(5.0, 0.0, 0.0),
            testing::GREY,
        );
        testing::add_box(
            &mut s,
            DVec3::new(1.0, 0.5, -6.0),
            DVec3::splat(0.5),
            DMat3::IDENTITY,
            [testing::RED; 6],
        );
        let tree = segment(&s, &SegmentParams::new(1.0, 1));
        let floor: f64 = tree.regions.iter().filter(|r| r.face == Some(0)).map(|r| r.area).sum();
        if want_half {
            assert!(
                (1.9..=2.0 + 1e-6).contains(&floor),
                "eye {dy:e} above the floor: floor area {floor} of the screen's 4"
            );
        } else {
            assert_eq!(floor, 0.0, "eye {dy:e} above the floor: the floor must not be seen");
        }
        check_hard(&format!("eye {dy:e} above a long floor"), &s, 2);
    }
}

#[test]
fn a_mesh_of_faces_each_below_the_threshold_still_hides_what_is_behind_it() {
    // A 40 x 40 grid of quads covering [-0.25, 0.25]² of the screen in front of a wall, with the
    // threshold raised to 1e-4 of the screen: every quad (4e-5 of the screen) is below it. The
    // pieces they cover must still go to mesh faces (not fall through to the wall), and every
    // leaf's representative point must trace its leaf's path.
    let mut s = testing::empty_scene(Camera {
        eye: DVec3::new(0.0, 0.0, 4.0),
        look_at: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 90.0,
    });
    testing::add_quad(&mut s, DVec3::new(0.0, 0.0, -4.0), DVec3::X * 10.0, DVec3::Y * 10.0, testing::GREY);
    let n = 40;
    let h = 1.0 / n as f64; // half-size of a quad: the grid spans [-1, 1]² at distance 4
    for i in 0..n {
        for j in 0..n {
            let c = DVec3::new(-1.0 + (2 * i + 1) as f64 * h, -1.0 + (2 * j + 1) as f64 * h, 0.0);
            testing::add_quad(
                &mut s,
                c,
                DVec3::X * h,
                DVec3::Y * h,
                if (i + j) % 2 == 0 { testing::RED } else { testing::BLUE },
            );
        }
    }
    let params = SegmentParams { area_threshold: 1e-4, ..SegmentParams::new(1.0, 1) };
    let tree = segment(&s, &params);
    let mesh: f64 = tree.regions.iter().filter(|r| r.face.is_some_and(|f| f > 0)).map(|r| r.area).sum();
    let wall: f64 = tree.regions.iter().filter(|r| r.face == Some(0)).map(|r| r.area).sum();
    assert!(
        (mesh - 0.25).abs() < 0.05,
        "the mesh covers 0.25 of the screen's 4 but got {mesh} (wall {wall})"
    );
    // Cut out and bisected down to parts of a few thresholds, each going to a mesh face.
    let mesh_regions = tree.regions.iter().filter(|r| r.face.is_some_and(|f| f > 0)).count();
    assert!(
        mesh_regions >= 50,
        "the mesh is kept at threshold resolution, not as one face: {mesh_regions} regions"
    );
    common::check_coverage(&tree, 128, 128, 5_000, 4).unwrap();
    let view = s.camera.view(1.0);
    for &r in &tree.leaves {
        let reg = &tree.regions[r];
        let traced = beamseg::cpu::trace_reference::trace_pixel(&s, &view, reg.interior, 1).path;
        assert_eq!(
            traced, reg.path,
            "leaf {r} (area {:e}): its interior {} traces another path",
            reg.area, reg.interior
        );
    }
}

#[test]
fn vertices_on_mirror_planes_stay_put() {
    // A box standing on a mirror (shared plane), and a box crossing a mirror's plane.
    let mut s = testing::empty_scene(Camera {
        eye: DVec3::new(4.0, 3.0, 5.0),
        look_at: DVec3::new(0.0, 0.3, 0.0),
        up: DVec3::Y,
        fov_y_deg: 50.0,
    });
    testing::add_quad(
        &mut s,
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, 3.0),
        DVec3::new(3.0, 0.0, 0.0),
        testing::MIRROR,
    );
    testing::add_box(
        &mut s,
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::splat(0.5),
        DMat3::IDENTITY,
        [testing::RED; 6],
    );
    testing::add_box(
        &mut s,
        DVec3::new(1.5, 0.0, -1.0),
        DVec3::new(0.4, 0.6, 0.4),
        testing::rot_y(0.7),
        [testing::BLUE; 6],
    );
    check_hard("boxes on and through a mirror", &s, 3);
}

#[test]
fn a_hall_of_mirrors_to_level_12() {
    let s = testing::two_mirrors();
    let tree = segment(&s, &SegmentParams::new(1.0, 12));
    assert_eq!(
        tree.stats.max_level_reached, 12,
        "two facing mirrors reach every level: {:?}",
        tree.stats.regions_per_level
    );
    common::check_coverage(&tree, 128, 128, 5_000, 12).unwrap();
    common::check_invariants(&s, &tree).unwrap();
    println!(
        "hall of mirrors level 12: {:?} regions per level, {} pieces, {:.2} ms",
        tree.stats.regions_per_level,
        tree.pieces.len(),
        tree.stats.total_ms
    );
    let shipped = common::shipped_scene("two-mirrors");
    let t = segment(&shipped, &SegmentParams::new(1.0, 12));
    common::check_coverage(&t, 128, 128, 5_000, 13).unwrap();
    common::check_invariants(&shipped, &t).unwrap();
}

#[test]
fn a_mirror_room_to_level_12() {
    // Inward mirrors on five sides: the region count grows with every level.
    let s = testing::mirror_room();
    check_hard("mirror room", &s, 5);
    let tree = segment(&s, &SegmentParams::new(1.0, 12));
    assert_eq!(tree.stats.max_level_reached, 12);
    common::check_coverage(&tree, 128, 128, 5_000, 12).unwrap();
    common::check_invariants(&s, &tree).unwrap();
    println!(
        "mirror room level 12: {:?} regions per level, {} leaves, {} pieces, {:.1} ms",
        tree.stats.regions_per_level,
        tree.leaves.len(),
        tree.pieces.len(),
        tree.stats.total_ms
    );
}

#[test]
fn scale_and_translation_do_not_change_the_segmentation() {
    let base = testing::cube_mirror();
    let want = segment(&base, &SegmentParams::new(1.0, 3));
    for (s, t) in [
        (1e-4, DVec3::ZERO),
        (1e4, DVec3::ZERO),
        (1.0, DVec3::new(1e5, -1e5, 1e5)),
        (1e-4, DVec3::new(3.0, 1.0, -2.0)),
    ] {
        let scene = common::transformed(&base, s, t);
        let got = segment(&scene, &SegmentParams::new(1.0, 3));
        assert_eq!(
            got.stats.regions_per_level, want.stats.regions_per_level,
            "scale {s}, translation {t}: region counts changed"
        );
        check_hard(&format!("cube-mirror scaled {s} moved {t}"), &scene, 3);
    }
}

#[test]
fn random_scenes_with_the_camera_anywhere_are_covered() {
    // Cameras placed among the boxes (possibly inside one, or in a face's plane).
    for seed in 0..40u64 {
        let mut s = testing::boxes_scene(500 + seed, 6, 2);
        let mut rng = testing::Rng::new(seed);
        s.camera.eye = DVec3::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        s.camera.look_at = s.camera.eye + rng.dir();
        if (s.camera.look_at - s.camera.eye).normalize().cross(s.camera.up).length() < 0.05 {
            s.camera.up = DVec3::X;
        }
        let tree = segment(&s, &SegmentParams::new(1.0, 3));
        common::check_coverage(&tree, 64, 64, 2_000, seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        common::check_invariants(&s, &tree).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let traced = common::traced_paths(&s, 1.0, 64, 64, 3);
        let a = common::check_paths(&tree, &traced, 64, 64);
        assert!(
            a.far_from_boundary.is_empty() && a.rate() >= 0.999,
            "seed {seed}: agreement {:.4}, far {:?}",
            a.rate(),
            a.far_from_boundary.first()
        );
    }
}
