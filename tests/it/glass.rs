//! Glass: the Fresnel split against the textbook formulas, the pictures it must make (the
//! reflectance at normal incidence, the lateral shift of a slab, total internal reflection in a
//! periscope), and every mode equal to the reference on glass scenes.

use crate::gpu_common::{shipped_scenes, with_gpu};
use beamseg::cpu::trace_reference::{trace_image, trace_pixel};
use beamseg::path::path_hash;
use beamseg::render::image::to_srgb8;
use beamseg::render::renderer::{ExactRoute, Mode, RenderOptions, Renderer};
use beamseg::scene::{parse_scene, Effects, Scene};
use beamseg::trace::glass_split;
use glam::DVec3;
use std::path::Path;

fn scene(text: &str) -> Scene {
    parse_scene(text, Path::new("glass-test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// A small deterministic generator (xorshift), so the random angles are the same on every run.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// At 10,000 random angles and indices, entering and leaving: R + T = 1, with T from the Fresnel
/// transmission amplitudes (not from 1 - R); the refracted ray is unit, obeys Snell's law
/// n1 sin i = n2 sin t and lies in the plane of incidence; past the critical angle R = 1.
#[test]
fn the_split_conserves_energy_and_obeys_snell() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let n = DVec3::new(0.3, 0.8, -0.52).normalize();
    let (mut split, mut total) = (0, 0);
    for _ in 0..10_000 {
        let ior = 1.0 + 2.0 * rng.unit();
        let d = DVec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5).normalize();
        let cos_i = d.dot(n).abs();
        let (n1, n2) = if d.dot(n) < 0.0 { (1.0, ior) } else { (ior, 1.0) };
        let sin_i = (1.0 - cos_i * cos_i).sqrt();
        let (r, t) = glass_split(n, d, ior);
        if n1 * sin_i / n2 >= 1.0 {
            assert!(r == 1.0 && t.is_none(), "past the critical angle: R {r}, t {t:?}");
            total += 1;
            continue;
        }
        let t = t.expect("a refracted ray below the critical angle");
        let cos_t = t.dot(n).abs();
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let ts = 2.0 * n1 * cos_i / (n1 * cos_i + n2 * cos_t);
        let tp = 2.0 * n1 * cos_i / (n2 * cos_i + n1 * cos_t);
        let transmitted = n2 * cos_t / (n1 * cos_i) * 0.5 * (ts * ts + tp * tp);
        assert!(
            (r + transmitted - 1.0).abs() < 1e-9,
            "R {r} + T {transmitted} != 1 (ior {ior}, cos_i {cos_i})"
        );
        assert!((t.length() - 1.0).abs() < 1e-12, "refracted direction not unit: {}", t.length());
        assert!((n1 * sin_i - n2 * sin_t).abs() < 1e-9, "Snell: {} vs {}", n1 * sin_i, n2 * sin_t);
        assert!(t.dot(d.cross(n)).abs() < 1e-9, "refracted ray leaves the plane of incidence");
        assert!(t.dot(n).signum() == d.dot(n).signum(), "the refracted ray goes back");
        split += 1;
    }
    assert!(
        split > 5000 && total > 500,
        "{split} splits and {total} total reflections: the angles miss a case"
    );
}

/// At 45 degrees inside glass of n = 1.5 (> sqrt 2, the periscope's prisms) reflection is total;
/// just inside the critical angle asin(1/n) it is not.
#[test]
fn total_internal_reflection_starts_at_the_critical_angle() {
    let n = DVec3::Z;
    let inside = |angle: f64| DVec3::new(angle.sin(), 0.0, angle.cos());
    assert_eq!(glass_split(n, inside(45f64.to_radians()), 1.5), (1.0, None));
    let critical = (1.0f64 / 1.5).asin();
    assert!(glass_split(n, inside(critical - 1e-6), 1.5).1.is_some(), "below the critical angle");
    assert_eq!(glass_split(n, inside(critical + 1e-6), 1.5).0, 1.0, "above the critical angle");
}

/// A black glass slab (its tint absorbs all that enters) seen straight on, with a wall of
/// radiance 1 (ambient only) behind the eye: the pixel is the reflectance at normal incidence,
/// ((n - 1) / (n + 1))², in the reference and in `exact`.
#[test]
fn the_reflectance_at_normal_incidence_is_the_fresnel_formula() {
    with_gpu(|gpu| {
        for ior in [1.5f64, 2.0, 1.33] {
            let s = scene(&format!(
                r#"
[camera]
eye = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
fov = 10.0
[render]
max_level = 3
ambient = [1.0, 1.0, 1.0]
background = [0.0, 0.0, 0.0]
[material.black-glass]
type = "glass"
ior = {ior}
tint = [0.0, 0.0, 0.0]
[material.white]
type = "diffuse"
color = [1.0, 1.0, 1.0]
[[object]]
type = "box"
material = "black-glass"
min = [-3.0, -3.0, -1.0]
max = [3.0, 3.0, 0.0]
[[object]]
type = "quad"
material = "white"
vertices = [[-50.0, -50.0, 20.0], [-50.0, 50.0, 20.0], [50.0, 50.0, 20.0], [50.0, -50.0, 20.0]]
"#
            ));
            let want = ((ior - 1.0) / (ior + 1.0)).powi(2);
            let mut r = Renderer::new(gpu, &s, Effects::of(&s, 3)).unwrap();
            for mode in [Mode::Reference, Mode::Exact, Mode::Flat] {
                let opts = RenderOptions { exact_route: ExactRoute::PerPixel, ..RenderOptions::default() };
                let img = r.render(mode, 16, 16, &opts).unwrap();
                let c = img.pixels.colors[8 * 16 + 8];
                for k in 0..3 {
                    assert!(
                        (f64::from(c[k]) - want).abs() < 1e-4,
                        "ior {ior}, {mode:?}: pixel {c:?}, expected R = {want}"
                    );
                }
            }
        }
    });
}

/// The column where the middle row of `img` (w x h) crosses from bright to dark, interpolated
/// between the two pixels around the midpoint of its range.
fn edge_column(colors: &[[f32; 4]], w: usize, h: usize) -> f64 {
    let row: Vec<f64> = (0..w).map(|i| f64::from(colors[(h / 2) * w + i][0])).collect();
    let (lo, hi) = row.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let mid = 0.5 * (lo + hi);
    let i = (0..w - 1).find(|&i| row[i] >= mid && row[i + 1] < mid).expect("an edge on the middle row");
    i as f64 + (row[i] - mid) / (row[i] - row[i + 1])
}

/// A slab of thickness t = 1 and index n = 1.5 seen at θ = 40° shifts the edge of a stripe behind
/// it sideways by t·sin θ·(1 − cos θ / sqrt(n² − sin² θ)) = 0.2795 (perpendicular to the ray):
/// the edge in the image moves by that over the pixel size, to within a pixel, in the reference
/// and in `exact`.
#[test]
fn a_slab_shifts_a_stripe_edge_by_the_lateral_shift_formula() {
    let (theta, n, t) = (40f64.to_radians(), 1.5f64, 1.0f64);
    let dist = 30.0;
    let eye = DVec3::new(dist * theta.sin(), 0.0, -0.5 + dist * theta.cos());
    let make = |with_slab: bool| {
        let slab = if with_slab {
            "[[object]]\ntype = \"box\"\nmaterial = \"clear\"\nmin = [-6.0, -6.0, 0.0]\nmax = [6.0, 6.0, 1.0]\n"
        } else {
            ""
        };
        scene(&format!(
            r#"
[camera]
eye = [{}, 0.0, {}]
look_at = [0.0, 0.0, -0.5]
fov = 4.0
[render]
max_level = 6
ambient = [1.0, 1.0, 1.0]
background = [0.0, 0.0, 0.0]
[material.clear]
type = "glass"
ior = {n}
[material.white]
type = "diffuse"
color = [1.0, 1.0, 1.0]
[material.black]
type = "diffuse"
color = [0.0, 0.0, 0.0]
[[object]]
type = "quad"
material = "white"
vertices = [[-8.0, -8.0, -0.5], [0.0, -8.0, -0.5], [0.0, 8.0, -0.5], [-8.0, 8.0, -0.5]]
[[object]]
type = "quad"
material = "black"
vertices = [[0.0, -8.0, -0.5], [8.0, -8.0, -0.5], [8.0, 8.0, -0.5], [0.0, 8.0, -0.5]]
{slab}"#,
            eye.x, eye.z
        ))
    };
    let (w, h) = (200usize, 100usize);
    let shift = t * theta.sin() * (1.0 - theta.cos() / (n * n - theta.sin().powi(2)).sqrt());
    // Pixel size perpendicular to the central ray at the edge's distance.
    let pixel = 2.0 * dist * (2f64.to_radians()).tan() / h as f64;
    with_gpu(|gpu| {
        let mut cols = Vec::new();
        for with_slab in [false, true] {
            let s = make(with_slab);
            let mut r = Renderer::new(gpu, &s, Effects::of(&s, 6)).unwrap();
            for mode in [Mode::Reference, Mode::Exact] {
                let img = r.render(mode, w as u32, h as u32, &RenderOptions::default()).unwrap();
                cols.push((with_slab, mode, edge_column(&img.pixels.colors, w, h)));
            }
        }
        let plain = cols[0].2;
        assert!((cols[1].2 - plain).abs() < 0.01, "exact without glass: {cols:?}");
        for &(_, mode, c) in &cols[2..] {
            let moved = (c - plain).abs();
            let want = shift / pixel;
            eprintln!("{mode:?}: edge moved {moved:.2} px, formula {want:.2} px");
            assert!(
                (moved - want).abs() < 1.0,
                "{mode:?}: the edge moved {moved:.2} px, the formula says {want:.2}"
            );
        }
    });
}

/// The periscope: the middle pixel of the lower prism sees the board behind the wall, through 4
/// refractions and 2 total internal reflections (so its path in the CPU twin holds the board and
/// its colour is the board's, filtered by the four crossings), not the wall right behind the prism.
#[test]
fn the_periscope_turns_the_view_twice_by_total_internal_reflection() {
    let s = beamseg::scene::load_scene(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/periscope.toml").as_path(),
    )
    .unwrap();
    let view = s.camera.view(1.0);
    let r = trace_pixel(&s, &view, glam::DVec2::new(0.0, 0.0), s.settings.max_level);
    let name = |f: u32| {
        let o = s.faces[f as usize].object;
        s.objects[o].name.clone()
    };
    let names: Vec<String> =
        r.path.iter().filter(|&&f| (f as usize) < s.faces.len()).map(|&f| name(f)).collect();
    let first_diffuse = names.iter().find(|n| !n.ends_with("prism")).expect("a diffuse face");
    assert!(first_diffuse.starts_with("board"), "the periscope shows {first_diffuse}, path {names:?}");
    assert!(r.glass_hits >= 6, "{} glass hits", r.glass_hits);
    assert!(!names.iter().any(|n| n == "wall"), "the view through the periscope meets the wall: {names:?}");
}

fn glass_cube_on_mirror(level: u32, coplanar: bool) -> Scene {
    // With `coplanar`, the cube's bottom lies in the mirror floor's plane (a glass face coplanar
    // with a mirror, touching it).
    let bottom = if coplanar { 0.0 } else { 0.3 };
    scene(&format!(
        r#"
[camera]
eye = [3.5, 2.6, 4.2]
look_at = [0.0, 0.6, 0.0]
fov = 45.0
[render]
max_level = {level}
ambient = [0.15, 0.15, 0.15]
background = [0.2, 0.3, 0.5]
[[light]]
position = [3.0, 6.0, 2.0]
intensity = [60.0, 60.0, 60.0]
shadows = true
[material.glass]
type = "glass"
ior = 1.5
tint = [0.9, 1.0, 0.95]
[material.silver]
type = "mirror"
ks = 0.85
[material.red]
type = "diffuse"
color = [0.8, 0.2, 0.15]
[material.grey]
type = "diffuse"
color = [0.6, 0.6, 0.6]
[[object]]
type = "box"
name = "glass-cube"
material = "glass"
min = [-0.6, {bottom}, -0.6]
max = [0.6, {top}, 0.6]
[[object]]
type = "quad"
name = "mirror-floor"
material = "silver"
vertices = [[-3.0, 0.0, -3.0], [-3.0, 0.0, 3.0], [3.0, 0.0, 3.0], [3.0, 0.0, -3.0]]
[[object]]
type = "box"
name = "red-block"
material = "red"
min = [-2.0, 0.0, -2.5]
max = [-0.8, 1.6, -1.7]
[[object]]
type = "box"
name = "back-wall"
material = "grey"
min = [-3.0, 0.0, -3.2]
max = [3.0, 2.5, -3.0]
"#,
        top = bottom + 1.2
    ))
}

/// `exact` (both routes) equals the reference within 1/255 on at least 99.9% of pixels
/// on a glass cube over a mirror floor, with shadows, at levels 1 to 8, and with the cube's bottom
/// coplanar with the mirror: glass regions are traced per pixel with the reference's own code.
#[test]
fn exact_equals_the_reference_on_glass_over_a_mirror() {
    const W: u32 = 96;
    with_gpu(|gpu| {
        for coplanar in [false, true] {
            for level in 1..=8 {
                let s = glass_cube_on_mirror(level, coplanar);
                let mut r = Renderer::new(gpu, &s, Effects::of(&s, level)).unwrap();
                let reference = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
                let b = to_srgb8(&reference.pixels.colors);
                for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
                    let mode = Mode::Exact;
                    let opts = RenderOptions { exact_route: route, ..RenderOptions::default() };
                    let img = r.render(mode, W, W, &opts).unwrap();
                    let a = to_srgb8(&img.pixels.colors);
                    let n = (W * W) as usize;
                    let off =
                        (0..n).filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1)).count();
                    let glass = img.stats.rays.glass_pixels;
                    assert!(level == 1 || glass > 0, "level {level}: no pixel met glass");
                    assert_eq!(glass, reference.stats.rays.glass_pixels, "level {level}: glass pixels");
                    assert_eq!(img.stats.glass_share, glass as f64 / n as f64);
                    if level > 1 {
                        assert!(img.stats.rays.refraction > 0, "level {level}: no refracted ray counted");
                    }
                    assert!(
                        off * 1000 <= n,
                        "coplanar {coplanar}, level {level}, {mode:?} {route:?}: {off} of {n} pixels differ by more than 1/255"
                    );
                }
            }
        }
    });
}

/// The GPU reference (f32, BVH, two-sided glass faces) against the f64 CPU twin (brute force) on
/// the glass scenes: path hashes equal on at least 99.9% of the pixels.
#[test]
fn the_gpu_reference_follows_the_cpu_twin_through_glass() {
    const W: u32 = 64;
    with_gpu(|gpu| {
        let mut scenes: Vec<(String, Scene)> =
            shipped_scenes().into_iter().filter(|(_, s)| s.glass_count() > 0).collect();
        assert!(scenes.len() >= 2, "the glass scenes are not shipped");
        scenes.push(("glass cube, level 6".into(), glass_cube_on_mirror(6, false)));
        for (name, s) in scenes {
            let level = s.settings.max_level;
            let mut r = Renderer::new(gpu, &s, Effects::of(&s, level)).unwrap();
            let g = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
            let c = trace_image(&s, W, W, level);
            let n = (W * W) as usize;
            let off = (0..n).filter(|&i| g.pixels.ids[i] != path_hash(&c.pixels[i].path)).count();
            let refracted: u32 = c.pixels.iter().map(|p| p.refraction_rays).sum();
            eprintln!("{name}: {off} of {n} paths differ, {refracted} refracted rays");
            assert!(refracted > 0, "{name}: nothing refracted");
            assert!(off * 1000 <= n, "{name}: {off} of {n} ray trees differ from the CPU twin");
        }
    });
}

/// Refraction runs only where glass can be seen: on in the glass scenes, off in every other
/// shipped scene; and a glass scene runs the level asked for.
#[test]
fn refraction_runs_only_where_glass_is_seen() {
    for (name, s) in shipped_scenes() {
        let e = Effects::of(&s, s.settings.max_level);
        assert_eq!(e.refraction, s.glass_count() > 0, "{name}: {:?}", e.reasons);
        if e.refraction {
            assert_eq!(e.level, s.settings.max_level, "{name}");
        }
    }
}

/// A unit cube as OBJ text, all faces with material `mat`.
fn cube_obj(mat: &str) -> String {
    let mut s = format!("mtllib m.mtl\nusemtl {mat}\n");
    for z in [0, 1] {
        for y in [0, 1] {
            for x in [0, 1] {
                s += &format!("v {x} {y} {z}\n");
            }
        }
    }
    // Outward, counter-clockwise: -z, +z, -y, +y, -x, +x (vertex k = x + 2y + 4z, 1-based).
    s += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    s
}

fn mesh_scene(dir: &Path, mtl: &str) -> Result<Scene, beamseg::scene::SceneError> {
    std::fs::write(dir.join("cube.obj"), cube_obj("clear")).unwrap();
    std::fs::write(dir.join("m.mtl"), mtl).unwrap();
    let toml = r#"
[camera]
eye = [3.0, 2.0, 4.0]
look_at = [0.5, 0.5, 0.5]
fov = 40.0
[material.white]
type = "diffuse"
[[object]]
type = "mesh"
name = "cube"
file = "cube.obj"
material = "white"
obj_materials = true
"#;
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    beamseg::scene::load_scene(&dir.join("s.toml"))
}

/// MTL `illum` 4, 6 or 7 with `Ni` reads as glass of that index, tinted by `Tf`; `illum` 7
/// without `Ni` stays a mirror, and an `Ni` of 1 or less is refused, naming the material.
#[test]
fn mtl_transparent_models_with_ni_read_as_glass() {
    let dir = tempfile::tempdir().unwrap();
    for illum in [4, 6, 7] {
        let s = mesh_scene(
            dir.path(),
            &format!("newmtl clear\nKs 1 1 1\nNi 1.6\nTf 0.9 0.8 0.7\nillum {illum}\n"),
        )
        .unwrap_or_else(|e| panic!("illum {illum}: {e}"));
        let g = s
            .material_of(0)
            .glass
            .unwrap_or_else(|| panic!("illum {illum}: not glass: {:?}", s.material_of(0)));
        assert!((g.ior - 1.6).abs() < 1e-6 && (g.tint - DVec3::new(0.9, 0.8, 0.7)).length() < 1e-6, "{g:?}");
    }
    let s = mesh_scene(dir.path(), "newmtl clear\nKs 1 1 1\nillum 7\n").unwrap();
    assert!(s.material_of(0).is_mirror() && !s.material_of(0).is_glass(), "{:?}", s.material_of(0));
    let e = mesh_scene(dir.path(), "newmtl clear\nNi 0.9\nillum 4\n").expect_err("Ni 0.9 accepted");
    assert!(e.to_string().contains("clear") && e.to_string().contains("Ni"), "{e}");
}

/// `export --format mitsuba` writes glass as a `dielectric` with its `int_ior` and tint, and
/// `export --format json` carries ior and transmittance through a round trip.
#[test]
fn exports_carry_glass() {
    let s = glass_cube_on_mirror(4, false);
    let effects = Effects::of(&s, 4);
    let (xml, _) = beamseg::scene::mitsuba::to_mitsuba(&s, &effects, 64, 48, "g.xml");
    assert!(
        xml.contains("<bsdf type=\"dielectric\">") && xml.contains("name=\"int_ior\" value=\"1.5\""),
        "no dielectric of ior 1.5 in:\n{xml}"
    );
    let json = beamseg::scene::json::to_json(&s, &effects);
    let (back, level) = beamseg::scene::json::from_json(&json).unwrap();
    assert_eq!(level, 4);
    assert_eq!(back.materials, s.materials, "materials changed in the JSON round trip");
    assert!(json.contains("\"refraction\":true"), "the effects lose refraction");
}

/// The reflected branch of glass is segmented like a mirror's: on glass-prism, the prism's
/// regions have children (the beam reflected off the glass), the leaves below them go through
/// the glass face and are traced per pixel for their refracted rays, and the stats count them.
#[test]
fn the_reflected_branch_of_glass_is_a_segmented_beam() {
    use beamseg::segment::{segment, SegmentParams};
    let s = crate::common::shipped_scene("glass-prism");
    let tree = segment(&s, &SegmentParams::new(4.0 / 3.0, 3));
    let glass: Vec<usize> = (0..tree.regions.len())
        .filter(|&r| tree.regions[r].face.is_some_and(|f| s.material_of(f).is_glass()))
        .collect();
    assert!(!glass.is_empty(), "no glass region");
    assert!(
        glass.iter().all(|&r| !tree.regions[r].children.is_empty()),
        "a glass region below level 3 has no beam"
    );
    let below = tree.leaves.iter().filter(|&&l| tree.regions[l].through_glass).count();
    assert!(below >= 2, "{below} leaves below glass");
    assert!(tree.leaves.iter().all(|&l| !tree.regions[l].through_glass || tree.regions[l].is_per_pixel()));
    assert_eq!(
        tree.stats.glass_regions,
        glass.len(),
        "stats count {} glass regions",
        tree.stats.glass_regions
    );
}

/// Two glass blocks facing each other before a bright wall: the eye sees block A, whose
/// reflection shows block B, whose reflection (ior 1.3: weight R² ≈ 0.0003, below the cut) shows the
/// wall. Claim: `exact` (which follows the known reflected path and traces the refracted rays)
/// gives the reference's linear colours to 1e-6 on at least 99.9% of the pixels, so it drops the
/// reflected path where the reference does, though the cut changes an 8-bit value rarely; and
/// the segmentation does reach the second block's face below the first's.
#[test]
fn exact_below_glass_is_the_reference_to_the_last_bits() {
    let s = scene(
        r#"
[camera]
eye = [0.0, 1.0, 6.0]
look_at = [0.0, 1.0, 0.0]
fov = 40.0
[render]
max_level = 5
ambient = [0.05, 0.05, 0.05]
background = [0.0, 0.0, 0.0]
[[light]]
position = [0.0, 5.0, 5.0]
intensity = [40.0, 40.0, 40.0]
[material.glass]
type = "glass"
ior = 1.3
[material.white]
type = "diffuse"
color = [1.0, 1.0, 1.0]
[[object]]
type = "box"
name = "block-a"
material = "glass"
min = [-1.5, 0.0, -0.5]
max = [1.5, 2.0, 0.5]
rotate = [0.0, 30.0, 0.0]
[[object]]
type = "box"
name = "block-b"
material = "glass"
min = [-1.0, 0.0, -0.5]
max = [1.0, 2.0, 0.5]
rotate = [0.0, -20.0, 0.0]
translate = [3.5, 0.0, 2.5]
[[object]]
type = "box"
name = "wall"
material = "white"
min = [-8.0, -1.0, -6.0]
max = [8.0, 6.0, -5.5]
[[object]]
type = "box"
name = "side-wall"
material = "white"
min = [-6.5, -1.0, -5.5]
max = [-6.0, 6.0, 8.0]
"#,
    );
    let tree = beamseg::segment::segment(&s, &beamseg::segment::SegmentParams::new(1.0, 5));
    let glass_faces = |r: &beamseg::segment::Region| {
        r.path.iter().filter(|&&f| (f as usize) < s.faces.len() && s.material_of(f).is_glass()).count()
    };
    assert!(
        tree.leaves.iter().any(|&l| glass_faces(&tree.regions[l]) >= 2),
        "no leaf path reflects off both blocks"
    );
    const W: u32 = 96;
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &s, Effects::of(&s, 5)).unwrap();
        let reference = r.render(Mode::Reference, W, W, &RenderOptions::default()).unwrap();
        for route in [ExactRoute::ClosedForm, ExactRoute::PerPixel] {
            let opts = RenderOptions { exact_route: route, ..RenderOptions::default() };
            let exact = r.render(Mode::Exact, W, W, &opts).unwrap();
            let n = (W * W) as usize;
            let off = (0..n)
                .filter(|&i| {
                    (0..3).any(|k| (exact.pixels.colors[i][k] - reference.pixels.colors[i][k]).abs() > 1e-6)
                })
                .count();
            eprintln!("{route:?}: off {off}");
            assert!(
                off * 1000 <= n,
                "{route:?}: {off} of {n} pixels differ from the reference by more than 1e-6"
            );
        }
    });
}

/// One glass face on a solid of another material is no glass solid (a ray entering it would
/// meet the other faces from behind): refused, naming the object and an open edge of its glass.
#[test]
fn a_glass_face_on_a_diffuse_box_is_refused() {
    let e = parse_scene(
        r#"
[camera]
eye = [4.0, 3.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 45.0
[material.glass]
type = "glass"
[material.white]
type = "diffuse"
[[object]]
type = "box"
name = "half-glass"
material = "white"
min = [-1.0, 0.0, -1.0]
max = [1.0, 2.0, 1.0]
face_materials = { "+x" = "glass" }
"#,
        Path::new("half-glass.toml"),
    )
    .expect_err("a box with one glass face was accepted");
    assert!(e.is(beamseg::scene::SceneErrorKind::Glass) && e.to_string().contains("half-glass"), "{e}");
}
