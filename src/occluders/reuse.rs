//! Frame-to-frame reuse: the occluder lists of an animation's previous frame, and the test of
//! which of its lists a new frame may copy instead of finding them again.

use super::grid::{PieceCells, GRID, PIECE_SLACK};
use super::pyramid::{scale_of, Blockers, ShadowPyramid};
use super::{shadow_test, OccluderLists, PieceBeams, Slot, SHADOWED, WALK_BVH};
use crate::geometry::polygon::grow;
use crate::path::BACKGROUND;
use crate::scene::{Effects, Face, Scene, View};
use crate::segment::RegionTree;
use glam::{DVec2, DVec3};

/// Distance (NDC) by which a piece's corner may lie outside a previous piece said to hold it:
/// rounding of the edges both have, far below the lists' own margins.
const CONTAIN_SLACK: f64 = 1e-12;

/// How much wider than a piece's own beam the beam is that [`CarryIndex`] checks for a whole piece:
/// room for the margins of its cells' beams, which are estimated from the cells' own corners.
const WIDEN: f64 = 4.0;

/// The lists of the previous frame of an animation, and what they were built from.
///
/// [`build_reusing`](super::build_reusing) copies a piece's lists from them, instead of finding them again, when
/// nothing they depend on changed:
/// * the camera, lights, materials, objects, effects, GPU origin and error scale are the same;
/// * the previous frame has a piece of the same path that is the same (path and polygon, bit
///   for bit: the same grid cells and shadow beams) or, failing that, one that holds the new
///   piece (under its centroid in the previous cut BSP; every corner of the new grown polygon in
///   the old one), so each of its beams holds the new piece's beam of the same cell;
/// * no face of the path moved, and no face that moved, where it was or where it is now, may
///   meet the old beam (the test that admits a face to a list; for a whole piece, the beam with
///   `WIDEN` (4) times its margin, room for its cells' own margins).
///
/// The old list then holds every face that can block a ray of the new beam, an old covering face
/// still covers it, and an empty list stays empty. A copy differs from a fresh search only in
/// faces that cannot block (which candidates survive depends on the BVH's boxes and on the
/// beam's size), so the image is the same. Copying from an unchanged frame gives exactly the
/// fresh lists.
pub struct CarriedLists<'a> {
    /// The previous frame's scene.
    pub scene: &'a Scene,
    /// Its segmentation.
    pub tree: &'a RegionTree,
    /// The view its lists were built for.
    pub view: View,
    /// Their GPU origin.
    pub origin: DVec3,
    /// The effects they were built for.
    pub effects: &'a Effects,
    /// The lists.
    pub lists: &'a OccluderLists,
}

/// What a frame may take from [`CarriedLists`]: its pieces by path and polygon, and the faces that
/// moved since, as they were and as they are.
pub(super) struct CarryIndex<'a> {
    pub(super) prev: &'a CarriedLists<'a>,
    pieces: rustc_hash::FxHashMap<u64, usize>,
    moved: Vec<bool>,
    /// Per moved object: its box then and now, and its faces then and now.
    movers: Vec<((DVec3, DVec3), Vec<&'a Face>)>,
}

impl<'a> CarryIndex<'a> {
    /// The reuse of `prev` for the lists of `new` seen through `view` (GPU origin `origin`,
    /// error scale `scale`), or `None` when anything but face positions changed (then every
    /// list is found afresh).
    pub(super) fn new(
        prev: &'a CarriedLists<'a>,
        new: &'a Scene,
        view: &View,
        origin: DVec3,
        effects: &Effects,
        scale: f64,
    ) -> Option<CarryIndex<'a>> {
        let old = prev.scene;
        let same = old.lights == new.lights
            && old.materials == new.materials
            && old.objects == new.objects
            && old.faces.len() == new.faces.len()
            && prev.view == *view
            && prev.origin == origin
            && prev.effects == effects
            && scale_of(old, prev.origin).to_bits() == scale.to_bits()
            && prev.lists.pieces.len() == prev.tree.pieces.len()
            && prev.lists.piece_stats.len() == prev.tree.pieces.len();
        if !same {
            return None;
        }
        let moved: Vec<bool> = old.faces.iter().zip(&new.faces).map(|(a, b)| a != b).collect();
        let mut movers = Vec::new();
        for o in &new.objects {
            let range = o.first_face..o.first_face + o.face_count;
            if !moved[range.clone()].iter().any(|&m| m) {
                continue;
            }
            let faces: Vec<&Face> = old.faces[range.clone()].iter().chain(&new.faces[range]).collect();
            let b = faces.iter().fold(crate::geometry::Aabb::EMPTY, |b, f| b.union(f.bounds()));
            movers.push(((b.lo, b.hi), faces));
        }
        let pieces = (0..prev.tree.pieces.len()).map(|p| (piece_key(prev.tree, p), p)).collect();
        Some(CarryIndex { prev, pieces, moved, movers })
    }

    /// The previous frame's piece equal to piece `p` of `tree`, if its lists may be reused.
    pub(super) fn piece(&self, tree: &RegionTree, p: usize) -> Option<usize> {
        let q = *self.pieces.get(&piece_key(tree, p))?;
        let (a, b) = (&tree.pieces[p], &self.prev.tree.pieces[q]);
        let path = &tree.regions[a.region].path;
        // A piece whose lists were its whole piece's has no cells to copy (see `Cells::Decided`).
        let same = a.polygon == b.polygon
            && *path == self.prev.tree.regions[b.region].path
            && !self.path_moved(path)
            && !self.prev.lists.whole.get(q).copied().unwrap_or(false);
        same.then_some(q)
    }

    /// The previous frame's piece that holds piece `p` of `tree` (grown to `grown`), on the same
    /// path, none of whose faces moved, with its grown polygon: the one under `p`'s centroid in
    /// the previous cut BSP, if every corner of `grown` lies in its own grown polygon.
    pub(super) fn container(
        &self,
        tree: &RegionTree,
        p: usize,
        grown: &[DVec2],
    ) -> Option<(usize, Vec<DVec2>)> {
        let piece = &tree.pieces[p];
        let c = crate::geometry::polygon::centroid(&piece.polygon);
        let old = self.prev.tree;
        let q = old.classify(c.x as f32, c.y as f32);
        let path = &tree.regions[piece.region].path;
        let o = &old.pieces[q];
        if old.regions[o.region].path != *path
            || old.regions[o.region].is_per_pixel()
            || self.path_moved(path)
            || !self.on_grid(q)
        {
            return None;
        }
        let outer = grow(&o.polygon, PIECE_SLACK);
        // A hair of slack: edges the two share are computed twice.
        let inside = |v: DVec2| {
            (0..outer.len()).all(|i| {
                let (a, b) = (outer[i], outer[(i + 1) % outer.len()]);
                (b - a).perp_dot(v - a) >= -CONTAIN_SLACK * (b - a).length()
            })
        };
        grown.iter().all(|&v| inside(v)).then_some((q, outer))
    }

    /// Whether the previous piece `q`'s cells are those of [`GRID`] (not split finer), so that a
    /// new piece's cell is one of them.
    pub(super) fn on_grid(&self, q: usize) -> bool {
        PieceCells::of(self.prev.lists.pieces[q]).grid == GRID
            && !self.prev.lists.whole.get(q).copied().unwrap_or(false)
    }

    /// Whether a face of `path` moved.
    fn path_moved(&self, path: &[u32]) -> bool {
        path.iter().any(|&f| f != BACKGROUND && f != crate::path::TRACED && self.moved[f as usize])
    }

    /// Whether no moved face, then or now, may meet `beam` grown by `factor` times its margin.
    pub(super) fn clear(&self, beam: &ShadowPyramid, factor: f64) -> bool {
        self.movers.iter().all(|((lo, hi), faces)| {
            !beam.meets_box_within(*lo, *hi, factor) || faces.iter().all(|f| !beam.may_meet_within(f, factor))
        })
    }

    /// Whether every beam of a whole piece has a margin and, `WIDEN` times as wide, meets no
    /// moved face: then neither does any beam of its cells.
    pub(super) fn all_clear(&self, beams: &[Slot]) -> bool {
        beams.iter().all(|s| s.beam.as_ref().is_some_and(|b| self.clear(b, WIDEN)))
    }

    /// The whole beams of the previous frame's piece `q`, if that frame kept them.
    pub(super) fn beams_of(&self, q: usize) -> Option<&PieceBeams> {
        self.prev
            .lists
            .piece_beams
            .get(q)
            .filter(|_| self.prev.lists.piece_beams.len() == self.prev.tree.pieces.len())
    }

    /// Appends piece `q`'s lists of the previous frame to `out`, as piece `pi`'s (the same piece:
    /// the same cells), with the shadow tests of this frame's faces (of `scene`, relative to
    /// `origin`).
    ///
    /// A list may hold a face that moved: one that its beam's test admitted but that cannot meet
    /// it, then or now (else the piece would not be copied). It stays in the list, harmless, but
    /// with its test of now: `test_of` is shared with the lists found afresh, where the same face
    /// may block.
    pub(super) fn copy_piece(
        &self,
        scene: &Scene,
        origin: DVec3,
        q: usize,
        out: &mut OccluderLists,
        test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
        pi: usize,
    ) {
        let lists = self.prev.lists;
        let light_count = scene.lights.len();
        let old = PieceCells::of(lists.pieces[q]);
        out.pieces.push(PieceCells { first: out.pairs.len() as u32, ..old }.entry());
        let (first, stride) = (old.first, old.stride);
        for i in 0..(old.cells() * stride) as usize {
            let light = i % stride as usize % light_count;
            let pair = self.copy_pair(scene, origin, first as usize + i, light, out, test_of);
            out.pairs.push(pair);
        }
        let [l, e, w, sh, fa] = lists.piece_stats[q];
        let st = &mut out.stats;
        (st.lists, st.empty, st.walk_bvh, st.shadowed, st.faces) = (
            st.lists + l as usize,
            st.empty + e as usize,
            st.walk_bvh + w as usize,
            st.shadowed + sh as usize,
            st.faces + fa as usize,
        );
        st.reused += l as usize;
        if w > 0 {
            out.walk_pieces.push(pi as u32);
        }
    }

    /// Copies pair `at` of the previous lists (for light `light`) into `out`: its faces, with
    /// their shadow tests of now (see [`CarryIndex::copy_piece`]); returns the pair.
    pub(super) fn copy_pair(
        &self,
        scene: &Scene,
        origin: DVec3,
        at: usize,
        light: usize,
        out: &mut OccluderLists,
        test_of: &mut rustc_hash::FxHashMap<(u32, usize), u32>,
    ) -> [u32; 2] {
        let lists = self.prev.lists;
        let [f, c] = lists.pairs[at];
        if c == 0 || c >= SHADOWED {
            return [f, c];
        }
        let pair = [out.faces.len() as u32, c];
        for k in f as usize..(f + c) as usize {
            let g = lists.faces[k];
            let at = *test_of.entry((g, light)).or_insert_with(|| {
                let at = out.tests.len() as u32;
                if self.moved[g as usize] {
                    out.tests.extend(shadow_test(scene, g, scene.lights[light].position, origin));
                } else {
                    // The face, the light and the origin are the same: its test is the
                    // previous frame's, rows `[n, w]`, `[d, count]` and one per edge.
                    let rows = lists.test_at[k] as usize
                        ..lists.test_at[k] as usize + 2 + scene.faces[g as usize].vertices.len();
                    out.tests.extend_from_slice(&lists.tests[rows]);
                }
                at
            });
            out.faces.push(g);
            out.test_at.push(at);
        }
        pair
    }

    /// What pair `at` of the previous lists says.
    pub(super) fn pair(&self, at: usize) -> Option<Blockers> {
        let lists = self.prev.lists;
        match lists.pairs[at] {
            [_, WALK_BVH] => None,
            [_, SHADOWED] => Some(Blockers::Covered),
            [first, count] => {
                Some(Blockers::List(lists.faces[first as usize..(first + count) as usize].to_vec()))
            }
        }
    }
}

/// A hash of piece `p`'s path and polygon bits.
fn piece_key(tree: &RegionTree, p: usize) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = rustc_hash::FxHasher::default();
    let piece = &tree.pieces[p];
    tree.regions[piece.region].path.hash(&mut h);
    for v in &piece.polygon {
        (v.x.to_bits(), v.y.to_bits()).hash(&mut h);
    }
    h.finish()
}
