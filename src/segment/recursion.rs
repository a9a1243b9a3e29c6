//! The recursion over levels (paper §1, steps 2 and 3): level 1 is the visibility step of the
//! primary beam on the whole screen; every mirror region of level `k < max_level` spawns the beam
//! reflected in its mirror, whose open set is the region's pieces. Levels are processed breadth
//! first, so regions come out level by level.

use super::beam::Beam;
use super::bsp::{WorldBsp, REL_TOL_3D};
use super::cuts::Cuts;
use super::parallel::visible_all;
use super::stats::SegmentStats;
use super::tree::{CutNode, Piece, Region, RegionTree, Unfold, LEAF};
use super::visibility::{visible, Claim};
use super::SegmentParams;
use crate::geometry::polygon::{bbox_union, centroid, inscribed_centre};
use crate::geometry::{side, CutLine};
use crate::path::{BACKGROUND, TRACED};
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;
use std::time::Instant;

/// Visibility steps run at once in a large scene (more than the cores, so that one dear step
/// does not leave the others idle; few enough that the memory bound is checked often).
const BATCH_STEPS: usize = 64;

/// Levels with at least this many regions find their interior points on all cores.
const PARALLEL_REGIONS: usize = 256;

/// One visibility step still to do.
struct Task {
    /// The mirror region it looks through (`None` for level 1).
    parent: Option<usize>,
    /// Eye, camera and near plane.
    beam: Beam,
    /// `T_k` of the regions it will create.
    unfold: Unfold,
    /// Its open set.
    open: Vec<usize>,
}

/// Builds the region tree with a world BSP of `scene`; see [`super::segment_with_bsp`].
pub(crate) fn build(scene: &Scene, bsp: &WorldBsp, params: &SegmentParams) -> RegionTree {
    let t0 = Instant::now();
    let params = params.sanitized();
    let tol = REL_TOL_3D * scene.extent();
    let view = scene.camera.view(params.aspect);
    let mut cuts = Cuts::new(params.area_threshold * super::SCREEN_AREA);
    let mut built = Built {
        scene,
        params: &params,
        regions: Vec::new(),
        region_pieces: Vec::new(),
        region_bytes: 0,
        stats: SegmentStats { bsp_fragments: bsp.fragments.len(), ..Default::default() },
    };
    let mut tasks =
        vec![Task { parent: None, beam: Beam::primary(&view, tol), unfold: Unfold::IDENTITY, open: vec![0] }];
    for level in 1..=params.max_level {
        if tasks.is_empty() {
            break;
        }
        tasks = built.level(bsp, &mut cuts, tasks, level);
    }
    built.into_tree(cuts, t0)
}

impl<'a> Built<'a> {
    /// Segments one level: every task's beam through its open pieces, then the interior points
    /// of the regions made; returns the next level's tasks.
    fn level(&mut self, bsp: &WorldBsp, cuts: &mut Cuts, tasks: Vec<Task>, level: u32) -> Vec<Task> {
        let (scene, params) = (self.scene, self.params);
        let floor = params.min_piece_area * super::SCREEN_AREA;
        let tl = Instant::now();
        let (mut n_regions, mut n_pieces) = (0, 0);
        let mut next = Vec::new();
        // Small scenes one step at a time; large ones a batch of steps at once (see `parallel`),
        // checking the memory bound between batches instead of between steps.
        let batch = if bsp.fragments.len() >= params.parallel_from { BATCH_STEPS } else { 1 };
        let mut todo = tasks.into_iter().peekable();
        while todo.peek().is_some() {
            if cuts.pieces.len() > params.max_pieces || cuts.bytes + self.region_bytes > params.max_bytes {
                // The bound on memory: the level's remaining mirror regions stay leaves (their
                // paths end in the mirror at this depth).
                let note = self.truncation_note(cuts, level);
                self.stats.truncated.get_or_insert(note);
                break;
            }
            let mut chunk: Vec<Task> = todo.by_ref().take(batch).collect();
            let claims = if batch == 1 {
                let open = std::mem::take(&mut chunk[0].open);
                vec![visible(scene, bsp, &chunk[0].beam, cuts, open, floor)]
            } else {
                let beams: Vec<(&Beam, &[usize])> = chunk.iter().map(|t| (&t.beam, &t.open[..])).collect();
                visible_all(scene, bsp, &beams, cuts, floor)
            };
            for (task, claims) in chunk.into_iter().zip(claims) {
                let (r, p) = self.record(cuts, level, task, claims, &mut next);
                n_regions += r;
                n_pieces += p;
            }
        }
        // The level's interior points, in parallel: the regions of one level hold disjoint
        // pieces, which no later task of the level cuts (a task cuts only its parent's pieces),
        // and the next level has not started.
        let made = self.regions.len() - n_regions..self.regions.len();
        let point = |r: usize| interior_point(cuts, &self.region_pieces[r]);
        let points: Vec<(DVec2, bool)> = if made.len() >= PARALLEL_REGIONS {
            made.clone().into_par_iter().map(point).collect()
        } else {
            // Waking the pool for a few regions cost more than their points.
            made.clone().map(point).collect()
        };
        for (r, (interior, confirmed)) in made.zip(points) {
            self.regions[r].interior = interior;
            self.stats.unconfirmed_interiors += usize::from(!confirmed);
        }
        let stats = &mut self.stats;
        stats.regions_per_level.push(n_regions);
        stats.pieces_per_level.push(n_pieces);
        stats.ms_per_level.push(tl.elapsed().as_secs_f64() * 1e3);
        if n_regions > 0 {
            stats.max_level_reached = level;
        }
        next
    }

    /// Why the segmentation stopped at `level`: the memory bound, with the figures.
    fn truncation_note(&self, cuts: &Cuts, level: u32) -> String {
        let params = self.params;
        format!(
            "stopped at level {} (of {}): {} pieces holding {} MiB made, past the limit of \
             {} pieces or {} MiB; mirror regions from level {} on may be leaves",
            level,
            params.max_level,
            cuts.pieces.len(),
            (cuts.bytes + self.region_bytes) >> 20,
            params.max_pieces,
            params.max_bytes >> 20,
            level - 1
        )
    }

    /// The finished tree: leaf pieces numbered leaf region by leaf region, the cut BSP's leaf
    /// references relinked to them, the statistics completed.
    fn into_tree(self, mut cuts: Cuts, t0: Instant) -> RegionTree {
        let params = *self.params;
        let Built { mut regions, region_pieces, region_bytes, mut stats, .. } = self;
        // Leaf pieces, numbered leaf region by leaf region; the BSP's leaf references follow.
        let leaf_regions = || region_pieces.iter().enumerate().filter(|&(r, _)| regions[r].is_leaf());
        let mut leaves = Vec::with_capacity(leaf_regions().count());
        // Sized at once: growing by doubling copied a mesh's 280,000 pieces twice over.
        let mut pieces = Vec::with_capacity(leaf_regions().map(|(_, wp)| wp.len()).sum());
        let mut final_of_work = vec![u32::MAX; cuts.pieces.len()];
        let mut kept = cuts.leaf_constraints();
        for (r, wp) in region_pieces.iter().enumerate() {
            if !regions[r].is_leaf() {
                continue;
            }
            leaves.push(r);
            for &w in wp {
                final_of_work[w] = pieces.len() as u32;
                regions[r].pieces.push(pieces.len());
                // Each work piece ends in at most one leaf: move its polygon out. It keeps only the
                // cuts that pass near it (see `window::SPAN_WINDOW`).
                let constraints = std::mem::take(&mut kept[w]);
                stats.leaf_depth += cuts.pieces[w].depth as usize;
                stats.leaf_constraints += constraints.len();
                let p = &mut cuts.pieces[w];
                pieces.push(Piece {
                    region: r,
                    constraints,
                    polygon: std::mem::take(&mut p.polygon),
                    area: p.area,
                    bbox: p.bbox,
                });
            }
        }
        let relink = |r: u32| if r & LEAF != 0 { LEAF | final_of_work[(r & !LEAF) as usize] } else { r };
        let cut_nodes: Vec<CutNode> = cuts
            .nodes
            .iter()
            .map(|n| CutNode { line: n.line, children: [relink(n.children[0]), relink(n.children[1])] })
            .collect();
        let cut_root = relink(cuts.root);

        stats.leaves = leaves.len();
        stats.leaf_pieces = pieces.len();
        stats.refused_splits = cuts.refused.0;
        stats.refused_split_area = cuts.refused.1 / super::SCREEN_AREA;
        stats.lines = cuts.lines.len();
        stats.piece_bytes = cuts.bytes + region_bytes;
        stats.total_ms = t0.elapsed().as_secs_f64() * 1e3;
        RegionTree { lines: cuts.lines.lines, regions, pieces, leaves, stats, params, cut_root, cut_nodes }
    }
}

/// The regions made so far, and what they are made for.
struct Built<'a> {
    /// The scene.
    scene: &'a Scene,
    /// The (sanitized) parameters.
    params: &'a SegmentParams,
    /// Regions, level by level.
    regions: Vec<Region>,
    /// Work-piece indices of each region, as they were when it was made.
    region_pieces: Vec<Vec<usize>>,
    /// Bytes the regions hold.
    region_bytes: usize,
    /// Statistics so far.
    stats: SegmentStats,
}

impl Built<'_> {
    /// Makes a region of every claim of `task`'s visibility step, and the next level's task of
    /// every mirror region among them (pushed to `next`); returns the regions and pieces made.
    fn record(
        &mut self,
        cuts: &Cuts,
        level: u32,
        task: Task,
        claims: Vec<Claim>,
        next: &mut Vec<Task>,
    ) -> (usize, usize) {
        let (mut n_regions, mut n_pieces) = (0, 0);
        let (scene, params) = (self.scene, self.params);
        let regions = &mut self.regions;
        for claim in claims {
            let idx = regions.len();
            let mut path = task.parent.map_or_else(Vec::new, |p| regions[p].path.clone());
            // A region of glass reflects like a mirror, and its beam is segmented; the refracted
            // rays share no beam (refraction is not a projective map), so the leaves below it are
            // traced per pixel (docs/glass.md).
            let glass = claim.face.is_some_and(|f| scene.material_of(f).is_glass());
            let through_glass = task.parent.is_some_and(|p| {
                regions[p].through_glass || regions[p].face.is_some_and(|f| scene.material_of(f).is_glass())
            });
            path.push(match (claim.traced, claim.face) {
                (true, _) => TRACED,
                (false, f) => f.unwrap_or(BACKGROUND),
            });
            let (area, bbox) =
                claim.pieces.iter().fold(
                    (0.0, (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY))),
                    |(a, b), &p| (a + cuts.pieces[p].area, bbox_union(&b, &cuts.pieces[p].bbox)),
                );
            if let Some(p) = task.parent {
                regions[p].children.push(idx);
            }
            n_regions += 1;
            n_pieces += claim.pieces.len();
            if glass {
                self.stats.glass_regions += 1;
                self.stats.glass_area += area / super::SCREEN_AREA;
            }
            if claim.traced {
                self.stats.traced_leaves += 1;
                self.stats.traced_pieces += claim.pieces.len();
                self.stats.traced_area += area / super::SCREEN_AREA;
            }
            if let Some(f) = claim.face {
                if level < params.max_level && (scene.material_of(f).is_mirror() || glass) {
                    let plane = scene.faces[f as usize].plane;
                    next.push(Task {
                        parent: Some(idx),
                        beam: task.beam.reflected(f, &plane),
                        unfold: task.unfold.compose(&Unfold::reflection(&plane)),
                        open: claim.pieces.clone(),
                    });
                }
            }
            // A deep mirror recursion holds far more regions than leaf pieces (1.5 million
            // regions for 243,000 pieces in a closed mirror box at level 50): count them too.
            self.region_bytes += std::mem::size_of::<Region>() + 4 * path.len() + 16 * claim.pieces.len();
            regions.push(Region {
                level,
                face: claim.face,
                path,
                unfold: task.unfold,
                virtual_eye: task.beam.eye,
                pieces: Vec::new(),
                area,
                bbox,
                interior: DVec2::ZERO,
                children: Vec::new(),
                parent: task.parent,
                through_glass,
            });
            self.region_pieces.push(claim.pieces);
        }
        (n_regions, n_pieces)
    }
}

/// A point of one of `pieces` that `side` puts inside it in `f32`, as far from the piece's edges as
/// possible, and whether one was confirmed. The piece is the one with the largest `area /
/// perimeter` (the inradius for tangential polygons: round pieces beat long slivers of the same
/// area); the point is its inscribed-circle centre, rounded to `f32`, or else its centroid or
/// points between the centroid and the vertices, each with its `f32` neighbours. If none passes
/// (a piece thinner than the `f32` spacing), the centroid is returned unconfirmed.
fn interior_point(cuts: &Cuts, pieces: &[usize]) -> (DVec2, bool) {
    let roundness = |p: usize| {
        let poly = &cuts.pieces[p].polygon;
        let perimeter: f64 = (0..poly.len()).map(|i| (poly[(i + 1) % poly.len()] - poly[i]).length()).sum();
        if perimeter > 0.0 {
            cuts.pieces[p].area / perimeter
        } else {
            0.0
        }
    };
    let Some(&best) = pieces.iter().max_by(|&&a, &&b| roundness(a).total_cmp(&roundness(b))) else {
        return (DVec2::ZERO, false);
    };
    let piece = &cuts.pieces[best];
    let lines: &[CutLine] = &cuts.lines.lines;
    let constraints = cuts.constraints_of(best);
    let inside = |x: f32, y: f32| constraints.iter().all(|&(l, s)| side(&lines[l as usize], x, y) == s);
    // The hint (where the piece's face is really seen), when `side` confirms it, needs no more.
    if let Some(h) = piece.hint {
        let (x, y) = (h.x as f32, h.y as f32);
        if inside(x, y) {
            return (DVec2::new(x as f64, y as f64), true);
        }
    }
    let c = centroid(&piece.polygon);
    let mut candidates = Vec::with_capacity(3 * piece.polygon.len() + 3);
    if let Some((centre, _)) = inscribed_centre(&piece.polygon) {
        candidates.push(centre);
    }
    candidates.push(c);
    for t in [0.5, 0.25, 0.75] {
        candidates.extend(piece.polygon.iter().map(|v| c + (*v - c) * t));
    }
    for cand in &candidates {
        let (x, y) = (cand.x as f32, cand.y as f32);
        for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1)] {
            let xx = step(x, dx);
            let yy = step(y, dy);
            if inside(xx, yy) {
                return (DVec2::new(xx as f64, yy as f64), true);
            }
        }
    }
    (DVec2::new(c.x as f32 as f64, c.y as f32 as f64), false)
}

/// `x` moved by one `f32` step in direction `d` (-1, 0, +1).
fn step(x: f32, d: i32) -> f32 {
    match d {
        1 => x.next_up(),
        -1 => x.next_down(),
        _ => x,
    }
}
