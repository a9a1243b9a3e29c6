//! The visibility steps of one level on all cores.
//!
//! A visibility step treats every open piece on its own: what a face does to one piece never
//! depends on the others (the open set's grid and the BSP culling only skip work). So a level's
//! steps can run as independent jobs on disjoint groups of pieces, each in a private
//! [`Cuts::fork`], joined back in job order: the result depends on the scene and the parameters
//! only, never on the number of threads or their timing.
//!
//! A beam whose open set is large (the primary beam's is the whole screen) is first cut into
//! vertical strips, so that its step becomes several jobs. The strip lines are ordinary cuts:
//! regions stay regions (a region is a set of pieces), with a few more pieces along the lines.
//! Small scenes keep the single-threaded walk: they segment in about a millisecond, and their
//! regions stay as they were.

use super::beam::Beam;
use super::bsp::WorldBsp;
use super::cuts::Cuts;
use super::visibility::{union_bbox, visible, Claim};
use crate::geometry::polygon::{self, area, centroid};
use crate::geometry::CutLine;
use crate::scene::{FaceId, Scene};
use glam::DVec2;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;

/// Strips a large open set is cut into (more than the cores, so that work stealing evens out
/// strips of unequal cost: a mesh in the middle of the screen makes the middle strips dear).
const STRIPS: usize = 8;

/// Open sets whose bounding box covers less than this share of the screen are not cut into
/// strips (a level holds many of them: they are the parallel jobs already).
const MIN_STRIP_SHARE: f64 = 1.0 / 16.0;

/// Runs the visibility steps of `beams` (each with its open pieces; the open sets disjoint) on
/// all cores; returns each beam's claims, as [`visible`] would.
pub(crate) fn visible_all(
    scene: &Scene,
    bsp: &WorldBsp,
    beams: &[(&Beam, &[usize])],
    cuts: &mut Cuts,
    floor: f64,
) -> Vec<Vec<Claim>> {
    // (beam, its pieces for this job)
    let mut jobs: Vec<(usize, Vec<usize>)> = Vec::new();
    for (b, (beam, open)) in beams.iter().enumerate() {
        jobs.extend(strips(bsp, beam, cuts, open).into_iter().filter(|s| !s.is_empty()).map(|s| (b, s)));
    }
    let mut forks: Vec<Cuts> = jobs.iter().map(|(_, open)| cuts.fork(open)).collect();
    let results: Vec<Vec<Claim>> = forks
        .par_iter_mut()
        .zip(&jobs)
        .map(|(local, (b, open))| visible(scene, bsp, beams[*b].0, local, (0..open.len()).collect(), floor))
        .collect();
    cuts.reserve_for(&forks, jobs.iter().map(|(_, open)| open.len()).sum());
    let mut per_beam: Vec<Vec<Vec<Claim>>> = vec![Vec::new(); beams.len()];
    for ((local, (b, open)), claims) in forks.into_iter().zip(jobs).zip(results) {
        let new_index = cuts.join(local, &open);
        per_beam[b].push(
            claims
                .into_iter()
                .map(|c| Claim { pieces: c.pieces.iter().map(|&p| new_index[p]).collect(), ..c })
                .collect(),
        );
    }
    per_beam.into_iter().map(merge).collect()
}

/// Cuts the pieces `open` of `beam` along `STRIPS - 1` vertical lines (a part below the area
/// threshold is not cut off) and groups them by strip. A small open set stays one group.
fn strips(bsp: &WorldBsp, beam: &Beam, cuts: &mut Cuts, open: &[usize]) -> Vec<Vec<usize>> {
    let (lo, hi) = union_bbox(cuts, open);
    if (hi - lo).x * (hi - lo).y < MIN_STRIP_SHARE * super::SCREEN_AREA {
        return vec![open.to_vec()];
    }
    let xs = strip_lines(bsp, beam, (lo, hi));
    let mut all = open.to_vec();
    for &x in &xs {
        let line = CutLine { a: 1.0, b: 0.0, c: -x };
        for i in 0..all.len() {
            let p = all[i];
            let (plo, phi) = cuts.pieces[p].bbox;
            if !(plo.x < x as f64 && phi.x > x as f64) {
                continue;
            }
            let split = polygon::split(&cuts.pieces[p].polygon, &line);
            if area(&split.pos) < cuts.threshold || area(&split.neg) < cuts.threshold {
                continue;
            }
            let q = cuts.cut(p, line, true, split.pos, split.neg);
            all.push(q);
        }
    }
    let mut groups = vec![Vec::new(); xs.len() + 1];
    for p in all {
        let cx = centroid(&cuts.pieces[p].polygon).x;
        groups[xs.partition_point(|&x| (x as f64) <= cx)].push(p);
    }
    groups
}

/// Where to cut the screen box `bounds` of `beam` into strips of about equal cost: at quantiles
/// of the screen x of the fragments' first vertices (a sample of them), since a step's cost grows
/// with the faces it meets; equal widths where too few project inside. `f32` positions: the lines
/// are `f32`, and a piece's side of one is decided in `f32`.
fn strip_lines(bsp: &WorldBsp, beam: &Beam, (lo, hi): (DVec2, DVec2)) -> Vec<f32> {
    const SAMPLES: usize = 4096;
    let stride = bsp.fragments.len().div_ceil(SAMPLES).max(1);
    let mut at: Vec<f64> = bsp
        .fragments
        .iter()
        .step_by(stride)
        .filter_map(|f| {
            let v = *f.poly.verts.first()?;
            let (p, q) = beam.screen_bounds(&crate::geometry::Aabb { lo: v, hi: v })?;
            let inside = p.x == q.x && p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y;
            inside.then_some(p.x)
        })
        .collect();
    at.sort_by(f64::total_cmp);
    let mut xs: Vec<f32> = if at.len() >= 4 * STRIPS {
        (1..STRIPS).map(|k| at[k * at.len() / STRIPS] as f32).collect()
    } else {
        (1..STRIPS).map(|k| (lo.x + (hi.x - lo.x) * k as f64 / STRIPS as f64) as f32).collect()
    };
    xs.dedup();
    xs
}

/// One beam's claims from its jobs, in job order: a face's pieces from every job in one claim
/// (in the order of the faces' first claims), then the background, then the traced pieces.
fn merge(jobs: Vec<Vec<Claim>>) -> Vec<Claim> {
    if jobs.len() == 1 {
        return jobs.into_iter().next().unwrap_or_default();
    }
    let mut out: Vec<Claim> = Vec::new();
    let mut slot: HashMap<(Option<FaceId>, bool), usize> = HashMap::default();
    for claim in jobs.into_iter().flatten() {
        match slot.get(&(claim.face, claim.traced)) {
            Some(&i) => out[i].pieces.extend(claim.pieces),
            None => {
                slot.insert((claim.face, claim.traced), out.len());
                out.push(claim);
            }
        }
    }
    // Stable: faces keep their order.
    out.sort_by_key(|c| (c.face.is_none(), c.traced));
    out
}
