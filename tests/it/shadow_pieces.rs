//! Shadow pieces (src/shadow.rs), checked on the CPU: the listed pieces that are cut are tiled
//! by their shadow pieces exactly once, by the side function the span pass uses, and wherever a
//! pixel of a shadow piece can be, its light mask answers "is the light blocked?" at every shaded
//! level of its path as an `f64` shadow ray against the whole scene does.

use crate::common::{shadow_queries, ShadowQuery};
use beamseg::bvh::Bvh;
use beamseg::cpu::trace_reference::occluded;
use beamseg::geometry::{pixel_centre_f32, side};
use beamseg::occluders::{self, MASK_LIGHTS};
use beamseg::scene::{load_scene, Effects, Scene};
use beamseg::segment::tables::{pack, GpuTables};
use beamseg::segment::{segment, testing, RegionTree, SegmentParams};
use beamseg::shadow::{self, ShadowPieces};
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// Pixels of the image the budget is made for.
const PIXELS: f64 = 1024.0 * 1024.0;

/// Points closer than this (NDC) to an edge of their shadow piece are not compared: there the
/// `f32` cut line and an `f32` shadow ray may decide differently, as at any region edge.
const EDGE: f64 = 1e-6;

/// One scene's segmentation (aspect 1), tables and shadow pieces at `level`.
struct Cut {
    tree: RegionTree,
    tables: GpuTables,
    shadow: ShadowPieces,
}

fn cut(scene: &Scene, level: u32) -> Cut {
    let effects = Effects::all(level);
    let tree = segment(scene, &SegmentParams::new(1.0, level));
    let tables = pack(&tree);
    let view = scene.camera.view(1.0);
    let origin = scene.camera.eye;
    let bvh = Bvh::build(scene, origin);
    // As `exact`'s closed-form route builds them: cells only where the whole piece's beams
    // decide its lights, the other pieces' lists made for the whole piece.
    let lists = occluders::build_reusing(
        scene,
        &tree,
        &view,
        &bvh,
        origin,
        &effects,
        None,
        occluders::Cells::Decided,
    );
    let casts = occluders::shadow_casters(scene, &effects);
    let masks = lists.light_masks(&casts);
    let inputs = shadow::Inputs {
        scene,
        tree: &tree,
        tables: &tables,
        view: &view,
        lists: &lists,
        casts: &casts,
        pixels: PIXELS,
    };
    let shadow = shadow::build(&inputs, &masks);
    Cut { tree, tables, shadow }
}

/// Whether NDC point (x, y) is in shadow piece `sp` of `s` by the side function (its piece's
/// constraints, then its own cuts), as the span pass decides it.
fn in_shadow_piece(s: &ShadowPieces, sp: usize, x: f32, y: f32) -> bool {
    let e = s.pieces[sp];
    let first = e.first_constraint as usize;
    s.constraints[first..first + e.constraint_count as usize]
        .iter()
        .all(|&c| side(&s.lines[(c >> 1) as usize], x, y) == (c & 1 != 0))
}

/// Distance (NDC) from `q` to the nearest edge line of the convex polygon `poly`.
fn edge_distance(poly: &[DVec2], q: DVec2) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let d = b - a;
            let len = d.length();
            if len == 0.0 {
                f64::INFINITY
            } else {
                (d.perp_dot(q - a) / len).abs()
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// Random points inside the convex polygon `poly`.
fn samples(poly: &[DVec2], rng: &mut ChaCha8Rng, n: usize) -> Vec<DVec2> {
    (0..n)
        .map(|_| {
            let w: Vec<f64> = poly.iter().map(|_| rng.random::<f64>().powi(2)).collect();
            let sum: f64 = w.iter().sum();
            poly.iter().zip(&w).map(|(&v, &wi)| v * wi).sum::<DVec2>() / sum
        })
        .collect()
}

/// What the mask check compared.
#[derive(Debug, Default)]
struct Tally {
    /// (point, level, light) queries compared with the whole scene.
    queries: usize,
    /// Of them, blocked.
    blocked: usize,
    /// Points skipped for lying within [`EDGE`] of their shadow piece's edge.
    near_edge: usize,
}

/// Compares every shadow piece's mask with `f64` shadow rays at `per_piece` random points of it;
/// panics with the numbers on a disagreement.
fn check_masks(name: &str, scene: &Scene, c: &Cut, per_piece: usize, seed: u64) -> Tally {
    let view = scene.camera.view(1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    for (i, poly) in c.shadow.polygons.iter().enumerate() {
        let parent = c.shadow.parents[i] as usize;
        let path = &c.tree.regions[c.tree.pieces[parent].region].path;
        let mask = c.shadow.masks[i];
        for q in samples(poly, &mut rng, per_piece) {
            if edge_distance(poly, q) < EDGE {
                tally.near_edge += 1;
                continue;
            }
            for ShadowQuery { depth: k, face: f, point: p, light: j } in shadow_queries(scene, &view, path, q)
            {
                let want = occluded(scene, p, scene.lights[j].position, f);
                let got = mask & (1 << (k as u32 * MASK_LIGHTS + j as u32)) != 0;
                tally.queries += 1;
                tally.blocked += usize::from(want);
                assert_eq!(
                    got,
                    want,
                    "{name}: shadow piece {i} of piece {parent} (path {path:?}) at NDC {q}, depth {k}, \
                     light {j}: its mask says blocked = {got}, the whole scene says {want} (hit point {p}, \
                     {:.2e} from its nearest edge)",
                    edge_distance(poly, q)
                );
            }
        }
    }
    tally
}

/// Checks that every pixel centre of a `w` x `w` grid and `random` random points that lie in a cut
/// piece lie in exactly one of its shadow pieces, inside that shadow piece's uploaded box, and that
/// no point outside its piece is in one of its shadow pieces. Returns how many points were in
/// cut pieces.
fn check_coverage(name: &str, c: &Cut, w: u32, random: usize, seed: u64) -> Result<usize, String> {
    let s = &c.shadow;
    let n = c.tables.pieces.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let grid = (0..w).flat_map(|j| (0..w).map(move |i| pixel_centre_f32(i, j, w, w)));
    let points: Vec<(f32, f32)> = grid
        .chain((0..random).map(|_| (rng.random_range(-1.0f32..=1.0), rng.random_range(-1.0f32..=1.0))))
        .collect();
    // The shadow pieces near each cell of a 64 x 64 grid of the screen (by their boxes, widened
    // by more than the span pass's window), so that a point is tried against those only.
    const G: usize = 64;
    let cell = |v: f64| (((v + 1.0) * 0.5 * G as f64).floor().clamp(0.0, (G - 1) as f64)) as usize;
    let mut near: Vec<Vec<usize>> = vec![Vec::new(); G * G];
    for sp in n..s.pieces.len() {
        let b = s.pieces[sp].bbox.map(f64::from);
        let m = 0.01;
        for cy in cell(b[1] - m)..=cell(b[3] + m) {
            for cx in cell(b[0] - m)..=cell(b[2] + m) {
                near[cy * G + cx].push(sp);
            }
        }
    }
    let mut inside = 0;
    for &(x, y) in &points {
        let p = c.tree.classify(x, y);
        let claims: Vec<usize> = near[cell(f64::from(y)) * G + cell(f64::from(x))]
            .iter()
            .copied()
            .filter(|&sp| in_shadow_piece(s, sp, x, y))
            .collect();
        if !s.cut[p] {
            if !claims.is_empty() {
                return Err(format!(
                    "{name}: point ({x}, {y}) of uncut piece {p} is in shadow pieces {claims:?}"
                ));
            }
            continue;
        }
        inside += 1;
        if claims.len() != 1 || s.parents[claims[0] - n] as usize != p {
            return Err(format!(
                "{name}: point ({x}, {y}) of cut piece {p} is in {} shadow pieces: {claims:?}",
                claims.len()
            ));
        }
        let b = s.pieces[claims[0]].bbox;
        if x < b[0] || y < b[1] || x > b[2] || y > b[3] {
            return Err(format!(
                "{name}: point ({x}, {y}) of shadow piece {} lies outside its uploaded box {b:?}",
                claims[0]
            ));
        }
    }
    Ok(inside)
}

fn scene_file(dir: &str, file: &str) -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(dir).join(file);
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `testing::boxes_scene` with its light casting shadows and a second shadow-casting light.
fn shadowed_boxes(seed: u64, boxes: usize, mirrors: usize) -> Scene {
    let mut scene = testing::boxes_scene(seed, boxes, mirrors);
    scene.lights[0].shadows = true;
    let mut second = scene.lights[0].clone();
    second.position = DVec3::new(-6.0, 8.0, -3.0);
    second.intensity = DVec3::splat(60.0);
    scene.lights.push(second);
    scene
}

/// The shipped scenes with shadow-casting lights, the shadow stability scene and random boxes
/// with two shadow-casting lights: wherever a shadow piece's pixels can be (away from its edges
/// by [`EDGE`]), its mask answers as the whole scene does; many pieces are cut, and both answers
/// occur.
#[test]
fn shadow_piece_masks_answer_as_the_whole_scene() {
    let mut scenes: Vec<(String, Scene, u32)> = vec![
        ("boxes-40".into(), scene_file("scenes", "boxes-40.toml"), 3),
        ("diffuse-only".into(), scene_file("scenes", "diffuse-only.toml"), 1),
        ("stab-shadows".into(), scene_file("tests/scenes", "stab-shadows.toml"), 2),
    ];
    for seed in 1..=4 {
        scenes.push((format!("random boxes {seed}"), shadowed_boxes(seed, 6, 2), 3));
    }
    let (mut queries, mut blocked, mut pieces) = (0, 0, 0);
    for (name, scene, level) in &scenes {
        let c = cut(scene, *level);
        let t = check_masks(name, scene, &c, 16, 0x5eed);
        eprintln!(
            "{name}: {} shadow pieces of {} cut pieces, {:?}; {t:?}",
            c.shadow.len(),
            c.shadow.cut.iter().filter(|&&x| x).count(),
            c.shadow.left
        );
        queries += t.queries;
        blocked += t.blocked;
        pieces += c.shadow.len();
    }
    assert!(pieces > 1000, "only {pieces} shadow pieces were made");
    assert!(queries > 20_000 && blocked > 2_000, "too few queries compared: {queries}, {blocked} blocked");
}

/// On the same scenes, every point of a cut piece is in exactly one of its shadow pieces (512 x 512
/// pixel centres and 50,000 random points), inside its box, and no other point is in one.
#[test]
fn shadow_pieces_tile_their_piece_exactly_once() {
    for (name, scene, level) in [
        ("boxes-40", scene_file("scenes", "boxes-40.toml"), 3),
        ("stab-shadows", scene_file("tests/scenes", "stab-shadows.toml"), 2),
        ("random boxes", shadowed_boxes(7, 6, 2), 3),
    ] {
        let c = cut(&scene, level);
        let inside = check_coverage(name, &c, 512, 50_000, 11).unwrap_or_else(|e| panic!("{e}"));
        assert!(inside > 10_000, "{name}: only {inside} points fell in cut pieces");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, max_shrink_iters: 10, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random boxes and mirrors with two shadow-casting lights, at a random level: the shadow
    /// pieces tile their pieces exactly once and their masks answer as the whole scene does.
    #[test]
    fn shadow_pieces_hold_on_random_scenes(
        seed in any::<u64>(),
        boxes in 1usize..8,
        mirrors in 0usize..3,
        level in 1u32..=3,
    ) {
        let scene = shadowed_boxes(seed, boxes, mirrors);
        let c = cut(&scene, level);
        check_coverage("random scene", &c, 128, 5_000, seed).map_err(TestCaseError::fail)?;
        check_masks("random scene", &scene, &c, 4, seed);
    }
}
