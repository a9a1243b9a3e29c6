//! The result of the segmentation: regions (nodes of the ray tree), their leaf pieces, the table of
//! cut lines and the 2D BSP of cuts that the pieces are the leaves of.

use super::stats::SegmentStats;
use super::SegmentParams;
use crate::geometry::{side, CutLine};
use crate::scene::{FaceId, Plane};
use glam::{DMat3, DVec2, DVec3};

/// An isometry `p -> linear * p + translation` of world space (a product of mirror reflections).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unfold {
    /// Linear part (orthogonal; determinant `(-1)^reflections`).
    pub linear: DMat3,
    /// Translation part.
    pub translation: DVec3,
}

impl Unfold {
    /// The identity (level 1: no mirror yet).
    pub const IDENTITY: Unfold = Unfold { linear: DMat3::IDENTITY, translation: DVec3::ZERO };

    /// The reflection `R(M)` through `plane`: `p - 2 (n·p - d) n`.
    pub fn reflection(plane: &Plane) -> Unfold {
        let n = plane.normal;
        let linear = DMat3::IDENTITY - 2.0 * DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        Unfold { linear, translation: n * (2.0 * plane.d) }
    }

    /// Image of point `p`.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.linear * p + self.translation
    }

    /// Image of direction `v`.
    pub fn apply_dir(&self, v: DVec3) -> DVec3 {
        self.linear * v
    }

    /// The inverse isometry (`linear` is orthogonal, so its inverse is its transpose).
    pub fn inverse(&self) -> Unfold {
        let lt = self.linear.transpose();
        Unfold { linear: lt, translation: -(lt * self.translation) }
    }

    /// The composition `self ∘ other` (apply `other` first): `T_{k+1} = T_k.then_after(R(M))`.
    pub fn compose(&self, other: &Unfold) -> Unfold {
        Unfold {
            linear: self.linear * other.linear,
            translation: self.linear * other.translation + self.translation,
        }
    }

    /// Whether the isometry reverses orientation (an odd number of reflections).
    pub fn is_reflecting(&self) -> bool {
        self.linear.determinant() < 0.0
    }
}

/// A node of the region tree: the set of screen points whose rays follow one path prefix.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Ray-tree level (1 = primary rays); equals `path.len()`.
    pub level: u32,
    /// The face this region shows at its level, `None` for the background and for a traced leaf.
    pub face: Option<FaceId>,
    /// Faces hit in order, same convention as `crate::path`: the mirrors, then `face` or `BACKGROUND`
    /// (or `TRACED` for a traced leaf, whose face is unknown).
    pub path: Vec<FaceId>,
    /// `T_{level-1}`: maps the world faces seen at this level into unfolded space (identity at
    /// level 1; `T_k = R(M1) ∘ … ∘ R(Mk)` below k mirrors).
    pub unfold: Unfold,
    /// The virtual eye `unfold⁻¹(eye)` from which this level's faces are seen in world space.
    pub virtual_eye: DVec3,
    /// Leaf regions: indices into [`RegionTree::pieces`]. Inner (mirror) regions: empty, since their
    /// pieces were handed on, whole or cut, to their children.
    pub pieces: Vec<usize>,
    /// Area in NDC units (the screen is 4).
    pub area: f64,
    /// Bounding box (min, max) in NDC.
    pub bbox: (DVec2, DVec2),
    /// A point of one of its pieces, as far from that piece's edges as possible (the inscribed
    /// circle centre of its roundest piece), with `f32` coordinates that `side` puts inside the
    /// piece: where the representative ray goes.
    pub interior: DVec2,
    /// Child regions (the next level seen through this mirror region).
    pub children: Vec<usize>,
    /// Parent region (`None` at level 1).
    pub parent: Option<usize>,
    /// Whether its path reflects off glass before its last level: each glass face of it also
    /// sends a refracted ray, which no beam can follow, so its pixels are traced per pixel
    /// (docs/glass.md).
    pub through_glass: bool,
}

impl Region {
    /// Whether this region has no children.
    pub fn is_leaf(&self) -> bool {
        self.children.is_empty()
    }

    /// Whether this is a traced leaf: its pieces fell below the segmentation's floor, and its
    /// pixels are traced per pixel from its level on (its path ends in `crate::path::TRACED`).
    pub fn is_traced(&self) -> bool {
        self.path.last() == Some(&crate::path::TRACED)
    }

    /// Whether the pixels of this leaf are traced per pixel: a traced leaf, or one whose path
    /// reflects off glass (its known path is followed, and the refracted rays traced).
    pub fn is_per_pixel(&self) -> bool {
        self.is_traced() || self.through_glass
    }
}

/// A convex leaf piece of the screen.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// Index of its (leaf) region in [`RegionTree::regions`].
    pub region: usize,
    /// The cuts on the way from the screen root that pass near the piece: `(line index, side)`. A
    /// point is in the piece iff it lies within `SPAN_WINDOW` of the piece's box and
    /// `side(lines[l], p) == s` for every pair (the cuts left out hold on all of that window; see
    /// `window::SPAN_WINDOW`). The screen boundary is not a constraint.
    pub constraints: Vec<(u32, bool)>,
    /// Counter-clockwise polygon in NDC (`f64`, following the `f32` lines up to `f64` rounding).
    pub polygon: Vec<DVec2>,
    /// Area in NDC units.
    pub area: f64,
    /// Bounding box (min, max) of the polygon.
    pub bbox: (DVec2, DVec2),
}

/// Flag marking a [`CutNode`] child (or [`RegionTree::cut_root`]) as a leaf: the low bits are an
/// index into [`RegionTree::pieces`].
pub const LEAF: u32 = 1 << 31;

/// An inner node of the 2D BSP of cuts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct CutNode {
    /// Index into [`RegionTree::lines`].
    pub line: u32,
    /// `children[side as usize]`: a node index, or `LEAF | piece`.
    pub children: [u32; 2],
}

/// The segmentation of the screen into regions, built once per scene and view (docs/architecture.md §4).
#[derive(Clone, Debug)]
pub struct RegionTree {
    /// Every cut line, once.
    pub lines: Vec<CutLine>,
    /// Every region (tree node), level by level: level-1 regions first.
    pub regions: Vec<Region>,
    /// Leaf pieces only; together they tile the screen `[-1, 1]²` (and the whole plane).
    pub pieces: Vec<Piece>,
    /// Indices of the leaf regions into `regions`.
    pub leaves: Vec<usize>,
    /// Counts, areas and timings.
    pub stats: SegmentStats,
    /// The parameters it was built with.
    pub params: SegmentParams,
    /// Root of the 2D BSP of cuts: a node index or `LEAF | piece` (a screen without cuts).
    pub cut_root: u32,
    /// Inner nodes of the 2D BSP of cuts.
    pub cut_nodes: Vec<CutNode>,
}

impl RegionTree {
    /// The leaf piece containing NDC point `(x, y)`, by walking the BSP of cuts: O(depth).
    pub fn classify(&self, x: f32, y: f32) -> usize {
        let mut r = self.cut_root;
        while r & LEAF == 0 {
            let n = &self.cut_nodes[r as usize];
            r = n.children[side(&self.lines[n.line as usize], x, y) as usize];
        }
        (r & !LEAF) as usize
    }

    /// Every piece whose constraint list contains `(x, y)`, by brute force (for coverage tests:
    /// the answer must always have exactly one element).
    pub fn pieces_containing(&self, x: f32, y: f32) -> Vec<usize> {
        (0..self.pieces.len()).filter(|&p| self.piece_contains(p, x, y)).collect()
    }

    /// Whether `(x, y)` lies in the window of piece `p` and satisfies every constraint it lists.
    pub fn piece_contains(&self, p: usize, x: f32, y: f32) -> bool {
        let piece = &self.pieces[p];
        let w = super::window::SPAN_WINDOW;
        let (xd, yd) = (x as f64, y as f64);
        let (lo, hi) = piece.bbox;
        xd >= lo.x - w
            && xd <= hi.x + w
            && yd >= lo.y - w
            && yd <= hi.y + w
            && piece.constraints.iter().all(|&(l, s)| side(&self.lines[l as usize], x, y) == s)
    }

    /// The (leaf) region of piece `p`.
    pub fn leaf_of_piece(&self, p: usize) -> usize {
        self.pieces[p].region
    }

    /// The path of `region`: mirrors in order, then its face or `BACKGROUND`.
    pub fn path(&self, region: usize) -> &[FaceId] {
        &self.regions[region].path
    }

    /// The leaf region containing `(x, y)`.
    pub fn leaf_at(&self, x: f32, y: f32) -> usize {
        self.leaf_of_piece(self.classify(x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reflection_is_an_involution_fixing_its_plane() {
        let plane = Plane { normal: DVec3::new(1.0, 2.0, -0.5).normalize(), d: 0.7 };
        let r = Unfold::reflection(&plane);
        let p = DVec3::new(0.3, -1.2, 4.0);
        assert!((r.apply(r.apply(p)) - p).length() < 1e-14);
        assert!((r.apply(p) - plane.reflect_point(p)).length() < 1e-14);
        let on = p - plane.normal * plane.distance(p);
        assert!((r.apply(on) - on).length() < 1e-14);
        assert!(r.is_reflecting());
        assert!((r.inverse().apply(r.apply(p)) - p).length() < 1e-14);
    }

    #[test]
    fn composition_applies_the_right_factor_first() {
        // Planes at 45 degrees: their reflections do not commute (the two orders differ by a
        // rotation of 180 degrees about their line), so a swapped composition fails.
        let a = Unfold::reflection(&Plane { normal: DVec3::X, d: 1.0 });
        let b = Unfold::reflection(&Plane { normal: DVec3::new(1.0, 1.0, 0.0).normalize(), d: 0.3 });
        let p = DVec3::new(0.5, 0.25, 3.0);
        let (ab, ba) = (a.apply(b.apply(p)), b.apply(a.apply(p)));
        assert!((ab - ba).length() > 0.5, "the test planes must not commute: {ab} vs {ba}");
        let got = a.compose(&b).apply(p);
        assert!((got - ab).length() < 1e-14, "a.compose(b) applies b first: {got} vs {ab}");
        assert!(!a.compose(&b).is_reflecting());
    }
}
