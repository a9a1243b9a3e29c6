//! Region counts and the shape of the region tree: cube-mirror at level 1 has one region per
//! visible face plus the background (7 with the paper's view: 3 cube faces, 3 plate faces,
//! background); counts are stable under a 1e-9 relative perturbation of the scene; the tree's
//! structure, statistics, exports and GPU tables are consistent.

use crate::common;

use beamseg::geometry::{pixel_centre_f32, side};
use beamseg::path::BACKGROUND;
use beamseg::scene::Scene;
use beamseg::segment::{export, segment, tables, testing, SegmentParams, LEAF};
use std::collections::BTreeSet;

/// Faces the reference tracer sees at level 1 on a `n` x `n` grid.
fn traced_level1_faces(scene: &Scene, n: u32) -> BTreeSet<u32> {
    common::traced_paths(scene, 1.0, n, n, 1).into_iter().map(|p| p[0]).collect()
}

fn check_cube_mirror(name: &str, scene: &Scene, cube: usize, plate: usize) {
    let tree = segment(scene, &SegmentParams::new(1.0, 1));
    let faces: Vec<Option<u32>> = tree.regions.iter().map(|r| r.face).collect();
    let of_object =
        |o: usize| faces.iter().flatten().filter(|&&f| scene.faces[f as usize].object == o).count();
    assert_eq!(
        (tree.regions.len(), of_object(cube), of_object(plate), faces.iter().filter(|f| f.is_none()).count()),
        (7, 3, 3, 1),
        "{name}: level 1 must have 3 cube regions, 3 plate regions and the background; got faces {faces:?}"
    );
    let seen: BTreeSet<u32> = faces.iter().map(|f| f.unwrap_or(BACKGROUND)).collect();
    assert_eq!(seen, traced_level1_faces(scene, 256), "{name}: regions are not the faces the tracer sees");
}

#[test]
fn cube_mirror_at_level_1_has_one_region_per_visible_face_plus_background() {
    check_cube_mirror("cube-mirror (programmatic)", &testing::cube_mirror(), 1, 0);
    let scene = common::shipped_scene("cube-mirror");
    let cube = scene.objects.iter().position(|o| o.name == "cube").expect("cube-mirror has an object `cube`");
    let plate = scene.objects.iter().position(|o| o.name.contains("plate")).expect("cube-mirror has a plate");
    check_cube_mirror("scenes/cube-mirror.toml", &scene, cube, plate);
}

#[test]
fn every_scene_has_one_region_per_face_the_tracer_sees_at_level_1() {
    for (name, scene) in common::all_scenes() {
        let tree = segment(&scene, &SegmentParams::new(1.0, 1));
        let regions: BTreeSet<u32> = tree.regions.iter().map(|r| r.face.unwrap_or(BACKGROUND)).collect();
        assert_eq!(regions.len(), tree.regions.len(), "{name}: two level-1 regions with one face");
        let traced = traced_level1_faces(&scene, 256);
        // Every traced face is a region; a region the grid misses must be smaller than a pixel.
        assert!(
            traced.is_subset(&regions),
            "{name}: traced faces {traced:?} are not all regions {regions:?}"
        );
        for r in &tree.regions {
            let f = r.face.unwrap_or(BACKGROUND);
            assert!(
                traced.contains(&f) || r.area < 4.0 / 256.0 / 256.0 * 4.0,
                "{name}: region of face {f} has area {} but no pixel",
                r.area
            );
        }
    }
}

#[test]
fn region_counts_are_stable_under_a_1e_9_relative_perturbation() {
    for (name, scene) in common::all_scenes() {
        for level in 1..=4 {
            let base = segment(&scene, &SegmentParams::new(1.0, level));
            for seed in 1..=6 {
                let p = testing::perturbed(&scene, 1e-9, seed);
                let t = segment(&p, &SegmentParams::new(1.0, level));
                assert_eq!(
                    (&t.stats.regions_per_level, t.leaves.len()),
                    (&base.stats.regions_per_level, base.leaves.len()),
                    "{name} level {level}, perturbation seed {seed}: region counts changed"
                );
            }
        }
    }
}

#[test]
fn region_trees_are_well_formed_on_every_scene_and_level() {
    for (name, scene) in common::all_scenes() {
        for level in 1..=5 {
            let tree = segment(&scene, &SegmentParams::new(1.0, level));
            if let Err(e) = common::check_invariants(&scene, &tree) {
                panic!("{name} level {level}: {e}");
            }
        }
    }
}

#[test]
fn regions_with_the_same_path_are_one_region_of_several_pieces() {
    for (name, scene) in common::all_scenes() {
        let tree = segment(&scene, &SegmentParams::new(1.0, 4));
        let paths: BTreeSet<&[u32]> = tree.regions.iter().map(|r| r.path.as_slice()).collect();
        assert_eq!(paths.len(), tree.regions.len(), "{name}: a path appears in two regions");
        assert!(tree.pieces.len() >= tree.leaves.len(), "{name}: fewer pieces than leaves");
        println!(
            "{name}: {} leaf regions in {} pieces, {} lines",
            tree.leaves.len(),
            tree.pieces.len(),
            tree.lines.len()
        );
    }
}

#[test]
fn cut_lines_are_stored_once() {
    let tree = segment(&testing::boxes_scene(5, 8, 2), &SegmentParams::new(1.0, 3));
    let keys: BTreeSet<[u32; 3]> =
        tree.lines.iter().map(|l| [l.a, l.b, l.c].map(|v| if v == 0.0 { 0 } else { v.to_bits() })).collect();
    assert_eq!(keys.len(), tree.lines.len(), "duplicate lines in the table");
}

#[test]
fn the_gpu_tables_classify_like_the_tree() {
    let scene = testing::cube_mirror();
    let tree = segment(&scene, &SegmentParams::new(1.0, 3));
    let t = tables::pack(&tree);
    assert_eq!(t.pieces.len(), tree.pieces.len());
    assert_eq!(t.leaves.len(), tree.leaves.len());
    assert_eq!(std::mem::size_of::<tables::GpuLeaf>(), 32);
    assert_eq!(std::mem::size_of::<tables::GpuPiece>(), 32);
    let (w, h) = (97, 61);
    for j in 0..h {
        for i in 0..w {
            let (x, y) = pixel_centre_f32(i, j, w, h);
            let mut r = t.root;
            while r & LEAF == 0 {
                let n = t.nodes[r as usize];
                let l = t.lines[n.line as usize];
                let l = beamseg::geometry::CutLine { a: l.a, b: l.b, c: l.c };
                r = if side(&l, x, y) { n.child_true } else { n.child_false };
            }
            let p = (r & !LEAF) as usize;
            assert_eq!(p, tree.classify(x, y));
            let gp = t.pieces[p];
            let cs = &t.constraints
                [gp.first_constraint as usize..(gp.first_constraint + gp.constraint_count) as usize];
            assert!(cs.iter().all(|&c| {
                let l = t.lines[(c >> 1) as usize];
                side(&beamseg::geometry::CutLine { a: l.a, b: l.b, c: l.c }, x, y) == (c & 1 == 1)
            }));
            assert!(
                x >= gp.bbox[0] && x <= gp.bbox[2] && y >= gp.bbox[1] && y <= gp.bbox[3],
                "pixel ({x}, {y}) of piece {p} outside its uploaded box {:?}",
                gp.bbox
            );
            let leaf = t.leaves[gp.leaf as usize];
            assert_eq!(leaf.region as usize, tree.leaf_of_piece(p));
            let path = &t.paths[leaf.path_offset as usize..(leaf.path_offset + leaf.path_len) as usize];
            assert_eq!(path, tree.path(leaf.region as usize));
        }
    }
}

#[test]
fn exports_draw_every_piece_and_every_pixel() {
    let scene = testing::cube_mirror();
    let tree = segment(&scene, &SegmentParams::new(4.0 / 3.0, 2));
    let svg = export::svg(&tree);
    assert_eq!(svg.matches("<polygon").count(), tree.pieces.len());
    assert!(svg.contains(r#"viewBox="-1.3333333333333333 -1 2.6666666666666665 2""#), "{}", &svg[..200]);
    let rgba = export::region_map_rgba(&tree, 64, 48);
    assert_eq!(rgba.len(), 64 * 48 * 4);
    let ids = export::region_ids(&tree, 64, 48);
    let distinct: BTreeSet<usize> = ids.iter().copied().collect();
    assert!(distinct.len() >= 5, "cube-mirror shows at least 5 leaf regions at 64x48: {distinct:?}");
    // Every pixel: a region's own colour inside it, the darkened colour where the right or lower
    // neighbour is another region; both kinds occur.
    let (mut inside, mut edge) = (0, 0);
    for j in 0..48usize {
        for i in 0..64usize {
            let id = ids[j * 64 + i];
            let boundary =
                (i + 1 < 64 && ids[j * 64 + i + 1] != id) || (j + 1 < 48 && ids[(j + 1) * 64 + i] != id);
            let c = export::region_colour(&tree, id);
            let want = if boundary { c.map(export::boundary_shade) } else { c };
            let k = (j * 64 + i) * 4;
            assert_eq!(&rgba[k..k + 3], &want[..], "pixel ({i}, {j}) of region {id}, boundary {boundary}");
            assert_eq!(rgba[k + 3], 255);
            if boundary {
                edge += 1;
                assert_ne!(want, c, "region {id}'s colour {c:?} must darken visibly");
            } else {
                inside += 1;
            }
        }
    }
    assert!(inside > 1000 && edge > 50, "{inside} interior and {edge} boundary pixels");
}
