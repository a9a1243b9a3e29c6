//! The occluder lists of `exact` (src/occluders/), checked on the CPU in f64 against the whole
//! scene: wherever a pixel of a piece can be, at every shaded face of its path and for every
//! shadow-casting light, the list of the pixel's grid cell answers "is the light blocked?" as the
//! full scene does (an empty list: never blocked; a fully shadowed pair: always blocked). And the
//! per-face shadow tests the GPU evaluates decide as the reference's ray/face intersection does,
//! watertight along shared edges.

use crate::common::{moved, shadow_queries, ShadowQuery, OFF_SCREEN_CASTER};
use beamseg::bvh::Bvh;
use beamseg::cpu::trace_reference::occluded;
use beamseg::occluders::{self, CarriedLists, OccluderLists, PieceCells, SHADOWED, WALK_BVH};
use beamseg::path::BACKGROUND;
use beamseg::scene::{load_scene, Effects, Light, Scene};
use beamseg::segment::bsp::WorldBsp;
use beamseg::segment::{segment, segment_with_bsp, testing, RegionTree, SegmentParams};
use beamseg::trace::SHADOW_EPS;
use beamseg::trace::{intersect_face, Ray};
use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// What one scene's check found.
#[derive(Debug, Default)]
struct Tally {
    /// Shadow queries compared with the whole scene (not those left to the BVH walk).
    queries: usize,
    /// Of them answered by an empty list, by a fully shadowed pair, by a list.
    empty: usize,
    shadowed: usize,
    listed: usize,
    /// Left to the BVH walk (not compared here; the GPU tests compare the image).
    walked: usize,
}

/// Whether face `g` blocks the segment from `p` to `light` as the reference decides it.
fn blocks(scene: &Scene, g: u32, p: DVec3, light: DVec3) -> bool {
    let f = &scene.faces[g as usize];
    intersect_face(&Ray { origin: p, dir: light - p }, &f.vertices, f.plane.normal, false)
        .is_some_and(|h| h.t > SHADOW_EPS && h.t < 1.0 - SHADOW_EPS)
}

/// The cell of an NDC point in a grid of `grid` cells per axis, computed in f32 as
/// shaders/include/occluders.glsl does.
fn cell(q: DVec2, grid: u32) -> (i64, i64) {
    let g = grid as f32;
    let c = |x: f64| (((x as f32 + 1.0) * (0.5 * g)).floor() as i64).clamp(0, i64::from(grid) - 1);
    (c(q.x), c(q.y))
}

/// Points where a piece's pixels can be: random points inside, kept away from the boundary by a
/// hair so that exactly degenerate shadow rays (through an occluder's edge) stay improbable.
fn samples(poly: &[DVec2], rng: &mut ChaCha8Rng, n: usize) -> Vec<DVec2> {
    let c = poly.iter().copied().sum::<DVec2>() / poly.len() as f64;
    (0..n)
        .map(|_| {
            let w: Vec<f64> = poly.iter().map(|_| rng.random::<f64>().powi(3)).collect();
            let sum: f64 = w.iter().sum();
            let x = poly.iter().zip(&w).map(|(&v, &wi)| v * wi).sum::<DVec2>() / sum;
            c + (x - c) * 0.999
        })
        .collect()
}

/// Checks every piece of `scene` at `level` (aspect 1) and returns the tally; panics with the
/// numbers on the first disagreement.
fn check(name: &str, scene: &Scene, level: u32, per_piece: usize) -> Tally {
    let effects = Effects::all(level);
    let tree: RegionTree = segment(scene, &SegmentParams::new(1.0, level));
    let view = scene.camera.view(1.0);
    let origin = scene.camera.eye;
    let bvh = Bvh::build(scene, origin);
    let lists: OccluderLists = occluders::build(scene, &tree, &view, &bvh, origin, &effects);
    check_lists(name, scene, &tree, &lists, per_piece)
}

/// [`check`] of given lists for `tree` (aspect 1).
fn check_lists(
    name: &str,
    scene: &Scene,
    tree: &RegionTree,
    lists: &OccluderLists,
    per_piece: usize,
) -> Tally {
    check_tests(name, scene, lists);
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
    let mut tally = Tally::default();
    for (pi, piece) in tree.pieces.iter().enumerate() {
        if tree.regions[piece.region].is_traced() {
            // Traced per pixel: every shadow ray of it walks the BVH, no list to check.
            continue;
        }
        for q in samples(&piece.polygon, &mut rng, per_piece) {
            check_point(name, scene, tree, lists, pi, q, &mut tally);
        }
    }
    tally
}

/// Checks that every face of every list has the shadow test that the GPU must run for it: that
/// of the face where it is now, for the pair's light, relative to the GPU origin (the eye).
fn check_tests(name: &str, scene: &Scene, lists: &OccluderLists) {
    let origin = scene.camera.eye;
    for (pi, &entry) in lists.pieces.iter().enumerate() {
        let PieceCells { first, stride, .. } = PieceCells::of(entry);
        let n = (PieceCells::of(entry).cells() * stride) as usize;
        for (i, &[at, count]) in lists.pairs[first as usize..first as usize + n].iter().enumerate() {
            if count == 0 || count >= SHADOWED {
                continue;
            }
            let light = i % stride as usize % scene.lights.len();
            for k in at as usize..(at + count) as usize {
                let face = lists.faces[k];
                let want = occluders::shadow_test(scene, face, scene.lights[light].position, origin);
                let from = lists.test_at[k] as usize;
                assert!(
                    lists.tests.get(from..from + want.len()) == Some(&want[..]),
                    "{name}: piece {pi}, pair {i}: face {face}'s shadow test for light {light} is not its \
                     test now: {:?} instead of {want:?}",
                    lists.tests.get(from..from + want.len())
                );
            }
        }
    }
}

/// Compares the lists of piece `pi` at NDC point `q` with the whole scene, adding to `tally`;
/// panics with the numbers on a disagreement.
fn check_point(
    name: &str,
    scene: &Scene,
    tree: &RegionTree,
    lists: &OccluderLists,
    pi: usize,
    q: DVec2,
    tally: &mut Tally,
) {
    let view = scene.camera.view(1.0);
    let lights = scene.lights.len();
    let path = &tree.regions[tree.pieces[pi].region].path;
    let cells = PieceCells::of(lists.pieces[pi]);
    let (first, stride) = (cells.first, cells.stride);
    let (x0, y0) = (i64::from(cells.x0), i64::from(cells.y0));
    let (across, down) = (i64::from(cells.across), i64::from(cells.down));
    let (cx, cy) = cell(q, cells.grid);
    let (dx, dy) = (cx - x0, cy - y0);
    assert!(
        (0..across).contains(&dx) && (0..down).contains(&dy),
        "{name}: point {q} of piece {pi} is in cell ({cx}, {cy}), outside the piece's cells \
         ({x0}, {y0}) + ({across}, {down})"
    );
    let base = first as usize + ((dy * across + dx) as usize) * stride as usize;
    for ShadowQuery { depth: k, face: f, point: p, light: i } in shadow_queries(scene, &view, path, q) {
        let light = &scene.lights[i];
        let [at, count] = lists.pairs[base + k * lights + i];
        let whole = occluded(scene, p, light.position, f);
        let (got, kind) = match count {
            // Not compared here: counted apart, so "compared" means compared.
            WALK_BVH => {
                tally.walked += 1;
                continue;
            }
            SHADOWED => {
                tally.shadowed += 1;
                (true, "fully shadowed pair")
            }
            0 => {
                tally.empty += 1;
                (false, "empty list")
            }
            n => {
                tally.listed += 1;
                let list = &lists.faces[at as usize..(at + n) as usize];
                (list.iter().any(|&g| blocks(scene, g, p, light.position)), "list")
            }
        };
        tally.queries += 1;
        assert_eq!(
            got, whole,
            "{name}: piece {pi} (path {path:?}) at NDC {q}, depth {k}, light {i}: the {kind} says \
             blocked = {got}, the whole scene says {whole} (hit point {p})"
        );
    }
}

fn scene_file(dir: &str, file: &str) -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(dir).join(file);
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped scenes with shadow-casting lights and the shadow stability scene (convex solids,
/// contacts, overflowing lists, a light in a face's plane): every compared query agrees, and
/// each kind of answer occurs.
#[test]
fn lists_answer_as_the_whole_scene_on_shadow_scenes() {
    let mut total = Tally::default();
    for (dir, file, level) in [
        ("scenes", "boxes-40.toml", 3),
        ("scenes", "diffuse-only.toml", 1),
        ("tests/scenes", "stab-shadows.toml", 2),
    ] {
        let scene = scene_file(dir, file);
        let t = check(file, &scene, level, 24);
        eprintln!("{file}: {t:?}");
        assert!(t.queries > 500, "{file}: only {} shadow queries were compared", t.queries);
        total.queries += t.queries;
        total.empty += t.empty;
        total.shadowed += t.shadowed;
        total.listed += t.listed;
        total.walked += t.walked;
    }
    assert!(
        total.empty > 0 && total.shadowed > 0 && total.listed > 0 && total.walked > 0,
        "some kind of answer never occurred: {total:?}"
    );
}

/// A build that makes cells only where the whole piece's beams decide its lights (as `exact`'s
/// closed-form route does), then completed for every other piece (as the per-pixel route and
/// exact-aa do): every compared query agrees, as the lists of a whole build do. Some pieces must
/// have been left whole, so the completion is exercised.
#[test]
fn lists_completed_after_a_decided_build_answer_as_the_whole_scene() {
    let mut scenes: Vec<(String, Scene, u32)> = vec![
        ("boxes-40".into(), scene_file("scenes", "boxes-40.toml"), 3),
        ("diffuse-only".into(), scene_file("scenes", "diffuse-only.toml"), 1),
        ("stab-shadows".into(), scene_file("tests/scenes", "stab-shadows.toml"), 2),
    ];
    for seed in 0..4u64 {
        let mut scene = testing::boxes_scene(seed, 8, 2);
        scene.lights = vec![
            Light { position: DVec3::new(3.0, 9.0, 2.0), intensity: DVec3::splat(80.0), shadows: true },
            Light { position: DVec3::new(-6.0, 2.0, -5.0), intensity: DVec3::splat(40.0), shadows: true },
        ];
        scenes.push((format!("random scene {seed}"), scene, 1 + (seed % 3) as u32));
    }
    let mut whole = 0;
    for (name, scene, level) in &scenes {
        let effects = Effects::all(*level);
        let tree: RegionTree = segment(scene, &SegmentParams::new(1.0, *level));
        let view = scene.camera.view(1.0);
        let origin = scene.camera.eye;
        let bvh = Bvh::build(scene, origin);
        let mut lists = occluders::build_reusing(
            scene,
            &tree,
            &view,
            &bvh,
            origin,
            &effects,
            None,
            occluders::Cells::Decided,
        );
        let left: Vec<usize> = (0..lists.whole.len()).filter(|&p| lists.whole[p]).collect();
        whole += left.len();
        occluders::complete(scene, &tree, &view, &bvh, origin, &effects, &mut lists, &left);
        assert!(!lists.has_whole(), "{name}: pieces left whole after completing them all");
        let t = check_lists(name, scene, &tree, &lists, 12);
        eprintln!("{name}: {} pieces completed; {t:?}", left.len());
        assert!(t.queries > 100, "{name}: only {} shadow queries were compared", t.queries);
    }
    assert!(whole > 100, "only {whole} pieces were left whole by the decided builds");
}

/// The off-screen caster scene (`common::OFF_SCREEN_CASTER`) with the caster moved by `dz`
/// along z and the slab by `dx` along x.
fn off_screen_caster(dz: f64, dx: f64) -> Scene {
    let scene = beamseg::scene::parse_scene(OFF_SCREEN_CASTER, std::path::Path::new("caster.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    moved(&moved(&scene, "caster", DVec3::new(0.0, 0.0, dz)), "slab", DVec3::new(dx, 0.0, 0.0))
}

/// The trees of two frames of one camera at `level`, the lists of the first, and those of the
/// second copied from the first's where they may be. Both are segmented as an animation's
/// frames are: with the world BSP of the objects that do not move, their faces put in.
fn two_frames(first: &Scene, second: &Scene, level: u32) -> [(RegionTree, OccluderLists); 2] {
    let effects = Effects::all(level);
    let params = SegmentParams::new(1.0, level);
    let origin = first.camera.eye;
    let view = first.camera.view(1.0);
    let range = |o: &beamseg::scene::ObjectInfo| o.first_face as u32..(o.first_face + o.face_count) as u32;
    let stays = |o: &beamseg::scene::ObjectInfo| {
        range(o).all(|f| first.faces[f as usize] == second.faces[f as usize])
    };
    let faces = |still: bool| first.objects.iter().filter(move |o| stays(o) == still).flat_map(range);
    let still = WorldBsp::build_of(first, faces(true).collect::<Vec<_>>().into_iter());
    let tree0 = segment_with_bsp(first, &still.with_faces(first, faces(false)), &params);
    let tree1 = segment_with_bsp(second, &still.with_faces(second, faces(false)), &params);
    let (bvh0, bvh1) = (Bvh::build(first, origin), Bvh::build(second, origin));
    let lists0 = occluders::build(first, &tree0, &view, &bvh0, origin, &effects);
    let prev = CarriedLists { scene: first, tree: &tree0, view, origin, effects: &effects, lists: &lists0 };
    let lists1 = occluders::build_reusing(
        second,
        &tree1,
        &view,
        &bvh1,
        origin,
        &effects,
        Some(&prev),
        occluders::Cells::Every,
    );
    [(tree0, lists0), (tree1, lists1)]
}

/// Two frames of a still camera and light; between them a box that casts a shadow into the view
/// from off the screen moves by 1.5 along z, so the segmentation stays the same and only the
/// shadow moves. Claim: the second frame's lists, copied from the first frame's wherever the
/// box (then or now) cannot meet a beam, answer as the whole scene does; many are copied and
/// some are found again; and a frame copying from an unchanged one copies every list, bit for
/// bit what a fresh build finds.
#[test]
fn lists_copied_from_the_frame_before_answer_as_the_whole_scene() {
    let (first, second) = (off_screen_caster(0.0, 0.0), off_screen_caster(1.5, 0.0));
    let [(tree0, lists0), (tree1, lists1)] = two_frames(&first, &second, 1);
    assert_eq!(tree0.pieces, tree1.pieces, "the box is off the screen: the segmentation should not change");
    let st = lists1.stats;
    assert!(
        st.reused > st.lists / 4 && st.reused < st.lists,
        "{} of {} lists copied: expected many but not all (the shadow moved)",
        st.reused,
        st.lists
    );
    let t = check_lists("off-screen caster moved", &second, &tree1, &lists1, 64);
    assert!(t.shadowed + t.listed > 100, "too few shadowed queries to see the shadow move: {t:?}");

    let [_, (_, again)] = two_frames(&first, &first, 1);
    assert_eq!(again.stats.reused, again.stats.lists, "an unchanged frame copies every list");
    let mut copied = again;
    copied.stats.reused = 0;
    assert!(copied == lists0, "lists copied from an unchanged frame differ from the fresh ones");
}

/// The off-screen caster moves as above, and a slab on the floor in view moves too, so that the
/// floor's pieces are cut anew. Claim: lists copied from previous pieces that hold the new ones
/// (not the same pieces) answer as the whole scene does, where the shadow moved across them.
#[test]
fn lists_copied_from_pieces_that_hold_the_new_ones_answer_as_the_whole_scene() {
    let (first, second) = (off_screen_caster(0.0, 0.0), off_screen_caster(1.5, 0.3));
    let [(tree0, _), (tree1, lists1)] = two_frames(&first, &second, 1);
    let changed =
        tree1.pieces.iter().filter(|p| !tree0.pieces.iter().any(|q| q.polygon == p.polygon)).count();
    assert!(changed > 0, "the slab's move cut no piece anew");
    let st = lists1.stats;
    eprintln!("{changed} of {} pieces cut anew; {st:?}", tree1.pieces.len());
    assert!(st.reused > 0 && st.reused < st.lists, "{} of {} lists copied", st.reused, st.lists);
    let t = check_lists("off-screen caster and slab moved", &second, &tree1, &lists1, 64);
    assert!(t.shadowed + t.listed > 100, "too few shadowed queries to see the shadow move: {t:?}");
}

/// Two frames of boxes-40, the mirror box `box-02` moved by 0.3 between them: the segmentation
/// changes around the box and in every mirror that shows it. Claim: the second frame's lists,
/// copied from the first frame's for pieces that are the same or that lie in a previous piece of
/// the same path, answer as the whole scene does.
#[test]
fn lists_copied_into_a_changed_segmentation_answer_as_the_whole_scene() {
    let first = scene_file("scenes", "boxes-40.toml");
    let second = moved(&first, "box-02", DVec3::new(0.0, 0.0, 0.3));
    let [(tree0, _), (tree1, lists1)] = two_frames(&first, &second, 3);
    let same = tree1.pieces.iter().filter(|p| tree0.pieces.iter().any(|q| q.polygon == p.polygon)).count();
    let st = lists1.stats;
    eprintln!("{same} of {} pieces unchanged; {st:?}", tree1.pieces.len());
    assert!(same < tree1.pieces.len(), "the segmentation did not change: nothing but copies is checked");
    assert!(st.reused > st.lists / 2 && st.reused < st.lists, "{} of {} lists copied", st.reused, st.lists);
    let t = check_lists("boxes-40, box-02 moved", &second, &tree1, &lists1, 24);
    assert!(t.queries > 500, "only {} shadow queries were compared", t.queries);

    // The first frame kept each piece's beams, which the second checked the movers against; a
    // first frame without them (as a segmentation over `KEEP_BEAMS` pieces keeps) has them
    // traced again, to the same lists.
    let effects = Effects::all(3);
    let (origin, view) = (first.camera.eye, first.camera.view(1.0));
    let (bvh0, bvh1) = (Bvh::build(&first, origin), Bvh::build(&second, origin));
    let mut lists0 = occluders::build(&first, &tree0, &view, &bvh0, origin, &effects);
    assert_eq!(lists0.piece_beams.len(), tree0.pieces.len(), "every piece's beams are kept");
    lists0.piece_beams.clear();
    let prev = CarriedLists { scene: &first, tree: &tree0, view, origin, effects: &effects, lists: &lists0 };
    let traced = occluders::build_reusing(
        &second,
        &tree1,
        &view,
        &bvh1,
        origin,
        &effects,
        Some(&prev),
        occluders::Cells::Every,
    );
    assert!(
        traced == lists1,
        "lists copied with beams traced again differ from those copied with kept beams"
    );
}

/// Seeded random scenes (boxes, mirrors, a floor; the builders' faces are not marked as convex
/// solids, so every face of the beam is listed) under two shadow-casting lights, levels 1 to 3.
#[test]
fn lists_answer_as_the_whole_scene_on_random_scenes() {
    for seed in 0..12u64 {
        let mut scene = testing::boxes_scene(seed, 8, 2);
        scene.lights = vec![
            Light { position: DVec3::new(3.0, 9.0, 2.0), intensity: DVec3::splat(80.0), shadows: true },
            Light { position: DVec3::new(-6.0, 2.0, -5.0), intensity: DVec3::splat(40.0), shadows: true },
        ];
        let level = 1 + (seed % 3) as u32;
        let t = check(&format!("random scene {seed}"), &scene, level, 8);
        assert!(t.queries > 0, "random scene {seed}: nothing compared ({} left to the BVH walk)", t.walked);
        assert_eq!(t.empty + t.shadowed + t.listed, t.queries, "random scene {seed}: {t:?}");
    }
}

/// The rows of `occluders::shadow_test`, evaluated in f64, decide as `intersect_face` does for
/// random segments from points around a face to a light (away from rounding-level ties), and two
/// faces that share an edge get exactly opposite rows for it, so that no segment slips between.
#[test]
fn shadow_tests_match_the_intersection_and_are_watertight() {
    let scene = scene_file("scenes", "boxes-40.toml");
    let origin = scene.camera.eye;
    let light = scene.lights[0].position;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut compared = 0;
    for (g, face) in scene.faces.iter().enumerate() {
        let rows = occluders::shadow_test(&scene, g as u32, light, origin);
        let (plane, info) = (rows[0], rows[1]);
        assert_eq!(info[1].to_bits() as usize, face.vertices.len(), "face {g}: edge count");
        let c = face.centroid();
        let r = face.vertices.iter().map(|v| (*v - c).length()).fold(0.0, f64::max);
        for _ in 0..20 {
            // A point beyond the face as seen from the light, near the face's shadow.
            let x = c + DVec3::new(
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            ) * r;
            let p = light + (x - light) * rng.random_range(1.05..1.6);
            let pr = p - origin;
            let f = |row: [f32; 4]| {
                DVec3::new(f64::from(row[0]), f64::from(row[1]), f64::from(row[2])).dot(pr)
                    - f64::from(row[3])
            };
            let dp = f(plane);
            let t = dp / (dp - f64::from(info[0]));
            let edges: Vec<f64> = rows[2..].iter().map(|&row| f(row)).collect();
            let tie = edges.iter().any(|e| e.abs() < 1e-4 * r) || (t - 0.5).abs() > 0.5 - 1e-3;
            if tie {
                continue;
            }
            let by_rows =
                t > f64::from(SHADOW_EPS as f32) && t < 1.0 - SHADOW_EPS && edges.iter().all(|&e| e <= 0.0);
            assert_eq!(
                by_rows,
                blocks(&scene, g as u32, p, light),
                "face {g}, point {p}: rows and intersection disagree"
            );
            compared += 1;
        }
    }
    assert!(compared > 1000, "only {compared} segments compared");
    // Shared edges: the same two endpoints in two faces of one object.
    let mut shared = 0;
    for (a, fa) in scene.faces.iter().enumerate() {
        for (b, fb) in scene.faces.iter().enumerate().skip(a + 1) {
            if fa.object != fb.object {
                continue;
            }
            for (i, &u) in fa.vertices.iter().enumerate() {
                let v = fa.vertices[(i + 1) % fa.vertices.len()];
                let Some(j) = (0..fb.vertices.len())
                    .find(|&j| fb.vertices[j] == v && fb.vertices[(j + 1) % fb.vertices.len()] == u)
                else {
                    continue;
                };
                let ra = occluders::shadow_test(&scene, a as u32, light, origin)[2 + i];
                let rb = occluders::shadow_test(&scene, b as u32, light, origin)[2 + j];
                // Only edges the light sees between the two faces (not a silhouette) must flip.
                let cb = fb.centroid() - origin;
                let side = |row: [f32; 4], x: DVec3| {
                    DVec3::new(f64::from(row[0]), f64::from(row[1]), f64::from(row[2])).dot(x)
                        - f64::from(row[3])
                };
                if side(ra, cb) > 0.0 {
                    assert_eq!(ra.map(|x| -x), rb, "faces {a} and {b}: edge rows are not exact opposites");
                    shared += 1;
                }
            }
        }
    }
    assert!(shared > 100, "only {shared} shared edges checked");
}

/// boxes-40 with its mirror box `box-02` keyed to slide 1.5 along z over 30 frames, frames 0 to
/// 3 segmented as `animate` segments them (the world BSP of the other objects, built at frame 1,
/// with the box's faces put in) and each frame's lists copied from the frame before. Claim: every
/// list's faces carry their shadow test of now, also a moved face that a copied list keeps (one
/// that its old beam's test admitted though it cannot meet the beam), and the lists answer as
/// the whole scene does.
#[test]
fn lists_copied_along_an_animation_test_each_face_where_it_is_now() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/boxes-40.toml"))
            .unwrap();
    let keyed = dir.path().join("boxes-40-moving.toml");
    let keys = "\n[[keyframe]]\nframe = 0\nobjects = { box-02 = { translate = [0.0, 0.0, 0.0] } }\n\n\
                [[keyframe]]\nframe = 29\nobjects = { box-02 = { translate = [0.0, 0.0, 1.5] } }\n";
    std::fs::write(&keyed, text + keys).unwrap();
    let anim = beamseg::scene::Animation::load(&keyed).unwrap_or_else(|e| panic!("{e}"));
    let frames: Vec<Scene> = (0..4).map(|f| anim.scene_at(f).unwrap()).collect();
    let effects = Effects::of(&frames[0], 3);
    let params = SegmentParams::new(1.0, 3).with_floor(1.0, 512, 512);
    let (origin, view) = (frames[0].camera.eye, frames[0].camera.view(1.0));
    let o = frames[0].objects.iter().find(|o| o.name == "box-02").unwrap();
    let mover = o.first_face as u32..(o.first_face + o.face_count) as u32;
    let others: Vec<u32> = (0..frames[0].faces.len() as u32).filter(|f| !mover.contains(f)).collect();
    let still = WorldBsp::build_of(&frames[1], others.into_iter());
    let mut prev: Option<(RegionTree, OccluderLists)> = None;
    for (k, s) in frames.iter().enumerate() {
        let tree = segment_with_bsp(s, &still.with_faces(s, mover.clone()), &params);
        let bvh = Bvh::build(s, origin);
        let lists = match &prev {
            None => occluders::build(s, &tree, &view, &bvh, origin, &effects),
            Some((pt, pl)) => {
                let p = CarriedLists {
                    scene: &frames[k - 1],
                    tree: pt,
                    view,
                    origin,
                    effects: &effects,
                    lists: pl,
                };
                occluders::build_reusing(
                    s,
                    &tree,
                    &view,
                    &bvh,
                    origin,
                    &effects,
                    Some(&p),
                    occluders::Cells::Every,
                )
            }
        };
        let t = check_lists(&format!("boxes-40 moving, frame {k}"), s, &tree, &lists, 8);
        assert!(t.queries > 500, "frame {k}: only {} shadow queries were compared", t.queries);
        if k > 0 {
            let st = lists.stats;
            assert!(st.reused > st.lists / 2, "frame {k}: {} of {} lists copied", st.reused, st.lists);
        }
        prev = Some((tree, lists));
    }
}

/// A generated 4,000-triangle sphere on a floor beside a mirror, one shadow light (the mesh
/// benchmarks' scene). Claims:
/// * every compared query agrees with the whole scene, lists longer than `MAX_LIST` included;
/// * a lit sphere face lists none of its neighbours where the light stands well above its plane
///   (the shadow rays start clear of them), so most of the sphere's lists are empty (without
///   that cap, 3% of them are: every other list holds the neighbours);
/// * `walk_cells` holds exactly the cells of each walk piece where a pair the shading reads
///   walks the BVH;
/// * a face turned away from the light (no pixel of it asks for a shadow ray) gets no list for
///   it: on the sphere's dark side those were long ones, through the sphere;
/// * cells whose lists would be long are split into finer ones, down to the finest grid, and the
///   comparison with the whole scene covers those too.
#[test]
fn a_fine_sphere_lists_no_neighbours_and_its_walk_cells_are_those_that_walk() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = beamseg::meshgen::write_scene(dir.path(), beamseg::meshgen::Shape::Sphere, 4000)
        .expect("write the mesh scene");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let level = 2;
    let effects = Effects::all(level);
    let tree: RegionTree = segment(&scene, &SegmentParams::new(1.0, level));
    let origin = scene.camera.eye;
    let bvh = Bvh::build(&scene, origin);
    let lists = occluders::build(&scene, &tree, &scene.camera.view(1.0), &bvh, origin, &effects);
    let t = check_lists("sphere 4k", &scene, &tree, &lists, 3);
    let shifts: Vec<u32> = lists.pieces.iter().map(|&e| PieceCells::of(e).shift()).collect();
    let refined = shifts.iter().filter(|&&s| s > 0).count();
    let finest = shifts.iter().filter(|&&s| s == occluders::MAX_GRID_SHIFT).count();
    eprintln!("sphere 4k: {t:?}, {:?}; {refined} pieces on finer cells, {finest} on the finest", lists.stats);
    assert!(refined > 0 && finest > 0, "{refined} pieces refined, {finest} to the finest grid: not checked");
    assert!(t.queries > 5000 && t.listed > 0, "too few queries compared: {t:?}");

    let lights = scene.lights.len();
    let (mut own, mut faces, mut sphere_lists, mut sphere_empty, mut long) = (0, 0, 0, 0, 0);
    let (mut behind, mut behind_listed) = (0, 0);
    let mut walking = Vec::new();
    for (pi, &entry) in lists.pieces.iter().enumerate() {
        let path = &tree.regions[tree.pieces[pi].region].path;
        let cells = PieceCells::of(entry);
        let (first, stride) = (cells.first, cells.stride);
        for cell in 0..cells.cells() {
            let mut walks = false;
            for (k, &f) in path.iter().enumerate().take_while(|&(_, &f)| f != BACKGROUND) {
                let face = &scene.faces[f as usize];
                if scene.materials[face.material].kd <= 0.0 {
                    continue;
                }
                for i in 0..lights {
                    let [at, count] = lists.pairs[(first + cell * stride) as usize + k * lights + i];
                    if face.plane.distance(scene.lights[i].position) < -1e-3 * scene.extent() {
                        // Turned away from the light: no pixel asks, so no list is made.
                        behind += 1;
                        behind_listed += usize::from([at, count] != [0, 0]);
                        continue;
                    }
                    walks |= count == WALK_BVH;
                    if count >= SHADOWED {
                        continue;
                    }
                    let list = &lists.faces[at as usize..(at + count) as usize];
                    own += list.iter().filter(|&&g| scene.faces[g as usize].object == face.object).count();
                    faces += list.len();
                    long += usize::from(list.len() > occluders::MAX_LIST);
                    if face.object == 0 {
                        sphere_lists += 1;
                        sphere_empty += usize::from(list.is_empty());
                    }
                }
            }
            if walks {
                let (cx, cy) = cells.cell(cell);
                walking.push([pi as u32, cx | (cy << 16)]);
            }
        }
    }
    eprintln!(
        "sphere 4k: {sphere_empty} of {sphere_lists} sphere lists empty, {own} of {faces} listed faces \
         the shaded face's object's, {long} lists longer than {}",
        occluders::MAX_LIST
    );
    assert!(
        2 * sphere_empty > sphere_lists,
        "only {sphere_empty} of the sphere's {sphere_lists} lists are empty: its faces list their neighbours"
    );
    assert!(long > 0, "no list is longer than MAX_LIST: the long lists were not checked");
    assert!(
        behind > 1000 && behind_listed == 0,
        "{behind_listed} of {behind} pairs of faces turned away from the light hold a list or a walk"
    );
    assert!(!walking.is_empty(), "no cell walks the BVH: the check below checks nothing");
    assert_eq!(lists.walk_cells, walking, "walk_cells are not the cells whose read pairs walk");
}
