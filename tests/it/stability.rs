//! Numerical stability of the whole pipeline on the hard cases of issue #7: every case is a scene
//! (under `tests/scenes/`, or generated here), segmented and rendered at 256x256 on the validated
//! Vulkan device, and held to the same contract by [`check_case`]:
//!
//! * no panic, and no NaN or infinity anywhere: in the region tree (cut lines, piece polygons,
//!   areas, boxes, region interiors, unfolds), in the GPU tables packed from it, and in the flat,
//!   exact and reference images;
//! * exactly-once coverage: the span pass writes every pixel once (`check_coverage`), every ID is
//!   a valid leaf slot, and the GPU ID buffer equals the CPU classification (BSP walk) of every
//!   pixel centre and the `exact` pass's own ID buffer;
//! * `representative_mismatches == 0`: every leaf's representative ray follows the leaf's path;
//! * path agreement: the leaf path at a pixel equals the path the reference ray through that pixel
//!   took on at least 99.5% of the pixels, and every disagreement lies within one pixel of a region
//!   boundary (some pixel of its 3x3 neighbourhood has another leaf);
//! * `exact` equals `reference` within 1/255 (8-bit sRGB, every channel) on at least 99.5% of the
//!   pixels.
//!
//! Each test adds the claims specific to its case. Every check prints its numbers (run with
//! `--nocapture` to see them for passing cases too).

use crate::gpu_common;

use beamseg::cpu::trace_reference::trace_pixel;
use beamseg::geometry::pixel_centre_f32;
use beamseg::gpu::Gpu;
use beamseg::meshgen::{self, Shape};
use beamseg::path::{path_hash, BACKGROUND};
use beamseg::render::image::to_srgb8;
use beamseg::render::renderer::{ExactRoute, Mode, RenderOptions, Renderer};
use beamseg::render::segmented::{shade_leaves, GpuRegions};
use beamseg::render::GpuScene;
use beamseg::scene::{load_scene, parse_scene, Effects, FaceId, Scene};
use beamseg::segment::{tables, testing, RegionTree, SCREEN_AREA};
use glam::{DVec2, DVec3};
use gpu_common::with_gpu;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Image size of every case.
const W: u32 = 256;
/// Image size of every case.
const H: u32 = 256;
/// Least fraction of pixels whose leaf path must equal the reference ray's path.
const MIN_PATH_AGREEMENT: f64 = 0.995;
/// Least fraction of pixels where `exact` must be within 1/255 of `reference`.
const MIN_EXACT_MATCH: f64 = 0.995;

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

fn scene_path(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("scenes").join(file)
}

/// Loads `tests/scenes/FILE`.
fn load(file: &str) -> Scene {
    load_scene(&scene_path(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Face ids of the object called `name`.
fn faces_of(scene: &Scene, name: &str) -> Range<FaceId> {
    let o = scene
        .objects
        .iter()
        .find(|o| o.name == name)
        .unwrap_or_else(|| panic!("no object {name:?} in the scene"));
    o.first_face as FaceId..(o.first_face + o.face_count) as FaceId
}

/// The one face of object `name` whose plane has normal `n` (within 1e-9).
fn face_with_normal(scene: &Scene, name: &str, n: DVec3) -> FaceId {
    let found: Vec<FaceId> = faces_of(scene, name)
        .filter(|&f| (scene.faces[f as usize].plane.normal - n).length() < 1e-9)
        .collect();
    assert_eq!(found.len(), 1, "object {name:?}: faces with normal {n}: {found:?}");
    found[0]
}

/// `scene` scaled by `s` about the origin, then translated by `t`: vertices, planes (normal
/// kept, `d` recomputed from the first vertex), camera and lights. Light intensities are scaled
/// by `s²` so that the inverse-square falloff, and so the image, stays the same.
fn transformed(scene: &Scene, s: f64, t: DVec3) -> Scene {
    let f = |p: DVec3| p * s + t;
    let mut out = scene.clone();
    for face in &mut out.faces {
        for v in &mut face.vertices {
            *v = f(*v);
        }
        face.plane.d = face.plane.normal.dot(face.vertices[0]);
    }
    out.camera.eye = f(out.camera.eye);
    out.camera.look_at = f(out.camera.look_at);
    for l in &mut out.lights {
        l.position = f(l.position);
        l.intensity *= s * s;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The common contract
// ---------------------------------------------------------------------------------------------

/// What [`check_case`] measured, for the case-specific claims and the report.
struct Checked {
    /// The region tree of the segmented renders.
    tree: RegionTree,
    /// Level actually simulated.
    level_used: u32,
    /// Leaf slot per pixel (flat ID buffer).
    slots: Vec<u32>,
    /// Path hash of the leaf at each pixel.
    leaf_hashes: Vec<u32>,
    /// Path hash of the reference ray at each pixel.
    reference_hashes: Vec<u32>,
}

/// Whether pixel `p` of a `W` x `H` slot image has a neighbour (3x3) in another leaf.
fn near_boundary(slots: &[u32], p: usize) -> bool {
    let (i, j) = ((p % W as usize) as i64, (p / W as usize) as i64);
    for dj in -1..=1i64 {
        for di in -1..=1i64 {
            let (x, y) = (i + di, j + dj);
            if x >= 0
                && y >= 0
                && x < W as i64
                && y < H as i64
                && slots[(y * W as i64 + x) as usize] != slots[p]
            {
                return true;
            }
        }
    }
    false
}

fn finite2(v: DVec2) -> bool {
    v.is_finite()
}

/// Every number of the tree that could go wrong, checked finite; the first offender, if any.
fn tree_nan(tree: &RegionTree) -> Option<String> {
    for (i, l) in tree.lines.iter().enumerate() {
        if !(l.a.is_finite() && l.b.is_finite() && l.c.is_finite()) {
            return Some(format!("line {i}: {l:?}"));
        }
    }
    for (i, p) in tree.pieces.iter().enumerate() {
        if !(p.area.is_finite()
            && finite2(p.bbox.0)
            && finite2(p.bbox.1)
            && p.polygon.iter().all(|v| finite2(*v)))
        {
            return Some(format!("piece {i}: area {}, bbox {:?}, polygon {:?}", p.area, p.bbox, p.polygon));
        }
    }
    for (i, r) in tree.regions.iter().enumerate() {
        let unfold_ok = r.unfold.linear.is_finite() && r.unfold.translation.is_finite();
        if !(r.area.is_finite()
            && finite2(r.bbox.0)
            && finite2(r.bbox.1)
            && finite2(r.interior)
            && unfold_ok
            && r.virtual_eye.is_finite())
        {
            return Some(format!(
                "region {i} (path {:?}): area {}, bbox {:?}, interior {}, virtual eye {}",
                r.path, r.area, r.bbox, r.interior, r.virtual_eye
            ));
        }
    }
    let s = &tree.stats;
    if !(s.refused_split_area.is_finite() && s.total_ms.is_finite()) {
        return Some(format!("stats: refused area {}, total ms {}", s.refused_split_area, s.total_ms));
    }
    None
}

/// The GPU tables packed from the tree, checked finite.
fn tables_nan(t: &tables::GpuTables) -> Option<String> {
    if let Some((i, l)) =
        t.lines.iter().enumerate().find(|(_, l)| !(l.a.is_finite() && l.b.is_finite() && l.c.is_finite()))
    {
        return Some(format!("table line {i}: {l:?}"));
    }
    if let Some((i, p)) = t.pieces.iter().enumerate().find(|(_, p)| !p.bbox.iter().all(|v| v.is_finite())) {
        return Some(format!("table piece {i}: {p:?}"));
    }
    if let Some((i, l)) = t.leaves.iter().enumerate().find(|(_, l)| !l.interior.iter().all(|v| v.is_finite()))
    {
        return Some(format!("table leaf {i}: {l:?}"));
    }
    None
}

fn non_finite(colors: &[[f32; 4]]) -> usize {
    colors.iter().filter(|c| !c.iter().all(|v| v.is_finite())).count()
}

/// For each leaf whose representative ray (GPU, `f32`) took another path: the leaf's path, its
/// interior point, its area, and the path the `f64` CPU tracer takes through the same point.
fn explain_mismatches(gpu: &Gpu, scene: &Scene, tree: &RegionTree, effects: &Effects) -> Vec<String> {
    let gscene = GpuScene::upload(gpu, scene).expect("scene upload");
    let regions = GpuRegions::upload(gpu, tree).expect("regions upload");
    let aspect = f64::from(W) / f64::from(H);
    let shading = shade_leaves(gpu, &gscene, scene, &regions, aspect, effects).expect("shade leaves");
    let view = scene.camera.view(aspect);
    regions
        .tables
        .leaves
        .iter()
        .zip(&shading.traced_hashes)
        .filter(|(l, h)| l.path_hash != **h)
        .map(|(l, _)| {
            let r = &tree.regions[l.region as usize];
            let ip = DVec2::new(f64::from(l.interior[0]), f64::from(l.interior[1]));
            let cpu = trace_pixel(scene, &view, ip, effects.level).path;
            let piece_areas: Vec<String> = r.pieces.iter().map(|&p| format!("{:.2e}", tree.pieces[p].area)).collect();
            format!(
                "region {} path {:?} (area {:.3e}, pieces {piece_areas:?}, interior ({:.6}, {:.6})): f64 CPU ray there takes {:?}{}",
                l.region,
                r.path,
                r.area,
                ip.x,
                ip.y,
                cpu,
                if cpu == r.path { " (agrees: an f32 effect)" } else { " (disagrees too)" }
            )
        })
        .collect()
}

/// Segments and renders `scene` at 256x256 down to `level` (flat with the coverage check, exact
/// and reference) and asserts the common contract (module docs); returns what it measured. All
/// numbers are printed first, then every failed claim is reported together.
fn check_case(gpu: &Gpu, name: &str, scene: &Scene, level: u32) -> Checked {
    let start = Instant::now();
    let n = (W * H) as usize;
    let effects = Effects::of(scene, level);
    let level_used = effects.level;
    let mut r =
        Renderer::new(gpu, scene, effects.clone()).unwrap_or_else(|e| panic!("{name}: renderer: {e}"));
    let flat_opts =
        RenderOptions { check_coverage: true, aa: 4, allow_fallback: false, ..RenderOptions::default() };
    let flat = r.render(Mode::Flat, W, H, &flat_opts).unwrap_or_else(|e| panic!("{name}: flat: {e}"));
    let exact = r
        .render(Mode::Exact, W, H, &RenderOptions { allow_fallback: false, ..RenderOptions::default() })
        .unwrap_or_else(|e| panic!("{name}: exact: {e}"));
    // The closed-form route, which `auto` leaves to larger images.
    let closed_opts = RenderOptions {
        allow_fallback: false,
        exact_route: ExactRoute::ClosedForm,
        ..RenderOptions::default()
    };
    let closed = r
        .render(Mode::Exact, W, H, &closed_opts)
        .unwrap_or_else(|e| panic!("{name}: exact (closed form): {e}"));
    let reference = r
        .render(Mode::Reference, W, H, &RenderOptions::default())
        .unwrap_or_else(|e| panic!("{name}: reference: {e}"));
    let tree = r
        .tree(f64::from(W) / f64::from(H))
        .unwrap_or_else(|| panic!("{name}: no tree after a flat render"))
        .clone();
    drop(r);
    let ctx = format!("{name} (level {level_used} of {level})");
    let mut failures: Vec<String> = Vec::new();

    // No NaN or Inf anywhere.
    if let Some(bad) = tree_nan(&tree) {
        failures.push(format!("non-finite number in the region tree: {bad}"));
    }
    let packed = tables::pack(&tree);
    if let Some(bad) = tables_nan(&packed) {
        failures.push(format!("non-finite number in the GPU tables: {bad}"));
    }
    for (mode, img) in [
        ("flat", &flat.pixels.colors),
        ("exact", &exact.pixels.colors),
        ("reference", &reference.pixels.colors),
    ] {
        assert_eq!(img.len(), n, "{ctx}: {mode} image has {} pixels, want {n}", img.len());
        let bad = non_finite(img);
        if bad > 0 {
            failures.push(format!("{bad} of {n} {mode} pixels are NaN or infinite"));
        }
    }

    // Exactly-once coverage.
    let cov = flat
        .pixels
        .coverage
        .as_ref()
        .unwrap_or_else(|| panic!("{ctx}: flat render returned no coverage counts"));
    let unwritten = cov.iter().filter(|&&c| c == 0).count();
    let multiple = cov.iter().filter(|&&c| c > 1).count();
    if unwritten + multiple > 0 {
        failures.push(format!(
            "coverage is not exactly once: {unwritten} pixels never written, {multiple} written more than once (max {})",
            cov.iter().max().unwrap_or(&0)
        ));
    }
    let slots = flat.pixels.ids.clone();
    let leaves = packed.leaves.len();
    let invalid = slots.iter().filter(|&&s| s as usize >= leaves).count();
    assert_eq!(invalid, 0, "{ctx}: {invalid} pixels hold a leaf slot >= the {leaves} leaves");
    let mut classify_off = Vec::new();
    for j in 0..H {
        for i in 0..W {
            let (x, y) = pixel_centre_f32(i, j, W, H);
            let want = packed.pieces[tree.classify(x, y)].leaf;
            let got = slots[(j * W + i) as usize];
            if want != got {
                classify_off.push((i, j, want, got));
            }
        }
    }
    if !classify_off.is_empty() {
        failures.push(format!(
            "{} pixels' GPU leaf differs from the CPU classification, e.g. (i, j, cpu, gpu) {:?}",
            classify_off.len(),
            &classify_off[..classify_off.len().min(5)]
        ));
    }
    let exact_off = slots.iter().zip(&exact.pixels.ids).filter(|(a, b)| a != b).count();
    if exact_off > 0 {
        failures.push(format!("the exact pass's ID buffer differs from the flat one at {exact_off} pixels"));
    }

    // Representative rays.
    let mismatches = flat.stats.representative_mismatches.expect("flat traces the representative rays");
    if mismatches > 0 {
        let why = explain_mismatches(gpu, scene, &tree, &effects);
        failures.push(format!(
            "representative_mismatches = {mismatches} of {leaves} leaves (want 0):\n    {}",
            why.join("\n    ")
        ));
    }

    // Path agreement with the reference.
    let leaf_hashes: Vec<u32> = slots.iter().map(|&s| packed.leaves[s as usize].path_hash).collect();
    let reference_hashes = reference.pixels.ids.clone();
    let mut disagree = 0usize;
    let mut far = Vec::new();
    let view = scene.camera.view(f64::from(W) / f64::from(H));
    // A traced leaf knows only its mirrors: it agrees where the reference ray takes them (its
    // path comes from the CPU twin of the tracer, since the ID buffer holds hashes).
    let traced_agrees = |p: usize| {
        let leaf = &packed.leaves[slots[p] as usize];
        if leaf.face != beamseg::path::TRACED {
            return false;
        }
        let (i, j) = ((p % W as usize) as u32, (p / W as usize) as u32);
        let path = trace_pixel(scene, &view, beamseg::scene::pixel_ndc(i, j, W, H), level_used).path;
        let mirrors = &tree.regions[leaf.region as usize].path;
        let k = mirrors.len() - 1;
        path.len() > k && path[..k] == mirrors[..k]
    };
    for p in 0..n {
        if leaf_hashes[p] != reference_hashes[p] && !traced_agrees(p) {
            disagree += 1;
            if !near_boundary(&slots, p) {
                far.push(p);
            }
        }
    }
    let path_agreement = 1.0 - disagree as f64 / n as f64;
    if path_agreement < MIN_PATH_AGREEMENT || !far.is_empty() {
        let far_desc: Vec<String> = far
            .iter()
            .take(5)
            .map(|&p| {
                let region = packed.leaves[slots[p] as usize].region as usize;
                format!(
                    "pixel ({}, {}) leaf path {:?}",
                    p % W as usize,
                    p / W as usize,
                    tree.regions[region].path
                )
            })
            .collect();
        failures.push(format!(
            "path agreement with the reference {:.4}% (want >= {:.1}%): {disagree} pixels off, {} of them farther \
             than one pixel from a region boundary, e.g. {far_desc:?}",
            100.0 * path_agreement,
            100.0 * MIN_PATH_AGREEMENT,
            far.len()
        ));
    }

    // The closed-form route against reference, and its ids against the per-pixel route's.
    {
        let (a, b) = (to_srgb8(&closed.pixels.colors), to_srgb8(&reference.pixels.colors));
        let off = (0..n).filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1)).count();
        let matched = 1.0 - off as f64 / n as f64;
        if matched < MIN_EXACT_MATCH || non_finite(&closed.pixels.colors) > 0 {
            failures.push(format!(
                "exact in closed form is within 1/255 of reference on only {:.4}% of pixels (want >= {:.1}%), {} NaN",
                100.0 * matched,
                100.0 * MIN_EXACT_MATCH,
                non_finite(&closed.pixels.colors)
            ));
        }
        if closed.pixels.ids != exact.pixels.ids {
            failures.push("the closed-form and per-pixel routes of exact give different leaf ids".into());
        }
    }

    // Exact against reference, 8-bit sRGB.
    let (a, b) = (to_srgb8(&exact.pixels.colors), to_srgb8(&reference.pixels.colors));
    let color_off: Vec<usize> =
        (0..n).filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1)).collect();
    let exact_match = 1.0 - color_off.len() as f64 / n as f64;
    if exact_match < MIN_EXACT_MATCH {
        let color_desc: Vec<String> = color_off
            .iter()
            .take(5)
            .map(|&p| {
                format!(
                    "pixel ({}, {}) exact {:?} reference {:?}",
                    p % W as usize,
                    p / W as usize,
                    &a[4 * p..4 * p + 3],
                    &b[4 * p..4 * p + 3]
                )
            })
            .collect();
        failures.push(format!(
            "exact is within 1/255 of reference on only {:.4}% of pixels (want >= {:.1}%): {} off, e.g. {color_desc:?}",
            100.0 * exact_match,
            100.0 * MIN_EXACT_MATCH,
            color_off.len()
        ));
    }

    let st = &tree.stats;
    eprintln!(
        "[stability] {ctx}: regions {} {:?}, leaves {}, pieces {}, lines {}, refused splits {} ({:.2e} of the screen); \
         coverage: {unwritten} unwritten, {multiple} multiple of {n} px, classify off {}, exact ids off {exact_off}; \
         representative mismatches {mismatches}; path agreement {:.4}% ({disagree} off, {} far from a boundary); \
         exact = reference {:.4}% ({} off); segmentation {:.1} ms, case {:.0} ms",
        tree.regions.len(),
        st.regions_per_level,
        tree.leaves.len(),
        tree.pieces.len(),
        tree.lines.len(),
        st.refused_splits,
        st.refused_split_area,
        classify_off.len(),
        100.0 * path_agreement,
        far.len(),
        100.0 * exact_match,
        color_off.len(),
        st.total_ms,
        start.elapsed().as_secs_f64() * 1e3,
    );
    assert!(failures.is_empty(), "{ctx}: {} claim(s) failed:\n  {}", failures.len(), failures.join("\n  "));
    Checked { tree, level_used, slots, leaf_hashes, reference_hashes }
}

/// Whether some region of `tree` has exactly this path.
fn has_path(tree: &RegionTree, path: &[FaceId]) -> bool {
    tree.regions.iter().any(|r| r.path == path)
}

/// Path hashes of every leaf whose path ends in the background.
fn background_hashes(tree: &RegionTree) -> HashSet<u32> {
    tree.leaves
        .iter()
        .map(|&l| &tree.regions[l].path)
        .filter(|p| p.last() == Some(&BACKGROUND))
        .map(|p| path_hash(p))
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The hard cases
// ---------------------------------------------------------------------------------------------

/// Case 1 — `stab-mirror-contacts.toml`: a cube standing on a mirror floor (bottom face and edges
/// in the mirror plane), a pyramid balanced on its apex (a vertex in the plane), a wedge on an
/// edge and a mirror wall standing on the floor, at level 4. Claim: the common contract holds,
/// and the reflections of the cube, pyramid and wedge in the floor exist as level-2 regions (the
/// vertices on the plane are kept, not clipped away).
#[test]
fn case01_vertices_and_edges_on_a_mirror_plane() {
    let scene = load("stab-mirror-contacts.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 1 mirror contacts", &scene, 4);
        assert_eq!(c.level_used, 4, "two mirrors that see each other reach level 4");
        let floor = faces_of(&scene, "mirror-floor").start;
        for obj in ["cube", "pyramid-on-apex", "wedge-on-edge"] {
            let seen: Vec<FaceId> = faces_of(&scene, obj)
                .filter(|&f| c.tree.regions.iter().any(|r| r.path == [floor, f]))
                .collect();
            assert!(!seen.is_empty(), "case 1: no level-2 region shows {obj} in the mirror floor");
        }
    });
}

/// Case 2a — `stab-coplanar-touching.toml`: four coplanar floor tiles meeting along shared edges
/// and at a shared vertex, two boxes touching face to face (coplanar tops), a mirror wall. Claim:
/// the common contract, and no cracks: no reference ray through a pixel deep inside the tiled area
/// (its whole 3x3 neighbourhood in leaves that end on a face) escapes to the background.
#[test]
fn case02a_coplanar_faces_touching() {
    let scene = load("stab-coplanar-touching.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 2a coplanar touching", &scene, 3);
        let bg = background_hashes(&c.tree);
        let mut cracks = Vec::new();
        for p in 0..(W * H) as usize {
            let (i, j) = ((p % W as usize) as i64, (p / W as usize) as i64);
            let mut inside = true;
            for dj in -1..=1i64 {
                for di in -1..=1i64 {
                    let (x, y) = (i + di, j + dj);
                    if x < 0
                        || y < 0
                        || x >= W as i64
                        || y >= H as i64
                        || bg.contains(&c.leaf_hashes[(y * W as i64 + x) as usize])
                    {
                        inside = false;
                    }
                }
            }
            if inside && bg.contains(&c.reference_hashes[p]) {
                cracks.push((i, j));
            }
        }
        assert!(
            cracks.is_empty(),
            "case 2a: {} reference pixels show background inside the tiles, e.g. {:?}",
            cracks.len(),
            &cracks[..cracks.len().min(5)]
        );
    });
}

/// Case 2b — `stab-coplanar-overlap.toml`: coplanar overlapping faces (two decals in the floor's
/// plane, one listed before and one after the floor; two overlapping wall quads), seen directly
/// and in a mirror. Claim: the common contract: the segmentation and the reference tracer pick the
/// same winner for every overlap, everywhere (a z-fight in either, or different winners, would
/// show as whole areas of disagreement far from any boundary).
///
/// Regression test: this case found that the GPU tracer gave exact ties to whichever face its BVH
/// listed first (the floor beat "decal-before": 2 representative mismatches, 4.0% of pixels off),
/// while the segmentation and the CPU tracer give them to the lowest face id. Fixed in trace.glsl:
/// ties go to the lowest id there too, and box tests have a few ulps of slack so that a box holding
/// a tie at exactly the best t is still visited. The documented winner is the lowest face id.
#[test]
fn case02b_coplanar_faces_overlapping() {
    use beamseg::segment::{segment, SegmentParams};
    let scene = load("stab-coplanar-overlap.toml");
    let tree = segment(&scene, &SegmentParams::new(1.0, 2));
    let area_of = |name: &str| -> f64 {
        let f = faces_of(&scene, name).start;
        tree.regions.iter().filter(|r| r.level == 1 && r.face == Some(f)).map(|r| r.area).sum()
    };
    let mut won = String::new();
    for name in ["decal-before", "floor", "decal-after", "wall-left", "wall-right"] {
        let _ = write!(won, "{name} (face {}) {:.4}; ", faces_of(&scene, name).start, area_of(name));
    }
    eprintln!("[stability] case 2b level-1 screen area per face (NDC units): {won}");
    // The rule the segmentation and the CPU tracer implement: the lowest face id wins a tie, so
    // the floor hides "decal-after" (listed after it) completely and "decal-before" shows whole.
    assert!(
        area_of("decal-before") > 0.1 && area_of("decal-after") == 0.0,
        "case 2b: not the lowest face id winning: {won}"
    );
    with_gpu(|gpu| {
        check_case(gpu, "case 2b coplanar overlap", &scene, 3);
    });
}

/// Case 3 — `stab-grazing.toml`: the eye exactly in the plane of the floor's top face, of a pillar
/// side and of a mirror fin, and then moved 1e-9 above and below the floor plane. Claim: the
/// common contract in all three positions; the floor's top face, which projects to a segment when
/// the eye is in its plane and is a back face from below, gets no level-1 region then; from 1e-9
/// above, the same face (which reaches under the eye) covers everything below the horizon, more
/// than a quarter of the screen.
#[test]
fn case03_grazing_views() {
    let base = load("stab-grazing.toml");
    let top = face_with_normal(&base, "floor-slab", DVec3::Y);
    with_gpu(|gpu| {
        for dy in [0.0, 1e-9, -1e-9] {
            let mut scene = base.clone();
            scene.camera.eye.y += dy;
            let c = check_case(gpu, &format!("case 3 grazing, eye at floor + {dy:e}"), &scene, 3);
            let band: Vec<f64> = c
                .tree
                .regions
                .iter()
                .filter(|r| r.level == 1 && r.face == Some(top))
                .map(|r| r.area)
                .collect();
            eprintln!("[stability] case 3 (eye at floor + {dy:e}): floor top level-1 areas {band:?}");
            if dy > 0.0 {
                let area: f64 = band.iter().sum();
                assert!(area > 1.0, "case 3 (eye 1e-9 above the floor): the floor top covers only {area:.4} of the screen below the horizon");
            } else {
                assert!(band.is_empty(), "case 3 (eye at floor + {dy:e}): the edge-on or back-facing floor top has level-1 regions of area {band:?}");
            }
        }
    });
}

/// Case 4 — `stab-near-plane.toml`: a floor, a ceiling and a wall running from in front of the eye
/// to far behind it, a triangle with one vertex behind the eye, a box behind the eye seen only in
/// the mirror ahead, and a second mirror behind the eye facing the first (level 3). Claim: the
/// common contract; the faces crossing the eye's plane have level-1 regions; the box shows at
/// level 2 through the front mirror and never at level 1.
#[test]
fn case04_faces_crossing_the_near_plane_and_behind_the_eye() {
    let scene = load("stab-near-plane.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 4 near plane", &scene, 3);
        let boxf = faces_of(&scene, "box-behind");
        let mirror = faces_of(&scene, "mirror-front").start;
        let direct: Vec<&Vec<FaceId>> = c
            .tree
            .regions
            .iter()
            .filter(|r| r.level == 1 && r.face.is_some_and(|f| boxf.contains(&f)))
            .map(|r| &r.path)
            .collect();
        assert!(direct.is_empty(), "case 4: the box behind the eye has level-1 regions {direct:?}");
        assert!(
            boxf.clone().any(|f| has_path(&c.tree, &[mirror, f])),
            "case 4: the box behind the eye is missing from the mirror"
        );
        for name in ["floor", "ceiling", "wall-right", "slanted-triangle"] {
            let f = faces_of(&scene, name).start;
            assert!(
                has_path(&c.tree, &[f]),
                "case 4: {name}, which crosses the eye's plane, has no level-1 region"
            );
        }
    });
}

/// Case 5 — `stab-hall-of-mirrors.toml` at level 12: two parallel facing mirrors, the eye between
/// them. Claims: the common contract; every level up to 12 is reached; the screen area of each
/// level's regions never grows with the level and shrinks overall (each level lies inside the
/// previous level's mirror regions); the region count per level stays bounded: at most 4 times the
/// largest of levels 1 to 3, and at most 64 (each image of the corridor holds one box, one floor,
/// one mirror and the background, so the count per level should stay about constant); and no
/// piece smaller than the area threshold survives.
#[test]
fn case05_hall_of_mirrors_to_level_12() {
    let scene = load("stab-hall-of-mirrors.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 5 hall of mirrors", &scene, 12);
        let st = &c.tree.stats;
        assert_eq!(
            st.max_level_reached, 12,
            "case 5: the hall of mirrors reaches level {} only: {:?}",
            st.max_level_reached, st.regions_per_level
        );
        let mut area = [0.0f64; 12];
        for r in &c.tree.regions {
            area[r.level as usize - 1] += r.area;
        }
        let ratios: Vec<f64> = area.windows(2).map(|w| w[1] / w[0]).collect();
        let areas: Vec<String> = area.iter().map(|a| format!("{a:.3e}")).collect();
        eprintln!(
            "[stability] case 5: screen area per level {areas:?}, ratio to the previous level {ratios:.3?}"
        );
        for k in 1..12 {
            assert!(
                area[k] <= area[k - 1] * (1.0 + 1e-9),
                "case 5: level {} covers {:.4e} of the screen, more than level {} ({:.4e})",
                k + 1,
                area[k],
                k,
                area[k - 1]
            );
        }
        assert!(
            area[11] < 0.5 * area[1],
            "case 5: the level-12 regions ({:.4e}) are not smaller than half of level 2's ({:.4e})",
            area[11],
            area[1]
        );
        let early = st.regions_per_level[..3].iter().copied().max().unwrap();
        let bound = (4 * early).min(64);
        for (k, &count) in st.regions_per_level.iter().enumerate() {
            assert!(count <= bound, "case 5: level {} has {count} regions, above the bound {bound} (4 x {early}, at most 64): {:?}", k + 1, st.regions_per_level);
        }
        let min_area = c.tree.params.area_threshold * SCREEN_AREA;
        let small: Vec<(usize, f64)> = c
            .tree
            .pieces
            .iter()
            .enumerate()
            .filter(|(_, p)| p.area < min_area)
            .map(|(i, p)| (i, p.area))
            .collect();
        let smallest = c.tree.pieces.iter().map(|p| p.area).fold(f64::INFINITY, f64::min);
        eprintln!("[stability] case 5: smallest piece {smallest:.3e} (threshold {min_area:.1e} NDC units)");
        assert!(
            small.is_empty(),
            "case 5: {} pieces are below the area threshold {min_area:.1e}, e.g. {:?}",
            small.len(),
            &small[..small.len().min(5)]
        );
    });
}

/// Case 6 — `stab-corner-reflector.toml`: three perpendicular mirrors sharing edges and a vertex,
/// the eye looking into the corner, at levels 1, 2, 3 and 4. Claim: the common contract at every
/// level, and at level 4 the thrice-reflected paths (three different mirrors, then the background
/// behind the eye) exist.
#[test]
fn case06_corner_reflector_levels_1_to_4() {
    let scene = load("stab-corner-reflector.toml");
    let mirrors: Vec<FaceId> =
        ["wall-x", "wall-y", "wall-z"].iter().map(|n| faces_of(&scene, n).start).collect();
    with_gpu(|gpu| {
        for level in 1..=4 {
            let c = check_case(gpu, "case 6 corner reflector", &scene, level);
            assert_eq!(c.level_used, level, "case 6: mirrors in a cycle reach every level");
            if level == 4 {
                let triple = c.tree.regions.iter().filter(|r| {
                    r.level == 4 && r.face.is_none() && {
                        let m: HashSet<FaceId> = r.path[..3].iter().copied().collect();
                        m.len() == 3 && m.iter().all(|f| mirrors.contains(f))
                    }
                });
                let area: f64 = triple.map(|r| r.area).sum();
                eprintln!("[stability] case 6: thrice-reflected background covers {area:.4} of the screen (NDC units)");
                assert!(area > 0.0, "case 6: no path through all three mirrors to the background at level 4");
            }
        }
    });
}

/// Asserts that a transformed scene's segmentation (`got`, with its leaf slot per pixel) is the
/// base scene's (`want`): the same regions (level, face, path, parent and children, in order), the
/// same number of pieces, and the same leaf slot at every pixel centre.
fn assert_same_segmentation(name: &str, got: (&RegionTree, &[u32]), want: (&RegionTree, &[u32])) {
    type RegionKey = (u32, Option<FaceId>, Vec<FaceId>, Option<usize>, Vec<usize>);
    let key = |t: &RegionTree| -> Vec<RegionKey> {
        t.regions.iter().map(|r| (r.level, r.face, r.path.clone(), r.parent, r.children.clone())).collect()
    };
    assert_eq!(
        got.0.stats.regions_per_level, want.0.stats.regions_per_level,
        "{name}: region counts per level changed"
    );
    assert!(key(got.0) == key(want.0), "{name}: the region tree changed");
    assert_eq!(got.0.pieces.len(), want.0.pieces.len(), "{name}: piece count changed");
    let off: Vec<(usize, u32, u32)> =
        (0..want.1.len()).filter(|&p| got.1[p] != want.1[p]).map(|p| (p, want.1[p], got.1[p])).collect();
    eprintln!(
        "[stability] {name}: same region tree as the base; {} pixel centres changed leaf slot",
        off.len()
    );
    assert!(
        off.is_empty(),
        "{name}: {} pixel centres changed leaf slot, e.g. (pixel, base, transformed) {:?}",
        off.len(),
        &off[..off.len().min(5)]
    );
}

/// Case 7a — `stab-scale-base.toml` scaled by 1e-4 and by 1e4 about the origin (camera and lights
/// with it, light intensities by the square of the scale). Claim: the common contract for both,
/// and the segmentation is the base scene's: the same regions (level, face, path, parent,
/// children, in order), the same pieces count and the same leaf slot at every pixel centre
/// (every threshold is relative to the scene).
#[test]
fn case07a_scaled_scenes_segment_identically() {
    let base = load("stab-scale-base.toml");
    with_gpu(|gpu| {
        let want = check_case(gpu, "case 7a base", &base, 3);
        for s in [1e-4, 1e4] {
            let name = format!("case 7a scaled by {s:e}");
            let got = check_case(gpu, &name, &transformed(&base, s, DVec3::ZERO), 3);
            assert_same_segmentation(&name, (&got.tree, &got.slots), (&want.tree, &want.slots));
        }
    });
}

/// Case 7b — `stab-scale-base.toml` translated by (1e5, 1e5, 1e5), camera and lights with it,
/// segmentation only. Claim: the region tree is the base scene's (the same regions in order, the
/// same pieces count) and every pixel centre of the 256x256 image classifies into the same leaf
/// slot (the segmentation works in f64 with relative thresholds).
#[test]
fn case07b_translated_scene_segments_identically() {
    use beamseg::segment::{segment, SegmentParams};
    let base = load("stab-scale-base.toml");
    let scene = transformed(&base, 1.0, DVec3::splat(1e5));
    let (want, got) =
        (segment(&base, &SegmentParams::new(1.0, 3)), segment(&scene, &SegmentParams::new(1.0, 3)));
    let slots = |t: &RegionTree| -> Vec<u32> {
        let packed = tables::pack(t);
        (0..W * H)
            .map(|p| {
                let (x, y) = pixel_centre_f32(p % W, p / W, W, H);
                packed.pieces[t.classify(x, y)].leaf
            })
            .collect()
    };
    if let Some(bad) = tree_nan(&got) {
        panic!("case 7b: non-finite number in the region tree: {bad}");
    }
    assert_same_segmentation("case 7b translated by 1e5", (&got, &slots(&got)), (&want, &slots(&want)));
}

/// Case 7c — the translated scene of case 7b, rendered. Claim: the common contract.
///
/// Regression test: this case found that the GPU tracers worked in absolute `f32` world
/// coordinates, so 1e5 from the origin everything was quantised to 1/128 and 430 pixels (0.66%)
/// left the reference. Fixed in render/layout.rs: positions go to the GPU relative to the eye
/// (subtracted in `f64`), and the translated scene now renders like the base scene.
#[test]
fn case07c_translated_scene_renders_like_the_reference() {
    let base = load("stab-scale-base.toml");
    let scene = transformed(&base, 1.0, DVec3::splat(1e5));
    with_gpu(|gpu| {
        check_case(gpu, "case 7c translated by 1e5", &scene, 3);
    });
}

/// Case 8 — `stab-slivers.toml`: strips with aspect ratio ~1e6 (diffuse and mirror), a needle
/// triangle, a pentagon with a vertex 1e-7 off its edge, a concave one the loader splits into
/// slivers, and an open mesh with T-junctions, above a mirror floor. Claim: the common contract,
/// and the slivers whose screen area exceeds the area threshold keep their level-1 regions.
#[test]
fn case08_slivers_and_t_junctions() {
    let scene = load("stab-slivers.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 8 slivers", &scene, 3);
        for name in ["strip", "mirror-strip", "needle-triangle"] {
            let f = faces_of(&scene, name).start;
            let area: f64 =
                c.tree.regions.iter().filter(|r| r.level == 1 && r.face == Some(f)).map(|r| r.area).sum();
            eprintln!("[stability] case 8: {name} covers {area:.3e} NDC units at level 1");
            assert!(area > 0.0, "case 8: the sliver {name} lost its level-1 region");
        }
    });
}

/// Case 9 — `stab-concave-mirror.toml`: a concave mirror prism (paper Fig. 3) whose notch and caps
/// reflect the prism itself, at levels 1 to 4. Claim: the common contract at every level, and from
/// level 3 on some path reflects off the prism twice in a row.
#[test]
fn case09_concave_mirror_reflecting_itself_to_level_4() {
    let scene = load("stab-concave-mirror.toml");
    let prism = faces_of(&scene, "notched-mirror");
    with_gpu(|gpu| {
        for level in 1..=4 {
            let c = check_case(gpu, "case 9 concave mirror", &scene, level);
            if level >= 3 {
                let twice = c
                    .tree
                    .regions
                    .iter()
                    .filter(|r| r.path.len() >= 3 && prism.contains(&r.path[0]) && prism.contains(&r.path[1]))
                    .count();
                assert!(twice > 0, "case 9 level {level}: no region sees the prism in the prism");
            }
        }
    });
}

/// Case 10 — `stab-scale-base.toml` and `stab-mirror-contacts.toml` with every vertex (and the eye)
/// moved by up to 1e-9 of the scene extent, two seeds each (shared vertices move together). Claim:
/// the common contract for the perturbed scenes, and the leaf path differs from the unperturbed
/// scene's only at pixels within one pixel of a boundary of the unperturbed segmentation.
#[test]
fn case10_perturbation_by_1e_9_moves_only_boundaries() {
    with_gpu(|gpu| {
        for (file, level) in [("stab-scale-base.toml", 3), ("stab-mirror-contacts.toml", 4)] {
            let base = load(file);
            let want = check_case(gpu, &format!("case 10 {file}"), &base, level);
            for seed in [1u64, 2] {
                let scene = testing::perturbed(&base, 1e-9, seed);
                let name = format!("case 10 {file} perturbed 1e-9 seed {seed}");
                let got = check_case(gpu, &name, &scene, level);
                let changed: Vec<usize> = (0..want.leaf_hashes.len())
                    .filter(|&p| got.leaf_hashes[p] != want.leaf_hashes[p])
                    .collect();
                let far: Vec<(usize, usize)> = changed
                    .iter()
                    .filter(|&&p| !near_boundary(&want.slots, p))
                    .map(|&p| (p % W as usize, p / W as usize))
                    .collect();
                eprintln!(
                    "[stability] {name}: {} pixels changed leaf path, {} far from a boundary",
                    changed.len(),
                    far.len()
                );
                assert!(
                    far.is_empty(),
                    "{name}: {} of {} changed pixels are farther than one pixel from a boundary, e.g. {:?}",
                    far.len(),
                    changed.len(),
                    &far[..far.len().min(5)]
                );
            }
        }
    });
}

/// Case 11 — `stab-mirror-backs.toml`: a mirror seen from its back side (invisible: the box
/// behind it shows through), a box whose mirror bottom faces away from the eye, a mirror facing
/// the empty sky, a mirror facing away from the whole scene, and a mirror whose view holds the
/// back of the first. Claim: the common contract; no path starts at a mirror the eye sees from
/// behind; the lost mirror is on no path; everything the sky mirror shows is background.
#[test]
fn case11_mirrors_seen_from_behind_and_facing_away() {
    let scene = load("stab-mirror-backs.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 11 mirror backs", &scene, 3);
        let back = faces_of(&scene, "back-mirror").start;
        let lost = faces_of(&scene, "lost-mirror").start;
        let sky = faces_of(&scene, "sky-mirror").start;
        let slab_bottom = face_with_normal(&scene, "slab", -DVec3::Y);
        for r in &c.tree.regions {
            assert!(
                r.path[0] != back && r.path[0] != slab_bottom,
                "case 11: the eye sees a mirror from behind: path {:?}",
                r.path
            );
            assert!(
                !r.path.contains(&lost),
                "case 11: a path reaches the mirror facing away from everything: {:?}",
                r.path
            );
            if r.path.len() == 2 && r.path[0] == sky {
                assert_eq!(r.face, None, "case 11: the sky mirror shows a face: path {:?}", r.path);
            }
        }
        assert!(has_path(&c.tree, &[sky]), "case 11: the sky mirror is not seen at all");
    });
}

/// The 10,000-face torus of case 12 (100 x 100 planar trapezoids, counter-clockwise seen from
/// outside) standing on a floor between two facing mirrors, as scene text.
fn torus_scene_text() -> String {
    let (big, small, n) = (2.0f64, 0.7f64, 100usize);
    let mut s = String::from(
        "[camera]\neye = [1.8, 3.6, 2.9]\nlook_at = [0.0, 0.5, 0.0]\nfov = 60.0\n\n\
         [render]\nmax_level = 3\nambient = [0.12, 0.12, 0.12]\n\n\
         [[light]]\nposition = [3.0, 6.0, 4.0]\nintensity = [60.0, 60.0, 60.0]\n\n\
         [material.silver]\ntype = \"mirror\"\nks = 0.9\n\n\
         [material.torus]\ntype = \"diffuse\"\ncolor = [0.8, 0.5, 0.2]\n\n\
         [material.floor]\ntype = \"diffuse\"\ncolor = [0.6, 0.6, 0.6]\n\n\
         [[object]]\ntype = \"quad\"\nname = \"floor\"\nmaterial = \"floor\"\n\
         vertices = [[-3.5, 0.0, 3.5], [3.5, 0.0, 3.5], [3.5, 0.0, -3.5], [-3.5, 0.0, -3.5]]\n\n\
         [[object]]\ntype = \"quad\"\nname = \"mirror-back\"\nmaterial = \"silver\"\n\
         vertices = [[-3.5, 0.0, -3.5], [3.5, 0.0, -3.5], [3.5, 2.5, -3.5], [-3.5, 2.5, -3.5]]\n\n\
         [[object]]\ntype = \"quad\"\nname = \"mirror-front\"\nmaterial = \"silver\"\n\
         vertices = [[-3.5, 0.0, 3.5], [-3.5, 2.5, 3.5], [3.5, 2.5, 3.5], [3.5, 0.0, 3.5]]\n\n\
         [[object]]\ntype = \"polyhedron\"\nname = \"torus\"\nmaterial = \"torus\"\nvertices = [\n",
    );
    let tau = std::f64::consts::TAU;
    for i in 0..n {
        let th = tau * i as f64 / n as f64;
        for j in 0..n {
            let ph = tau * j as f64 / n as f64;
            let rr = big + small * ph.cos();
            let _ = writeln!(
                s,
                "[{:?}, {:?}, {:?}],",
                rr * th.cos(),
                small + 0.05 + small * ph.sin(),
                rr * th.sin()
            );
        }
    }
    s.push_str("]\nfaces = [\n");
    let v = |i: usize, j: usize| (i % n) * n + (j % n);
    for i in 0..n {
        for j in 0..n {
            let _ = writeln!(s, "[{}, {}, {}, {}],", v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
        }
    }
    s.push_str("]\n");
    s
}

/// Rough bytes held by a region tree (its vectors' contents, not their spare capacity).
fn tree_bytes(t: &RegionTree) -> usize {
    use std::mem::size_of;
    let lines = t.lines.len() * size_of::<beamseg::geometry::CutLine>();
    let pieces: usize = t
        .pieces
        .iter()
        .map(|p| size_of::<beamseg::segment::Piece>() + p.polygon.len() * 16 + p.constraints.len() * 8)
        .sum();
    let regions: usize = t
        .regions
        .iter()
        .map(|r| {
            size_of::<beamseg::segment::Region>() + 4 * r.path.len() + 8 * (r.pieces.len() + r.children.len())
        })
        .sum();
    lines + pieces + regions + t.cut_nodes.len() * size_of::<beamseg::segment::CutNode>() + 8 * t.leaves.len()
}

/// Bytes of the packed GPU tables.
fn table_bytes(t: &tables::GpuTables) -> usize {
    use std::mem::size_of;
    t.lines.len() * size_of::<beamseg::geometry::CutLine>()
        + t.nodes.len() * size_of::<tables::GpuNode>()
        + t.pieces.len() * size_of::<tables::GpuPiece>()
        + t.constraints.len() * 4
        + t.leaves.len() * size_of::<tables::GpuLeaf>()
        + t.paths.len() * 4
}

/// Loads the case-12 torus scene; the load time in milliseconds.
fn torus_scene() -> (Scene, f64) {
    let text = torus_scene_text();
    let t0 = Instant::now();
    let scene = parse_scene(&text, Path::new("generated-torus.toml")).unwrap_or_else(|e| panic!("{e}"));
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let torus = faces_of(&scene, "torus");
    assert_eq!(torus.len(), 10_000, "case 12: the torus has {} faces", torus.len());
    (scene, load_ms)
}

/// Case 12a — a generated 10,000-face torus (one closed polyhedron) on a floor between two facing
/// mirrors, at level 3: size. Claim: through the renderer, with a coverage-checked flat render,
/// the region tree stays under 24 MiB and its GPU tables under 8 MiB (measured 9.4 and 2.9 MiB),
/// coverage is exactly once and the tree holds no NaN (all printed, times too). Its time is
/// `cargo bench`'s to measure, and the process's peak memory is checked alone in its own binary
/// (tests/memory_bounds.rs), where no other test's memory counts.
#[test]
fn case12a_ten_thousand_face_mesh_size() {
    let (scene, load_ms) = torus_scene();
    with_gpu(|gpu| {
        let t0 = Instant::now();
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).expect("renderer");
        let flat = r
            .render(
                Mode::Flat,
                W,
                H,
                &RenderOptions {
                    check_coverage: true,
                    aa: 4,
                    allow_fallback: false,
                    ..RenderOptions::default()
                },
            )
            .expect("flat render");
        let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        let tree = r.tree(1.0).expect("tree");
        let st = &tree.stats;
        let (tb, gb) = (tree_bytes(tree), table_bytes(&tables::pack(tree)));
        let cov = flat.pixels.coverage.as_ref().expect("coverage");
        let bad_cov = cov.iter().filter(|&&c| c != 1).count();
        eprintln!(
            "[stability] case 12a: {} faces loaded in {load_ms:.0} ms; segmentation {:.0} ms (BSP {:.0} ms, {} fragments; per level {:.0?} ms); \
             upload + shade + raster + segmentation {wall_ms:.0} ms; regions {:?}, leaves {}, pieces {}, lines {}; \
             tree ~{:.2} MiB, GPU tables {:.2} MiB; coverage off at {bad_cov} px",
            scene.faces.len(),
            st.total_ms,
            st.bsp_ms,
            st.bsp_fragments,
            st.ms_per_level,
            st.regions_per_level,
            tree.leaves.len(),
            tree.pieces.len(),
            tree.lines.len(),
            tb as f64 / 1048576.0,
            gb as f64 / 1048576.0,
        );
        assert_eq!(r.effects().level, 3, "case 12a: two facing mirrors reach level 3");
        assert!(tb < 24 << 20, "case 12a: region tree holds ~{tb} bytes (bound 24 MiB)");
        assert!(gb < 8 << 20, "case 12a: GPU tables hold {gb} bytes (bound 8 MiB)");
        assert_eq!(bad_cov, 0, "case 12a: {bad_cov} pixels not written exactly once");
        if let Some(bad) = tree_nan(tree) {
            panic!("case 12a: non-finite number in the region tree: {bad}");
        }
    });
}

/// Case 12b — the 10,000-face torus of case 12a. Claim: the common contract.
///
/// Regression test: this case found that the rule "a face overlapping a piece by less than the
/// area threshold does not claim it" was applied face by face, so a piece covered by many tiny
/// torus faces (each below the threshold) fell through to the mirror behind them: a spurious
/// region and 3 representative mismatches. Fixed in the segmentation: sub-threshold overlaps still
/// hide what lies behind them (the piece goes to those faces once they cover half of it).
#[test]
fn case12b_ten_thousand_face_mesh_common_contract() {
    let (scene, _) = torus_scene();
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 12b 10k-face torus", &scene, 3);
        assert_eq!(c.level_used, 3, "case 12b: two facing mirrors reach level 3");
    });
}

/// A generated mesh scene (`beamseg::meshgen`: the mesh on a floor beside a mirror wall, one
/// shadow light, level 3), written with its OBJ into a temporary directory and loaded from there.
fn mesh_scene(shape: Shape, triangles: usize) -> Scene {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = meshgen::write_scene(dir.path(), shape, triangles).expect("write the mesh scene");
    load_scene(&path).unwrap_or_else(|e| panic!("generated {shape:?} scene: {e}"))
}

/// Case 14 — generated meshes of 2k to 20k triangles (a UV sphere, a torus, a grid of tessellated
/// boxes whose faces meet in T-junctions and coplanar neighbours) beside a mirror, with a shadow
/// light: the meshes that the axis-aligned top of the visibility structure splits and clips.
/// Claim: the common contract on each, and the mirror shows the mesh (level 2 reached).
#[test]
fn case14_generated_meshes_beside_a_mirror() {
    with_gpu(|gpu| {
        for (shape, n) in [(Shape::Sphere, 2_000), (Shape::Torus, 8_000), (Shape::Boxes, 20_000)] {
            let scene = mesh_scene(shape, n);
            let c = check_case(gpu, &format!("case 14 {shape:?} {n}"), &scene, 3);
            assert_eq!(c.level_used, 2, "case 14 {shape:?}: one mirror reaches level 2");
            assert!(
                c.tree.regions.iter().filter(|r| r.level == 2).count() > 10,
                "case 14 {shape:?}: the mirror shows the mesh in pieces"
            );
        }
    });
}

/// Case 15 — `stab-glass-on-mirror.toml`: a glass cube standing on a mirror floor (its bottom face
/// in the mirror's plane), a glass prism lying on one edge, a mirror wall, a shadow-casting light,
/// at level 6. Claim: the common contract holds (`exact` = reference, coverage, path agreement
/// where the leaf's path is known: below glass, the reflected path first), the glass regions
/// reflect beams at level 2, and leaves below glass exist at every level from 2 to 4.
#[test]
fn case15_glass_touching_mirrors() {
    let scene = load("stab-glass-on-mirror.toml");
    with_gpu(|gpu| {
        let c = check_case(gpu, "case 15 glass on mirrors", &scene, 6);
        assert_eq!(c.level_used, 6, "glass runs the level asked for");
        for level in 2..=4 {
            assert!(
                c.tree
                    .leaves
                    .iter()
                    .any(|&l| c.tree.regions[l].through_glass && c.tree.regions[l].level == level),
                "case 15: no leaf below glass at level {level}"
            );
        }
    });
}

/// Sanity of the helpers: the 3x3 boundary test and the transform keep planes consistent.
/// Case 13 — `stab-shadows.toml`: shadows in hard places for `exact`'s occluder lists (blinds of
/// 40 slats, a stack of 40 strips that overflows the lists, a light exactly in a box's top plane,
/// a grazing light, boxes
/// on the floor and on each other, a mirror showing shadows). Claim: the common contract at levels
/// 1 to 3; the lists were really put to every use (some pairs empty, some fully shadowed, some
/// left to the BVH walk, whose pass ran); and `exact` agrees with the reference's shadows: no
/// pixel whose leaf path is the reference ray's path is off by more than 1/255 (the others are
/// the common contract's path disagreements at region boundaries).
#[test]
fn case13_shadows_for_the_occluder_lists() {
    let scene = load("stab-shadows.toml");
    with_gpu(|gpu| {
        for level in 1..=3 {
            let c = check_case(gpu, "case 13 shadows", &scene, level);
            let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, level)).unwrap();
            let exact = r.render(Mode::Exact, W, H, &RenderOptions::default()).unwrap();
            let reference = r.render(Mode::Reference, W, H, &RenderOptions::default()).unwrap();
            let st = exact.stats.occluders.expect("exact reports its occluder lists");
            let walked = exact.stats.passes.iter().any(|p| p.name == "shade_exact_walk");
            eprintln!("[stability] case 13 level {level}: occluder lists {st:?}, walk pass {walked}");
            assert!(
                st.empty > 0 && st.shadowed > 0 && st.walk_bvh > 0,
                "case 13 level {level}: lists {st:?}"
            );
            assert!(walked, "case 13 level {level}: pairs were left to the BVH but no walk pass ran");
            let (a, b) = (to_srgb8(&exact.pixels.colors), to_srgb8(&reference.pixels.colors));
            let off: Vec<usize> = (0..(W * H) as usize)
                .filter(|&i| c.leaf_hashes[i] == c.reference_hashes[i])
                .filter(|&i| (0..3).any(|k| a[4 * i + k].abs_diff(b[4 * i + k]) > 1))
                .collect();
            assert!(
                off.is_empty(),
                "case 13 level {level}: on the reference's own path, exact differs from it by more than 1/255 at {} \
                 pixels, e.g. {:?}",
                off.len(),
                off.iter().take(5).map(|&p| (p % W as usize, p / W as usize)).collect::<Vec<_>>()
            );
        }
    });
}

#[test]
fn helpers_are_sound() {
    let mut slots = vec![0u32; (W * H) as usize];
    slots[(10 * W + 10) as usize] = 1;
    assert!(near_boundary(&slots, (10 * W + 10) as usize));
    assert!(near_boundary(&slots, (11 * W + 11) as usize));
    assert!(!near_boundary(&slots, (12 * W + 12) as usize));
    let base = load("stab-scale-base.toml");
    let t = transformed(&base, 1e4, DVec3::new(1e5, 0.0, 0.0));
    for f in &t.faces {
        let worst = f.vertices.iter().map(|v| f.plane.distance(*v).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-9 * t.extent(), "transformed face off its plane by {worst}");
    }
}
