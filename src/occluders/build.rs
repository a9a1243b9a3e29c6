//! List building: per piece of a segmentation, per grid cell it covers, per shaded depth and
//! shadow-casting light, the faces that may block its shadow rays, found afresh or copied from
//! the previous frame.

use super::grid::{cell_of, cell_range, PieceCells, CELL_SLACK, GRID, PIECE_SLACK};
use super::pyramid::{
    self, blockers, candidates, exit_faces_suffice, scale_of, skipped_exit, walk_cost, Blockers,
    ShadowPyramid,
};
use super::reuse::{CarriedLists, CarryIndex};
use super::{
    shadow_test, OccluderLists, PieceBeams, Slot, KEEP_BEAMS, LONGEST_LIST, MAX_LIST, SHADOWED, WALK_BVH,
};
use crate::bvh::Bvh;
use crate::geometry::polygon::{bbox, clip_rect, grow};
use crate::scene::{Effects, Scene, View};
use crate::segment::RegionTree;
use glam::{DVec2, DVec3};
use rayon::prelude::*;

/// GPU cost of testing one list entry (its plane, light distance and edge rows), in the units
/// of [`walk_cost`].
const ENTRY_COST: f64 = 0.7;

/// Most candidates kept for a whole piece's beam (its cells filter them); beyond, each cell
/// walks the BVH itself.
const PIECE_CANDIDATES: usize = 512;

/// Builds the lists for every piece of `tree` seen through `view`, for a BVH built relative to
/// `origin` (the GPU's coordinate origin; errors are bounded in those coordinates).
pub fn build(
    scene: &Scene,
    tree: &RegionTree,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
) -> OccluderLists {
    build_reusing(scene, tree, view, bvh, origin, effects, None, Cells::Every)
}

/// Which pieces get per-cell lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cells {
    /// Every piece.
    Every,
    /// Only those whose lights the whole piece's beams decide (cheaply: no cell traces a beam).
    /// Each other piece gets one list per pair for the whole piece, in one cell standing for all
    /// of its pixels ([`OccluderLists::whole`]): what the shadow cuts read, and no pass; [`complete`]
    /// gives the pieces left listed their cells. Most of a list build's time is in its cells.
    Decided,
}

/// [`build`], copying from `previous` the lists whose inputs did not change (see [`CarriedLists`]),
/// with the cells `cells` says.
#[allow(clippy::too_many_arguments)]
pub fn build_reusing(
    scene: &Scene,
    tree: &RegionTree,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
    previous: Option<&CarriedLists<'_>>,
    cells: Cells,
) -> OccluderLists {
    if !(effects.shadows && effects.lambert && scene.lights.iter().any(|l| l.shadows)) {
        // No shadow test will be asked for (no shadow-casting light, or the shaders compile the
        // test out): no lists, and every piece covers no cell.
        return OccluderLists { pieces: vec![[0; 4]; tree.pieces.len()], ..OccluderLists::default() };
    }
    let mut ctx = ListInputs::new(scene, tree, view, bvh, origin, effects);
    ctx.keep = tree.pieces.len() <= KEEP_BEAMS;
    ctx.reuse = previous.and_then(|p| CarryIndex::new(p, scene, view, origin, effects, ctx.scale));
    ctx.whole_first = cells == Cells::Decided;
    // The pieces are independent: the pool's cores take chunks of at most 32 (their costs vary
    // a lot), at least four per core so that a scene of few pieces is shared too (44 pieces in
    // two chunks of 32 and 12 kept one core busy for most of the time), then the tables are
    // joined in piece order.
    let n = tree.pieces.len();
    let chunk = chunk_of(n);
    let parts: Vec<OccluderLists> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .with_max_len(1)
        .map(|c| build_each(&ctx, c * chunk..((c + 1) * chunk).min(n)))
        .collect();
    let mut out = OccluderLists::default();
    for part in parts {
        let entries = append(&mut out, &part);
        out.pieces.extend(entries);
        out.piece_stats.extend_from_slice(&part.piece_stats);
        out.whole.extend_from_slice(&part.whole);
        out.piece_beams.extend(part.piece_beams);
        let (a, b) = (&mut out.stats, part.stats);
        a.lists += b.lists;
        a.empty += b.empty;
        a.walk_bvh += b.walk_bvh;
        a.shadowed += b.shadowed;
        a.faces += b.faces;
        a.reused += b.reused;
    }
    out
}

/// Appends the tables of `part` (built with indices from 0) to `out`'s: its pairs, faces, tests
/// and walk lists; returns its piece entries, renumbered for `out`.
fn append(out: &mut OccluderLists, part: &OccluderLists) -> Vec<[u32; 4]> {
    let (pairs0, faces0, tests0) = (out.pairs.len() as u32, out.faces.len() as u32, out.tests.len() as u32);
    out.pairs.extend(
        part.pairs.iter().map(|&[f, c]| if c > 0 && c < SHADOWED { [f + faces0, c] } else { [f, c] }),
    );
    out.faces.extend_from_slice(&part.faces);
    out.test_at.extend(part.test_at.iter().map(|&t| t + tests0));
    out.tests.extend_from_slice(&part.tests);
    out.walk_pieces.extend_from_slice(&part.walk_pieces);
    out.walk_cells.extend_from_slice(&part.walk_cells);
    part.pieces.iter().map(|p| [p[0] + pairs0, p[1], p[2], p[3]]).collect()
}

/// Gives each of `pieces` whose lists a [`Cells::Decided`] build made for the whole piece its
/// per-cell lists, as [`build`] makes them (the same inputs as that build), in place: the whole
/// piece's tables are left unreferenced. Returns the pieces it completed.
#[allow(clippy::too_many_arguments)]
pub fn complete(
    scene: &Scene,
    tree: &RegionTree,
    view: &View,
    bvh: &Bvh,
    origin: DVec3,
    effects: &Effects,
    lists: &mut OccluderLists,
    pieces: &[usize],
) -> Vec<usize> {
    let pieces: Vec<usize> = pieces.iter().copied().filter(|&p| lists.whole.get(p) == Some(&true)).collect();
    if pieces.is_empty() {
        return pieces;
    }
    let ctx = ListInputs::new(scene, tree, view, bvh, origin, effects);
    let parts: Vec<(&[usize], OccluderLists)> = pieces
        .par_chunks(chunk_of(pieces.len()))
        .with_max_len(1)
        .map(|ps| (ps, build_each(&ctx, ps.iter().copied())))
        .collect();
    for (ps, part) in parts {
        let entries = append(lists, &part);
        for ((&p, entry), piece_stats) in ps.iter().zip(entries).zip(&part.piece_stats) {
            let old = std::mem::replace(&mut lists.piece_stats[p], *piece_stats);
            let s = &mut lists.stats;
            s.lists = s.lists + piece_stats[0] as usize - old[0] as usize;
            s.empty = s.empty + piece_stats[1] as usize - old[1] as usize;
            s.walk_bvh = s.walk_bvh + piece_stats[2] as usize - old[2] as usize;
            s.shadowed = s.shadowed + piece_stats[3] as usize - old[3] as usize;
            s.faces = s.faces + piece_stats[4] as usize - old[4] as usize;
            lists.pieces[p] = entry;
            lists.whole[p] = false;
        }
    }
    // In piece order, as a whole build leaves them.
    lists.walk_pieces.sort_unstable();
    lists.walk_cells.sort_unstable();
    pieces
}

/// Pieces per job of a list build over `n` pieces: at most 32 (their costs vary a lot), at least
/// four jobs per core, so that a scene of few pieces is shared too.
fn chunk_of(n: usize) -> usize {
    (n / (4 * rayon::current_num_threads())).clamp(1, 32)
}

/// What every piece's lists are built from.
pub(super) struct ListInputs<'a> {
    scene: &'a Scene,
    tree: &'a RegionTree,
    view: &'a View,
    bvh: &'a Bvh,
    origin: DVec3,
    effects: &'a Effects,
    scale: f64,
    exits: Vec<Vec<bool>>,
    /// Whether to keep each piece's beams for the next frame (see [`KEEP_BEAMS`]).
    keep: bool,
    reuse: Option<CarryIndex<'a>>,
    /// Lists for the whole piece where its beams do not decide its lights (see [`Cells::Decided`]).
    whole_first: bool,
}

impl<'a> ListInputs<'a> {
    /// The inputs of a fresh build: no beams kept, nothing copied, every cell made.
    fn new(
        scene: &'a Scene,
        tree: &'a RegionTree,
        view: &'a View,
        bvh: &'a Bvh,
        origin: DVec3,
        effects: &'a Effects,
    ) -> Self {
        let scale = scale_of(scene, origin);
        let exits = exit_faces_suffice(scene, scale);
        ListInputs {
            scene,
            tree,
            view,
            bvh,
            origin,
            effects,
            scale,
            exits,
            keep: false,
            reuse: None,
            whole_first: false,
        }
    }

    /// The shadow beams of `polygon`, whose rays follow `path` (see [`pyramid::beams`]).
    pub(super) fn beams(&self, path: &[u32], polygon: &[DVec2]) -> Vec<Slot> {
        pyramid::beams(self.scene, self.view, self.origin, self.effects, self.scale, path, polygon)
    }
}

/// The lists of `pieces`, one after another (indices into the tables it returns start at 0;
/// `walk_pieces` holds absolute piece indices).
fn build_each(ctx: &ListInputs<'_>, pieces: impl Iterator<Item = usize>) -> OccluderLists {
    let mut out = OccluderLists::default();
    let mut test_of: rustc_hash::FxHashMap<(u32, usize), u32> = rustc_hash::FxHashMap::default();
    for pi in pieces {
        let whole_before = out.whole.len();
        let before = out.stats;
        piece_lists(ctx, pi, &mut out, &mut test_of);
        let s = out.stats;
        let d = |a: usize, b: usize| (a - b) as u32;
        out.piece_stats.push([
            d(s.lists, before.lists),
            d(s.empty, before.empty),
            d(s.walk_bvh, before.walk_bvh),
            d(s.shadowed, before.shadowed),
            d(s.faces, before.faces),
        ]);
        // Per-cell lists, unless the piece's lists were made for it whole (which said so).
        if out.whole.len() == whole_before {
            out.whole.push(false);
        }
    }
    out
}

/// Appends the lists of piece `pi` to `out` (`test_of`: where each (face, light)'s shadow test
/// already is in `out.tests`).
fn piece_lists(
    ctx: &ListInputs<'_>,
    pi: usize,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
) {
    let ListInputs { scene, tree, bvh, origin, ref exits, ref reuse, .. } = *ctx;
    let light_count = scene.lights.len();
    let piece = &tree.pieces[pi];
    if tree.regions[piece.region].is_per_pixel() {
        // Traced per pixel (render::walk): no cell, so every shadow ray of it walks the BVH.
        out.pieces.push([out.pairs.len() as u32, 0, 0, 0]);
        keep_beams(ctx, out, PieceBeams::default());
        return;
    }
    let path = &tree.regions[piece.region].path;
    // The previous frame's twin of this piece, its whole beams (the same: so are their inputs),
    // and whether no mover reaches any of them (then every list is copied without looking at
    // its cells' beams).
    let before = reuse.as_ref().and_then(|r| Some((r, r.piece(tree, pi)?)));
    // The grown polygon, made here only when the beams are traced (a copied piece needs none).
    let mut grown = None;
    let whole_beams = match before.and_then(|(r, q)| r.beams_of(q)) {
        Some(kept) => kept.clone(),
        None => PieceBeams(ctx.beams(path, grown.insert(grow(&piece.polygon, PIECE_SLACK))).into()),
    };
    if let Some((r, q)) = before.filter(|(r, _)| r.all_clear(&whole_beams.0)) {
        r.copy_piece(scene, origin, q, out, test_of, pi);
        note_walk_cells(out, pi, &whole_beams.0);
        keep_beams(ctx, out, whole_beams);
        return;
    }
    let (mut walks, mut long_lists) = (false, false);
    // The counts before this piece: refining its cells counts them again.
    let stats_before = out.stats;
    let grown = grown.unwrap_or_else(|| grow(&piece.polygon, PIECE_SLACK));
    let (lo, hi) = bbox(&grown);
    let grid = GRID;
    let (x0, x1) = (cell_of(lo.x - CELL_SLACK, grid), cell_of(hi.x + CELL_SLACK, grid));
    let (y0, y1) = (cell_of(lo.y - CELL_SLACK, grid), cell_of(hi.y + CELL_SLACK, grid));
    let stride = (path.len() * light_count) as u32;
    let (across, down) = (x1 - x0 + 1, y1 - y0 + 1);
    let entry = PieceCells { first: out.pairs.len() as u32, x0, y0, across, down, stride, grid }.entry();
    // The whole piece's beams, walked through the BVH once (on first need): each cell then
    // only filters these candidates (where the piece's margin covers the cell's).
    let whole_of = || -> Vec<Option<(f64, Vec<u32>)>> {
        whole_beams
            .0
            .iter()
            .map(|slot| {
                let beam = slot.beam.as_ref()?;
                let found =
                    candidates(scene, bvh, origin, beam, slot.face, &exits[slot.light], PIECE_CANDIDATES)?;
                Some((beam.margin, found))
            })
            .collect()
    };
    let mut whole = None;
    // Else a previous piece of the same path that holds this one: its lists hold every face that
    // can block a beam of this piece, since each of its beams holds this piece's.
    let within = match before {
        Some(_) => None,
        None => reuse.as_ref().and_then(|r| {
            let (q, old) = r.container(tree, pi, &grown)?;
            // The old piece's whole beams: kept, or traced again from its grown polygon.
            let clear = match r.beams_of(q) {
                Some(kept) => r.all_clear(&kept.0),
                None => r.all_clear(&ctx.beams(path, &old)),
            };
            Some((r, q, old, clear))
        }),
    };
    // Per slot, the pair every cell gets where the whole piece's beam decides it: lit where
    // nothing may meet the beam, shadowed where one face covers it (a cell's beam lies inside the
    // piece's, with its margin). Then no cell traces that slot's beam or filters for it.
    let listed: Vec<Option<Blockers>> = if before.is_none() && within.is_none() {
        let whole = whole.get_or_insert_with(whole_of);
        whole_beams.0.iter().zip(whole.iter()).map(|(slot, w)| whole_blockers(ctx, slot, w)).collect()
    } else {
        Vec::new()
    };
    let uniform: Vec<Option<[u32; 2]>> = listed.iter().map(uniform_pair).collect();
    let decided = uniform.len() == whole_beams.0.len();
    let all_uniform = decided && uniform.iter().all(Option::is_some);
    if ctx.whole_first && decided && !all_uniform {
        // One cell for every pixel of the piece, with the whole piece's lists (what its shadow cuts
        // read): the cells come later, if a pass reads them (`complete`).
        out.pieces.push(
            PieceCells { first: out.pairs.len() as u32, x0: 0, y0: 0, across: 1, down: 1, stride, grid }
                .entry(),
        );
        let first = out.pairs.len();
        out.pairs.extend(std::iter::repeat_n([0, 0], stride as usize));
        for (slot, list) in whole_beams.0.iter().zip(&listed) {
            let list = whole_answer(ctx, slot, list, true).flatten();
            put_pair(ctx, out, test_of, first + slot.pair, slot.light, list);
            out.stats.tally(out.pairs[first + slot.pair]);
        }
        out.whole.push(true);
        keep_beams(ctx, out, whole_beams);
        return;
    }
    out.pieces.push(entry);
    for cy in y0..=y1 {
        for cx in x0..=x1 {
            let ((ax, bx), (ay, by)) = (cell_range(cx, grid), cell_range(cy, grid));
            let part = clip_rect(&grown, DVec2::new(ax, ay), DVec2::new(bx, by));
            let first = out.pairs.len();
            // Pairs that no shading reads (a depth without diffuse shading, a light that casts
            // no shadow or lies behind the face) keep an empty list; the others are set below.
            out.pairs.extend(std::iter::repeat_n([0, 0], stride as usize));
            if part.len() < 3 {
                // No pixel of the piece can be in this cell (the part is empty even with
                // the slack), so nothing reads these pairs either.
                continue;
            }
            // Where pair `slot` of this cell is in the previous piece `q`'s lists (one on the
            // same grid: see `CarryIndex::on_grid`).
            let old_at = |r: &CarryIndex<'_>, q: usize, slot: usize| {
                Some(PieceCells::of(r.prev.lists.pieces[q]).pairs_of(cx, cy)? + slot)
            };
            let old_pair = |r: &CarryIndex<'_>, q: usize, slot: usize| r.pair(old_at(r, q, slot)?);
            if all_uniform {
                for (slot, pair) in whole_beams.0.iter().zip(&uniform) {
                    let pair = pair.expect("every slot is uniform");
                    out.pairs[first + slot.pair] = pair;
                    out.stats.tally(pair);
                }
                continue;
            }
            if let Some((r, q, _, true)) = &within {
                // Every beam of the previous piece that holds this one is clear: each pair of
                // this cell is the previous piece's of the same cell (outside its cells: walk).
                for slot in whole_beams.0.iter() {
                    let pair = match old_at(r, *q, slot.pair) {
                        Some(at) => r.copy_pair(scene, origin, at, slot.light, out, test_of),
                        None => [0, WALK_BVH],
                    };
                    out.pairs[first + slot.pair] = pair;
                    out.stats.reused += 1;
                    out.stats.tally(pair);
                    walks |= pair[1] == WALK_BVH;
                }
                continue;
            }
            // Per slot (its pair and light): what blocks it, and whether it walks because its
            // list was too long.
            let found: Vec<(usize, usize, Option<Blockers>, bool)> = {
                // The beams the previous piece's lists were found for, where it holds this one.
                let old_part = within.as_ref().map(|(r, q, old, _)| {
                    (*r, *q, ctx.beams(path, &clip_rect(old, DVec2::new(ax, ay), DVec2::new(bx, by))))
                });
                // A piece inside one cell (most of a fine mesh's) is its own part there: the
                // part's beams are the whole piece's, bit for bit, and so are its candidates.
                let whole_part = part == grown;
                let traced;
                let cell_beams: &[Slot] = if whole_part {
                    &whole_beams.0
                } else {
                    traced = ctx.beams(path, &part);
                    &traced
                };
                cell_beams
                    .iter()
                    .enumerate()
                    .map(|(i, slot)| {
                        let (pair, light) = (slot.pair, slot.light);
                        let Some(beam) = slot.beam.as_ref() else { return (pair, light, None, false) };
                        let copied = match (before, &old_part) {
                            (Some((r, q)), _) if r.on_grid(q) && r.clear(beam, 1.0) => Some((r, q)),
                            (_, Some((r, q, old)))
                                if old[i].beam.as_ref().is_some_and(|b| r.clear(b, 1.0)) =>
                            {
                                Some((*r, *q))
                            }
                            _ => None,
                        };
                        match copied {
                            Some((r, q)) => {
                                out.stats.reused += 1;
                                (pair, light, old_pair(r, q, pair), false)
                            }
                            None => {
                                let given =
                                    listed.get(i).and_then(|l| whole_answer(ctx, slot, l, whole_part));
                                let list = given.unwrap_or_else(|| {
                                    let whole = whole.get_or_insert_with(whole_of);
                                    cell_blockers(ctx, beam, slot.face, light, &whole[i], whole_part)
                                });
                                let long = list.is_none();
                                (pair, light, list, long)
                            }
                        }
                    })
                    .collect()
            };
            for (pair, light, list, long) in found {
                long_lists |= long;
                walks |= put_pair(ctx, out, test_of, first + pair, light, list);
                out.stats.tally(out.pairs[first + pair]);
            }
        }
    }
    // Finer cells where a list was too long, unless lists were copied from a previous frame
    // (whose cells must then be this grid's: see `CarryIndex::on_grid`).
    if long_lists && reuse.is_none() {
        let whole = whole.get_or_insert_with(whole_of);
        walks = super::refine::refine(ctx, path, &grown, &whole_beams.0, whole, stats_before, out, test_of);
    }
    if walks {
        out.walk_pieces.push(pi as u32);
    }
    note_walk_cells(out, pi, &whole_beams.0);
    keep_beams(ctx, out, whole_beams);
}

/// Writes pair `at` of `out` (for light `light`) as `list` says, with the faces and their shadow
/// tests; returns whether it walks the BVH.
pub(super) fn put_pair(
    ctx: &ListInputs<'_>,
    out: &mut OccluderLists,
    test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
    at: usize,
    light: usize,
    list: Option<Blockers>,
) -> bool {
    let (scene, origin) = (ctx.scene, ctx.origin);
    match list {
        Some(Blockers::Covered) => out.pairs[at] = [0, SHADOWED],
        Some(Blockers::List(list)) => {
            // An empty list points nowhere, like a cell the piece does not reach.
            let first = if list.is_empty() { 0 } else { out.faces.len() as u32 };
            out.pairs[at] = [first, list.len() as u32];
            for f in list {
                let test = *test_of.entry((f, light)).or_insert_with(|| {
                    let test = out.tests.len() as u32;
                    out.tests.extend(shadow_test(scene, f, scene.lights[light].position, origin));
                    test
                });
                out.faces.push(f);
                out.test_at.push(test);
            }
        }
        None => {
            out.pairs[at] = [0, WALK_BVH];
            return true;
        }
    }
    false
}

/// Records in `out.walk_cells` the cells of piece `pi` (the last in `out.pieces`) where a pair of
/// one of its `slots` (those the shading reads: its beams') walks the BVH, if it is a walk piece.
fn note_walk_cells(out: &mut OccluderLists, pi: usize, slots: &[Slot]) {
    if out.walk_pieces.last() != Some(&(pi as u32)) {
        return;
    }
    let cells = PieceCells::of(out.pieces[out.pieces.len() - 1]);
    for cell in 0..cells.cells() {
        let at = (cells.first + cell * cells.stride) as usize;
        if slots.iter().any(|slot| out.pairs[at + slot.pair][1] == WALK_BVH) {
            let (cx, cy) = cells.cell(cell);
            out.walk_cells.push([pi as u32, cx | (cy << 16)]);
        }
    }
}

/// Keeps a piece's whole beams in `out` for the next frame, if `ctx` says so.
fn keep_beams(ctx: &ListInputs<'_>, out: &mut OccluderLists, beams: PieceBeams) {
    if ctx.keep {
        out.piece_beams.push(beams);
    }
}

/// The blockers of the whole piece's beam for `slot` (`whole`: its candidates), where it has a
/// beam and at most [`LONGEST_LIST`] candidates.
fn whole_blockers(ctx: &ListInputs<'_>, slot: &Slot, whole: &Option<(f64, Vec<u32>)>) -> Option<Blockers> {
    let beam = slot.beam.as_ref()?;
    let (_, found) = whole.as_ref()?;
    (found.len() <= LONGEST_LIST).then(|| blockers(ctx.scene, beam, found.clone()))
}

/// The pair every cell of a piece gets where its whole beam's blockers decide all its pixels
/// alike: none, lit (`[0, 0]`); one face covering the beam, shadowed.
fn uniform_pair(blockers: &Option<Blockers>) -> Option<[u32; 2]> {
    match blockers {
        Some(Blockers::List(list)) if list.is_empty() => Some([0, 0]),
        Some(Blockers::Covered) => Some([0, SHADOWED]),
        _ => None,
    }
}

/// The answer of the whole piece's `listed` blockers for a cell of `slot`, where they give one, as
/// [`cell_blockers`] would find it: where they decide every pixel alike (no face, or one face
/// covering the beam), and where the cell is the whole piece (`whole_part`): its list, or `None`
/// where the BVH walk is the cheaper.
fn whole_answer(
    ctx: &ListInputs<'_>,
    slot: &Slot,
    listed: &Option<Blockers>,
    whole_part: bool,
) -> Option<Option<Blockers>> {
    match listed.as_ref()? {
        Blockers::Covered => Some(Some(Blockers::Covered)),
        Blockers::List(list) if list.is_empty() => Some(Some(Blockers::List(Vec::new()))),
        Blockers::List(list) if whole_part => {
            let beam = slot.beam.as_ref()?;
            Some((!walk_is_cheaper(ctx, beam, slot.face, list.len())).then(|| Blockers::List(list.clone())))
        }
        Blockers::List(_) => None,
    }
}

/// Whether a list of `n` faces for `beam` (from face `f`) is past [`MAX_LIST`] and would cost
/// more per pixel than the BVH walk it replaces.
fn walk_is_cheaper(ctx: &ListInputs<'_>, beam: &ShadowPyramid, f: u32, n: usize) -> bool {
    n > MAX_LIST && n as f64 * ENTRY_COST > walk_cost(ctx.bvh, ctx.origin, beam, f)
}

/// The blockers of a cell's `beam` (from face `f` to light `light`): the piece's candidates
/// filtered where the piece's beam was walked with a margin at least the cell's, else a BVH walk
/// of its own; `None` where more than [`MAX_LIST`] may block it. `is_whole`: the beam is the
/// piece's own, so its candidates need no filtering (they passed the same test).
pub(super) fn cell_blockers(
    ctx: &ListInputs<'_>,
    beam: &ShadowPyramid,
    f: u32,
    light: usize,
    whole: &Option<(f64, Vec<u32>)>,
    is_whole: bool,
) -> Option<Blockers> {
    let (scene, exits) = (ctx.scene, &ctx.exits[light]);
    let found = match whole {
        Some((_, found)) if is_whole => (found.len() <= LONGEST_LIST).then(|| found.clone())?,
        Some((margin, found)) if *margin >= beam.margin => {
            let found: Vec<u32> = found
                .iter()
                .copied()
                .filter(|&g| {
                    let face = &scene.faces[g as usize];
                    !skipped_exit(face, beam, exits) && beam.may_meet(face)
                })
                .collect();
            (found.len() <= LONGEST_LIST).then_some(found)?
        }
        _ => candidates(scene, ctx.bvh, ctx.origin, beam, f, exits, LONGEST_LIST)?,
    };
    if walk_is_cheaper(ctx, beam, f, found.len()) {
        return None;
    }
    Some(blockers(scene, beam, found))
}
