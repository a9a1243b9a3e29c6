//! The GPU reference tracer against its CPU twin, and the physical claims it must honour:
//! watertight closed meshes, the mirror law, shadows only where asked for.

use crate::gpu_common;

use beamseg::cpu::trace_reference::{nearest_hit, trace_image, trace_ray};
use beamseg::gpu::Gpu;
use beamseg::path::path_hash;
use beamseg::path::BACKGROUND;
use beamseg::render::image::linear_to_srgb;
use beamseg::render::reference::{render_reference, render_reference_in_bands};
use beamseg::render::{FrameContext, GpuScene, Shaded};
use beamseg::scene::{parse_scene, Effects, Scene};
use glam::DVec3;
use gpu_common::{shipped_scenes, with_gpu};
use std::path::Path;

/// The GPU reference image of `scene` at `w` x `h`; its `ids` are the path hashes.
fn render(gpu: &Gpu, scene: &Scene, w: u32, h: u32, level: u32) -> Shaded {
    let gscene = GpuScene::upload(gpu, scene).expect("upload");
    let effects = Effects::all(level);
    let ctx = FrameContext::new(gpu, &gscene, scene, &effects, (w, h));
    render_reference(&ctx, 1).expect("render")
}

fn srgb8(v: f64) -> i32 {
    (linear_to_srgb(v as f32) * 255.0 + 0.5) as i32
}

/// On every shipped scene at 128x128 and the scene's own max_level, the GPU tracer (f32, BVH)
/// and the CPU twin (f64, brute force) agree: 8-bit sRGB colours within 2/255 on at least 99.9%
/// of pixels, path ids equal on at least 99.9%.
#[test]
fn gpu_tracer_matches_cpu_twin_on_every_scene() {
    const W: u32 = 128;
    const H: u32 = 128;
    with_gpu(|gpu| {
        for (path, scene) in shipped_scenes() {
            let level = scene.settings.max_level;
            let g = render(gpu, &scene, W, H, level);
            let c = trace_image(&scene, W, H, level);
            let n = (W * H) as usize;
            let (mut colour_off, mut path_off, mut worst) = (0, 0, 0);
            for i in 0..n {
                let cp = &c.pixels[i];
                let d = (0..3)
                    .map(|k| (srgb8(f64::from(g.pixels.colors[i][k])) - srgb8(cp.color[k])).abs())
                    .max()
                    .unwrap();
                assert!(g.pixels.colors[i].iter().all(|v| v.is_finite()), "{}: NaN at pixel {i}", path);
                worst = worst.max(d);
                colour_off += usize::from(d > 2);
                path_off += usize::from(g.pixels.ids[i] != path_hash(&cp.path));
            }
            eprintln!("{}: colour off {colour_off}/{n} (worst {worst}/255), path off {path_off}/{n}", path);
            assert!(
                colour_off * 1000 <= n,
                "{}: {colour_off} of {n} pixels differ by more than 2/255 (worst {worst})",
                path
            );
            assert!(path_off * 1000 <= n, "{}: {path_off} of {n} path ids differ", path);
        }
    });
}

fn box_scene(extra: &str) -> Scene {
    let text = format!(
        r#"
[camera]
eye = [3.0, 2.5, 4.0]
look_at = [0.0, 0.0, 0.0]
fov = 50.0
[render]
max_level = 2
ambient = [0.2, 0.2, 0.2]
background = [0.0, 0.0, 0.0]
[material.white]
type = "diffuse"
color = [1.0, 1.0, 1.0]
kd = 1.0
[[object]]
type = "box"
material = "white"
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
rotate = [17.0, 33.0, 5.0]
{extra}
"#
    );
    parse_scene(&text, Path::new("inline.toml")).unwrap_or_else(|e| panic!("{e}"))
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct TestRay {
    origin: [f32; 4],
    dir: [f32; 4],
}

/// Closed polyhedron (a rotated box) and a 60-face closed mesh: 4,000 seeded rays each, from
/// outside, aimed exactly at shared edges and vertices; the GPU's BVH search (the tracer's own
/// `nearest_hit`) finds a face for every one: none falls through a crack.
#[test]
fn rays_at_shared_edges_and_vertices_never_miss() {
    use beamseg::gpu::run_shader;
    use beamseg::render::layout::GpuFrame;
    use rand::{Rng, SeedableRng};
    let prism = r#"
[[object]]
type = "prism"
material = "white"
base = [[1.0, 0.0], [0.81, 0.59], [0.31, 0.95], [-0.31, 0.95], [-0.81, 0.59], [-1.0, 0.0], [-0.81, -0.59], [-0.31, -0.95], [0.31, -0.95], [0.81, -0.59]]
height = 1.3
translate = [0.0, 3.0, 0.0]
rotate = [40.0, 10.0, 70.0]
"#;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    with_gpu(|gpu| {
        for (name, scene) in [("box", box_scene("")), ("prism", box_scene(prism))] {
            let mut rays = Vec::new();
            // Per ray, the faces sharing the aimed-at corner: the hit must be one of them.
            let mut expect: Vec<Vec<u32>> = Vec::new();
            while rays.len() < 4000 {
                let f = &scene.faces[rng.random_range(0..scene.faces.len())];
                let k = rng.random_range(0..f.vertices.len());
                let (a, b) = (f.vertices[k], f.vertices[(k + 1) % f.vertices.len()]);
                let target = if rays.len() % 2 == 0 { a } else { a.lerp(b, rng.random_range(0.0..1.0)) };
                // A ray through a silhouette edge may rightly pass outside once rounded to f32; the
                // claim is about edges between faces that both face the ray, where a crack would be.
                let sharing_ids: Vec<u32> = (0..scene.faces.len() as u32)
                    .filter(|&g| {
                        let g = &scene.faces[g as usize];
                        g.plane.distance(target).abs() < 1e-9 && g.vertices.contains(&a)
                    })
                    .collect();
                let sharing: Vec<DVec3> =
                    sharing_ids.iter().map(|&g| scene.faces[g as usize].plane.normal).collect();
                let mean = sharing.iter().copied().sum::<DVec3>().normalize();
                let jitter = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let dir = -(mean + jitter * 0.4);
                if sharing.len() < 2 || sharing.iter().any(|n| n.dot(dir.normalize()) > -0.05) {
                    continue;
                }
                let origin = target - dir.normalize_or(DVec3::X) * 20.0;
                let d = target - origin;
                // The GPU works relative to the eye (render::layout::gpu_origin).
                let origin = origin - scene.camera.eye;
                rays.push(TestRay {
                    origin: [origin.x as f32, origin.y as f32, origin.z as f32, 0.0],
                    dir: [d.x as f32, d.y as f32, d.z as f32, 0.0],
                });
                // Or whatever face the f64 CPU search meets first (another solid may be in front).
                let cpu_ray =
                    beamseg::trace::Ray { origin: target - dir.normalize_or(DVec3::X) * 20.0, dir: d };
                let mut want = sharing_ids;
                want.extend(nearest_hit(&scene, &cpu_ray, None).map(|(f, _)| f));
                expect.push(want);
            }
            let gscene = GpuScene::upload(gpu, &scene).unwrap();
            let frame =
                gpu.upload("frame", &[GpuFrame::new(&scene, &scene.camera.view(1.0), 1, 1, 1)]).unwrap();
            let ray_buf = gpu.upload("rays", &rays).unwrap();
            // Pre-filled with a sentinel that is neither a face id nor the miss value, so that a
            // shader that writes nothing fails.
            const UNWRITTEN: u32 = 0xDEAD_BEEF;
            let hits = gpu.upload("hits", &vec![UNWRITTEN; rays.len()]).unwrap();
            let push = [rays.len() as u32];
            run_shader(
                gpu,
                "test_nearest_hit",
                &gscene.bind(&frame, &[("Rays", &ray_buf), ("Hits", &hits)]),
                bytemuck::cast_slice(&push),
                [rays.len() as u32, 1, 1],
            )
            .unwrap();
            let hits: Vec<u32> = hits.read();
            let unwritten = hits.iter().filter(|&&h| h == UNWRITTEN).count();
            assert_eq!(unwritten, 0, "{name}: the shader left {unwritten} of {} hits unwritten", rays.len());
            let wrong: Vec<(u32, &Vec<u32>)> = hits
                .iter()
                .zip(&expect)
                .filter(|(h, want)| **h != u32::MAX && !want.contains(h))
                .map(|(h, want)| (*h, want))
                .collect();
            assert!(
                wrong.is_empty(),
                "{name}: {} rays hit neither a face holding the aimed-at corner nor the CPU's hit, e.g. (hit, allowed) {:?}",
                wrong.len(),
                &wrong[..wrong.len().min(3)]
            );
            let misses: Vec<&TestRay> =
                rays.iter().zip(&hits).filter(|(_, h)| **h == u32::MAX).map(|(r, _)| r).collect();
            assert!(
                misses.is_empty(),
                "{name}: {} of {} edge/vertex rays fell through, e.g. {:?}",
                misses.len(),
                rays.len(),
                &misses[..misses.len().min(3)]
            );
        }
    });
}

/// A ray hitting a mirror leaves at the angle it arrived: the reflected direction's angle with
/// the normal equals the incoming one, in the plane of incidence, and it hits what the mirror
/// law predicts (checked through the path: the floor seen in a tilted mirror).
#[test]
fn mirror_law_angle_in_equals_angle_out() {
    let text = r#"
[camera]
eye = [0.0, 1.0, 5.0]
look_at = [0.0, 1.0, 0.0]
fov = 40.0
[render]
max_level = 2
[material.mirror]
type = "mirror"
ks = 1.0
[material.target]
type = "diffuse"
color = [1.0, 0.0, 0.0]
[[object]]
type = "quad"
name = "mirror"
material = "mirror"
vertices = [[-2.0, -1.0, 0.0], [2.0, -1.0, 0.0], [2.0, 3.0, 0.0], [-2.0, 3.0, 0.0]]
rotate = [0.0, 30.0, 0.0]
translate = [0.0, 0.0, 0.0]
[[object]]
type = "quad"
name = "target"
material = "target"
vertices = [[10.0, -5.0, -10.0], [10.0, -5.0, 10.0], [10.0, 7.0, 10.0], [10.0, 7.0, -10.0]]
"#;
    let scene = parse_scene(text, Path::new("mirror-law.toml")).unwrap_or_else(|e| panic!("{e}"));
    let mirror = &scene.faces[0];
    let n = mirror.plane.normal;
    let eye = scene.camera.eye;
    let d = (mirror.centroid() - eye).normalize();
    let r = mirror.plane.reflect_dir(d);
    let cos_in = -d.dot(n);
    let cos_out = r.dot(n);
    assert!((cos_in - cos_out).abs() < 1e-12, "angle in {} vs out {}", cos_in.acos(), cos_out.acos());
    assert!(d.cross(n).dot(r).abs() < 1e-12, "reflected ray leaves the plane of incidence");
    // The tracer agrees, ray by ray over a grid of points on the mirror: where the mirror law
    // (computed here, independently of the tracer) lands the reflected ray on the target wall
    // x = 10, the tracer's path is [mirror, target] and its hit is the predicted point; where the
    // law sends it past the wall's edges, the path ends in the background. Both kinds occur.
    let (mut on, mut off) = (0, 0);
    let v = &mirror.vertices;
    for i in 1..20 {
        for j in 1..20 {
            let q = v[0] + (v[1] - v[0]) * (i as f64 / 20.0) + (v[3] - v[0]) * (j as f64 / 20.0);
            let d = (q - eye).normalize();
            let r = mirror.plane.reflect_dir(d);
            let t = (10.0 - q.x) / r.x;
            let predicted = q + r * t;
            let lands = t > 0.0 && predicted.y > -5.0 && predicted.y < 7.0 && predicted.z.abs() < 10.0;
            let traced = trace_ray(&scene, eye, d, 2);
            if lands {
                on += 1;
                assert_eq!(traced.path, vec![0, 1], "point ({i}, {j}): path {:?}", traced.path);
                let ray = beamseg::trace::Ray { origin: q, dir: r };
                let (f, th) = nearest_hit(&scene, &ray, Some(0)).expect("the reflected ray hits");
                let hit = q + r * th;
                assert_eq!(f, 1);
                assert!(
                    (hit - predicted).length() < 1e-9,
                    "point ({i}, {j}): hit {hit} vs mirror law {predicted}"
                );
            } else {
                off += 1;
                assert_eq!(traced.path, vec![0, BACKGROUND], "point ({i}, {j}): the law misses the wall");
            }
        }
    }
    assert!(on > 20 && off > 20, "both outcomes must occur: {on} on the wall, {off} past it");
}

/// A light with shadows = true darkens the floor behind a box; with shadows = false the same
/// pixel is lit. Checked on the GPU at a pixel whose shadow status is known geometrically.
#[test]
fn shadows_only_where_asked() {
    let make = |shadows: bool| {
        let text = format!(
            r#"
[camera]
eye = [0.0, 6.0, 0.01]
look_at = [0.0, 0.0, 0.0]
fov = 60.0
[render]
max_level = 1
ambient = [0.1, 0.1, 0.1]
[[light]]
position = [0.0, 10.0, 0.0]
intensity = [100.0, 100.0, 100.0]
shadows = {shadows}
[material.white]
type = "diffuse"
color = [1.0, 1.0, 1.0]
[[object]]
type = "plate"
material = "white"
size = [20.0, 20.0]
[[object]]
type = "box"
material = "white"
min = [-0.5, 2.0, -0.5]
max = [0.5, 2.2, 0.5]
translate = [2.0, 0.0, 0.0]
"#
        );
        parse_scene(&text, Path::new("shadow.toml")).unwrap_or_else(|e| panic!("{e}"))
    };
    with_gpu(|gpu| {
        // Floor point (2.0, 0, 0) lies straight below the box centre and the light is straight
        // above at x = 0: the segment from (2.0, 0, 0) to the light passes x = 1.6 at y = 2.0..2.2,
        // inside the box [1.5, 2.5]. The floor point (-2, 0, 0) is unshadowed either way.
        let lit = make(false);
        let shadowed = make(true);
        let w = 65;
        let a = render(gpu, &lit, w, w, 1);
        let b = render(gpu, &shadowed, w, w, 1);
        // Find the pixels nearest to the two floor points by the CPU twin's projection.
        let view = lit.camera.view(1.0);
        let pixel_of = |p: DVec3| {
            let ndc = view.camera_to_ndc(view.to_camera(p));
            let i = ((ndc.x + 1.0) * 0.5 * f64::from(w)) as usize;
            let j = ((1.0 - ndc.y) * 0.5 * f64::from(w)) as usize;
            j * w as usize + i
        };
        let under = pixel_of(DVec3::new(2.0, 0.0, 0.0));
        let free = pixel_of(DVec3::new(-2.0, 0.0, 0.0));
        assert!(
            b.pixels.colors[under][0] < 0.5 * a.pixels.colors[under][0],
            "shadowed {} vs lit {}",
            b.pixels.colors[under][0],
            a.pixels.colors[under][0]
        );
        assert!(
            (b.pixels.colors[free][0] - a.pixels.colors[free][0]).abs() < 1e-6,
            "unshadowed pixel changed: {} vs {}",
            b.pixels.colors[free][0],
            a.pixels.colors[free][0]
        );
        assert_eq!(a.rays.shadow, 0, "shadows = false must trace no shadow rays");
        assert!(b.rays.shadow > 0);
        let cpu =
            trace_ray(&shadowed, shadowed.camera.eye, DVec3::new(2.0, 0.0, 0.0) - shadowed.camera.eye, 1);
        assert!(
            (cpu.color.x - 0.1).abs() < 1e-9,
            "CPU twin: shadowed floor shows only ambient, got {}",
            cpu.color.x
        );
    });
}

/// A mirror floor on a tilted plane (its f32 plane is rounded), under a box, seen from above; the
/// same floor with its reversed twin (a double-sided mirror, as a glTF `doubleSided` primitive
/// loads). The twin faces down, into the rays the floor reflects, from the floor's own plane.
/// Claim: a ray leaving the floor never hits the twin at t ~ 0, so the twin changes no pixel: in
/// the GPU tracer and in its CPU twin, every path id equals the single-sided floor's, and every
/// colour is the same. (Before a reflected ray had to rise off the mirror's plane, 1.2% of the
/// pixels at 128x128 hit the twin and went dark.)
#[test]
fn a_double_sided_mirror_reflects_as_a_single_sided_one() {
    const FLOOR: &str = r#"
[camera]
eye = [0.0, 2.5, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 45.0
[[light]]
position = [2.0, 4.0, 3.0]
intensity = [30.0, 30.0, 30.0]
[material.orange]
type = "diffuse"
color = [0.8, 0.4, 0.1]
[material.chrome]
type = "mirror"
ks = 0.9
[[object]]
type = "box"
material = "orange"
min = [-0.5, 0.3, -0.5]
max = [0.5, 1.3, 0.5]
[[object]]
type = "quad"
material = "chrome"
vertices = [[-3.0, -1.2, -3.0], [-3.0, 0.0, 3.0], [3.0, 0.6, 3.0], [3.0, -0.6, -3.0]]
"#;
    const TWIN: &str = r#"
[[object]]
type = "quad"
material = "chrome"
vertices = [[-3.0, -1.2, -3.0], [3.0, -0.6, -3.0], [3.0, 0.6, 3.0], [-3.0, 0.0, 3.0]]
"#;
    const W: u32 = 128;
    let parse = |text: &str| parse_scene(text, Path::new("floor.toml")).unwrap_or_else(|e| panic!("{e}"));
    let single = parse(FLOOR);
    let double = parse(&format!("{FLOOR}{TWIN}"));
    assert_eq!(double.faces.len(), single.faces.len() + 1, "the twin is one more face");
    with_gpu(|gpu| {
        let (a, b) = (render(gpu, &single, W, W, 3), render(gpu, &double, W, W, 3));
        let paths_off = a.pixels.ids.iter().zip(&b.pixels.ids).filter(|(x, y)| x != y).count();
        let colours_off = a.pixels.colors.iter().zip(&b.pixels.colors).filter(|(x, y)| x != y).count();
        let mirrored = a.pixels.ids.iter().filter(|&&h| h != a.pixels.ids[0]).count();
        assert!(mirrored > 1000, "only {mirrored} pixels see anything but the background");
        assert_eq!(
            (paths_off, colours_off),
            (0, 0),
            "GPU: of {} pixels, the twin changed {paths_off} paths and {colours_off} colours",
            a.pixels.ids.len()
        );
    });
    let (a, b) = (trace_image(&single, 64, 64, 3), trace_image(&double, 64, 64, 3));
    let twin = (double.faces.len() - 1) as u32;
    let through_twin = b.pixels.iter().filter(|p| p.path.contains(&twin)).count();
    let paths_off = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x.path != y.path).count();
    assert_eq!(
        (through_twin, paths_off),
        (0, 0),
        "CPU twin: {through_twin} paths meet the twin, {paths_off} differ"
    );
}

/// `reference-aa`'s colour does not depend on how its samples are banded into dispatches: a band
/// goes on from the sum the bands before it left, sample by sample. two-mirrors at 4 x 4 samples
/// (48x40, its level 8), in one band, in bands of 3 samples and of 1: the same `f32` bits on
/// every pixel.
#[test]
fn reference_aa_is_the_same_bits_however_its_samples_are_banded() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/two-mirrors.toml");
    let scene = beamseg::scene::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let effects = Effects::of(&scene, scene.settings.max_level);
    with_gpu(|gpu| {
        let gscene = GpuScene::upload(gpu, &scene).expect("upload");
        let ctx = FrameContext::new(gpu, &gscene, &scene, &effects, (48, 40));
        let bits = |per_band: u32| -> Vec<u32> {
            let shaded = render_reference_in_bands(&ctx, 4, per_band).expect("render");
            shaded.pixels.colors.iter().flat_map(|c| c.iter().map(|v| v.to_bits())).collect()
        };
        let whole = bits(16);
        for per_band in [3, 1] {
            let banded = bits(per_band);
            let differ = whole.iter().zip(&banded).filter(|(a, b)| a != b).count();
            assert_eq!(
                differ,
                0,
                "bands of {per_band} samples: {differ} of {} colour words differ",
                whole.len()
            );
        }
    });
}

/// The tracer deals a workgroup's blocks of 4 x 2 pixels out to its invocations in 8 x 8-pixel
/// footprints (shaders/include/reference.glsl); every pixel of an image whose sides are no
/// multiple of a block, a footprint or a workgroup is still traced, once, as its own ray.
/// boxes-40 and cube-mirror at 45x23 and 70x37: the path ids equal the CPU twin's on all but
/// 0.5% of pixels (a block dealt twice leaves another one untraced, eight pixels or more).
#[test]
fn every_pixel_of_a_ragged_image_is_traced() {
    with_gpu(|gpu| {
        for name in ["boxes-40", "cube-mirror"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml"));
            let scene = beamseg::scene::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
            let level = scene.settings.max_level;
            for (w, h) in [(45, 23), (70, 37)] {
                let g = render(gpu, &scene, w, h, level);
                let c = trace_image(&scene, w, h, level);
                let n = (w * h) as usize;
                assert_eq!(g.pixels.ids.len(), n, "{name} at {w}x{h}: one path id per pixel");
                let off: Vec<usize> =
                    (0..n).filter(|&i| g.pixels.ids[i] != path_hash(&c.pixels[i].path)).collect();
                assert!(
                    off.len() * 200 <= n,
                    "{name} at {w}x{h}: {} of {n} path ids differ from the CPU twin's, e.g. pixels {:?}",
                    off.len(),
                    &off[..off.len().min(8)]
                );
            }
        }
    });
}
