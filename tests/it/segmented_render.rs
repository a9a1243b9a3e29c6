//! The segmented GPU render (`flat` mode): span raster coverage, agreement with the CPU
//! classification, representative rays, flat = reference where flat shading is exact, and one
//! segmentation serving several image sizes.

use crate::gpu_common;

use beamseg::cpu::raster_regions::raster_regions as cpu_raster;
use beamseg::geometry::pixel_centre_f32;
use beamseg::render::image::to_srgb8;
use beamseg::render::reference::render_reference;
use beamseg::render::segmented::{raster_regions, shade_leaves, GpuRegions, RasterOptions};
use beamseg::render::{FrameContext, GpuScene};
use beamseg::scene::{Effects, Scene};
use beamseg::segment::{segment, RegionTree, SegmentParams};
use gpu_common::{shipped_scenes, with_gpu};

fn segment_for(scene: &Scene, w: u32, h: u32, level: u32) -> (RegionTree, Effects) {
    let effects = Effects::of(scene, level);
    let tree = segment(scene, &SegmentParams::new(f64::from(w) / f64::from(h), effects.level));
    (tree, effects)
}

/// Every pixel centre is written exactly once by the span pass (its `--check-coverage` build), on
/// every scene, at 256x256 and at the non-square 200x120; and the GPU ID buffer equals both the
/// CPU twin of the pass and the CPU classification (BSP walk with the same side function).
#[test]
fn span_raster_covers_every_pixel_once_and_matches_cpu() {
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            for (w, h) in [(256u32, 256u32), (200, 120)] {
                let (tree, _) = segment_for(&scene, w, h, scene.settings.max_level);
                let regions = GpuRegions::upload(gpu, &tree).unwrap();
                let r = raster_regions(
                    gpu,
                    &regions,
                    None,
                    w,
                    h,
                    RasterOptions { check_coverage: true, tile: None },
                )
                .unwrap();
                let cov = r.coverage.as_ref().unwrap();
                let zero = cov.iter().filter(|&&c| c == 0).count();
                let many = cov.iter().filter(|&&c| c > 1).count();
                assert!(
                    zero == 0 && many == 0,
                    "{name} {w}x{h}: {zero} pixels never written, {many} written more than once"
                );
                let (cpu_ids, _) = cpu_raster(&regions.tables, w, h);
                let twin_off = cpu_ids.iter().zip(&r.ids).filter(|(a, b)| a != b).count();
                assert_eq!(
                    twin_off, 0,
                    "{name} {w}x{h}: GPU and CPU span rasters differ at {twin_off} pixels"
                );
                let mut off = Vec::new();
                for j in 0..h {
                    for i in 0..w {
                        let (x, y) = pixel_centre_f32(i, j, w, h);
                        let want = regions.tables.pieces[tree.classify(x, y)].leaf;
                        let got = r.ids[(j * w + i) as usize];
                        if want != got {
                            off.push((i, j, want, got));
                        }
                    }
                }
                assert!(
                    off.is_empty(),
                    "{name} {w}x{h}: {} pixels differ from the CPU classification, e.g. {:?}",
                    off.len(),
                    &off[..off.len().min(5)]
                );
            }
        }
    });
}

/// On every shipped scene, the representative ray of every leaf follows the leaf's own path.
#[test]
fn representative_rays_follow_their_leaf_paths() {
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            let (tree, effects) = segment_for(&scene, 1, 1, scene.settings.max_level);
            let gscene = GpuScene::upload(gpu, &scene).unwrap();
            let regions = GpuRegions::upload(gpu, &tree).unwrap();
            let s = shade_leaves(gpu, &gscene, &scene, &regions, 1.0, &effects).unwrap();
            let bad: Vec<_> = regions
                .tables
                .leaves
                .iter()
                .zip(&s.traced_hashes)
                .filter(|(l, h)| l.path_hash != **h)
                .map(|(l, _)| (l.region, tree.regions[l.region as usize].path.clone(), l.interior))
                .collect();
            assert_eq!(
                s.mismatches,
                0,
                "{name}: {} of {} leaves mismatch: {bad:?}",
                s.mismatches,
                regions.leaf_count()
            );
            assert!(s.colors.iter().flatten().all(|v| v.is_finite()), "{name}: NaN in leaf colours");
        }
    });
}

/// Ambient-only variants of the shipped scenes (no lights, no Fresnel: shading is constant per
/// face, so a flat region colour is exact) render identically to the reference, within 1/255 on
/// at least 99.9% of pixels, at every level 1 to 4.
#[test]
fn flat_equals_reference_where_flat_shading_is_exact() {
    const W: u32 = 128;
    const H: u32 = 128;
    with_gpu(|gpu| {
        for (name, mut scene) in shipped_scenes() {
            if scene.glass_count() > 0 {
                // Glass regions are traced leaves, shaded by the traced-leaf pass this test does
                // not run (tests/it/glass.rs checks them).
                continue;
            }
            scene.lights.clear();
            for m in &mut scene.materials {
                m.fresnel = false;
            }
            let gscene = GpuScene::upload(gpu, &scene).unwrap();
            for level in 1..=4 {
                let (tree, effects) = segment_for(&scene, W, H, level);
                let regions = GpuRegions::upload(gpu, &tree).unwrap();
                let shading = shade_leaves(gpu, &gscene, &scene, &regions, 1.0, &effects).unwrap();
                let flat =
                    raster_regions(gpu, &regions, Some(&shading), W, H, RasterOptions::default()).unwrap();
                let ctx = FrameContext::new(gpu, &gscene, &scene, &effects, (W, H));
                let reference = render_reference(&ctx, 1).unwrap();
                let want = to_srgb8(&reference.pixels.colors);
                let n = (W * H) as usize;
                let off = (0..n)
                    .filter(|&i| {
                        (0..3).any(|k| {
                            (i32::from(want[4 * i + k]) - i32::from(flat.rgba8[4 * i + k])).abs() > 1
                        })
                    })
                    .count();
                assert!(
                    off * 1000 <= n,
                    "{name} level {level}: {off} of {n} pixels differ from the reference by more than 1/255"
                );
            }
        }
    });
}

/// One segmentation serves several sizes: at the pixel centres that 128x128 and 384x384 share
/// (pixel i of the small image is pixel 3i + 1 of the large one), the leaf ids are equal except
/// where the centre lies on a cut line within f32 rounding.
#[test]
fn one_segmentation_serves_every_size() {
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            let (tree, _) = segment_for(&scene, 1, 1, scene.settings.max_level);
            let regions = GpuRegions::upload(gpu, &tree).unwrap();
            let small = raster_regions(gpu, &regions, None, 128, 128, RasterOptions::default()).unwrap();
            let large = raster_regions(gpu, &regions, None, 384, 384, RasterOptions::default()).unwrap();
            let mut off = 0;
            for j in 0..128u32 {
                for i in 0..128u32 {
                    let a = small.ids[(j * 128 + i) as usize];
                    let b = large.ids[((3 * j + 1) * 384 + 3 * i + 1) as usize];
                    if a != b {
                        let (x, y) = pixel_centre_f32(i, j, 128, 128);
                        let near_cut = tree.lines.iter().any(|l| (l.a * x + l.b * y + l.c).abs() < 1e-6);
                        assert!(
                            near_cut,
                            "{name}: pixel ({i}, {j}) is leaf {a} at 128 but {b} at 384, away from any cut"
                        );
                        off += 1;
                    }
                }
            }
            assert!(off <= 8, "{name}: {off} shared pixel centres changed leaf");
        }
    });
}
