//! `exact`'s closed form (src/closed_form.rs) against the per-level arithmetic it replaces: at
//! random points of every piece of the shipped, programmatic and stability scenes (deep mirror
//! levels and grazing views included), the hit points that the closed form's `f32` constants give
//! match those of intersecting the path's planes one level after another in `f64`.

use crate::common::all_scenes;
use beamseg::closed_form::{self, MAX_LEVELS};
use beamseg::path::BACKGROUND;
use beamseg::render::layout::gpu_origin;
use beamseg::scene::{load_scene, Effects, Scene};
use beamseg::segment::{segment, SegmentParams};
use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use std::path::Path;

/// The scenes: shipped and programmatic ones, and every stability scene at its own level.
fn scenes() -> Vec<(String, Scene)> {
    let mut v = all_scenes();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in files {
        let scene = load_scene(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        v.push((f.file_name().unwrap().to_string_lossy().into_owned(), scene));
    }
    v
}

/// Hit points of `path` for the unit direction `d` from `eye`, level after level in `f64`.
fn per_level(scene: &Scene, eye: DVec3, d: DVec3, path: &[u32]) -> Vec<DVec3> {
    let (mut o, mut d) = (eye, d);
    let mut hits = Vec::new();
    for &f in path.iter().take_while(|&&f| f != BACKGROUND) {
        let plane = scene.faces[f as usize].plane;
        let t = (plane.d - plane.normal.dot(o)) / plane.normal.dot(d);
        let p = o + d * t;
        hits.push(p);
        d -= 2.0 * plane.normal.dot(d) * plane.normal;
        o = p;
    }
    hits
}

#[test]
fn closed_form_hits_match_the_per_level_arithmetic() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let mut report = Vec::new();
    let mut worst_all = 0.0f64;
    let mut deepest = 0usize;
    for (name, scene) in scenes() {
        let aspect = 1.0;
        let tree = segment(&scene, &SegmentParams::for_scene(&scene, aspect));
        let view = scene.camera.view(aspect);
        let origin = gpu_origin(&scene);
        let effects = Effects::of(&scene, scene.settings.max_level);
        let forms = closed_form::build(&scene, &tree, &view, origin, &effects);
        let mut worst = 0.0f64;
        let mut tested = 0usize;
        for (slot, &leaf) in tree.leaves.iter().enumerate() {
            let region = &tree.regions[leaf];
            for &p in &region.pieces {
                let poly = &tree.pieces[p].polygon;
                for _ in 0..4 {
                    // A random convex combination of the piece's vertices: a point inside it.
                    let w: Vec<f64> = poly.iter().map(|_| rng.random::<f64>() + 1e-3).collect();
                    let sum: f64 = w.iter().sum();
                    let q: DVec2 = poly.iter().zip(&w).map(|(v, w)| *v * *w).sum::<DVec2>() / sum;
                    let d = view.ray_dir(q).normalize();
                    let Some(cf) = forms.hit_points(slot, d.as_vec3(), origin, scene.lights.len()) else {
                        continue;
                    };
                    let exact = per_level(&scene, view.eye, d, &region.path);
                    assert_eq!(
                        cf.len(),
                        exact.len(),
                        "{name}: leaf {slot} has {} hits in closed form",
                        cf.len()
                    );
                    for (a, b) in cf.iter().zip(&exact) {
                        // Relative to the distance travelled: what f32 positions can resolve.
                        let scale = (*b - view.eye).length().max(scene.extent() * 1e-3);
                        worst = worst.max((*a - *b).length() / scale);
                    }
                    deepest = deepest.max(cf.len());
                    tested += 1;
                }
            }
        }
        worst_all = worst_all.max(worst);
        report.push(format!("{name}: {tested} points, worst relative hit error {worst:.2e}"));
    }
    let report = report.join("\n");
    eprintln!("{report}");
    assert!(deepest >= 4, "no path of 4 or more faces was tested (deepest {deepest}):\n{report}");
    assert!(deepest <= MAX_LEVELS, "a path of {deepest} faces was given a closed form");
    // Measured: 1.4e-5 at worst (the mirror room, 6 faces deep), 1e-7..3e-6 elsewhere.
    assert!(worst_all < 1e-4, "closed-form hit points off by {worst_all:.2e} of the distance:\n{report}");
}

#[test]
fn paths_longer_than_the_closed_form_fall_back_to_the_per_level_arithmetic() {
    // The hall of mirrors at level 12: paths of up to 12 faces, more than the closed form takes.
    let scene =
        load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/stab-hall-of-mirrors.toml"))
            .unwrap();
    let tree = segment(&scene, &SegmentParams::new(1.0, 12));
    let view = scene.camera.view(1.0);
    let effects = Effects::of(&scene, 12);
    let forms = closed_form::build(&scene, &tree, &view, gpu_origin(&scene), &effects);
    let long: Vec<usize> = (0..tree.leaves.len())
        .filter(|&s| {
            let path = &tree.regions[tree.leaves[s]].path;
            path.iter().filter(|&&f| f != BACKGROUND).count() > MAX_LEVELS
        })
        .collect();
    assert!(!long.is_empty(), "the hall of mirrors has no path longer than {MAX_LEVELS} faces");
    for s in &long {
        assert!(
            forms.fallback.contains(&(*s as u32)),
            "leaf {s} (a path of more than {MAX_LEVELS} faces) has a closed form"
        );
    }
}
