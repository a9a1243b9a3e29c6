//! The CPU work of `exact` after the segmentation (all cores, no GPU): the occluder lists of every
//! leaf piece and the shadow pieces cut from the listed ones, on the shipped scenes with
//! shadow-casting lights (boxes-40 at level 3, diffuse-only at level 1), for 1024x1024.
//! Both run once per segmentation of a render, and `bench` charges them to `exact`'s time.

use beamseg::bvh::Bvh;
use beamseg::occluders::{self, shadow_casters, Cells};
use beamseg::render::layout::gpu_origin;
use beamseg::scene::{load_scene, Effects, Scene};
use beamseg::segment::{segment, tables, RegionTree, SegmentParams, DEFAULT_MIN_PIECE_PX};
use beamseg::shadow;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

/// The binary's allocator, so the figures are the binary's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const SIZE: u32 = 1024;

fn scene(name: &str) -> Scene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.toml"));
    load_scene(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn case(c: &mut Criterion, name: &str) {
    let scene = scene(name);
    let effects = Effects::of(&scene, scene.settings.max_level);
    // As a render segments: with the default floor of tiny pieces at this size.
    let params = SegmentParams::new(1.0, effects.level).with_floor(DEFAULT_MIN_PIECE_PX, SIZE, SIZE);
    let tree: RegionTree = segment(&scene, &params);
    let view = scene.camera.view(1.0);
    let origin = gpu_origin(&scene);
    let bvh = Bvh::build(&scene, origin);
    let casts = shadow_casters(&scene, &effects);
    let packed = tables::pack(&tree);
    let lists = occluders::build(&scene, &tree, &view, &bvh, origin, &effects);
    let masks = lists.light_masks(&casts);
    let inputs = shadow::Inputs {
        scene: &scene,
        tree: &tree,
        tables: &packed,
        view: &view,
        lists: &lists,
        casts: &casts,
        pixels: f64::from(SIZE * SIZE),
    };
    let cut = shadow::build(&inputs, &masks);
    eprintln!(
        "{name}: {} pieces, {} lists, {} of them listed, cut into {} shadow pieces",
        tree.pieces.len(),
        lists.stats.lists,
        masks.iter().filter(|m| m.is_none()).count(),
        cut.len()
    );
    let mut g = c.benchmark_group(name);
    g.bench_function("occluder lists", |b| {
        b.iter(|| black_box(occluders::build(&scene, &tree, &view, &bvh, origin, &effects)))
    });
    g.bench_function("occluder lists, cells where decided", |b| {
        b.iter(|| {
            black_box(occluders::build_reusing(
                &scene,
                &tree,
                &view,
                &bvh,
                origin,
                &effects,
                None,
                Cells::Decided,
            ))
        })
    });
    g.bench_function("shadow pieces", |b| b.iter(|| black_box(shadow::build(&inputs, &masks))));
    let decided =
        occluders::build_reusing(&scene, &tree, &view, &bvh, origin, &effects, None, Cells::Decided);
    let decided_masks = decided.light_masks(&casts);
    let decided_inputs = shadow::Inputs { lists: &decided, ..inputs };
    g.bench_function("shadow pieces, from the whole pieces' lists", |b| {
        b.iter(|| black_box(shadow::build(&decided_inputs, &decided_masks)))
    });
    g.finish();
}

fn boxes_40(c: &mut Criterion) {
    case(c, "boxes-40");
}

fn diffuse_only(c: &mut Criterion) {
    case(c, "diffuse-only");
}

fn config() -> Criterion {
    // No plots: the plotters backend needs system fonts, which CI machines may lack.
    Criterion::default()
        .without_plots()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = boxes_40, diffuse_only }
criterion_main!(benches);
