//! The trace fallback: a segmented mode traces every pixel where segmenting would cost more than
//! it saves (many leaf pieces per pixel), says so in its statistics, and then gives exactly the
//! image of its ground truth; where the pieces are few it segments as always.

use crate::gpu_common;

use beamseg::meshgen::{self, Shape};
use beamseg::render::renderer::{trace_fallback, Mode, RenderOptions, Renderer, FALLBACK_MIN_PIECES};
use beamseg::scene::{load_scene, Effects, Scene};
use gpu_common::{shipped_scenes, with_gpu};

/// The mesh-scale scene with a generated sphere of `triangles` triangles.
fn sphere_scene(triangles: usize) -> Scene {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = meshgen::write_scene(dir.path(), Shape::Sphere, triangles).expect("write the mesh scene");
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The rule at its edges, as documented: a segmented mode traces from more than one leaf piece
/// per 100 pixels (`exact`) or per 40 (`exact-aa`, `flat`, `interp`), and only from
/// `FALLBACK_MIN_PIECES` pieces on. Claim: at exactly one piece per 100 (40) pixels it segments,
/// one pixel fewer and it traces; one piece below the minimum it segments at any density. So
/// neither threshold nor the minimum can move without this failing.
#[test]
fn the_thresholds_are_one_piece_per_100_and_per_40_pixels_from_the_minimum_on() {
    let n = FALLBACK_MIN_PIECES + 1_000;
    for (mode, per_piece) in
        [(Mode::Exact, 100u64), (Mode::ExactAa, 40), (Mode::Flat, 40), (Mode::Interp, 40)]
    {
        let edge = n as u64 * per_piece;
        assert_eq!(
            trace_fallback(mode, n, edge, false),
            None,
            "{mode:?}: {n} pieces on {edge} pixels traced"
        );
        let why = trace_fallback(mode, n, edge - 1, false);
        assert!(
            why.as_deref().is_some_and(|w| w.contains(&format!("one per {per_piece}"))),
            "{mode:?}: {n} pieces on {} pixels: {why:?}",
            edge - 1
        );
        let few = FALLBACK_MIN_PIECES - 1;
        assert_eq!(trace_fallback(mode, few, 1, false), None, "{mode:?}: {few} pieces on one pixel traced");
        assert!(
            trace_fallback(mode, FALLBACK_MIN_PIECES, 1, false).is_some(),
            "{mode:?}: the minimum itself"
        );
    }
}

/// The rule: few pieces never fall back whatever the size; many pieces per pixel do, `exact` at
/// a lower density than the others; the reference and the region map never do.
#[test]
fn the_rule_weighs_pieces_against_pixels_per_mode() {
    let small = FALLBACK_MIN_PIECES - 1;
    assert_eq!(trace_fallback(Mode::Exact, small, 16, false), None, "below the minimum nothing falls back");
    let n = 15_000;
    let px = 1024 * 1024;
    // 15k pieces on 1M pixels: one per 70 pixels, above exact's 1/100 and below the others' 1/40.
    assert!(trace_fallback(Mode::Exact, n, px, false).is_some());
    for m in [Mode::ExactAa, Mode::Flat, Mode::Interp] {
        assert_eq!(trace_fallback(m, n, px, false), None, "{m:?}");
    }
    assert!(trace_fallback(Mode::Flat, n, px / 2, false).is_some());
    for m in [Mode::Regions, Mode::Reference, Mode::ReferenceAa] {
        assert_eq!(trace_fallback(m, n, 1, false), None, "{m:?} never falls back");
    }
    let why = trace_fallback(Mode::Exact, n, px, true).expect("falls back");
    assert!(why.contains("predicted") && why.contains("reference"), "the reason names the prediction: {why}");
}

/// A 9,800-triangle sphere at 64x64: about 29k predicted pieces for 4,096 pixels. Claim: `exact`
/// and `flat` trace every pixel without segmenting (no tree is made, no segmentation time), say
/// why in `fallback`, and give the reference image bit for bit; `exact-aa` gives `reference-aa`'s;
/// with the fallback off, `exact` segments.
#[test]
fn a_dense_mesh_at_a_small_size_is_traced_and_equals_the_reference() {
    let scene = sphere_scene(9_800);
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 3)).expect("renderer");
        let opts = RenderOptions::default();
        let reference = r.render(Mode::Reference, 64, 64, &opts).expect("reference");
        for mode in [Mode::Exact, Mode::Flat] {
            let out = r.render(mode, 64, 64, &opts).expect("render");
            let why = out.stats.fallback.as_deref().unwrap_or_else(|| panic!("{mode:?} did not fall back"));
            assert!(why.contains("leaf pieces"), "{mode:?}: reason {why:?}");
            assert_eq!(out.stats.segment_ms, 0.0, "{mode:?}: predicted, so nothing was segmented");
            assert!(r.tree(1.0).is_none(), "{mode:?}: no segmentation was made");
            assert!(
                out.pixels.colors == reference.pixels.colors,
                "{mode:?}: the traced image differs from the reference"
            );
        }
        let opts_aa = RenderOptions { aa: 2, ..RenderOptions::default() };
        let truth = r.render(Mode::ReferenceAa, 64, 64, &opts_aa).expect("reference-aa");
        let aa = r.render(Mode::ExactAa, 64, 64, &opts_aa).expect("exact-aa");
        assert!(aa.stats.fallback.is_some(), "exact-aa falls back too");
        assert!(aa.pixels.colors == truth.pixels.colors, "exact-aa traced differs from reference-aa");
        let forced = RenderOptions { allow_fallback: false, ..RenderOptions::default() };
        let seg = r.render(Mode::Exact, 64, 64, &forced).expect("exact without fallback");
        assert_eq!(seg.stats.fallback, None);
        // The floor (1 px of 64x64) leaves the sub-pixel pieces to traced leaves: still thousands.
        assert!(seg.stats.pieces > 2_000 && seg.stats.segment_ms > 0.0, "segmented: {:?}", seg.stats);
        assert!(seg.stats.traced_leaves > 0, "a dense mesh at 64x64 has traced leaves: {:?}", seg.stats);
    });
}

/// The shipped scenes at 64x64 (their pieces are a few thousand at most). Claim: no mode falls back.
#[test]
fn shipped_scenes_never_fall_back() {
    with_gpu(|gpu| {
        for (name, scene) in shipped_scenes() {
            let mut r =
                Renderer::new(gpu, &scene, Effects::of(&scene, scene.settings.max_level)).expect("renderer");
            for mode in [Mode::Flat, Mode::Exact] {
                let out = r.render(mode, 64, 64, &RenderOptions::default()).expect("render");
                assert_eq!(out.stats.fallback, None, "{name} {mode:?}: {} pieces", out.stats.pieces);
            }
        }
    });
}

/// A closed box of mirrors with the eye inside, at level 64, under a piece limit of 3,000 (below
/// the density rule's minimum, so only the limit can make it trace).
/// Claims: the segmentation stops at the limit (bounded memory), says where, and still tiles the
/// screen exactly once; `exact` then traces every pixel and equals the reference.
#[test]
fn a_piece_limit_bounds_deep_mirror_recursion_and_the_render_traces() {
    use beamseg::segment::{segment, SegmentParams};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/stab-mirror-box.toml");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let params = SegmentParams { max_pieces: 3_000, ..SegmentParams::new(1.0, 64) };
    let tree = segment(&scene, &params);
    let why = tree.stats.truncated.as_deref().expect("level 64 needs more than 3,000 pieces");
    assert!(why.contains("3000") && tree.stats.max_level_reached < 64, "{why}");
    // The last level may finish its started steps: the bound is the limit plus one step's pieces.
    assert!(tree.pieces.len() < 10_000, "{} pieces under a limit of 3,000", tree.pieces.len());
    for (x, y) in [(0.1f32, 0.2f32), (-0.7, 0.4), (0.93, -0.88)] {
        let p = tree.classify(x, y);
        assert!(tree.piece_contains(p, x, y), "({x}, {y}) is not in the piece the walk finds");
    }
    with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, 64)).expect("renderer");
        r.set_max_pieces(3_000);
        let exact = r.render(Mode::Exact, 48, 48, &RenderOptions::default()).expect("exact");
        let why = exact.stats.fallback.as_deref().expect("a truncated segmentation is not rendered");
        assert!(why.contains("stopped at level"), "{why}");
        let reference = r.render(Mode::Reference, 48, 48, &RenderOptions::default()).expect("reference");
        assert!(
            exact.pixels.colors == reference.pixels.colors,
            "the traced image differs from the reference"
        );
    });
}

/// A scene whose first level alone would pass the piece limit is refused for segmentation before
/// anything is allocated, with the face count and the estimate (a million-triangle mesh under the
/// default limit); smaller scenes are not.
#[test]
fn scenes_too_large_to_segment_are_refused_with_the_estimate() {
    use beamseg::render::renderer::too_large_to_segment;
    use beamseg::segment::DEFAULT_MAX_PIECES;
    let why = too_large_to_segment(1_000_000, DEFAULT_MAX_PIECES).expect("a million faces is too many");
    assert!(why.contains("1000000 faces") && why.contains("3000000 pieces") && why.contains("MiB"), "{why}");
    assert_eq!(too_large_to_segment(160_000, DEFAULT_MAX_PIECES), None);
    assert!(too_large_to_segment(40_000, 100_000).is_some(), "the limit is the caller's");
}

/// Every shipped, glTF, mesh and stability scene, at 61 x 37 (bins cut at the right and bottom
/// edges), whole and in tiles of 24 x 16, the fallback forced by a piece limit of one; with one
/// sample a pixel, and with 3 x 3 (the tiles then in bands of one sample). Claim: the reference,
/// `reference-aa` and the fallbacks of `exact` and `exact-aa` take their first level from the bins
/// of projected faces (the pass `trace_visible`, render::visible) and give the colours and path
/// ids of the ground truth whose every ray walks the BVH (`bins` off) bit for bit; a scene with
/// glass is traced by that walk.
#[test]
fn first_levels_from_projected_faces_are_the_bvh_walks_image_bit_for_bit() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for (dir, exts) in
        [("scenes", &["toml", "gltf"][..]), ("scenes/mesh", &["toml"]), ("tests/scenes", &["toml"])]
    {
        for e in std::fs::read_dir(root.join(dir)).unwrap_or_else(|e| panic!("{dir}: {e}")) {
            let p = e.expect("directory entry").path();
            if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() > 20, "{} scene files", files.len());
    let (w, h) = (61, 37);
    with_gpu(|gpu| {
        let mut binned = 0;
        for path in &files {
            let name = path.strip_prefix(root).unwrap_or(path).display().to_string();
            let scene = load_scene(path).unwrap_or_else(|e| panic!("{e}"));
            let effects = Effects::of(&scene, scene.settings.max_level);
            let glass = effects.refraction;
            let mut r = Renderer::new(gpu, &scene, effects).unwrap_or_else(|e| panic!("{name}: {e}"));
            r.set_max_pieces(1);
            for (truth, fallback, aa) in
                [(Mode::Reference, Mode::Exact, 1), (Mode::ReferenceAa, Mode::ExactAa, 3)]
            {
                let walked = RenderOptions { bins: false, aa, ..RenderOptions::default() };
                let reference = r.render(truth, w, h, &walked).expect("reference");
                assert!(
                    reference.stats.passes.iter().all(|p| p.name == "trace_reference"),
                    "{name} {truth:?}: without bins, {:?}",
                    reference.stats.passes
                );
                for (mode, tile) in
                    [truth, fallback].into_iter().flat_map(|m| [(m, None), (m, Some((24, 16)))])
                {
                    let sample_band = tile.map(|_| 1);
                    let opts = RenderOptions { tile, aa, sample_band, ..RenderOptions::default() };
                    let out = r.render(mode, w, h, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
                    assert_eq!(
                        out.stats.fallback.is_some(),
                        mode == fallback,
                        "{name}: the piece limit of one forces {fallback:?}'s fallback, and only its"
                    );
                    let visible = out.stats.passes.iter().any(|p| p.name == "trace_visible");
                    assert_eq!(visible, !glass, "{name} {mode:?} {tile:?}: passes {:?}", out.stats.passes);
                    binned += usize::from(visible);
                    let off = |a: &[f32], b: &[f32]| {
                        a.iter().zip(b).filter(|(x, y)| x.to_bits() != y.to_bits()).count()
                    };
                    let colors = off(
                        bytemuck::cast_slice(&out.pixels.colors),
                        bytemuck::cast_slice(&reference.pixels.colors),
                    );
                    let ids =
                        out.pixels.ids.iter().zip(&reference.pixels.ids).filter(|(a, b)| a != b).count();
                    assert!(
                        colors == 0 && ids == 0,
                        "{name} {mode:?} {tile:?}: {colors} colour words and {ids} path ids of {} pixels differ from the BVH walk's",
                        w * h
                    );
                }
            }
        }
        assert!(binned >= 160, "only {binned} renders took their first level from bins");
    });
}
