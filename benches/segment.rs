//! Segmentation benchmarks (one core, the segmentation only, no rendering):
//! * cube-mirror at level 2 (target: under 1 ms), with and without building the world BSP;
//! * boxes-40 at levels 1 to 4;
//! * scaling with 100, 1,000 and 10,000 faces (boxes on a grid seen from a low camera): the
//!   segmentation time should follow the visible regions, not the face count; the BSP build,
//!   once per scene, is measured apart;
//! * meshes: generated spheres of 1,000, 10,000 and 40,000 triangles beside a mirror (targets:
//!   10,000 in at most 100 ms; the structure's build time per face within 3x across sizes).
//!
//! Region and piece counts are printed once per case, before its timings.

use beamseg::scene::{load_scene, Scene};
use beamseg::segment::bsp::WorldBsp;
use beamseg::segment::{segment, segment_with_bsp, testing, SegmentParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

/// `scenes/NAME.toml` if it loads, else `fallback()`.
fn scene_or(name: &str, fallback: impl FnOnce() -> Scene) -> (String, Scene) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.toml"));
    match load_scene(&p) {
        Ok(s) => (name.to_string(), s),
        Err(_) => (format!("{name} (programmatic)"), fallback()),
    }
}

fn describe(what: &str, scene: &Scene, level: u32) {
    let t = segment(scene, &SegmentParams::new(1.0, level));
    let s = &t.stats;
    eprintln!(
        "{what}: {} faces, level {level}: regions per level {:?}, {} leaf regions in {} pieces, {} lines, \
         refused {} splits ({:.2e} of the screen), BSP {} fragments",
        scene.faces.len(),
        s.regions_per_level,
        s.leaves,
        s.leaf_pieces,
        s.lines,
        s.refused_splits,
        s.refused_split_area,
        s.bsp_fragments
    );
}

fn cube_mirror(c: &mut Criterion) {
    let (name, scene) = scene_or("cube-mirror", testing::cube_mirror);
    describe(&name, &scene, 2);
    let bsp = WorldBsp::build(&scene);
    let params = SegmentParams::new(1.0, 2);
    let mut g = c.benchmark_group("cube-mirror level 2");
    g.bench_function("segment (with BSP build)", |b| {
        b.iter(|| black_box(segment(black_box(&scene), &params)))
    });
    g.bench_function("segment_with_bsp", |b| {
        b.iter(|| black_box(segment_with_bsp(black_box(&scene), &bsp, &params)))
    });
    g.finish();
}

fn boxes_40(c: &mut Criterion) {
    let (name, scene) = scene_or("boxes-40", || testing::boxes_scene(40, 40, 4));
    let bsp = WorldBsp::build(&scene);
    let mut g = c.benchmark_group("boxes-40");
    for level in 1..=4 {
        describe(&name, &scene, level);
        let params = SegmentParams::new(1.0, level);
        g.bench_with_input(BenchmarkId::new("segment_with_bsp level", level), &level, |b, _| {
            b.iter(|| black_box(segment_with_bsp(black_box(&scene), &bsp, &params)))
        });
    }
    g.bench_function("BSP build", |b| b.iter(|| black_box(WorldBsp::build(black_box(&scene)))));
    g.finish();
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling (grid of boxes, level 3)");
    for n in [100usize, 1_000, 10_000] {
        let scene = testing::grid_scene(n);
        describe(&format!("grid {n}"), &scene, 3);
        let bsp = WorldBsp::build(&scene);
        let params = SegmentParams::new(1.0, 3);
        g.bench_with_input(BenchmarkId::new("segment_with_bsp", n), &n, |b, _| {
            b.iter(|| black_box(segment_with_bsp(black_box(&scene), &bsp, &params)))
        });
        g.bench_with_input(BenchmarkId::new("BSP build", n), &n, |b, _| {
            b.iter(|| black_box(WorldBsp::build(black_box(&scene))))
        });
    }
    g.finish();
}

/// The mesh-scale scene (`beamseg::meshgen`: a UV sphere on a floor beside a mirror wall, one
/// shadow light) with about `n` triangles, written to a temporary directory and loaded.
fn sphere_scene(n: usize) -> Scene {
    use beamseg::meshgen::{write_scene, Shape};
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = write_scene(dir.path(), Shape::Sphere, n).expect("write the mesh scene");
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn meshes(c: &mut Criterion) {
    let mut g = c.benchmark_group("meshes (sphere beside a mirror, level 3)");
    g.sample_size(10);
    for n in [1_000usize, 10_000, 40_000] {
        let scene = sphere_scene(n);
        describe(&format!("sphere {n}"), &scene, 3);
        let params = SegmentParams::new(1.0, 3);
        g.bench_with_input(BenchmarkId::new("segment (with build)", n), &n, |b, _| {
            b.iter(|| black_box(segment(black_box(&scene), &params)))
        });
        g.bench_with_input(BenchmarkId::new("visibility structure build", n), &n, |b, _| {
            b.iter(|| black_box(WorldBsp::build(black_box(&scene))))
        });
    }
    g.finish();
}

fn config() -> Criterion {
    // No plots: the plotters backend needs system fonts, which CI machines may lack.
    Criterion::default()
        .without_plots()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = cube_mirror, boxes_40, scaling, meshes }
criterion_main!(benches);
