//! Tiled rendering: an image rendered in small, odd tiles (so that tile borders cross regions,
//! pieces, traced leaves and the anti-aliasing band) equals the untiled render bit for bit, in
//! every mode and on both exact routes; a render stopped between tiles leaves no partial file and
//! keeps the existing one; sizes beyond the limits are refused before any GPU work.

use crate::common::{beamseg, shipped_scene};
use crate::gpu_common::with_gpu;

use beamseg::output::Outputs;
use beamseg::render::renderer::{ExactRoute, Mode, Output, RenderOptions, Renderer};
use beamseg::render::stream::ImageStream;
use beamseg::render::RenderError;
use beamseg::scene::{Effects, Scene};

/// Where two renders of one image first differ (colour bits, 8-bit colours, ids, coverage).
fn first_difference(a: &Output, b: &Output) -> Option<String> {
    let bits = |o: &Output| o.pixels.colors.iter().flat_map(|c| c.map(f32::to_bits)).collect::<Vec<u32>>();
    let (ca, cb) = (bits(a), bits(b));
    let w = a.width as usize;
    let at = |i: usize| format!("pixel ({}, {})", i % w, i / w);
    if ca.len() != cb.len() {
        return Some(format!("{} colour values against {}", ca.len(), cb.len()));
    }
    if let Some(i) = (0..ca.len()).find(|&i| ca[i] != cb[i]) {
        let n = ca.iter().zip(&cb).filter(|(x, y)| x != y).count();
        return Some(format!("{n} colour values differ, first at {}", at(i / 4)));
    }
    if a.pixels.rgba8 != b.pixels.rgba8 {
        let i = a.pixels.rgba8.iter().zip(&b.pixels.rgba8).position(|(x, y)| x != y).unwrap_or(0);
        return Some(format!(
            "8-bit colours differ ({} against {} bytes), first at {}",
            a.pixels.rgba8.len(),
            b.pixels.rgba8.len(),
            at(i / 4)
        ));
    }
    if a.pixels.ids != b.pixels.ids {
        let i = a.pixels.ids.iter().zip(&b.pixels.ids).position(|(x, y)| x != y).unwrap_or(0);
        return Some(format!(
            "ids differ ({} against {}), first at {}",
            a.pixels.ids.len(),
            b.pixels.ids.len(),
            at(i)
        ));
    }
    (a.pixels.coverage != b.pixels.coverage).then(|| "coverage differs".to_string())
}

/// Renders `scene` in `mode` whole and in `tile`s, and fails with the first difference.
fn check_tiled(
    r: &mut Renderer,
    name: &str,
    mode: Mode,
    size: (u32, u32),
    tile: (u32, u32),
    opts: RenderOptions,
) {
    let whole = r.render(mode, size.0, size.1, &opts).unwrap_or_else(|e| panic!("{name} {mode:?}: {e}"));
    let tiled_opts = RenderOptions { tile: Some(tile), ..opts };
    let tiled =
        r.render(mode, size.0, size.1, &tiled_opts).unwrap_or_else(|e| panic!("{name} {mode:?}: {e}"));
    assert_eq!(whole.stats.tiles, 1, "{name} {mode:?}: the untiled render was tiled");
    assert!(tiled.stats.tiles > 1, "{name} {mode:?}: the tiled render had one tile");
    if let Some(d) = first_difference(&whole, &tiled) {
        panic!("{name} {mode:?} at {}x{} in {}x{} tiles: {d}", size.0, size.1, tile.0, tile.1);
    }
}

/// The shipped mirror scenes, and one with traced leaves (a floor of 40 pixels at the size).
/// Claim: in 37 x 29 tiles every mode's image (colours, 8-bit colours, ids) is the untiled one
/// bit for bit, exact on both routes and exact-aa too, whose edge test reads across tile borders.
#[test]
fn tiled_renders_equal_untiled_ones_in_every_mode() {
    let size = (100, 76);
    with_gpu(|gpu| {
        for (name, floor) in [("boxes-40", 0.0), ("cube-mirror", 0.0), ("two-mirrors", 40.0)] {
            let scene = shipped_scene(name);
            let effects = Effects::of(&scene, scene.settings.max_level);
            let mut r = Renderer::new(gpu, &scene, effects).unwrap();
            r.set_floor(floor, Some(size));
            let opts = RenderOptions { aa: 3, allow_fallback: false, ..RenderOptions::default() };
            for mode in Mode::ALL {
                check_tiled(&mut r, name, mode, size, (37, 29), opts);
            }
            for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
                let opts = RenderOptions { exact_route: route, ..opts };
                check_tiled(&mut r, name, Mode::Exact, size, (37, 29), opts);
                check_tiled(&mut r, name, Mode::ExactAa, size, (37, 29), opts);
            }
            let coverage = RenderOptions { check_coverage: true, ..opts };
            check_tiled(&mut r, name, Mode::Regions, size, (37, 29), coverage);
            if floor > 0.0 {
                let traced = r.render(Mode::Exact, size.0, size.1, &opts).unwrap().stats.traced_pixels;
                assert!(traced > 0, "{name}: no pixel in a traced leaf at a floor of {floor} px");
            }
        }
    });
}

/// A tiled render's statistics: the tile size and count, and the same rays as untiled where no
/// pixel is shaded twice (exact, whose tiles have no halo). Claim: the counts add up per tile.
#[test]
fn tiled_statistics_add_up_over_the_tiles() {
    with_gpu(|gpu| {
        let scene: Scene = shipped_scene("boxes-40");
        let effects = Effects::of(&scene, scene.settings.max_level);
        let mut r = Renderer::new(gpu, &scene, effects).unwrap();
        let opts = RenderOptions { allow_fallback: false, ..RenderOptions::default() };
        let whole = r.render(Mode::Exact, 90, 64, &opts).unwrap().stats;
        let tiled =
            r.render(Mode::Exact, 90, 64, &RenderOptions { tile: Some((40, 20)), ..opts }).unwrap().stats;
        assert_eq!((tiled.tile, tiled.tiles), ([40, 20], 3 * 4), "tile size and count");
        assert_eq!(tiled.rays, whole.rays, "rays of exact, tiled against untiled");
        let names = |s: &beamseg::render::renderer::RenderStats| {
            s.passes.iter().map(|p| p.name.clone()).collect::<Vec<_>>()
        };
        assert_eq!(names(&tiled), names(&whole), "one timing per pass, summed over the tiles");
    });
}

/// A render that stops between tiles (the sink fails after three of them, as a full disk would).
/// Claim: the existing output is kept as it was and no temporary is left.
#[test]
fn a_render_stopped_between_tiles_leaves_no_partial_file() {
    with_gpu(|gpu| {
        let scene = shipped_scene("cube-mirror");
        let effects = Effects::of(&scene, scene.settings.max_level);
        let mut r = Renderer::new(gpu, &scene, effects).unwrap();
        for ext in ["png", "exr", "jpg"] {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join(format!("out.{ext}"));
            std::fs::write(&path, b"the old image").unwrap();
            let mut outputs = Outputs::new::<&std::path::Path>(&[]);
            let tmp = outputs.begin(&path).unwrap();
            let mut image = ImageStream::create(&path, &tmp, 64, 64).unwrap();
            let opts = RenderOptions { tile: Some((16, 16)), ..RenderOptions::default() };
            let mut done = 0;
            let result = r.render_tiles(Mode::Exact, 64, 64, &opts, &mut |t| {
                image.add_linear(&t.tile, &t.pixels.colors)?;
                done += 1;
                if done == 3 {
                    return Err(RenderError::Output { path: path.clone(), message: "no space left".into() });
                }
                Ok(())
            });
            let err = result.expect_err("the sink's error stops the render");
            assert!(err.to_string().contains("no space left"), "{ext}: {err}");
            assert_eq!(done, 3, "{ext}: tiles rendered after the error");
            drop(image);
            drop(outputs);
            assert_eq!(std::fs::read(&path).unwrap(), b"the old image", "{ext}: the old output changed");
            let left: Vec<_> =
                std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
            assert_eq!(left.len(), 1, "{ext}: files left: {left:?}");
        }
    });
}

/// A streamed image in every format, tile by tile. Claim: it decodes to the untiled render's
/// pixels (PNG exactly; EXR the linear floats exactly).
#[test]
fn streamed_images_decode_to_the_rendered_pixels() {
    with_gpu(|gpu| {
        let dir = tempfile::tempdir().unwrap();
        let scene = shipped_scene("two-mirrors");
        let effects = Effects::of(&scene, scene.settings.max_level);
        let mut r = Renderer::new(gpu, &scene, effects).unwrap();
        let (w, h) = (70, 45);
        let whole = r.render(Mode::Exact, w, h, &RenderOptions::default()).unwrap();
        for ext in ["png", "exr"] {
            let path = dir.path().join(format!("out.{ext}"));
            let mut outputs = Outputs::new::<&std::path::Path>(&[]);
            let tmp = outputs.begin(&path).unwrap();
            let mut image = ImageStream::create(&path, &tmp, w, h).unwrap();
            let opts = RenderOptions { tile: Some((33, 20)), ..RenderOptions::default() };
            r.render_tiles(Mode::Exact, w, h, &opts, &mut |t| image.add_linear(&t.tile, &t.pixels.colors))
                .unwrap();
            image.finish().unwrap();
            outputs.finish(&path).unwrap();
            outputs.commit().unwrap();
            let img = image::open(&path).unwrap_or_else(|e| panic!("{ext}: {e}"));
            assert_eq!((img.width(), img.height()), (w, h), "{ext}: size");
            if ext == "png" {
                assert_eq!(
                    img.to_rgba8().into_raw(),
                    beamseg::render::image::to_srgb8(&whole.pixels.colors),
                    "png pixels"
                );
            } else {
                let got = img.to_rgba32f().into_raw();
                let want: Vec<f32> = whole.pixels.colors.iter().flatten().copied().collect();
                assert!(got == want, "exr pixels differ from the linear colours");
            }
        }
    });
}

/// `beamseg render --tile`: two sizes from one segmentation, in tiles of 50 x 30. Claim: each
/// file decodes to the untiled render's pixels, and the stats name the tiles.
#[test]
fn the_command_line_streams_tiles_into_the_same_images() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    for (mode, ext) in [("exact-aa", "png"), ("flat", "png"), ("reference", "exr"), ("regions", "png")] {
        let (whole, tiled, stats) = (p(&format!("whole.{ext}")), p(&format!("tiled.{ext}")), p("stats.json"));
        let size = "64x48,128x96";
        let base = ["render", "scenes/boxes-40.toml", "--mode", mode, "--size", size, "--no-fallback"];
        let (code, err) = beamseg(&[&base[..], &["--out", &whole]].concat());
        assert_eq!(code, 0, "{mode} untiled: {err}");
        let (code, err) =
            beamseg(&[&base[..], &["--out", &tiled, "--tile", "50x30", "--stats", &stats]].concat());
        assert_eq!(code, 0, "{mode} tiled: {err}");
        for (w, h) in [(64, 48), (128, 96)] {
            let name = |stem: &str| p(&format!("{stem}-{w}x{h}.{ext}"));
            let a = image::open(name("whole")).unwrap().to_rgba32f().into_raw();
            let b = image::open(name("tiled")).unwrap().to_rgba32f().into_raw();
            assert!(a == b, "{mode} {w}x{h}: the tiled file's pixels differ from the untiled one's");
        }
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let renders = v["renders"].as_array().expect("one entry per size");
        assert_eq!(renders[1]["tile"], serde_json::json!([50, 30]), "{mode}: {}", renders[1]);
        assert_eq!(renders[1]["tiles"], 3 * 4, "{mode}: tiles of 128x96");
    }
}

/// A documented size past the dispatch limit's rows (lavapipe dispatches at most 65,535
/// workgroup rows): `render --size 16x65536` is cut into bands by default, as `--tile 16x1024`
/// would be, and its image is whole. It was refused ("exceeds the device's dispatch limit").
#[test]
fn an_image_taller_than_the_dispatch_limit_renders_in_bands_by_default() {
    let dir = tempfile::tempdir().unwrap();
    for mode in ["flat", "exact-aa"] {
        let out = dir.path().join(format!("tall-{mode}.png"));
        let (code, err) = beamseg(&[
            "render",
            "scenes/cube-mirror.toml",
            "--mode",
            mode,
            "--aa",
            "2",
            "--size",
            "16x65536",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{mode} at 16x65536: {err}");
        assert!(err.contains("in 2 tiles"), "{mode}: expected two bands: {err}");
        let img = image::open(&out).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert_eq!((img.width(), img.height()), (16, 65536), "{mode}");
    }
}
