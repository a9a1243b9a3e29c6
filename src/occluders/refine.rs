//! Finer cells where a list would be long: a piece's cells whose pairs walk the BVH are split
//! into the four cells of the next finer grid, each with lists of its own, down to
//! [`MAX_GRID_SHIFT`].

use super::build::{cell_blockers, put_pair, ListInputs};
use super::grid::{cell_of, cell_range, PieceCells, CELL_SLACK, MAX_GRID_SHIFT};
use super::{OccluderLists, OccluderStats, Slot, WALK_BVH};
use crate::geometry::polygon::{bbox, clip_rect};
use glam::DVec2;

/// Splits the cells of the last piece in `out` (one of `path`, polygon `grown`, beams `slots`,
/// whole candidates `whole`) where a list was too long into the four cells of the next finer
/// grid, each with lists of its own, and again where one is still too long, down to
/// [`MAX_GRID_SHIFT`]. Its other cells keep their lists in each quarter: a cell's list holds
/// every face that can block a ray from any part of it. `out.stats` then counts the finest table
/// on top of `before`, the counts before the piece. Returns whether a pair still walks.
#[allow(clippy::too_many_arguments)]
pub(super) fn refine(
    ctx: &ListInputs<'_>,
    path: &[u32],
    grown: &[DVec2],
    slots: &[Slot],
    whole: &[Option<(f64, Vec<u32>)>],
    before: OccluderStats,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) -> bool {
    let (lo, hi) = bbox(grown);
    let mut walks = true;
    let mut long = true;
    while long && PieceCells::of(out.pieces[out.pieces.len() - 1]).shift() < MAX_GRID_SHIFT {
        let coarse = PieceCells::of(out.pieces.pop().expect("the piece being refined"));
        out.stats = before;
        let grid = coarse.grid * 2;
        let (x0, x1) = (cell_of(lo.x - CELL_SLACK, grid), cell_of(hi.x + CELL_SLACK, grid));
        let (y0, y1) = (cell_of(lo.y - CELL_SLACK, grid), cell_of(hi.y + CELL_SLACK, grid));
        let stride = coarse.stride as usize;
        // The coarse table, then the fine one in its place.
        let old: Vec<[u32; 2]> = out.pairs.drain(coarse.first as usize..).collect();
        let fine = PieceCells {
            first: out.pairs.len() as u32,
            x0,
            y0,
            across: x1 - x0 + 1,
            down: y1 - y0 + 1,
            stride: coarse.stride,
            grid,
        };
        (walks, long) = (false, false);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let first = out.pairs.len();
                // The grids nest: this cell lies in cell (cx / 2, cy / 2) of the coarse one.
                let parent = coarse.pairs_of(cx / 2, cy / 2).map(|at| at - coarse.first as usize);
                match parent {
                    Some(at) => out.pairs.extend_from_slice(&old[at..at + stride]),
                    None => out.pairs.extend(std::iter::repeat_n([0, 0], stride)),
                }
                let ((ax, bx), (ay, by)) = (cell_range(cx, grid), cell_range(cy, grid));
                let part = clip_rect(grown, DVec2::new(ax, ay), DVec2::new(bx, by));
                if part.len() < 3 {
                    // As in the coarse table: no pixel of the piece is here.
                    out.pairs[first..first + stride].fill([0, 0]);
                    continue;
                }
                let walk_slot = |out: &OccluderLists| {
                    slots.iter().any(|slot| out.pairs[first + slot.pair][1] == WALK_BVH)
                };
                if walk_slot(out) {
                    long |= refine_cell(ctx, path, grown, &part, slots, whole, first, out, test_of);
                }
                walks |= walk_slot(out);
                for slot in slots {
                    out.stats.tally(out.pairs[first + slot.pair]);
                }
            }
        }
        out.pieces.push(fine.entry());
    }
    walks
}

/// The lists of one finer cell (`part` of the piece, its pairs from `first`, copied from the
/// coarser cell) for each of `slots` that walks there; returns whether one is still too long.
#[allow(clippy::too_many_arguments)]
fn refine_cell(
    ctx: &ListInputs<'_>,
    path: &[u32],
    grown: &[DVec2],
    part: &[DVec2],
    slots: &[Slot],
    whole: &[Option<(f64, Vec<u32>)>],
    first: usize,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) -> bool {
    let mut long = false;
    let whole_part = part == grown;
    let traced;
    let cell_beams: &[Slot] = if whole_part {
        slots
    } else {
        traced = ctx.beams(path, part);
        &traced
    };
    for (i, slot) in cell_beams.iter().enumerate() {
        if out.pairs[first + slot.pair][1] != WALK_BVH {
            continue;
        }
        let Some(beam) = slot.beam.as_ref() else { continue };
        let list = cell_blockers(ctx, beam, slot.face, slot.light, &whole[i], whole_part);
        long |= list.is_none();
        put_pair(ctx, out, test_of, first + slot.pair, slot.light, list);
    }
    long
}
