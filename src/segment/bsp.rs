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

/// The items of a build and the lists that name them. Items stay where they are: a node's lists
/// hold their indices, so sorting them by a plane moves 4 bytes each, not the item (moving whole
/// items was a fifth of the 1M-face build). A split item keeps its index for its front part.
struct Arena {
    items: Vec<Item>,
}

impl Arena {
    /// Room for the parts that splits add to `n` items, to allocate with them (a quarter more:
    /// the 1M-face sphere's splits add 0.43 fragments per face; growing the arena later copies it).
    fn capacity(n: usize) -> usize {
        n + n / 4
    }

    /// The item at index `i`.
    fn at(&self, i: u32) -> &Item {
        &self.items[i as usize]
    }

    /// Moves item `i`'s polygon into a fragment stored at the node being built.
    fn store(&mut self, i: u32, out: &mut Vec<Fragment>) {
        let it = &mut self.items[i as usize];
        out.push(Fragment { face: it.face, poly: std::mem::take(&mut it.poly) });
    }

    /// The items of `list`, moved into an arena of their own (indices 0.. in list order).
    fn take(&mut self, list: &[u32]) -> Arena {
        let mut items = Vec::with_capacity(Arena::capacity(list.len()));
        items.extend(list.iter().map(|&i| {
            let it = &mut self.items[i as usize];
            Item { face: it.face, plane: it.plane, poly: std::mem::take(&mut it.poly), bounds: it.bounds }
        }));
        Arena { items }
    }
}

/// The nodes (root first, every child after its parent) and fragments of the tree of `items`.
/// Large sets split at the root by an axis plane build their two subtrees in parallel; the
/// result is the one the sequential build gives (same numbering, same fragment order).
fn build_tree(items: Vec<Item>, tol: f64, max_depth: usize) -> (Vec<BspNode>, Vec<Fragment>) {
    let n = items.len();
    let quick = n >= PARALLEL_MIN;
    let mut arena = Arena { items };
    let all: Vec<u32> = (0..n as u32).collect();
    // A small scene never asks the pool (asking starts it: a cold process paid that here).
    if n < PARALLEL_MIN || rayon::current_num_threads() < 2 {
        return build_sequential(arena, all, tol, max_depth, 0, quick);
    }
    let Some(plane) = choose_axis_split(&arena, &all, tol) else {
        return build_sequential(arena, all, tol, max_depth, 0, quick);
    };
    let mut fragments = Vec::new();
    let (front, back) = distribute_axis(&mut arena, all, &plane, tol, &mut fragments);
    let root_frags = fragments.len() as u32;
    let (front, back) = (arena.take(&front), arena.take(&back));
    drop(arena);
    let build = |sub: Arena| {
        if sub.items.is_empty() {
            (Vec::new(), Vec::new())
        } else {
            let all = (0..sub.items.len() as u32).collect();
            build_sequential(sub, all, tol, max_depth, 1, quick)
        }
    };
    let ((front_nodes, front_frags), (back_nodes, back_frags)) = rayon::join(|| build(front), || build(back));
    let unbounded = Aabb::EMPTY;
    let front_at = 1u32;
    let back_at = front_at + front_nodes.len() as u32;
    let mut nodes = vec![BspNode {
        plane,
        frags: (0, root_frags),
        front: (!front_nodes.is_empty()).then_some(front_at),
        back: (!back_nodes.is_empty()).then_some(back_at),
        bounds: unbounded,
    }];
    // Subtrees append after the root: shift their node and fragment indices.
    nodes.reserve(front_nodes.len() + back_nodes.len());
    fragments.reserve(front_frags.len() + back_frags.len());
    for (sub, sub_frags, at) in [(front_nodes, front_frags, front_at), (back_nodes, back_frags, back_at)] {
        let f0 = fragments.len() as u32;
        nodes.extend(sub.into_iter().map(|mut n| {
            n.frags = (n.frags.0 + f0, n.frags.1 + f0);
            n.front = n.front.map(|c| c + at);
            n.back = n.back.map(|c| c + at);
            n
        }));
        fragments.extend(sub_frags);
    }
    (nodes, fragments)
}

/// The tree of the items `list` of `arena` built on one thread, its kd part starting at `depth`;
/// `quick`: every cell takes the first face plane that splits nothing (see the module docs).
fn build_sequential(
    mut arena: Arena,
    list: Vec<u32>,
    tol: f64,
    max_depth: usize,
    depth: usize,
    quick: bool,
) -> (Vec<BspNode>, Vec<Fragment>) {
    let mut nodes: Vec<BspNode> = Vec::new();
    let mut fragments: Vec<Fragment> = Vec::with_capacity(arena.items.len() + arena.items.len() / 2);
    // Work list: (items, slot to link the new node into, depth of the kd part above).
    let mut work: Vec<(Vec<u32>, Link, usize)> = vec![(list, Link::Root, depth)];
    while let Some((list, link, depth)) = work.pop() {
        let id = nodes.len() as u32;
        match link {
            Link::Root => {}
            Link::Front(p) => nodes[p as usize].front = Some(id),
            Link::Back(p) => nodes[p as usize].back = Some(id),
        }
        let first = fragments.len() as u32;
        let kd = if list.len() > KD_LEAF && depth < max_depth {
            choose_axis_split(&arena, &list, tol)
        } else {
            None
        };
        let (plane, front, back, kd_depth) = match kd {
            Some(plane) => {
                let (front, back) = distribute_axis(&mut arena, list, &plane, tol, &mut fragments);
                (plane, front, back, depth + 1)
            }
            None => {
                let (plane, front, back) = distribute_face(&mut arena, list, tol, quick, &mut fragments);
                (plane, front, back, max_depth)
            }
        };
        let last = fragments.len() as u32;
        nodes.push(BspNode { plane, frags: (first, last), front: None, back: None, bounds: Aabb::EMPTY });
        if !back.is_empty() {
            work.push((back, Link::Back(id), kd_depth));
        }
        if !front.is_empty() {
            work.push((front, Link::Front(id), kd_depth));
        }
    }
    (nodes, fragments)
}

/// What a front-to-back walk does at each subtree and fragment.
pub trait BspVisitor {
    /// Whether to enter a subtree with these bounds.
    fn enter(&mut self, bounds: &Aabb) -> bool;
    /// Visits one fragment; `Break` ends the walk.
    fn visit(&mut self, frag: &Fragment) -> ControlFlow<()>;
}

/// A face (part) waiting to be placed.
struct Item {
    face: FaceId,
    plane: Plane,
    poly: Poly3,
    /// Bounding box of `poly`.
    bounds: Aabb,
}

/// Face `i` of `scene` as a whole item.
fn item_of(scene: &Scene, i: FaceId) -> Item {
    let f = &scene.faces[i as usize];
    Item::new(i, f.plane, Poly3::new(f.vertices.clone()))
}

impl Item {
    fn new(face: FaceId, plane: Plane, poly: Poly3) -> Item {
        Item { bounds: poly.bounds(), face, plane, poly }
    }
}

/// Where a new node hangs.
enum Link {
    Root,
    Front(u32),
    Back(u32),
}

/// Largest item count left to the face-plane auto-partition without trying an axis split.
const KD_LEAF: usize = 128;

/// Item count above which an axis split is made whenever one separates anything.
const KD_FORCE: usize = 128;

/// Bins per axis of the surface-area heuristic.
const SAH_BINS: usize = 16;

/// Depth limit of the axis-aligned part: `8 + 1.3 log2(n)` (pbrt's kd-tree rule), so the number of
/// clipped fragments stays bounded even where splits do not separate the faces.
fn kd_depth_limit(n: usize) -> usize {
    8 + (1.3 * (n.max(1) as f64).log2()).round() as usize
}

/// The best axis-aligned splitting plane for the items `list` by the surface-area heuristic over
/// their bounding boxes (items straddling a candidate count on both sides), or `None` when no
/// candidate is predicted to beat leaving them to the face-plane auto-partition.
fn choose_axis_split(arena: &Arena, list: &[u32], tol: f64) -> Option<Plane> {
    let Aabb { lo, hi } = list.iter().fold(Aabb::EMPTY, |b, &i| b.union(arena.at(i).bounds));
    let ext = hi - lo;
    let area = |e: DVec3| e.x * e.y + e.y * e.z + e.z * e.x;
    let count = list.len();
    // A leaf of n items costs about n per unit of area (every beam reaching it meets them all).
    let leaf_cost = area(ext) * count as f64;
    // starts[axis][b]: items whose box begins in bin b; ends[axis][b]: items whose box ends in
    // bin b. All three axes in one pass over the items.
    let bin =
        |x: f64, axis: usize| (((x - lo[axis]) / ext[axis] * SAH_BINS as f64) as usize).min(SAH_BINS - 1);
    let mut starts = [[0u32; SAH_BINS]; 3];
    let mut ends = [[0u32; SAH_BINS]; 3];
    for &i in list {
        let b = arena.at(i).bounds;
        for axis in 0..3 {
            starts[axis][bin(b.lo[axis], axis)] += 1;
            ends[axis][bin(b.hi[axis], axis)] += 1;
        }
    }
    let mut best = (f64::INFINITY, None);
    for axis in 0..3 {
        let (a0, a1) = (lo[axis], hi[axis]);
        let width = a1 - a0;
        if width.is_nan() || width <= 4.0 * tol {
            continue;
        }
        // Candidate k lies between bins k-1 and k: left has the items starting before it, right
        // the items ending at or after it.
        let mut left = 0usize;
        let mut right = count;
        for k in 1..SAH_BINS {
            left += starts[axis][k - 1] as usize;
            right -= ends[axis][k - 1] as usize;
            let x = a0 + width * k as f64 / SAH_BINS as f64;
            let mut el = ext;
            el[axis] = x - a0;
            let mut er = ext;
            er[axis] = a1 - x;
            let cost = area(el) * left as f64 + area(er) * right as f64;
            if cost < best.0 && left < count && right < count {
                best = (cost, Some((axis, x)));
            }
        }
    }
    // Large sets are always split where a split makes progress: the face-plane auto-partition
    // costs O(n²) on them.
    if best.0 >= leaf_cost && count <= KD_FORCE {
        return None;
    }
    let (axis, x) = best.1?;
    let mut normal = DVec3::ZERO;
    normal[axis] = 1.0;
    Some(Plane { normal, d: x })
}

/// Sorts the items `list` by the axis plane `plane`: items within `tol` of it are stored at the
/// node (in `out`), the others go to the front or back list, spanning ones split in two.
fn distribute_axis(
    arena: &mut Arena,
    list: Vec<u32>,
    plane: &Plane,
    tol: f64,
    out: &mut Vec<Fragment>,
) -> (Vec<u32>, Vec<u32>) {
    let axis = if plane.normal.x != 0.0 {
        0
    } else if plane.normal.y != 0.0 {
        1
    } else {
        2
    };
    // Sized by a counting pass, so the lists are allocated once.
    let (mut n_front, mut n_back) = (0, 0);
    for &i in &list {
        let b = arena.at(i).bounds;
        let (a, b) = (b.lo[axis] - plane.d, b.hi[axis] - plane.d);
        n_front += (b > tol) as usize;
        n_back += (a < -tol) as usize;
    }
    let (mut front, mut back) = (Vec::with_capacity(n_front), Vec::with_capacity(n_back));
    for i in list {
        let b = arena.at(i).bounds;
        let (a, b) = (b.lo[axis] - plane.d, b.hi[axis] - plane.d);
        if a > tol || (a >= -tol && b > tol) {
            front.push(i);
        } else if b < -tol || (b <= tol && a < -tol) {
            back.push(i);
        } else if a >= -tol && b <= tol {
            arena.store(i, out);
        } else {
            split_item(arena, i, plane, tol, &mut front, &mut back);
        }
    }
    (front, back)
}

/// Picks a face plane among the items `list` (see [`choose_splitter`]) and sorts them by it:
/// faces coplanar with it are stored at the node (in `out`), the others go front or back,
/// spanning ones split.
fn distribute_face(
    arena: &mut Arena,
    list: Vec<u32>,
    tol: f64,
    quick: bool,
    out: &mut Vec<Fragment>,
) -> (Plane, Vec<u32>, Vec<u32>) {
    let (pick, sides) = choose_splitter(arena, &list, tol, quick);
    let plane = arena.at(list[pick]).plane;
    let (mut front, mut back) = (Vec::new(), Vec::new());
    for (k, (i, side)) in list.into_iter().zip(sides).enumerate() {
        // The splitter itself always stays here, even if its vertices stray from its plane by
        // more than the tolerance (the loader allows 1e-6 of the face diameter): every node
        // takes at least one item, so the build terminates.
        let side = if k == pick { PlaneSide::Coplanar } else { side };
        match side {
            PlaneSide::Coplanar => arena.store(i, out),
            PlaneSide::Front => front.push(i),
            PlaneSide::Back => back.push(i),
            PlaneSide::Spanning => split_item(arena, i, &plane, tol, &mut front, &mut back),
        }
    }
    (plane, front, back)
}

/// Splits the spanning item `i` by `plane`: its front part keeps index `i`, its back part is
/// appended to the arena.
fn split_item(arena: &mut Arena, i: u32, plane: &Plane, tol: f64, front: &mut Vec<u32>, back: &mut Vec<u32>) {
    let it = &arena.items[i as usize];
    let (face, face_plane) = (it.face, it.plane);
    let (f, b) = clip3d::split(&it.poly, plane, tol);
    match f {
        Some(poly) => {
            arena.items[i as usize] = Item::new(face, face_plane, poly);
            front.push(i);
        }
        None => arena.items[i as usize].poly = Poly3::default(),
    }
    if let Some(poly) = b {
        back.push(arena.items.len() as u32);
        arena.items.push(Item::new(face, face_plane, poly));
    }
}

/// Index in `list` of the best of a few evenly spaced candidate splitters, and the side of every
/// item relative to its plane (so that distributing them does not classify them again).
fn choose_splitter(arena: &Arena, list: &[u32], tol: f64, quick: bool) -> (usize, Vec<PlaneSide>) {
    let n = list.len();
    let sides_of = |plane: &Plane| -> Vec<PlaneSide> {
        list.iter().map(|&i| clip3d::plane_side(&arena.at(i).poly.verts, plane, tol)).collect()
    };
    if n <= 2 {
        return (0, sides_of(&arena.at(list[0]).plane));
    }
    // Large sets inside a kd leaf are mostly patches of meshes, where no face plane splits
    // another: take the first candidate that splits nothing, which keeps their build linear per
    // node instead of scoring a dozen candidates against every item.
    let large = quick || n > 32;
    let k = CANDIDATES.min(n);
    let mut best = (usize::MAX, 0usize, Vec::new());
    for c in 0..k {
        let idx = c * n / k;
        let sides = sides_of(&arena.at(list[idx]).plane);
        let (mut f, mut b, mut s) = (0usize, 0usize, 0usize);
        for side in &sides {
            match side {
                PlaneSide::Front => f += 1,
                PlaneSide::Back => b += 1,
                PlaneSide::Spanning => s += 1,
                PlaneSide::Coplanar => {}
            }
        }
        let score = 5 * s + f.abs_diff(b);
        if score < best.0 {
            best = (score, idx, sides);
        }
        if large && s == 0 {
            break;
        }
    }
    (best.1, best.2)
}

#[cfg(test)]
mod tests;
