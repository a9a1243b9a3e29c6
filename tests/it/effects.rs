//! Only the effects a scene calls for are simulated, and skipping the others changes nothing.

use crate::gpu_common;

use beamseg::gpu::Gpu;
use beamseg::render::renderer::{Mode, Output, RenderOptions, Renderer};
use beamseg::scene::{load_scene, Effects, Scene};
use gpu_common::with_gpu;
use std::path::Path;

fn scene(name: &str) -> Scene {
    load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.toml")))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A 96x96 render of `s` in `mode` simulating `effects`, with a fresh renderer.
fn render_96(gpu: &Gpu, s: &Scene, effects: Effects, mode: Mode) -> Output {
    Renderer::new(gpu, s, effects).unwrap().render(mode, 96, 96, &RenderOptions::default()).unwrap()
}

/// The largest difference of a colour channel between two images of one size (of 96 x 96
/// pixels: a short or empty image fails here, instead of comparing as equal).
fn max_diff(a: &[[f32; 4]], b: &[[f32; 4]]) -> f32 {
    assert!(a.len() == b.len() && a.len() == 96 * 96, "images of {} and {} pixels", a.len(), b.len());
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs())).fold(0.0, f32::max)
}

/// `diffuse-only`: no reflection is simulated, no reflection ray is traced, and the image equals
/// the render with every effect forced on.
#[test]
fn diffuse_only_runs_no_reflection_and_matches_all_effects() {
    let s = scene("diffuse-only");
    let auto = Effects::of(&s, s.settings.max_level);
    assert!(!auto.reflection && auto.level == 1, "effects {:?}", auto);
    with_gpu(|gpu| {
        for mode in [Mode::Reference, Mode::Flat] {
            let a = render_96(gpu, &s, auto.clone(), mode);
            let b = render_96(gpu, &s, Effects::all(s.settings.max_level), mode);
            assert_eq!(a.stats.rays.reflection, 0, "{}: reflection rays traced", mode.name());
            let d = max_diff(&a.pixels.colors, &b.pixels.colors);
            assert!(d == 0.0, "{}: automatic effects differ from --effects all by {d}", mode.name());
        }
    });
}

/// `cube-mirror` asked for level 8 uses level 2 (one plane mirror), and its image equals the
/// level-8 reference with every effect on.
#[test]
fn one_plane_mirror_needs_only_level_two() {
    let s = scene("cube-mirror");
    let auto = Effects::of(&s, 8);
    assert_eq!(auto.level, 2, "level used for a single plane mirror: {:?}", auto.reasons);
    with_gpu(|gpu| {
        let a = render_96(gpu, &s, auto, Mode::Reference);
        let b = render_96(gpu, &s, Effects::all(8), Mode::Reference);
        assert_eq!(a.stats.level_used, 2);
        let d = max_diff(&a.pixels.colors, &b.pixels.colors);
        assert!(d == 0.0, "level-2 image differs from the level-8 reference by {d}");
    });
}

/// Two facing mirrors asked for level 6 use level 6: they see each other in a cycle.
#[test]
fn facing_mirrors_use_the_requested_level() {
    let s = scene("two-mirrors");
    let e = Effects::of(&s, 6);
    assert_eq!(e.level, 6, "{:?}", e.reasons);
    assert!(e.reflection);
}

/// A scene whose lights all have `shadows = false` traces zero shadow rays, and its effects say
/// shadows are off; `--effects all` still gives the same image (no light asks for shadows).
#[test]
fn no_shadow_rays_without_shadow_casting_lights() {
    let s = scene("cube-mirror");
    assert!(s.lights.iter().all(|l| !l.shadows), "cube-mirror is expected to have no shadow-casting light");
    let auto = Effects::of(&s, s.settings.max_level);
    assert!(!auto.shadows, "{:?}", auto.reasons);
    with_gpu(|gpu| {
        for mode in [Mode::Reference, Mode::Flat] {
            let a = render_96(gpu, &s, auto.clone(), mode);
            assert_eq!(a.stats.rays.shadow, 0, "{}: shadow rays traced", mode.name());
            let b = render_96(gpu, &s, Effects::all(s.settings.max_level), mode);
            assert_eq!(
                b.stats.rays.shadow,
                0,
                "{}: --effects all traced shadow rays for lights without shadows",
                mode.name()
            );
            assert!(!a.pixels.colors.is_empty() && a.pixels.colors.len() == b.pixels.colors.len());
            let differ = a.pixels.colors.iter().zip(&b.pixels.colors).filter(|(x, y)| x != y).count();
            assert_eq!(
                differ,
                0,
                "{}: --effects all changes {differ} of {} pixels",
                mode.name(),
                a.pixels.colors.len()
            );
        }
    });
}

/// The shadow decision is not a blanket "on": a lone convex box under a shadow-casting light has
/// nothing that can shade it, while a box on a floor does.
#[test]
fn shadows_need_an_occluder() {
    let base = r#"
[camera]
eye = [4.0, 3.0, 5.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0
[[light]]
position = [3.0, 6.0, 2.0]
intensity = [50.0, 50.0, 50.0]
shadows = true
[material.white]
type = "diffuse"
[[object]]
type = "box"
material = "white"
min = [-1.0, 0.0, -1.0]
max = [1.0, 1.0, 1.0]
"#;
    let lone = beamseg::scene::parse_scene(base, Path::new("lone.toml")).unwrap();
    assert!(!Effects::of(&lone, 3).shadows, "{:?}", Effects::of(&lone, 3).reasons);
    let floor = format!("{base}\n[[object]]\ntype = \"plate\"\nmaterial = \"white\"\nsize = [10.0, 10.0]\n");
    let floored = beamseg::scene::parse_scene(&floor, Path::new("floor.toml")).unwrap();
    assert!(Effects::of(&floored, 3).shadows, "{:?}", Effects::of(&floored, 3).reasons);
}

/// Representative rays are traced only by the modes that show them: on cube-mirror, `exact` and
/// `interp` run no `shade_leaves` pass and report no representative mismatches (`None`, not 0);
/// a `flat` render after them on the same renderer traces them once, charged to it (its pass
/// and rays), with 0 mismatches, a second `flat` render traces none again, and an `exact` render
/// after them still reports none.
#[test]
fn only_flat_and_regions_trace_representative_rays() {
    let s = scene("cube-mirror");
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &s, Effects::of(&s, s.settings.max_level)).unwrap();
        let opts = RenderOptions::default();
        let leaves_pass = |o: &Output| o.stats.passes.iter().filter(|p| p.name == "shade_leaves").count();
        for mode in [Mode::Exact, Mode::Interp] {
            let o = r.render(mode, 96, 96, &opts).unwrap();
            assert_eq!(leaves_pass(&o), 0, "{}: passes {:?}", mode.name(), o.stats.passes);
            assert_eq!(o.stats.representative_mismatches, None, "{}", mode.name());
        }
        let first = r.render(Mode::Flat, 96, 96, &opts).unwrap();
        assert_eq!(leaves_pass(&first), 1, "first flat: passes {:?}", first.stats.passes);
        assert_eq!(first.stats.representative_mismatches, Some(0));
        assert!(first.stats.rays.primary >= first.stats.leaves as u64, "rays {:?}", first.stats.rays);
        let again = r.render(Mode::Flat, 96, 96, &opts).unwrap();
        assert_eq!(leaves_pass(&again), 0, "second flat: passes {:?}", again.stats.passes);
        assert_eq!(again.stats.representative_mismatches, Some(0));
        // Traced now, but not by exact: it still reports none.
        let exact = r.render(Mode::Exact, 96, 96, &opts).unwrap();
        assert_eq!(exact.stats.representative_mismatches, None, "exact after flat");
    });
}
