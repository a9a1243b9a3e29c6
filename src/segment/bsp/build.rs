//! Building the world BSP: the binned SAH kd-splits at the top, the auto-partition below, both
//! over an arena of items named by index (see the parent module for the why).

use super::*;

/// The items of a build and the lists that name them. Items stay where they are: a node's lists
/// hold their indices, so sorting them by a plane moves 4 bytes each, not the item (moving whole
/// items was a fifth of the 1M-face build). A split item keeps its index for its front part.
pub(super) struct Arena {
    pub(super) items: Vec<Item>,
}

impl Arena {
    /// Room for the parts that splits add to `n` items, to allocate with them (a quarter more:
    /// the 1M-face sphere's splits add 0.43 fragments per face; growing the arena later copies it).
    pub(super) fn capacity(n: usize) -> usize {
        n + n / 4
    }

    /// The item at index `i`.
    pub(super) fn at(&self, i: u32) -> &Item {
        &self.items[i as usize]
    }

    /// Moves item `i`'s polygon into a fragment stored at the node being built.
    pub(super) fn store(&mut self, i: u32, out: &mut Vec<Fragment>) {
        let it = &mut self.items[i as usize];
        out.push(Fragment { face: it.face, poly: std::mem::take(&mut it.poly) });
    }

    /// The items of `list`, moved into an arena of their own (indices 0.. in list order).
    pub(super) fn take(&mut self, list: &[u32]) -> Arena {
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
pub(super) fn build_tree(items: Vec<Item>, tol: f64, max_depth: usize) -> (Vec<BspNode>, Vec<Fragment>) {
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
pub(super) fn build_sequential(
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

/// A face (part) waiting to be placed.
pub(super) struct Item {
    pub(super) face: FaceId,
    pub(super) plane: Plane,
    pub(super) poly: Poly3,
    /// Bounding box of `poly`.
    pub(super) bounds: Aabb,
}

/// Face `i` of `scene` as a whole item.
pub(super) fn item_of(scene: &Scene, i: FaceId) -> Item {
    let f = &scene.faces[i as usize];
    Item::new(i, f.plane, Poly3::new(f.vertices.clone()))
}

impl Item {
    pub(super) fn new(face: FaceId, plane: Plane, poly: Poly3) -> Item {
        Item { bounds: poly.bounds(), face, plane, poly }
    }
}

/// Where a new node hangs.
pub(super) enum Link {
    Root,
    Front(u32),
    Back(u32),
}

/// Largest item count left to the face-plane auto-partition without trying an axis split.
pub(super) const KD_LEAF: usize = 128;

/// Item count above which an axis split is made whenever one separates anything.
pub(super) const KD_FORCE: usize = 128;

/// Bins per axis of the surface-area heuristic.
pub(super) const SAH_BINS: usize = 16;

/// Depth limit of the axis-aligned part: `8 + 1.3 log2(n)` (pbrt's kd-tree rule), so the number of
/// clipped fragments stays bounded even where splits do not separate the faces.
pub(super) fn kd_depth_limit(n: usize) -> usize {
    8 + (1.3 * (n.max(1) as f64).log2()).round() as usize
}

/// The best axis-aligned splitting plane for the items `list` by the surface-area heuristic over
/// their bounding boxes (items straddling a candidate count on both sides), or `None` when no
/// candidate is predicted to beat leaving them to the face-plane auto-partition.
pub(super) fn choose_axis_split(arena: &Arena, list: &[u32], tol: f64) -> Option<Plane> {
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
pub(super) fn distribute_axis(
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
pub(super) fn distribute_face(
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
pub(super) fn split_item(
    arena: &mut Arena,
    i: u32,
    plane: &Plane,
    tol: f64,
    front: &mut Vec<u32>,
    back: &mut Vec<u32>,
) {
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
pub(super) fn choose_splitter(arena: &Arena, list: &[u32], tol: f64, quick: bool) -> (usize, Vec<PlaneSide>) {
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
