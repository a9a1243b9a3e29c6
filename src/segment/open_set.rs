//! The open pieces of one visibility step, indexed by a uniform grid over the beam's screen box,
//! so that a face (or a subtree of the visibility structure) meets only the open pieces near its
//! screen box instead of every open piece. Without it the visibility step of a mesh costs
//! (visited faces) x (open pieces): 13.5 million box tests for the first level of a 10k-triangle
//! sphere, most of its time.
//!
//! A piece is registered in every cell its box overlaps when it is opened. A piece that is cut
//! keeps its index for one part and its (now too large) registration: candidates are always
//! filtered by their current box. Closed pieces are removed from their cells' live counts at once
//! and from the cell lists lazily, when a query passes over them.

use glam::DVec2;

/// Open pieces with a grid index over their boxes.
#[derive(Debug)]
pub(crate) struct OpenSet {
    /// Grid origin and cells per unit.
    lo: DVec2,
    scale: DVec2,
    /// Cells per row and per column.
    g: usize,
    rows: usize,
    /// Piece indices registered in each cell (some closed, removed lazily).
    cells: Vec<Vec<u32>>,
    /// Open pieces registered in each cell.
    live: Vec<u32>,
    /// Per piece: the cell range it is registered in while open (`x0, y0, x1, y1`, inclusive), and
    /// the stamp of the last query that reported it (so that a query reports each piece once).
    /// Pieces made during the step (index `base` on) are kept by offset; the few older ones (the
    /// step's initial open set) in a map, so that a step costs nothing per piece of the whole
    /// segmentation (a deep mirror recursion runs thousands of small steps).
    recent: Vec<Slot>,
    older: rustc_hash::FxHashMap<usize, Slot>,
    base: usize,
    /// Number of open pieces.
    count: usize,
    query: u32,
}

/// What the set knows of one piece.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    member: Option<[u16; 4]>,
    stamp: u32,
}

impl OpenSet {
    /// An empty set for pieces inside `bounds`, with about `g` x `g` cells, as square as the box
    /// allows (a narrow strip of the screen gets narrow columns, not narrow cells); pieces numbered
    /// from `base` on are expected to be made during the step.
    pub fn new(bounds: (DVec2, DVec2), g: usize, base: usize) -> OpenSet {
        let ext = (bounds.1 - bounds.0).max(DVec2::splat(1e-300));
        let aspect = (ext.x / ext.y).clamp(1.0 / 64.0, 64.0).sqrt();
        let (cols, rows) = ((g as f64 * aspect).round() as usize, (g as f64 / aspect).round() as usize);
        let (g, rows) = (cols.clamp(1, 256), rows.clamp(1, 256));
        OpenSet {
            lo: bounds.0,
            scale: DVec2::new(g as f64, rows as f64) / ext,
            g,
            rows,
            cells: vec![Vec::new(); g * rows],
            live: vec![0; g * rows],
            recent: Vec::new(),
            older: rustc_hash::FxHashMap::default(),
            base,
            count: 0,
            query: 0,
        }
    }

    fn slot(&self, p: usize) -> Slot {
        if p >= self.base {
            self.recent.get(p - self.base).copied().unwrap_or_default()
        } else {
            self.older.get(&p).copied().unwrap_or_default()
        }
    }

    fn slot_mut(&mut self, p: usize) -> &mut Slot {
        if p >= self.base {
            let i = p - self.base;
            if i >= self.recent.len() {
                self.recent.resize(i + 1, Slot::default());
            }
            &mut self.recent[i]
        } else {
            self.older.entry(p).or_default()
        }
    }

    /// Number of open pieces.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether no piece is open.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Whether piece `p` is open.
    pub fn contains(&self, p: usize) -> bool {
        self.slot(p).member.is_some()
    }

    /// Cell range covered by `b`, clamped to the grid.
    fn range(&self, b: &(DVec2, DVec2)) -> [u16; 4] {
        // NaN and infinities clamp to the grid too (`as` saturates; NaN becomes 0).
        let cell = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1) as u16;
        let a = (b.0 - self.lo) * self.scale;
        let c = (b.1 - self.lo) * self.scale;
        [cell(a.x, self.g), cell(a.y, self.rows), cell(c.x, self.g), cell(c.y, self.rows)]
    }

    /// Opens piece `p` with box `b`.
    pub fn insert(&mut self, p: usize, b: &(DVec2, DVec2)) {
        if self.contains(p) {
            return;
        }
        let r = self.range(b);
        for y in r[1]..=r[3] {
            for x in r[0]..=r[2] {
                let c = y as usize * self.g + x as usize;
                self.cells[c].push(p as u32);
                self.live[c] += 1;
            }
        }
        self.slot_mut(p).member = Some(r);
        self.count += 1;
    }

    /// Closes piece `p` (no effect if it is not open).
    pub fn remove(&mut self, p: usize) {
        let Some(r) = self.slot(p).member else { return };
        self.slot_mut(p).member = None;
        for y in r[1]..=r[3] {
            for x in r[0]..=r[2] {
                self.live[y as usize * self.g + x as usize] -= 1;
            }
        }
        self.count -= 1;
    }

    /// The open pieces registered in cells that `b` overlaps, each once, in ascending order.
    /// (Their current boxes may not overlap `b`: the caller filters.)
    pub fn query(&mut self, b: &(DVec2, DVec2), out: &mut Vec<usize>) {
        out.clear();
        self.query = self.query.wrapping_add(1);
        if self.query == 0 {
            self.recent.iter_mut().for_each(|s| s.stamp = 0);
            self.older.values_mut().for_each(|s| s.stamp = 0);
            self.query = 1;
        }
        let r = self.range(b);
        for y in r[1]..=r[3] {
            for x in r[0]..=r[2] {
                let c = y as usize * self.g + x as usize;
                if self.live[c] == 0 {
                    self.cells[c].clear();
                    continue;
                }
                let mut cell = std::mem::take(&mut self.cells[c]);
                if cell.len() > 2 * self.live[c] as usize {
                    cell.retain(|&p| self.contains(p as usize));
                }
                for &p in cell.iter() {
                    let p = p as usize;
                    let q = self.query;
                    let slot = self.slot_mut(p);
                    if slot.member.is_some() && slot.stamp != q {
                        slot.stamp = q;
                        out.push(p);
                    }
                }
                self.cells[c] = cell;
            }
        }
        out.sort_unstable();
    }

    /// Whether some open piece whose current box (from `bbox_of`) overlaps `b` exists.
    pub fn any_overlap(&self, b: &(DVec2, DVec2), bbox_of: impl Fn(usize) -> (DVec2, DVec2)) -> bool {
        let r = self.range(b);
        for y in r[1]..=r[3] {
            for x in r[0]..=r[2] {
                let c = y as usize * self.g + x as usize;
                if self.live[c] == 0 {
                    continue;
                }
                for &p in &self.cells[c] {
                    let p = p as usize;
                    if self.contains(p) && crate::geometry::polygon::bbox_overlap(b, &bbox_of(p)) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Every open piece, ascending; the set is left empty.
    pub fn drain(&mut self) -> Vec<usize> {
        let mut open: Vec<usize> =
            self.older.iter().filter(|(_, s)| s.member.is_some()).map(|(&p, _)| p).collect();
        open.sort_unstable();
        open.extend(
            (0..self.recent.len()).filter(|&i| self.recent[i].member.is_some()).map(|i| i + self.base),
        );
        for &p in &open {
            self.remove(p);
        }
        open
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bx(x0: f64, y0: f64, x1: f64, y1: f64) -> (DVec2, DVec2) {
        (DVec2::new(x0, y0), DVec2::new(x1, y1))
    }

    #[test]
    fn queries_find_exactly_the_open_pieces_near_a_box() {
        let mut s = OpenSet::new(bx(-1.0, -1.0, 1.0, 1.0), 8, 1);
        let boxes = [bx(-1.0, -1.0, -0.5, -0.5), bx(0.6, 0.6, 0.9, 0.9), bx(-1.0, -1.0, 1.0, 1.0)];
        for (i, b) in boxes.iter().enumerate() {
            s.insert(i, b);
        }
        assert_eq!(s.len(), 3);
        let mut out = Vec::new();
        s.query(&bx(0.7, 0.7, 0.8, 0.8), &mut out);
        assert_eq!(out, vec![1, 2], "the small box far away is not a candidate");
        s.remove(2);
        s.query(&bx(0.7, 0.7, 0.8, 0.8), &mut out);
        assert_eq!(out, vec![1], "closed pieces are not reported");
        assert!(s.any_overlap(&bx(-0.9, -0.9, -0.8, -0.8), |p| boxes[p]));
        assert!(!s.any_overlap(&bx(0.0, -0.9, 0.1, -0.8), |p| boxes[p]), "piece 2 is closed");
        assert_eq!(s.drain(), vec![0, 1]);
        assert!(s.is_empty() && !s.contains(0));
    }
}
