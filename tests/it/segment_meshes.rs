//! Segmentation of random meshes (the scale that the axis-aligned visibility structure is for):
//! perturbed spheres, tori and boxes touching at faces, with a mirror behind them, random camera,
//! level and aspect. Claims: exactly-once coverage (brute force and BSP walk agree on every point)
//! and path agreement with the f64 CPU tracer on at least 99.5% of pixel centres, every
//! disagreement next to a region boundary.

use crate::common;

use beamseg::meshgen::{Mesh, Shape};
use beamseg::scene::{Camera, Scene};
use beamseg::segment::testing::{self, MIRROR, RED};
use beamseg::segment::{segment, SegmentParams};
use glam::{DMat3, DVec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random mesh scene: `shape` with about `n` triangles, its vertices pushed radially by up to
/// `jitter` (a closed mesh stays closed; triangles stay planar), beside a mirror quad; or, for
/// `Shape::Boxes`, a row of unit boxes touching face to face.
fn mesh_scene(seed: u64, shape: Shape, n: usize, jitter: f64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let eye = DVec3::new(4.5 * a.cos(), rng.random_range(0.5..3.5), 4.5 * a.sin());
    let cam = Camera {
        eye,
        look_at: DVec3::new(0.0, 0.3, 0.0),
        up: DVec3::Y,
        fov_y_deg: rng.random_range(30.0..70.0),
    };
    let mut s = testing::empty_scene(cam);
    // A mirror behind the mesh, seen from the eye.
    let back = -DVec3::new(a.cos(), 0.0, a.sin()) * 3.0;
    let side = DVec3::new(-a.sin(), 0.0, a.cos()) * 3.0;
    testing::add_quad(&mut s, back, -side, DVec3::Y * 2.5, MIRROR);
    if shape == Shape::Boxes {
        // Boxes of side 0.8 in a row along x, each touching the next face to face, slightly turned.
        let rot = DMat3::from_rotation_y(rng.random_range(-0.3..0.3));
        for k in 0..4 {
            let c = rot * DVec3::new(-1.2 + 0.8 * k as f64, 0.4 + 0.2 * (k % 2) as f64, 0.0);
            testing::add_box(&mut s, c, DVec3::splat(0.4), rot, [RED; 6]);
        }
        return s;
    }
    let m = Mesh::generate(shape, n);
    let vs: Vec<DVec3> =
        m.vertices.iter().map(|&v| v * (1.0 + rng.random_range(-jitter..=jitter)) + DVec3::Y * 0.4).collect();
    let faces =
        m.triangles.iter().map(|t| testing::face(t.iter().map(|&i| vs[i as usize]).collect(), RED)).collect();
    testing::push_object(&mut s, "mesh", faces);
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, max_shrink_iters: 10, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_meshes_are_covered_once_and_agree_with_the_tracer(
        seed in any::<u64>(),
        shape in prop_oneof![Just(Shape::Sphere), Just(Shape::Torus), Just(Shape::Boxes)],
        n in 200usize..1500,
        jitter in prop_oneof![Just(0.0), Just(0.02)],
        level in 1u32..=3,
        aspect in prop_oneof![Just(1.0), Just(1.5), Just(0.75)],
    ) {
        let scene = mesh_scene(seed, shape, n, jitter);
        let tree = segment(&scene, &SegmentParams::new(aspect, level));
        let ctx = format!("seed {seed}, {shape:?} ~{n} triangles, jitter {jitter}, level {level}, aspect {aspect}, {} pieces", tree.pieces.len());
        let r = common::check_coverage(&tree, 96, 96, 4_000, seed);
        prop_assert!(r.is_ok(), "{ctx}: {}", r.unwrap_err());
        let (w, h) = (64u32, (64.0 / aspect).round() as u32);
        let traced = common::traced_paths(&scene, aspect, w, h, level);
        let a = common::check_paths(&tree, &traced, w, h);
        prop_assert!(a.pixels > 0, "{ctx}: nothing compared");
        prop_assert!(a.rate() >= 0.995 && a.far_from_boundary.is_empty(),
            "{ctx}: path agreement {:.4}, far from a boundary: {:?}", a.rate(), &a.far_from_boundary[..a.far_from_boundary.len().min(3)]);
    }
}
