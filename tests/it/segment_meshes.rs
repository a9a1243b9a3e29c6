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
        parallel in any::<bool>(),
    ) {
        let scene = mesh_scene(seed, shape, n, jitter);
        // These meshes are below the size from which the steps run in parallel: force it for half.
        let parallel_from = if parallel { 0 } else { usize::MAX };
        let tree = segment(&scene, &SegmentParams { parallel_from, ..SegmentParams::new(aspect, level) });
        let ctx = format!("seed {seed}, {shape:?} ~{n} triangles, jitter {jitter}, level {level}, aspect {aspect}, parallel {parallel}, {} pieces", tree.pieces.len());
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

/// A 3,000-triangle torus beside a mirror, segmented with its visibility steps in parallel (cut
/// into strips) on one thread and on four. Claim: the same tree, piece for piece: the result is
/// a function of the scene and the parameters, never of the cores or their timing.
#[test]
fn parallel_segmentation_does_not_depend_on_the_thread_count() {
    let scene = mesh_scene(7, Shape::Torus, 3_000, 0.02);
    let params = SegmentParams { parallel_from: 0, ..SegmentParams::new(1.25, 3) };
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        pool.install(|| segment(&scene, &params))
    };
    let (one, four) = (on(1), on(4));
    let shape = |t: &beamseg::segment::RegionTree| {
        (t.regions.len(), t.pieces.len(), t.lines.len(), t.cut_nodes.len(), t.stats.regions_per_level.clone())
    };
    assert_eq!(
        shape(&one),
        shape(&four),
        "(regions, pieces, lines, cut nodes, regions per level): 1 vs 4 threads"
    );
    assert!(
        one.stats.regions_per_level.len() >= 2,
        "the mirror shows the torus: {:?}",
        one.stats.regions_per_level
    );
    for (k, (a, b)) in one.pieces.iter().zip(&four.pieces).enumerate() {
        assert!(
            a.region == b.region && a.polygon == b.polygon && a.constraints == b.constraints,
            "piece {k} differs between 1 and 4 threads: {:?} vs {:?}",
            a.polygon,
            b.polygon
        );
    }
    assert_eq!(one.lines, four.lines, "the line tables differ");
    assert_eq!(one.cut_nodes, four.cut_nodes, "the cut BSPs differ");
    for (k, (a, b)) in one.regions.iter().zip(&four.regions).enumerate() {
        assert_eq!(
            (&a.path, a.interior),
            (&b.path, b.interior),
            "region {k} differs between 1 and 4 threads"
        );
    }
}

/// The same torus segmented one step at a time and with its steps in parallel. Claim: both cover
/// the screen exactly once and agree with the f64 tracer on at least 99.5% of pixel centres (the
/// strips change the pieces, not what they show), and the strips cost few extra pieces.
#[test]
fn parallel_and_sequential_segmentations_both_agree_with_the_tracer() {
    let scene = mesh_scene(11, Shape::Torus, 3_000, 0.0);
    let (w, h) = (80u32, 64u32);
    let aspect = f64::from(w) / f64::from(h);
    let traced = common::traced_paths(&scene, aspect, w, h, 3);
    let mut pieces = Vec::new();
    for parallel_from in [usize::MAX, 0] {
        let tree = segment(&scene, &SegmentParams { parallel_from, ..SegmentParams::new(aspect, 3) });
        let ctx = format!("parallel_from {parallel_from}, {} pieces", tree.pieces.len());
        if let Err(e) = common::check_coverage(&tree, w, h, 4_000, 5) {
            panic!("{ctx}: {e}");
        }
        let a = common::check_paths(&tree, &traced, w, h);
        assert!(
            a.rate() >= 0.995 && a.far_from_boundary.is_empty(),
            "{ctx}: path agreement {:.4}, far from a boundary: {:?}",
            a.rate(),
            &a.far_from_boundary[..a.far_from_boundary.len().min(3)]
        );
        pieces.push(tree.pieces.len());
    }
    assert!(
        (pieces[1] as f64) < 1.2 * pieces[0] as f64,
        "strips should add few pieces: {} sequential, {} parallel",
        pieces[0],
        pieces[1]
    );
}
