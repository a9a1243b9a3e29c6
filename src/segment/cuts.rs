//! The growing 2D BSP of cuts: pieces under construction, the line table, and the one operation
//! that changes the tiling, [`Cuts::cut`], which replaces a leaf piece by two children.
//!
//! Every piece is a leaf of the BSP and records the `(line, side)` pairs on its way from the root,
//! so coverage is exactly-once by construction: a point goes left or right at every node.

use super::tree::{CutNode, LEAF};
use super::window::KeepTest;
use crate::geometry::polygon::{area, bbox};
use crate::geometry::{CutLine, LineTable};
use glam::DVec2;
use rayon::prelude::*;

/// Cut BSPs with at least this many nodes find their leaves' lists on all cores.
const PARALLEL_NODES: usize = 16384;

/// Subtrees a large cut BSP's lists are found in, in parallel (many more than the cores: their
/// sizes differ a lot).
const PARALLEL_SUBTREES: usize = 256;

/// A cut `(line, side)`: the side of the line a piece lies on.
type Constraint = (u32, bool);

/// A subtree, its parent's list, and the cut leading to it.
type Entry = (u32, Vec<Constraint>, Option<Constraint>);

/// A piece under construction.
#[derive(Clone, Debug)]
pub(crate) struct WorkPiece {
    /// Counter-clockwise polygon.
    pub polygon: Vec<DVec2>,
    /// Its area.
    pub area: f64,
    /// Its bounding box.
    pub bbox: (DVec2, DVec2),
    /// Number of cuts from the root (the constraint list itself is read off the BSP when needed,
    /// [`Cuts::constraints_of`]: copying it into every new piece made a third of the mesh
    /// segmentation's time, mostly page faults of the growing copies).
    pub depth: u32,
    /// Where the BSP refers to it: `None` = the root, else (node, side).
    pub slot: Option<(u32, bool)>,
    /// For a piece given whole to a nearer face by the majority rule (see `visibility`): a point
    /// inside that face's overlap with it, where its representative ray should go.
    pub hint: Option<DVec2>,
}

/// Pieces, lines and nodes of the 2D BSP, plus the threshold bookkeeping.
#[derive(Debug)]
pub(crate) struct Cuts {
    /// Distinct lines.
    pub lines: LineTable,
    /// All pieces ever made that are still leaves (indices stay valid: a cut piece is reused for
    /// one child).
    pub pieces: Vec<WorkPiece>,
    /// Inner nodes.
    pub nodes: Vec<CutNode>,
    /// Root reference (`LEAF | piece` or a node).
    pub root: u32,
    /// Where each node hangs: `None` = the root, else (parent node, side).
    pub node_slot: Vec<Option<(u32, bool)>>,
    /// Absolute area threshold in NDC units.
    pub threshold: f64,
    /// Refused splits and their area (NDC units).
    pub refused: (usize, f64),
    /// Bytes held by the pieces' polygons and constraint lists (what bounds the segmentation's
    /// memory: a constraint list grows by one entry per cut above the piece).
    pub bytes: usize,
    /// Nodes made on a piece that had no slot, with that piece: the root's first cut, or in a
    /// [`Self::fork`], the first cut of each forked piece (where [`Self::join`] grafts it).
    grafts: Vec<(u32, usize)>,
}

impl Cuts {
    /// One piece: the screen `[-1, 1]²`.
    pub fn new(threshold: f64) -> Cuts {
        let polygon = crate::geometry::polygon::rect(DVec2::splat(-1.0), DVec2::splat(1.0)).to_vec();
        let root = WorkPiece {
            area: area(&polygon),
            bbox: bbox(&polygon),
            polygon,
            depth: 0,
            slot: None,
            hint: None,
        };
        Cuts {
            lines: LineTable::new(),
            pieces: vec![root],
            nodes: Vec::new(),
            root: LEAF,
            node_slot: Vec::new(),
            threshold,
            refused: (0, 0.0),
            bytes: 0,
            grafts: Vec::new(),
        }
    }

    /// Moves pieces `base` into a new, private `Cuts` (its pieces `0..base.len()`, in that order),
    /// so that several visibility steps on disjoint pieces can cut at once; [`Self::join`] puts the
    /// result back. The forked pieces' polygons are moved out: `self` must not read them until then.
    pub fn fork(&mut self, base: &[usize]) -> Cuts {
        let pieces = base
            .iter()
            .map(|&p| {
                let w = &mut self.pieces[p];
                WorkPiece { polygon: std::mem::take(&mut w.polygon), slot: None, ..w.clone() }
            })
            .collect();
        Cuts {
            lines: LineTable::new(),
            pieces,
            nodes: Vec::new(),
            root: LEAF,
            node_slot: Vec::new(),
            threshold: self.threshold,
            refused: (0, 0.0),
            bytes: 0,
            grafts: Vec::new(),
        }
    }

    /// Makes room for joining `forks` (one growth of each table instead of one per fork: the
    /// tables of a mesh hold hundreds of thousands of entries).
    pub fn reserve_for(&mut self, forks: &[Cuts], bases: usize) {
        let nodes: usize = forks.iter().map(|f| f.nodes.len()).sum();
        let pieces: usize = forks.iter().map(|f| f.pieces.len()).sum::<usize>() - bases;
        self.nodes.reserve(nodes);
        self.node_slot.reserve(nodes);
        self.pieces.reserve(pieces);
    }

    /// Takes back a [`Self::fork`] of pieces `base`: its lines, nodes and pieces join this BSP,
    /// each forked piece's subtree hanging where the piece hung. Returns the new index of every
    /// piece of `local` (the forked ones keep theirs).
    pub fn join(&mut self, local: Cuts, base: &[usize]) -> Vec<usize> {
        let n0 = self.nodes.len() as u32;
        let p0 = self.pieces.len();
        let line_of: Vec<u32> = local.lines.lines.iter().map(|l| self.lines.insert(*l)).collect();
        let piece_of: Vec<usize> = (0..local.pieces.len())
            .map(|i| if i < base.len() { base[i] } else { p0 + i - base.len() })
            .collect();
        let child =
            |c: u32| if c & LEAF != 0 { LEAF | piece_of[(c & !LEAF) as usize] as u32 } else { c + n0 };
        let hung: Vec<Option<(u32, bool)>> = base.iter().map(|&p| self.pieces[p].slot).collect();
        for (n, slot) in local.nodes.iter().zip(&local.node_slot) {
            self.nodes.push(CutNode { line: line_of[n.line as usize], children: n.children.map(child) });
            self.node_slot.push(slot.map(|(m, s)| (m + n0, s)));
        }
        for &(node, i) in &local.grafts {
            let (node, slot) = (node + n0, hung[i]);
            self.node_slot[node as usize] = slot;
            match slot {
                None => self.root = node,
                Some((n, s)) => self.nodes[n as usize].children[s as usize] = node,
            }
        }
        for (i, mut w) in local.pieces.into_iter().enumerate() {
            w.slot = match w.slot {
                Some((m, s)) => Some((m + n0, s)),
                None => hung[i],
            };
            if i < base.len() {
                self.pieces[base[i]] = w;
            } else {
                self.pieces.push(w);
            }
        }
        self.refused.0 += local.refused.0;
        self.refused.1 += local.refused.1;
        self.bytes += local.bytes;
        piece_of
    }

    /// Records a refused split of area `a`.
    pub fn refuse(&mut self, a: f64) {
        if a > 0.0 {
            self.refused.0 += 1;
            self.refused.1 += a;
        }
    }

    /// The cuts from the root to piece `p`, root first: the `(line, side)` pairs a point must
    /// satisfy to lie in it.
    pub fn constraints_of(&self, p: usize) -> Vec<(u32, bool)> {
        let mut out = Vec::with_capacity(self.pieces[p].depth as usize);
        let mut at = self.pieces[p].slot;
        while let Some((n, side)) = at {
            out.push((self.nodes[n as usize].line, side));
            at = self.node_slot[n as usize];
        }
        out.reverse();
        out
    }

    /// For every piece, the cuts from the root that pass near it (root first): the pairs of
    /// [`Self::constraints_of`] that [`super::window::keeps_constraint`] keeps for the piece's bounding box.
    ///
    /// One walk down the BSP instead of one walk up per piece: a node's cut is tested against
    /// the bounding box of its whole subtree, and a cut that box leaves clear is clear for every
    /// smaller box below it (the line's least value on a smaller box is no lower, the rounding
    /// allowance no larger), so it is dropped there once for all the pieces below. On a
    /// 160k-triangle sphere that is 74 cuts per piece on the way up but 15 kept. A large BSP's
    /// subtrees are walked on all cores (the 160k sphere's lists: 107–143 → 62–101 ms).
    pub fn leaf_constraints(&self) -> Vec<Vec<Constraint>> {
        let empty = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        let mut node_box = vec![empty; self.nodes.len()];
        // A child node is always made after its parent: fill the boxes bottom-up.
        for i in (0..self.nodes.len()).rev() {
            let [a, b] = self.nodes[i].children.map(|c| self.subtree_box(c, &node_box));
            node_box[i] = (a.0.min(b.0), a.1.max(b.1));
        }
        let mut out = vec![Vec::new(); self.pieces.len()];
        if self.nodes.len() < PARALLEL_NODES {
            self.constraints_below(&node_box, (self.root, &[], None), &mut |p, list| out[p] = list);
            return out;
        }
        // A large tree (a cut BSP is deep and lopsided: a cut often takes a sliver off a large
        // piece): down to subtrees of at most 1/PARALLEL_SUBTREES of the leaves, each with the
        // list its parent hands it, then the subtrees on all cores. An entry's list is the same
        // whichever walk computes it, so the lists do not depend on the split.
        let mut leaves = vec![0u32; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            leaves[i] = self.nodes[i]
                .children
                .iter()
                .map(|&c| if c & LEAF != 0 { 1 } else { leaves[c as usize] })
                .sum();
        }
        let limit = (self.pieces.len() / PARALLEL_SUBTREES).max(1) as u32;
        let mut frontier: Vec<Entry> = Vec::new();
        let mut split: Vec<Entry> = vec![(self.root, Vec::new(), None)];
        while let Some((r, parent, cut)) = split.pop() {
            if r & LEAF != 0 || leaves[r as usize] <= limit {
                frontier.push((r, parent, cut));
                continue;
            }
            let own = self.kept_below(&node_box, r, &parent, cut);
            let n = &self.nodes[r as usize];
            for side in [true, false] {
                split.push((n.children[side as usize], own.clone(), Some((n.line, side))));
            }
        }
        let found: Vec<Vec<(usize, Vec<Constraint>)>> = frontier
            .into_par_iter()
            .map(|(r, parent, cut)| {
                let mut found = Vec::new();
                self.constraints_below(&node_box, (r, &parent, cut), &mut |p, list| found.push((p, list)));
                found
            })
            .collect();
        for (p, list) in found.into_iter().flatten() {
            out[p] = list;
        }
        out
    }

    /// The bounding box of subtree `r` (a leaf reference or a node), `node_box` holding the nodes'.
    fn subtree_box(&self, r: u32, node_box: &[(DVec2, DVec2)]) -> (DVec2, DVec2) {
        if r & LEAF != 0 {
            self.pieces[(r & !LEAF) as usize].bbox
        } else {
            node_box[r as usize]
        }
    }

    /// The list of subtree `r`: the cuts of `parent` (its parent's list), then the `cut` leading
    /// to it, that [`super::window::keeps_constraint`] keeps for its box.
    fn kept_below(
        &self,
        node_box: &[(DVec2, DVec2)],
        r: u32,
        parent: &[Constraint],
        cut: Option<Constraint>,
    ) -> Vec<Constraint> {
        let lines = &self.lines.lines;
        let test = KeepTest::new(&self.subtree_box(r, node_box));
        let keeps = |c: &Constraint| test.keeps(&lines[c.0 as usize], c.1);
        parent.iter().copied().chain(cut).filter(keeps).collect()
    }

    /// Hands every piece under subtree `top.0` (with its parent's list `top.1` and the cut
    /// leading to it `top.2`) its list to `found`, depth first.
    fn constraints_below(
        &self,
        node_box: &[(DVec2, DVec2)],
        top: (u32, &[Constraint], Option<Constraint>),
        found: &mut impl FnMut(usize, Vec<Constraint>),
    ) {
        let lines = &self.lines.lines;
        // The lists on the way down, stacked in `live`: an entry's parent list is
        // `live[from..to]`, its own list is the kept part of that plus its own cut, appended at
        // `to`. Depth first, whatever lies above `to` when an entry is taken belongs to entries
        // already done, so it is dropped then.
        let mut live: Vec<Constraint> = top.1.to_vec();
        // (subtree, its parent's list as `live[from..to]`, the cut leading to it)
        let mut work: Vec<(u32, usize, usize, Option<Constraint>)> = vec![(top.0, 0, live.len(), top.2)];
        while let Some((r, from, to, cut)) = work.pop() {
            live.truncate(to);
            let test = KeepTest::new(&self.subtree_box(r, node_box));
            for k in from..to {
                let c = live[k];
                if test.keeps(&lines[c.0 as usize], c.1) {
                    live.push(c);
                }
            }
            if let Some(c) = cut.filter(|c| test.keeps(&lines[c.0 as usize], c.1)) {
                live.push(c);
            }
            if r & LEAF != 0 {
                found((r & !LEAF) as usize, live[to..].to_vec());
                continue;
            }
            let n = &self.nodes[r as usize];
            let end = live.len();
            for side in [true, false] {
                work.push((n.children[side as usize], to, end, Some((n.line, side))));
            }
        }
    }

    /// Cuts piece `p` by `line`: `p` keeps the part on side `keep` (polygon `kept`), a new piece gets
    /// the other part (polygon `other`) and is returned.
    pub fn cut(&mut self, p: usize, line: CutLine, keep: bool, kept: Vec<DVec2>, other: Vec<DVec2>) -> usize {
        let li = self.lines.insert(line);
        let q = self.pieces.len();
        let node = self.nodes.len() as u32;
        let mut children = [0u32; 2];
        children[keep as usize] = LEAF | p as u32;
        children[!keep as usize] = LEAF | q as u32;
        self.nodes.push(CutNode { line: li, children });
        self.node_slot.push(self.pieces[p].slot);
        match self.pieces[p].slot {
            None => {
                self.root = node;
                self.grafts.push((node, p));
            }
            Some((n, s)) => self.nodes[n as usize].children[s as usize] = node,
        }
        let held = |c: usize, v: usize| std::mem::size_of::<WorkPiece>() + 8 * c + 16 * v;
        let depth = self.pieces[p].depth + 1;
        self.bytes += held(depth as usize, other.len())
            + 8
            + 16 * kept.len().saturating_sub(self.pieces[p].polygon.len());
        let piece = &mut self.pieces[p];
        piece.depth = depth;
        piece.slot = Some((node, keep));
        piece.hint = None;
        piece.area = area(&kept);
        piece.bbox = bbox(&kept);
        piece.polygon = kept;
        self.pieces.push(WorkPiece {
            area: area(&other),
            bbox: bbox(&other),
            polygon: other,
            depth,
            slot: Some((node, !keep)),
            hint: None,
        });
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::polygon::{centroid, split};
    use crate::segment::window::keeps_constraint;

    /// The screen cut `n` times, each time a piece (chosen by a fixed pseudo-random sequence)
    /// through its centroid at a pseudo-random angle.
    fn cut_screen(n: usize) -> Cuts {
        let mut cuts = Cuts::new(0.0);
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        while cuts.nodes.len() < n {
            let p = (next() % cuts.pieces.len() as u64) as usize;
            let c = centroid(&cuts.pieces[p].polygon);
            let angle = (next() % 10_000) as f64 * std::f64::consts::PI / 10_000.0;
            let (a, b) = (angle.cos() as f32, angle.sin() as f32);
            let line = CutLine { a, b, c: -(a as f64 * c.x + b as f64 * c.y) as f32 };
            let s = split(&cuts.pieces[p].polygon, &line);
            if area(&s.pos) > 1e-12 && area(&s.neg) > 1e-12 {
                cuts.cut(p, line, true, s.pos, s.neg);
            }
        }
        cuts
    }

    #[test]
    fn leaf_lists_are_the_cuts_above_each_piece_that_pass_near_it() {
        // Small trees are walked on one core, large ones in subtrees on all: both must give each
        // piece exactly the cuts on its way from the root that its own box keeps, in root order.
        for n in [500, PARALLEL_NODES + 500] {
            let cuts = cut_screen(n);
            let lists = cuts.leaf_constraints();
            let lines = &cuts.lines.lines;
            let mut kept = 0;
            for (p, list) in lists.iter().enumerate() {
                let bbox = cuts.pieces[p].bbox;
                let expected: Vec<(u32, bool)> = cuts
                    .constraints_of(p)
                    .into_iter()
                    .filter(|c| keeps_constraint(&lines[c.0 as usize], c.1, &bbox))
                    .collect();
                assert_eq!(*list, expected, "{n} cuts: piece {p} of {}", cuts.pieces.len());
                kept += list.len();
            }
            let above: usize = (0..cuts.pieces.len()).map(|p| cuts.pieces[p].depth as usize).sum();
            assert!(kept > 0 && kept < above, "{n} cuts: {kept} kept of {above} above the pieces");
        }
    }
}
