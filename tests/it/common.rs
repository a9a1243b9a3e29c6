//! Shared helpers of the segmentation tests: the scenes to run on and the two central checks,
//! exactly-once coverage and path agreement with the reference tracer.

#![allow(dead_code)]

use beamseg::cpu::trace_reference::trace_pixel;
use beamseg::geometry::pixel_centre_f32;
use beamseg::scene::{load_scene, pixel_ndc, FaceId, Scene};
use beamseg::segment::{testing, RegionTree};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// The shipped scene files (`scenes/*.toml`), sorted by name; panics if the folder is missing or
/// holds none, or if one fails to load, so that no test silently runs on nothing.
pub fn shipped_scenes() -> Vec<(String, Scene)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read the shipped scenes in {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    assert!(!paths.is_empty(), "no scene files in {}", dir.display());
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            let scene = load_scene(&p).unwrap_or_else(|e| panic!("scene {} does not load: {e}", p.display()));
            (name, scene)
        })
        .collect()
}

/// The shipped scene `scenes/NAME.toml`; panics if it is not there.
pub fn shipped_scene(name: &str) -> Scene {
    shipped_scenes()
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("scenes/{name}.toml is not shipped"))
        .1
}

/// Shipped scenes plus the programmatic ones of `segment::testing`.
pub fn all_scenes() -> Vec<(String, Scene)> {
    let mut v = shipped_scenes();
    v.push(("prog-cube-mirror".into(), testing::cube_mirror()));
    v.push(("prog-two-mirrors".into(), testing::two_mirrors()));
    v.push(("prog-boxes-12".into(), testing::boxes_scene(12, 12, 3)));
    v.push(("prog-mirror-room".into(), testing::mirror_room()));
    v
}

/// Exactly-once coverage: every pixel centre of a `w` x `h` grid and `n_random` uniform points
/// of the screen lie in exactly one leaf piece by brute force over every piece's constraint list
/// (no bounding-box shortcut), the BSP walk finds that same piece, and the point lies within the
/// piece's box widened by the GPU tables' margin. Returns a description of the first failure.
pub fn check_coverage(tree: &RegionTree, w: u32, h: u32, n_random: usize, seed: u64) -> Result<(), String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let grid = (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).map(|(i, j)| pixel_centre_f32(i, j, w, h));
    let random: Vec<(f32, f32)> =
        (0..n_random).map(|_| (rng.random_range(-1.0f32..=1.0), rng.random_range(-1.0f32..=1.0))).collect();
    for (k, (x, y)) in grid.chain(random).enumerate() {
        let mut found = None;
        for p in 0..tree.pieces.len() {
            if tree.piece_contains(p, x, y) {
                if let Some(q) = found {
                    return Err(format!("point #{k} ({x}, {y}) is in pieces {q} and {p}"));
                }
                found = Some(p);
            }
        }
        let Some(p) = found else {
            return Err(format!("point #{k} ({x}, {y}) is in no piece"));
        };
        let (lo, hi) = tree.pieces[p].bbox;
        let m = beamseg::segment::window::BBOX_MARGIN;
        let (xd, yd) = (x as f64, y as f64);
        if xd < lo.x - m || xd > hi.x + m || yd < lo.y - m || yd > hi.y + m {
            return Err(format!(
                "point #{k} ({x}, {y}) of piece {p} lies outside its box {lo} {hi} by more than the margin"
            ));
        }
        let c = tree.classify(x, y);
        if c != p {
            return Err(format!("point #{k} ({x}, {y}): brute force says piece {p}, the BSP walk says {c}"));
        }
    }
    Ok(())
}

/// Outcome of comparing the segmentation with the reference tracer on a pixel grid.
#[derive(Debug, Default)]
pub struct Agreement {
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels whose leaf path differs from the traced path.
    pub disagree: usize,
    /// Disagreeing pixels that are not within one pixel of a region boundary.
    pub far_from_boundary: Vec<(u32, u32, Vec<FaceId>, Vec<FaceId>)>,
}

impl Agreement {
    /// Fraction of agreeing pixels.
    pub fn rate(&self) -> f64 {
        1.0 - self.disagree as f64 / self.pixels.max(1) as f64
    }
}

/// Paths traced at `max_trace` levels for every pixel of a `w` x `h` image (row-major); a path
/// at a lower max level is the prefix of this one (the tracer stops at the same hits).
pub fn traced_paths(scene: &Scene, aspect: f64, w: u32, h: u32, max_trace: u32) -> Vec<Vec<FaceId>> {
    let view = scene.camera.view(aspect);
    let rows: Vec<u32> = (0..h).collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = rows.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let hs: Vec<_> = rows
            .chunks(chunk)
            .map(|js| {
                let view = &view;
                s.spawn(move || {
                    let mut out = Vec::new();
                    for &j in js {
                        for i in 0..w {
                            out.push(trace_pixel(scene, view, pixel_ndc(i, j, w, h), max_trace).path);
                        }
                    }
                    out
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    })
}

/// The index in its path of the first glass face of a leaf that is `through_glass`: where its
/// ancestors first turn `through_glass`, their parent is that face's region.
fn first_glass_level(tree: &RegionTree, leaf: usize) -> usize {
    let mut r = leaf;
    while let Some(p) = tree.regions[r].parent {
        if !tree.regions[p].through_glass {
            return tree.regions[p].path.len() - 1;
        }
        r = p;
    }
    0
}

/// Compares leaf paths at pixel centres with `traced` (from [`traced_paths`], truncated to the
/// tree's max level). A disagreeing pixel is near a boundary if a pixel of its 3x3 neighbourhood
/// is in another leaf region, or its centre is within 1.5 pixels of one of its piece's lines.
pub fn check_paths(tree: &RegionTree, traced: &[Vec<FaceId>], w: u32, h: u32) -> Agreement {
    let level = tree.params.max_level as usize;
    let leaf: Vec<usize> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let (x, y) = pixel_centre_f32(i, j, w, h);
            tree.leaf_at(x, y)
        })
        .collect();
    let pix = 2.0 / w.min(h) as f32;
    let mut a = Agreement { pixels: leaf.len(), ..Default::default() };
    for j in 0..h {
        for i in 0..w {
            let k = (j * w + i) as usize;
            let t = &traced[k];
            let want = &t[..t.len().min(level)];
            let got = tree.path(leaf[k]);
            // A traced leaf knows its mirrors only: the ray must take them, then anything.
            let traced_prefix = tree.regions[leaf[k]].is_traced()
                && want.len() >= got.len()
                && want[..got.len() - 1] == got[..got.len() - 1];
            // Through glass, the reference traces the known (reflected) path first and the
            // refracted rays after it; it ends the reflected path early where its weight falls
            // below the cut. So the ray must follow the path at least past its first glass face.
            let glass_prefix = tree.regions[leaf[k]].through_glass && {
                let first_glass = first_glass_level(tree, leaf[k]);
                let common = want.iter().zip(got).take_while(|(a, b)| a == b).count();
                want.starts_with(got) || common > first_glass
            };
            if got == want || traced_prefix || glass_prefix {
                continue;
            }
            a.disagree += 1;
            let mut near = false;
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (ii, jj) = (i as i64 + di, j as i64 + dj);
                    if ii >= 0
                        && jj >= 0
                        && ii < w as i64
                        && jj < h as i64
                        && leaf[(jj * w as i64 + ii) as usize] != leaf[k]
                    {
                        near = true;
                    }
                }
            }
            if !near {
                let (x, y) = pixel_centre_f32(i, j, w, h);
                let p = tree.classify(x, y);
                near = tree.pieces[p].constraints.iter().any(|&(l, _)| {
                    let l = &tree.lines[l as usize];
                    (l.a * x + l.b * y + l.c).abs() <= 1.5 * pix
                });
            }
            if !near {
                a.far_from_boundary.push((i, j, got.to_vec(), want.to_vec()));
            }
        }
    }
    a
}

/// `scene` scaled by `s` about the origin and then moved by `t` (faces, planes, camera, lights).
pub fn transformed(scene: &Scene, s: f64, t: glam::DVec3) -> Scene {
    let mut out = scene.clone();
    let m = |p: glam::DVec3| p * s + t;
    out.camera.eye = m(out.camera.eye);
    out.camera.look_at = m(out.camera.look_at);
    for l in &mut out.lights {
        l.position = m(l.position);
    }
    for f in &mut out.faces {
        for v in &mut f.vertices {
            *v = m(*v);
        }
        f.plane.d = f.plane.normal.dot(f.vertices[0]);
    }
    out
}

/// A floor with a mirror post on it, seen from above, a low slab on the floor in view, and a box
/// (`caster`) off the screen's left edge between a low shadow-casting light and the floor, whose
/// shadow falls across the middle of the view: moving the caster moves only a shadow, moving the
/// slab cuts the floor's pieces anew.
pub const OFF_SCREEN_CASTER: &str = r#"
[camera]
eye = [0.0, 8.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0

[render]
max_level = 2

[[light]]
position = [-20.0, 6.0, 0.0]
intensity = [400.0, 400.0, 400.0]
shadows = true

[material.grey]
type = "diffuse"
color = [0.6, 0.6, 0.6]

[material.chrome]
type = "mirror"
ks = 0.8

[[object]]
type = "box"
name = "floor"
material = "grey"
min = [-20.0, -0.5, -20.0]
max = [20.0, 0.0, 20.0]

[[object]]
type = "box"
name = "post"
material = "chrome"
min = [1.0, 0.0, -0.5]
max = [1.5, 2.0, 0.5]

[[object]]
type = "box"
name = "caster"
material = "grey"
min = [-9.5, 1.0, -1.35]
max = [-9.0, 3.0, -0.15]

[[object]]
type = "box"
name = "slab"
material = "grey"
min = [2.0, 0.0, 1.5]
max = [2.4, 0.1, 2.0]
"#;

/// `scene` with the faces of the object named `name` moved by `t`.
pub fn moved(scene: &Scene, name: &str, t: glam::DVec3) -> Scene {
    let mut out = scene.clone();
    let o = scene.objects.iter().find(|o| o.name == name).unwrap_or_else(|| panic!("no object {name}"));
    for f in &mut out.faces[o.first_face..o.first_face + o.face_count] {
        f.vertices.iter_mut().for_each(|v| *v += t);
        f.plane.d += f.plane.normal.dot(t);
    }
    out
}

/// Structural invariants of a region tree; returns the first violation.
pub fn check_invariants(scene: &Scene, tree: &RegionTree) -> Result<(), String> {
    use beamseg::segment::Unfold;
    let eye = scene.camera.eye;
    let max_level = tree.params.max_level;
    let mut last_level = 1;
    let mut misplaced: Vec<String> = Vec::new();
    for (r, reg) in tree.regions.iter().enumerate() {
        if reg.level < last_level {
            return Err(format!("region {r} at level {} comes after level {last_level}", reg.level));
        }
        last_level = reg.level;
        if reg.path.len() != reg.level as usize {
            return Err(format!("region {r}: path {:?} at level {}", reg.path, reg.level));
        }
        let term = *reg.path.last().unwrap();
        let want_term = if reg.is_traced() {
            beamseg::path::TRACED
        } else {
            reg.face.unwrap_or(beamseg::path::BACKGROUND)
        };
        if reg.is_traced() && reg.face.is_some() {
            return Err(format!("region {r}: traced, but with face {:?}", reg.face));
        }
        if want_term != term {
            return Err(format!("region {r}: face {:?} but path ends in {term}", reg.face));
        }
        let glass_before = reg.path[..reg.path.len() - 1].iter().any(|&f| scene.material_of(f).is_glass());
        if reg.through_glass != glass_before {
            return Err(format!("region {r}: through_glass {} for path {:?}", reg.through_glass, reg.path));
        }
        let mut t = Unfold::IDENTITY;
        for &m in &reg.path[..reg.path.len() - 1] {
            if !scene.material_of(m).is_mirror() && !scene.material_of(m).is_glass() {
                return Err(format!("region {r}: path {:?} passes through non-mirror {m}", reg.path));
            }
            t = t.compose(&Unfold::reflection(&scene.faces[m as usize].plane));
        }
        let ext = scene.extent();
        if (t.inverse().apply(eye) - reg.virtual_eye).length() > 1e-9 * ext.max(eye.length()) {
            return Err(format!(
                "region {r}: virtual eye {} but T⁻¹(eye) = {}",
                reg.virtual_eye,
                t.inverse().apply(eye)
            ));
        }
        if (reg.unfold.apply(glam::DVec3::ONE) - t.apply(glam::DVec3::ONE)).length() > 1e-9 * ext.max(1.0) {
            return Err(format!("region {r}: unfold is not the product of the path's reflections"));
        }
        // Mirrors and glass reflect a beam (glass also refracts, traced per pixel).
        let recurses =
            reg.face.is_some_and(|f| scene.material_of(f).is_mirror() || scene.material_of(f).is_glass())
                && reg.level < max_level;
        if recurses == reg.children.is_empty() {
            return Err(format!(
                "region {r} (face {:?}, level {}): {} children",
                reg.face,
                reg.level,
                reg.children.len()
            ));
        }
        for &c in &reg.children {
            if tree.regions[c].parent != Some(r) || tree.regions[c].level != reg.level + 1 {
                return Err(format!("region {r}: child {c} does not point back"));
            }
        }
        if reg.children.is_empty() == reg.pieces.is_empty() {
            return Err(format!(
                "region {r}: leaf {} with {} pieces",
                reg.children.is_empty(),
                reg.pieces.len()
            ));
        }
        if reg.area.is_nan() || reg.area <= 0.0 || !reg.interior.is_finite() {
            return Err(format!("region {r}: area {} interior {}", reg.area, reg.interior));
        }
        if reg.is_leaf() {
            let (x, y) = (reg.interior.x as f32, reg.interior.y as f32);
            let p = tree.classify(x, y);
            if tree.leaf_of_piece(p) != r {
                // Only the regions the segmentation itself reported unconfirmed may fail this.
                misplaced.push(format!(
                    "region {r}: interior {} classifies into region {}",
                    reg.interior,
                    tree.leaf_of_piece(p)
                ));
                if misplaced.len() > tree.stats.unconfirmed_interiors {
                    return Err(format!(
                        "{} leaf interiors lie outside their regions, but only {} were reported unconfirmed: {}",
                        misplaced.len(),
                        tree.stats.unconfirmed_interiors,
                        misplaced.join("; ")
                    ));
                }
            }
            let sum: f64 = reg.pieces.iter().map(|&p| tree.pieces[p].area).sum();
            if (sum - reg.area).abs() > 1e-12 {
                return Err(format!("region {r}: area {} but pieces sum to {sum}", reg.area));
            }
        }
    }
    for (p, piece) in tree.pieces.iter().enumerate() {
        if !tree.regions[piece.region].pieces.contains(&p) {
            return Err(format!("piece {p} is not listed by its region {}", piece.region));
        }
        if piece.polygon.iter().any(|v| !v.is_finite()) {
            return Err(format!("piece {p} has a non-finite vertex"));
        }
    }
    if tree.lines.iter().any(|l| !(l.a.is_finite() && l.b.is_finite() && l.c.is_finite())) {
        return Err("a cut line is not finite".into());
    }
    let s = &tree.stats;
    if s.regions_per_level.iter().sum::<usize>() != tree.regions.len()
        || s.leaves != tree.leaves.len()
        || s.leaf_pieces != tree.pieces.len()
        || s.lines != tree.lines.len()
    {
        return Err(format!("stats disagree with the tree: {s:?}"));
    }
    if !(s.refused_split_area >= 0.0 && s.refused_split_area.is_finite()) {
        return Err(format!("refused area {}", s.refused_split_area));
    }
    Ok(())
}

/// Runs the `beamseg` binary with `args` in the repository root: its exit code and stderr.
pub fn beamseg(args: &[&str]) -> (i32, String) {
    // With the validation layer on, as every test runs the device: its messages reach stderr
    // through the binary's log, and any of them fails the test.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_beamseg"))
        .args(args)
        .env("BEAMSEG_VALIDATION", "1")
        .env("RUST_LOG", "warn,naga=error")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("] vulkan: "), "beamseg {args:?}: validation messages on stderr:\n{stderr}");
    (out.status.code().unwrap_or(-1), stderr)
}

/// One shadow ray the shading asks for along a pixel's path: at the path's `depth`-th face
/// `face`, from its hit `point`, towards light `light`.
pub struct ShadowQuery {
    pub depth: usize,
    pub face: u32,
    pub point: glam::DVec3,
    pub light: usize,
}

/// The shadow rays of the pixel at NDC `q` along `path` in `f64` (hits level by level from the
/// eye, reflected at each face): at every diffuse face, one per shadow-casting light in front of
/// it (a light behind the face gives a negative cosine, and no ray is asked).
pub fn shadow_queries(
    scene: &Scene,
    view: &beamseg::scene::View,
    path: &[u32],
    q: glam::DVec2,
) -> Vec<ShadowQuery> {
    let (mut o, mut d) = (view.eye, view.ray_dir(q).normalize());
    let mut out = Vec::new();
    for (depth, &f) in path.iter().take_while(|&&f| f != beamseg::path::BACKGROUND).enumerate() {
        let face = &scene.faces[f as usize];
        let t = (face.plane.d - face.plane.normal.dot(o)) / face.plane.normal.dot(d);
        let point = o + d * t;
        if scene.materials[face.material].kd > 0.0 {
            for (light, l) in scene.lights.iter().enumerate() {
                if l.shadows && face.plane.normal.dot(l.position - point) > 0.0 {
                    out.push(ShadowQuery { depth, face: f, point, light });
                }
            }
        }
        o = point;
        d = face.plane.reflect_dir(d);
    }
    out
}
