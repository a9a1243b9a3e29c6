//! The world visibility structure: a BSP of all scene faces, built once per scene, traversed front
//! to back from any (virtual) eye (docs/architecture.md §2: one tree serves every level and every mirror).
//!
//! **Two kinds of node, one traversal.** The top of the tree splits by axis-aligned planes chosen
//! with the surface-area heuristic (a kd-tree); below a few dozen faces per cell it splits by face
//! planes (an auto-partition). Both are BSP nodes (a plane, the fragments lying in it, a front and
//! a back subtree), so one walk orders both: near subtree, the node's own fragments, far subtree.
//!
//! **Why this shape.** A pure auto-partition degenerates on meshes: on a closed, roughly convex
//! mesh every face plane has all other faces on one side, so each node peels off one face, the
//! tree is a list of depth n, its build is O(n²) and a beam walks O(n) nodes (a 9,800-triangle
//! sphere took 7.3 s to build). Axis-aligned splits order exactly from any eye because the cells
//! are convex and every fragment lies inside its cell (faces that cross a split are clipped into
//! fragments that keep their edges' support points, so their screen lines stay bit-identical); the
//! binned SAH makes that part O(n log n), and a cell's bounding box lets a beam skip what its open
//! pieces cannot see. Inside a small cell the auto-partition is cheap and exact, and unlike
//! depth-sorting it needs no tie rules for faces that overlap in depth. The leaf size (128) was
//! measured on generated spheres: smaller cells clip more faces into fragments (each fragment
//! cuts the pieces of its face along the clip line: 46k pieces for the 9,800-triangle sphere at 16
//! per cell, 27k at 128), larger ones make the auto-partition quadratic again.
//!
//! **Auto-partition.** At each node a few evenly spaced candidate faces are scored by `5 * splits +
//! |front - back|` and the best is taken (in cells of more than 32 faces, the first that splits
//! nothing); faces coplanar with it (either orientation, within the tolerance) are stored at the
//! node. In a scene of at least `PARALLEL_MIN` (4,096) faces every cell takes the first candidate
//! that splits nothing: its cells are patches of meshes, where scoring a dozen candidates made the
//! small cells cost as much as the large ones (15–25% of the build) and saved no pieces. Building
//! and traversal use explicit stacks (no recursion depth limit). Each node stores
//! the bounding box of its subtree for culling during traversal.
//!
//! **Putting faces in.** `with_faces` adds faces to a built tree without touching what is in it:
//! each new face is pushed down from the root, split by the planes it spans, stored at a node
//! whose plane it lies in (in face order with the node's own), and the faces that reach an empty
//! subtree get a tree of their own there. Every node's plane still separates its subtrees, so
//! the order stays exact from any eye. An animation builds the tree of its objects that do not
//! move once and puts the moving ones in per frame: the static faces keep their fragments, so
//! they cut the screen the same way from frame to frame.
//!
//! The build works on indices: items stay in an arena and a node's lists name them, so sorting by
//! a plane moves 4 bytes per item, not the item.
//!
//! Measured build (the 2-core development machine, both cores from the root split on; best of 4):
//! 16 ms for a 10,000-triangle sphere, 263 ms for 160,000, 2.1 s for 1,000,000 (1.6 / 1.6 / 2.1
//! µs per face).

use crate::geometry::clip3d::{self, PlaneSide, Poly3};
use crate::geometry::Aabb;
use crate::scene::{FaceId, Plane, Scene};
use glam::DVec3;
use std::ops::ControlFlow;

/// A convex piece of one scene face.
#[derive(Clone, Debug, PartialEq)]
pub struct Fragment {
    /// The face it is part of.
    pub face: FaceId,
    /// Its polygon, with support points of the original edges.
    pub poly: Poly3,
}

/// One node of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct BspNode {
    /// Splitting plane (the plane of the first face stored here).
    pub plane: Plane,
    /// Fragments lying in the plane: `fragments[frags.0 .. frags.1]`.
    pub frags: (u32, u32),
    /// Subtree in front of the plane.
    pub front: Option<u32>,
    /// Subtree behind the plane.
    pub back: Option<u32>,
    /// Bounding box of every fragment in this subtree.
    pub bounds: Aabb,
}

/// Auto-partition BSP of the scene's faces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldBsp {
    /// Nodes; the root is node 0 when there is any.
    pub nodes: Vec<BspNode>,
    /// Fragments, grouped by node.
    pub fragments: Vec<Fragment>,
    /// Distance tolerance used for classification (relative to the scene extent).
    pub tol: f64,
}

/// Number of candidate splitters scored per node.
const CANDIDATES: usize = 12;

/// Distance tolerance of the BSP, the segmentation's 3D plane tests, relative to `Scene::extent()`.
pub const REL_TOL_3D: f64 = 1e-8;

impl WorldBsp {
    /// Builds the tree of all faces of `scene`.
    pub fn build(scene: &Scene) -> WorldBsp {
        Self::build_of(scene, 0..scene.faces.len() as FaceId)
    }

    /// Builds the tree of the faces `faces` of `scene` (in increasing order).
    pub fn build_of(scene: &Scene, faces: impl ExactSizeIterator<Item = FaceId>) -> WorldBsp {
        let tol = REL_TOL_3D * scene.extent();
        let mut items: Vec<Item> = Vec::with_capacity(Arena::capacity(faces.len()));
        items.extend(faces.map(|i| item_of(scene, i)));
        let mut bsp = WorldBsp { nodes: Vec::new(), fragments: Vec::new(), tol };
        if items.is_empty() {
            return bsp;
        }
        let max_depth = kd_depth_limit(items.len());
        (bsp.nodes, bsp.fragments) = build_tree(items, tol, max_depth);
        bsp.bound();
        bsp
    }

    /// This tree (of some of `scene`'s faces) with the faces `faces` (in increasing order) put
    /// in: each is pushed down from the root, split by the planes it spans, stored at a node
    /// whose plane it lies in, and where it reaches an empty subtree the faces that arrive there
    /// get a tree of their own. The fragments already in the tree stay as they are, so a
    /// static scene's tree serves every frame of its moving objects; the order is exact from
    /// any eye as in a built tree (a node's plane still separates its subtrees), and the
    /// fragments of a node stay in face order (coplanar ties go to the lowest face id).
    pub fn with_faces(&self, scene: &Scene, faces: impl IntoIterator<Item = FaceId>) -> WorldBsp {
        let tol = REL_TOL_3D * scene.extent();
        // Per node, the new fragments in its plane; per empty subtree (parent, front side),
        // the items that reach it.
        let mut at_node: Vec<Vec<Fragment>> = vec![Vec::new(); self.nodes.len()];
        let mut at_leaf: std::collections::BTreeMap<(Option<u32>, bool), Vec<Item>> = Default::default();
        let mut work = Vec::new();
        for f in faces {
            let item = item_of(scene, f);
            if self.nodes.is_empty() {
                at_leaf.entry((None, true)).or_default().push(item);
                continue;
            }
            work.push((0u32, item));
            while let Some((n, item)) = work.pop() {
                let node = &self.nodes[n as usize];
                let mut down = |front: bool, item: Item, work: &mut Vec<(u32, Item)>| match if front {
                    node.front
                } else {
                    node.back
                } {
                    Some(c) => work.push((c, item)),
                    None => at_leaf.entry((Some(n), front)).or_default().push(item),
                };
                match clip3d::plane_side(&item.poly.verts, &node.plane, tol) {
                    PlaneSide::Coplanar => {
                        at_node[n as usize].push(Fragment { face: item.face, poly: item.poly })
                    }
                    PlaneSide::Front => down(true, item, &mut work),
                    PlaneSide::Back => down(false, item, &mut work),
                    PlaneSide::Spanning => {
                        let (front, back) = clip3d::split(&item.poly, &node.plane, tol);
                        // The back part is pushed first so that the front part is placed first:
                        // either order gives a valid tree, this one a fixed one.
                        if let Some(poly) = back {
                            down(false, Item::new(item.face, item.plane, poly), &mut work);
                        }
                        if let Some(poly) = front {
                            down(true, Item::new(item.face, item.plane, poly), &mut work);
                        }
                    }
                }
            }
        }
        let mut nodes = self.nodes.clone();
        let mut fragments =
            Vec::with_capacity(self.fragments.len() + at_node.iter().map(Vec::len).sum::<usize>());
        for (node, extra) in nodes.iter_mut().zip(at_node) {
            let first = fragments.len();
            fragments.extend_from_slice(self.node_fragments(node));
            if !extra.is_empty() {
                fragments.extend(extra);
                // Stable: parts of one face keep their order.
                fragments[first..].sort_by_key(|f| f.face);
            }
            node.frags = (first as u32, fragments.len() as u32);
        }
        for ((parent, front), mut items) in at_leaf {
            // Items arrive in face order per face, but parts of a spanning face may arrive
            // after later faces' parts: sorted (stably) so that the subtree is built in face order.
            items.sort_by_key(|it| it.face);
            let all = (0..items.len() as u32).collect();
            let max_depth = kd_depth_limit(items.len());
            let (sub, sub_frags) = build_sequential(Arena { items }, all, tol, max_depth, 0, false);
            let (at, f0) = (nodes.len() as u32, fragments.len() as u32);
            nodes.extend(sub.into_iter().map(|mut n| {
                n.frags = (n.frags.0 + f0, n.frags.1 + f0);
                n.front = n.front.map(|c| c + at);
                n.back = n.back.map(|c| c + at);
                n
            }));
            fragments.extend(sub_frags);
            match (parent, front) {
                (None, _) => {}
                (Some(p), true) => nodes[p as usize].front = Some(at),
                (Some(p), false) => nodes[p as usize].back = Some(at),
            }
        }
        let mut bsp = WorldBsp { nodes, fragments, tol };
        bsp.bound();
        bsp
    }

    /// Sets every node's bounds to its subtree's (children always come after their parent).
    fn bound(&mut self) {
        for i in (0..self.nodes.len()).rev() {
            let n = &self.nodes[i];
            let mut b = Aabb::EMPTY;
            for f in &self.fragments[n.frags.0 as usize..n.frags.1 as usize] {
                b = b.union(f.poly.bounds());
            }
            for c in [n.front, n.back].into_iter().flatten() {
                b = b.union(self.nodes[c as usize].bounds);
            }
            self.nodes[i].bounds = b;
        }
    }

    /// Fragments stored at node `n`.
    pub fn node_fragments(&self, n: &BspNode) -> &[Fragment] {
        &self.fragments[n.frags.0 as usize..n.frags.1 as usize]
    }

    /// Visits fragments front to back as seen from `eye`: a fragment is visited before any fragment
    /// that could hide it. `v.enter(bounds)` is asked before each subtree and may skip it by
    /// returning `false`; `v.visit` may stop the walk with `ControlFlow::Break`. Fragments whose
    /// plane does not face the eye are visited too (the caller culls back faces with its tolerance).
    pub fn front_to_back(&self, eye: DVec3, v: &mut impl BspVisitor) {
        if self.nodes.is_empty() {
            return;
        }
        enum Step {
            Node(u32),
            Frags(u32),
        }
        let mut stack = vec![Step::Node(0)];
        while let Some(step) = stack.pop() {
            match step {
                Step::Node(i) => {
                    let n = &self.nodes[i as usize];
                    if !v.enter(&n.bounds) {
                        continue;
                    }
                    let (near, far) =
                        if n.plane.distance(eye) >= 0.0 { (n.front, n.back) } else { (n.back, n.front) };
                    if let Some(f) = far {
                        stack.push(Step::Node(f));
                    }
                    stack.push(Step::Frags(i));
                    if let Some(nr) = near {
                        stack.push(Step::Node(nr));
                    }
                }
                Step::Frags(i) => {
                    for f in self.node_fragments(&self.nodes[i as usize]) {
                        if v.visit(f).is_break() {
                            return;
                        }
                    }
                }
            }
        }
    }
}

/// Item count above which the two subtrees of the root are built in parallel (on the rayon pool).
const PARALLEL_MIN: usize = 4096;

/// What a front-to-back walk does at each subtree and fragment.
pub trait BspVisitor {
    /// Whether to enter a subtree with these bounds.
    fn enter(&mut self, bounds: &Aabb) -> bool;
    /// Visits one fragment; `Break` ends the walk.
    fn visit(&mut self, frag: &Fragment) -> ControlFlow<()>;
}

mod build;

use build::*;

#[cfg(test)]
mod tests;
