//! The accuracy ladder: `exact` equals the reference, `exact-aa` approaches `reference-aa`.

use crate::gpu_common;

use beamseg::render::image::to_srgb8;
use beamseg::render::renderer::{ExactRoute, Mode, RenderOptions, Renderer};
use beamseg::scene::{Effects, Scene};
use gpu_common::{shipped_scenes, with_gpu};

/// PSNR in dB of two linear images after 8-bit sRGB encoding (what a viewer sees).
pub fn psnr(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
    let (a, b) = (to_srgb8(a), to_srgb8(b));
    let mut se = 0.0;
    let mut n = 0.0;
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        if i % 4 != 3 {
            se += (f64::from(*x) - f64::from(*y)).powi(2);
            n += 1.0;
        }
    }
    let mse = se / n;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// On every shipped scene at 256x256 and levels 1 to 4, `exact` (shading along each region's
/// known path) equals `reference` within 1/255 on at least 99.9% of pixels, by either route: the
/// closed-form span pass and the per-pixel pass (at this size `auto` would take the per-pixel
/// pass almost everywhere), and both give every pixel the same leaf id.
#[test]
fn exact_equals_reference() {
    const W: u32 = 256;
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            for level in 1..=4 {
                let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, level)).unwrap();
                let reference = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
                let mut ids = Vec::new();
                for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
                    let opts = RenderOptions { exact_route: route, ..RenderOptions::default() };
                    let exact = r.render(Mode::Exact, W, W, &opts).unwrap();
                    let (a, b) = (to_srgb8(&exact.pixels.colors), to_srgb8(&reference.pixels.colors));
                    let n = (W * W) as usize;
                    let off =
                        (0..n).filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1)).count();
                    assert!(
                        exact.pixels.colors.iter().flatten().all(|v| v.is_finite()),
                        "{name}: NaN in exact ({route:?})"
                    );
                    assert!(off * 1000 <= n, "{name} level {level}, {route:?}: exact differs from reference by more than 1/255 at {off} of {n} pixels");
                    ids.push(exact.pixels.ids.clone());
                }
                assert!(ids[0] == ids[1], "{name} level {level}: the two routes give different leaf ids");
            }
        }
    });
}

/// On every shipped scene at 128x128 with 4x4 samples, `exact-aa` (supersampling only region and
/// shadow edges) is within 40 dB PSNR of `reference-aa` (every pixel supersampled).
#[test]
fn exact_aa_is_within_40_db_of_reference_aa() {
    const W: u32 = 128;
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, scene.settings.max_level)).unwrap();
            let opts = RenderOptions { aa: 4, ..RenderOptions::default() };
            let truth = r.render(Mode::ReferenceAa, W, W, &opts).unwrap();
            for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
                let aa =
                    r.render(Mode::ExactAa, W, W, &RenderOptions { exact_route: route, ..opts }).unwrap();
                let p = psnr(&aa.pixels.colors, &truth.pixels.colors);
                eprintln!("{name}: exact-aa ({route:?}) vs reference-aa {p:.1} dB");
                assert!(p >= 40.0, "{name}: exact-aa ({route:?}) is only {p:.1} dB from reference-aa");
            }
        }
    });
}

/// On every shipped scene with point lights, at 128x128, `interp` (several rays per piece,
/// interpolated) is at most half as far from the reference as `flat` (one ray per region), by
/// mean absolute error of 8-bit sRGB values, and within a quarter (plus 0.005/255) of its measured
/// error on each scene: 4.607/255 on boxes-40, 0.596 on concave-mirror, 0.004 on
/// corner-reflector, 0.118 on cube-mirror, 6.325 on diffuse-only, 2.851 on two-mirrors, 0.716 on
/// glass-prism, 0.164 on periscope (2.2 to 27
/// times closer than flat). So an `interp` that degrades towards flat colours on any scene fails,
/// not only one that reaches them.
#[test]
fn interp_is_no_worse_than_flat() {
    use beamseg::bench::image_error;
    const W: u32 = 128;
    let measured = |name: &str| match name {
        "boxes-40" => 4.607,
        "concave-mirror" => 0.596,
        "corner-reflector" => 0.004,
        "cube-mirror" => 0.118,
        "diffuse-only" => 6.325,
        "two-mirrors" => 2.851,
        "glass-prism" => 0.716,
        "periscope" => 0.164,
        other => panic!("{other}: no measured interp error; render it and add it here"),
    };
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes().into_iter().filter(|(_, s)| !s.lights.is_empty()) {
            let bound = 1.25 * measured(&name) + 0.005;
            let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, scene.settings.max_level)).unwrap();
            let opts = RenderOptions::default();
            let reference = r.render(Mode::Reference, W, W, &opts).unwrap();
            let flat = r.render(Mode::Flat, W, W, &opts).unwrap();
            let interp = r.render(Mode::Interp, W, W, &opts).unwrap();
            assert!(interp.pixels.colors.iter().flatten().all(|v| v.is_finite()), "{name}: NaN in interp");
            let ef = image_error(&flat.pixels.colors, &reference.pixels.colors);
            let ei = image_error(&interp.pixels.colors, &reference.pixels.colors);
            eprintln!("{name}: mean error flat {:.3}/255, interp {:.3}/255", ef.mean_abs, ei.mean_abs);
            assert!(
                ef.mean_abs > 0.0 && 2.0 * ei.mean_abs <= ef.mean_abs,
                "{name}: interp error {:.3}/255 is not at most half the flat error {:.3}/255",
                ei.mean_abs,
                ef.mean_abs
            );
            assert!(
                ei.mean_abs <= bound,
                "{name}: interp error {:.3}/255 is above {bound:.3}/255 (measured {:.3}/255)",
                ei.mean_abs,
                measured(&name)
            );
        }
    });
}

/// Regression: on lavapipe, span loops with expensive per-pixel shading lost the tail of long
/// spans (3,159 unwritten pixels on boxes-40 at 1024x1024) until the exact pass cut spans into
/// chunks. At that size every pixel is written and exact still equals the reference.
#[test]
fn exact_writes_every_pixel_of_long_spans() {
    const W: u32 = 1024;
    let (name, scene) =
        shipped_scenes().into_iter().find(|(n, _)| n == "boxes-40").expect("boxes-40 is shipped");
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).unwrap();
        let exact = r.render(Mode::Exact, W, W, &RenderOptions::default()).unwrap();
        let unwritten = exact.pixels.colors.iter().filter(|c| c[3] != 1.0).count();
        assert_eq!(unwritten, 0, "{name}: {unwritten} pixels never shaded by the exact pass");
        let reference = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
        let e = beamseg::bench::image_error(&exact.pixels.colors, &reference.pixels.colors);
        assert!(
            e.frac_off <= 1e-3,
            "{name}: exact differs from reference by more than 1/255 on {:.4}% of pixels",
            100.0 * e.frac_off
        );
    });
}

/// Regression: the BVH walk pass of `exact` (pieces whose shadow lists were left to the BVH) lost
/// the tail of long spans the same way, leaving those pixels lit: 2,118 wrong pixels in the
/// shadow of the shipped 20k-triangle torus at 1024x1024, until its jobs were cut into chunks of
/// `WALK_CHUNK` columns. Claim: there, exact equals the reference within 1/255 on 99.9% of the
/// pixels, and the walk pass ran; on both routes, so that the closed-form span pass also reads
/// the lists of pieces whose cells were split finer (the torus's shadow edge has such pieces).
#[test]
fn exact_walk_pass_shades_every_pixel_of_long_spans_on_a_mesh() {
    const W: u32 = 1024;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mesh/torus-mirror.toml");
    let scene = beamseg::scene::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).unwrap();
        let opts = RenderOptions { allow_fallback: false, ..RenderOptions::default() };
        let reference = r.render(Mode::Reference, W, W, &opts).unwrap();
        for route in [ExactRoute::PerPixel, ExactRoute::ClosedForm] {
            let exact = r.render(Mode::Exact, W, W, &RenderOptions { exact_route: route, ..opts }).unwrap();
            assert!(
                exact.stats.passes.iter().any(|p| p.name == "shade_exact_walk"),
                "{route:?}: the torus's shadow must need the walk pass: {:?}",
                exact.stats.passes
            );
            let e = beamseg::bench::image_error(&exact.pixels.colors, &reference.pixels.colors);
            assert!(
                e.frac_off <= 1e-3,
                "torus, {route:?}: exact differs from reference by more than 1/255 on {:.4}% of pixels ({:.0} px)",
                100.0 * e.frac_off,
                e.frac_off * f64::from(W * W)
            );
        }
    });
}

/// `reference-aa`, the ground truth of `exact-aa`, at `--aa N` and W x W equals `--aa N/2` at
/// 2W x 2W averaged over 2 x 2 pixels: the same stratified sample positions, summed in another
/// order. On boxes-40 (two shadow lights, mirrors) for N = 16 and 32. Regression: one dispatch
/// per image lost the tail of the sample loop beyond about 64 samples (29% of pixels wrong at
/// `--aa 16`, too few shadow rays), until the samples were traced in bands.
#[test]
fn reference_aa_agrees_with_half_the_samples_at_twice_the_size() {
    let (_, scene) =
        shipped_scenes().into_iter().find(|(n, _)| n == "boxes-40").expect("boxes-40 is shipped");
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).unwrap();
        for (n, w) in [(16u32, 24u32), (32, 12)] {
            let fine = r
                .render(Mode::ReferenceAa, w, w, &RenderOptions { aa: n, ..RenderOptions::default() })
                .unwrap();
            let half = r
                .render(
                    Mode::ReferenceAa,
                    2 * w,
                    2 * w,
                    &RenderOptions { aa: n / 2, ..RenderOptions::default() },
                )
                .unwrap();
            let (mut worst, mut off) = (0.0f32, 0);
            for j in 0..w as usize {
                for i in 0..w as usize {
                    let at = |x: usize, y: usize| half.pixels.colors[y * 2 * w as usize + x];
                    let (a, b, c, d) = (
                        at(2 * i, 2 * j),
                        at(2 * i + 1, 2 * j),
                        at(2 * i, 2 * j + 1),
                        at(2 * i + 1, 2 * j + 1),
                    );
                    let got = fine.pixels.colors[j * w as usize + i];
                    for k in 0..3 {
                        let avg = (a[k] + b[k] + c[k] + d[k]) / 4.0;
                        let e = (avg - got[k]).abs();
                        worst = worst.max(e);
                        off += usize::from(e > 1.0 / 255.0);
                    }
                }
            }
            let (rf, rh) = (fine.stats.rays.shadow as f64, half.stats.rays.shadow as f64);
            eprintln!("aa {n} at {w}: worst {worst:.2e}, {off} channels off, shadow rays {rf} vs {rh}");
            assert_eq!(fine.stats.rays.primary, half.stats.rays.primary, "aa {n}: primary rays");
            assert!((rf - rh).abs() <= 1e-3 * rh, "aa {n}: {rf} shadow rays vs {rh} at half the samples");
            assert!(
                off == 0,
                "aa {n} at {w}x{w}: {off} channels differ by more than 1/255 (worst {worst:.3e})"
            );
        }
    });
}

/// `exact-aa` at the CLI's largest `--aa` (16 x 16 samples on edge pixels) against the banded
/// `reference-aa` on boxes-40: its per-pixel sample loop keeps every sample (the long-loop tail
/// loss would leave edge pixels with too few shadow rays, far below 40 dB).
#[test]
fn exact_aa_at_16_samples_matches_reference_aa() {
    const W: u32 = 48;
    let (_, scene) =
        shipped_scenes().into_iter().find(|(n, _)| n == "boxes-40").expect("boxes-40 is shipped");
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).unwrap();
        let opts = RenderOptions { aa: 16, ..RenderOptions::default() };
        let aa = r.render(Mode::ExactAa, W, W, &opts).unwrap();
        let truth = r.render(Mode::ReferenceAa, W, W, &opts).unwrap();
        let p = psnr(&aa.pixels.colors, &truth.pixels.colors);
        eprintln!("boxes-40 at --aa 16: exact-aa vs reference-aa {p:.1} dB");
        assert!(p >= 40.0, "exact-aa at --aa 16 is only {p:.1} dB from reference-aa");
    });
}

/// The scenes with shadow-casting lights (boxes-40, diffuse-only, the shadow stability scene) at
/// 512x512 on the closed-form route: the listed pieces are cut into shadow pieces, shaded with no
/// per-pixel shadow test, and `exact` still equals the reference within 1/255 on at least 99.9%
/// of the pixels (the pixels a shadow cut decides otherwise than the reference's `f32` shadow ray
/// lie next to a shadow edge: counted and printed). On the two shipped scenes `auto` takes that
/// route too (the listed pieces left cover little of the screen).
#[test]
fn exact_with_shadow_pieces_equals_reference() {
    const W: u32 = 512;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    with_gpu(|gpu| {
        for (file, level, auto_closes) in [
            ("scenes/boxes-40.toml", 3, true),
            ("scenes/diffuse-only.toml", 1, true),
            ("tests/scenes/stab-shadows.toml", 2, false),
        ] {
            let scene = beamseg::scene::load_scene(&root.join(file)).unwrap_or_else(|e| panic!("{e}"));
            let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, level)).unwrap();
            let reference = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
            let closed = RenderOptions { exact_route: ExactRoute::ClosedForm, ..RenderOptions::default() };
            let routes = if auto_closes { vec![RenderOptions::default(), closed] } else { vec![closed] };
            for opts in routes {
                let exact = r.render(Mode::Exact, W, W, &opts).unwrap();
                let st = &exact.stats;
                let names: Vec<&str> = st.passes.iter().map(|p| p.name.as_str()).collect();
                assert!(
                    st.shadow_pieces > 0 && names.contains(&"shade_spans") && !names.contains(&"shade_exact"),
                    "{file} ({:?}): expected the closed-form route with shadow pieces, got {} shadow pieces, \
                     {} listed, passes {names:?}",
                    opts.exact_route,
                    st.shadow_pieces,
                    st.listed_pieces
                );
                let (a, b) = (to_srgb8(&exact.pixels.colors), to_srgb8(&reference.pixels.colors));
                let n = (W * W) as usize;
                let off = (0..n).filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1)).count();
                eprintln!(
                    "{file} ({:?}): {} shadow pieces, {} listed pieces; {off} of {n} pixels off by more than 1/255",
                    opts.exact_route, st.shadow_pieces, st.listed_pieces
                );
                assert!(
                    off * 1000 <= n,
                    "{file}: exact differs from reference by more than 1/255 at {off} of {n} pixels"
                );
            }
        }
    });
}

/// Every shipped scene and a 2,000-triangle sphere beside a mirror (whose small pieces make
/// traced leaves), written into `dir`.
fn shipped_scenes_and_a_sphere(dir: &std::path::Path) -> Vec<(String, Scene)> {
    use beamseg::meshgen::{self, Shape};
    let sphere = meshgen::write_scene(dir, Shape::Sphere, 2_000).expect("write the mesh scene");
    let mut scenes = shipped_scenes();
    scenes.push(("sphere-2k".into(), beamseg::scene::load_scene(&sphere).unwrap_or_else(|e| panic!("{e}"))));
    scenes
}

/// `RenderOptions::rgba8`, what `render` asks for a PNG or a JPEG: `exact` (both routes) and
/// `interp` store packed 8-bit sRGB from their passes, `flat` resolves no linear colours. On every
/// shipped scene and a 2,000-triangle sphere beside a mirror (traced leaves, and the per-pixel
/// tracer's own store), at 96x80. Claim: the packed image holds every pixel and no linear ones;
/// it is the 8-bit encoding of the linear render within one level on every channel (the GPU's
/// `pow` against the CPU's), differing in at most 0.1% of the channels (`flat`: any share, since
/// one leaf's colour, encoded once, fills its region); and rendered in 13x7 tiles it is the
/// untiled one bit for bit.
#[test]
fn packed_8_bit_colours_are_the_linear_ones_encoded() {
    const W: u32 = 96;
    const H: u32 = 80;
    let dir = tempfile::tempdir().unwrap();
    let scenes = shipped_scenes_and_a_sphere(dir.path());
    with_gpu(|gpu| {
        let mut traced_seen = false;
        for (name, scene) in &scenes {
            let mut r = Renderer::new(gpu, scene, Effects::of(scene, scene.settings.max_level)).unwrap();
            let cases = [
                (Mode::Exact, ExactRoute::ClosedForm),
                (Mode::Exact, ExactRoute::PerPixel),
                (Mode::Interp, ExactRoute::Auto),
                (Mode::Flat, ExactRoute::Auto),
            ];
            for (mode, route) in cases {
                let linear =
                    RenderOptions { allow_fallback: false, exact_route: route, ..RenderOptions::default() };
                let packed = RenderOptions { rgba8: true, ..linear };
                let want = r.render(mode, W, H, &linear).unwrap();
                let got = r.render(mode, W, H, &packed).unwrap();
                traced_seen |= got.stats.traced_pixels > 0;
                let case = format!("{name} {mode:?} {route:?}");
                assert!(
                    got.pixels.colors.is_empty(),
                    "{case}: packed, yet {} linear colours",
                    got.pixels.colors.len()
                );
                assert_eq!(got.pixels.rgba8.len(), 4 * (W * H) as usize, "{case}: packed bytes");
                let encoded = to_srgb8(&want.pixels.colors);
                let off: Vec<usize> =
                    (0..encoded.len()).filter(|&i| encoded[i] != got.pixels.rgba8[i]).collect();
                let worst =
                    off.iter().map(|&i| (i32::from(encoded[i]) - i32::from(got.pixels.rgba8[i])).abs()).max();
                assert!(
                    worst.unwrap_or(0) <= 1 && (mode == Mode::Flat || off.len() * 1000 <= encoded.len()),
                    "{case}: {} of {} channels differ from the encoded linear image, by up to {worst:?} \
                     (first at byte {:?})",
                    off.len(),
                    encoded.len(),
                    off.first()
                );
                let tiled = r.render(mode, W, H, &RenderOptions { tile: Some((13, 7)), ..packed }).unwrap();
                assert!(
                    tiled.pixels.rgba8 == got.pixels.rgba8,
                    "{case}: the packed image in 13x7 tiles differs"
                );
            }
        }
        assert!(traced_seen, "no scene had traced leaves: the tracer's store went untested");
    });
}

/// Scenes: every shipped scene and a 2k-triangle sphere (traced leaves), at 96x80. Claim: an
/// `exact` render that asks for no ids (`RenderOptions::ids` off, as `render` to a file and
/// `bench` do) has the same colours bit for bit and the same ray counts, the traced leaves'
/// included, on both routes, linear and packed, untiled and in 13x7 tiles; its ids are empty.
/// `exact-aa` keeps its ids (its edge pass reads them) and its image.
#[test]
fn exact_without_ids_shades_the_same_pixels() {
    const W: u32 = 96;
    const H: u32 = 80;
    let dir = tempfile::tempdir().unwrap();
    let scenes = shipped_scenes_and_a_sphere(dir.path());
    with_gpu(|gpu| {
        let (mut traced_seen, mut compared) = (false, 0);
        for (name, scene) in &scenes {
            let mut r = Renderer::new(gpu, scene, Effects::of(scene, scene.settings.max_level)).unwrap();
            for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
                for (rgba8, tile) in [(false, None), (true, None), (true, Some((13, 7)))] {
                    let with = RenderOptions {
                        allow_fallback: false,
                        exact_route: route,
                        rgba8,
                        tile,
                        ..RenderOptions::default()
                    };
                    let without = RenderOptions { ids: false, ..with };
                    let case = format!("{name} {route:?} rgba8 {rgba8} tile {tile:?}");
                    let want = r.render(Mode::Exact, W, H, &with).unwrap();
                    let got = r.render(Mode::Exact, W, H, &without).unwrap();
                    assert_eq!(want.pixels.ids.len(), (W * H) as usize, "{case}: ids asked for");
                    assert!(
                        got.pixels.ids.is_empty(),
                        "{case}: {} ids, none asked for",
                        got.pixels.ids.len()
                    );
                    assert!(
                        got.pixels.colors == want.pixels.colors && got.pixels.rgba8 == want.pixels.rgba8,
                        "{case}: the image differs without ids"
                    );
                    assert_eq!(got.stats.rays, want.stats.rays, "{case}: ray counts");
                    assert_eq!(got.stats.traced_rays, want.stats.traced_rays, "{case}: traced leaves' rays");
                    traced_seen |= got.stats.traced_rays.primary > 0;
                    compared += 1;
                }
            }
            let aa = RenderOptions { aa: 2, ids: false, ..RenderOptions::default() };
            let want = r.render(Mode::ExactAa, W, H, &RenderOptions { ids: true, ..aa }).unwrap();
            let got = r.render(Mode::ExactAa, W, H, &aa).unwrap();
            assert!(got.pixels.colors == want.pixels.colors, "{name}: exact-aa's image differs without ids");
        }
        assert!(traced_seen && compared > 20, "traced leaves seen: {traced_seen}; {compared} cases compared");
    });
}

/// `exact-aa` and `reference-aa` do not depend on how their samples are banded into dispatches:
/// a band goes on from the sum the bands before it left, sample by sample. boxes-40 (level 3,
/// shadows: edge samples test occluder lists) and two-mirrors (level 8, traced leaves) at 4 x 4
/// samples, 48x40, in the renderer's bands and in bands of at most 3 samples and of 1: the same
/// `f32` bits on every pixel, by both `exact` routes.
#[test]
fn aa_modes_are_the_same_bits_however_their_samples_are_banded() {
    let (w, h) = (48, 40);
    let scenes = shipped_scenes();
    with_gpu(|gpu| {
        for (name, level) in [("boxes-40", 3), ("two-mirrors", 8)] {
            let (_, scene) = scenes.iter().find(|(n, _)| n == name).expect("the scene is shipped");
            let mut r = Renderer::new(gpu, scene, Effects::of(scene, level)).unwrap();
            for (mode, route) in [
                (Mode::ExactAa, ExactRoute::ClosedForm),
                (Mode::ExactAa, ExactRoute::PerPixel),
                (Mode::ReferenceAa, ExactRoute::Auto),
            ] {
                let opts = RenderOptions {
                    aa: 4,
                    exact_route: route,
                    allow_fallback: false,
                    ..RenderOptions::default()
                };
                // The colour bits, and the dispatches the samples took.
                let bits = |r: &mut Renderer, band: Option<u32>| -> (Vec<u32>, usize) {
                    let shaded = r.render(mode, w, h, &RenderOptions { sample_band: band, ..opts }).unwrap();
                    let bits =
                        shaded.pixels.colors.iter().flat_map(|c| c.iter().map(|v| v.to_bits())).collect();
                    (bits, shaded.stats.sample_bands)
                };
                let (whole, _) = bits(&mut r, None);
                for band in [3, 1] {
                    let (banded, dispatches) = bits(&mut r, Some(band));
                    assert_eq!(
                        dispatches,
                        16u32.div_ceil(band) as usize,
                        "{name} {mode:?}: the dispatches of bands of {band} samples"
                    );
                    let differ = whole.iter().zip(&banded).filter(|(a, b)| a != b).count();
                    assert_eq!(
                        differ,
                        0,
                        "{name} {mode:?} {route:?}: in bands of {band} samples {differ} of {} colour words differ",
                        whole.len()
                    );
                }
            }
        }
    });
}
