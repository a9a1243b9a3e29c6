//! Bounding-volume hierarchy over the scene's faces: binned SAH build on the CPU, flattened in
//! depth-first order (`render::layout::gpu_nodes` makes the nodes the GPU walks from it).

use crate::geometry::Aabb;
use crate::scene::Scene;
use glam::{DVec3, Vec3};
use std::ops::ControlFlow;

/// Number of SAH bins per axis.
const BINS: usize = 16;
/// Leaves hold at most this many faces.
const MAX_LEAF: usize = 4;

/// A flattened BVH node. Inner nodes: `count == 0`, the left child is the next node and the right
/// child is at `right_or_first`. Leaves: faces `order[right_or_first .. right_or_first + count]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhNode {
    /// Box minimum.
    pub lo: Vec3,
    /// Box maximum.
    pub hi: Vec3,
    /// Right child (inner node) or first face slot (leaf).
    pub right_or_first: u32,
    /// Face count (leaf) or 0 (inner node).
    pub count: u32,
    /// Split axis of an inner node (0, 1, 2 = x, y, z; its left child holds the lower side), 0
    /// for a leaf: the GPU walk visits the child nearer along the ray first.
    pub axis: u8,
}

/// The hierarchy plus the face order its leaves index into.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Nodes in depth-first order; node 0 is the root.
    pub nodes: Vec<BvhNode>,
    /// Face ids in leaf order.
    pub order: Vec<u32>,
    /// Depth of the deepest leaf (root = 1).
    pub depth: u32,
}

struct Item {
    bounds: Aabb,
    centre: DVec3,
    face: u32,
}

impl Bvh {
    /// Builds the hierarchy over all faces of `scene`, with boxes in coordinates relative to
    /// `origin` (the GPU works relative to the eye; see `render::layout`).
    pub fn build(scene: &Scene, origin: DVec3) -> Self {
        let mut items: Vec<Item> = scene
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let bounds = f.bounds().relative_to(origin);
                Item { bounds, centre: bounds.centre(), face: i as u32 }
            })
            .collect();
        let mut bvh = Bvh { nodes: Vec::new(), order: Vec::new(), depth: 0 };
        if !items.is_empty() {
            let n = items.len();
            bvh.build_node(&mut items[..n], 1);
        }
        bvh
    }

    /// The same hierarchy over `scene`, whose faces may have moved since (same ids), with every
    /// box recomputed bottom-up relative to `origin`: the partial rebuild of an animation's
    /// frames. Each box bounds its faces again (rounded outwards as in [`Bvh::build`]), so every
    /// walk finds what it would in a fresh build; only its cost grows as moved faces leave their
    /// old neighbours (see [`Bvh::cost`]). `None` if the face count changed.
    pub fn refit(&self, scene: &Scene, origin: DVec3) -> Option<Bvh> {
        if self.order.len() != scene.faces.len() {
            return None;
        }
        let mut nodes = self.nodes.clone();
        // Children follow their parent in depth-first order: fill the boxes from the back.
        for i in (0..nodes.len()).rev() {
            let n = nodes[i];
            let (lo, hi) = if n.count > 0 {
                let first = n.right_or_first as usize;
                let faces = &self.order[first..first + n.count as usize];
                let b = faces
                    .iter()
                    .fold(Aabb::EMPTY, |b, &f| b.union(scene.faces[f as usize].bounds().relative_to(origin)));
                (round_down(b.lo), round_up(b.hi))
            } else {
                let (l, r) = (nodes[i + 1], nodes[n.right_or_first as usize]);
                (l.lo.min(r.lo), l.hi.max(r.hi))
            };
            nodes[i].lo = lo;
            nodes[i].hi = hi;
        }
        Some(Bvh { nodes, order: self.order.clone(), depth: self.depth })
    }

    /// The expected cost of a walk, in the units of the SAH build: the boxes' half areas over
    /// the root's, each inner box weighted by one traversal and each leaf by its face count.
    pub fn cost(&self) -> f64 {
        let half = |n: &BvhNode| {
            let e = (n.hi - n.lo).max(Vec3::ZERO).as_dvec3();
            e.x * e.y + e.y * e.z + e.z * e.x
        };
        let Some(root) = self.nodes.first() else { return 0.0 };
        let r = half(root).max(f64::MIN_POSITIVE);
        self.nodes.iter().map(|n| half(n) / r * f64::from(n.count.max(1))).sum()
    }

    /// Walks the hierarchy on the CPU, in the GPU's layout and stored order (left child first):
    /// `enter(node)` decides whether to descend into a node's box, `visit(face)` is called for
    /// each face of an entered leaf and may stop the walk with `Break`. The one CPU walk of the
    /// flattened nodes, for queries that are not rays (the occluder lists' shadow pyramids).
    pub fn walk(
        &self,
        mut enter: impl FnMut(&BvhNode) -> bool,
        mut visit: impl FnMut(u32) -> ControlFlow<()>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let n = &self.nodes[i];
            if !enter(n) {
                continue;
            }
            if n.count == 0 {
                stack.push(n.right_or_first as usize);
                stack.push(i + 1);
                continue;
            }
            let first = n.right_or_first as usize;
            for &f in &self.order[first..first + n.count as usize] {
                if visit(f).is_break() {
                    return;
                }
            }
        }
    }

    fn build_node(&mut self, items: &mut [Item], depth: u32) {
        self.depth = self.depth.max(depth);
        let Aabb { lo, hi } = bounds(items);
        let index = self.nodes.len();
        // Boxes are rounded outwards to f32 so the GPU never misses a face its box should contain.
        self.nodes.push(BvhNode {
            lo: round_down(lo),
            hi: round_up(hi),
            right_or_first: 0,
            count: 0,
            axis: 0,
        });
        let split = if items.len() <= MAX_LEAF { None } else { sah_split(items) };
        match split {
            None => {
                self.nodes[index].right_or_first = self.order.len() as u32;
                self.nodes[index].count = items.len() as u32;
                self.order.extend(items.iter().map(|i| i.face));
            }
            Some((mid, axis)) => {
                self.nodes[index].axis = axis as u8;
                let (left, right) = items.split_at_mut(mid);
                self.build_node(left, depth + 1);
                self.nodes[index].right_or_first = self.nodes.len() as u32;
                self.build_node(right, depth + 1);
            }
        }
    }
}

fn bounds(items: &[Item]) -> Aabb {
    items.iter().fold(Aabb::EMPTY, |b, i| b.union(i.bounds))
}

/// Partitions `items` along the best binned-SAH plane (lower side first); returns the split
/// point and axis, or `None` when a leaf is cheaper.
fn sah_split(items: &mut [Item]) -> Option<(usize, usize)> {
    let Aabb { lo: clo, hi: chi } = items.iter().fold(Aabb::EMPTY, |b, i| b.grow(i.centre));
    let extent = chi - clo;
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let bin_of = |c: DVec3| (((c[axis] - clo[axis]) / extent[axis] * BINS as f64) as usize).min(BINS - 1);
        let mut counts = [0usize; BINS];
        let mut boxes = [Aabb::EMPTY; BINS];
        for it in items.iter() {
            let b = bin_of(it.centre);
            counts[b] += 1;
            boxes[b] = boxes[b].union(it.bounds);
        }
        for cut in 1..BINS {
            let merge = |r: std::ops::Range<usize>| {
                r.fold((0usize, Aabb::EMPTY), |(n, bb), b| (n + counts[b], bb.union(boxes[b])))
            };
            let (nl, left) = merge(0..cut);
            let (nr, right) = merge(cut..BINS);
            if nl == 0 || nr == 0 {
                continue;
            }
            let cost = nl as f64 * left.half_area() + nr as f64 * right.half_area();
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, cut));
            }
        }
    }
    let (cost, axis, cut) = best?;
    let all = bounds(items);
    // Leaf cost in the same units (intersection cost 1, traversal cost 1 relative to a face test).
    if items.len() <= 2 * MAX_LEAF && cost >= items.len() as f64 * all.half_area() {
        return None;
    }
    let mut mid = 0;
    for i in 0..items.len() {
        let b = (((items[i].centre[axis] - clo[axis]) / extent[axis] * BINS as f64) as usize).min(BINS - 1);
        if b < cut {
            items.swap(i, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < items.len()).then_some((mid, axis))
}

fn round_down(v: DVec3) -> Vec3 {
    Vec3::new(next_down(v.x), next_down(v.y), next_down(v.z))
}

fn round_up(v: DVec3) -> Vec3 {
    -round_down(-v)
}

/// An f32 below both `x` and `x` rounded to f32 (the GPU's vertices are the nearest f32s, which
/// may lie below `x`), strictly: a ray that grazes a face's edge along a box's side, with no
/// slope across it, then still starts inside the slab instead of on its edge, where the slab
/// test's zero-times-huge gives no room.
fn next_down(x: f64) -> f32 {
    (x as f32).next_down()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_rounding_is_conservative() {
        for x in [0.1, -0.1, 1e-30, 3.0e38, 1.0 / 3.0] {
            assert!(f64::from(next_down(x)) <= x);
            assert!(f64::from(round_up(DVec3::splat(x)).x) >= x);
        }
    }

    /// Whether every face below node `i` lies in its box (relative to `origin`); returns the faces.
    fn faces_below(bvh: &Bvh, scene: &Scene, origin: DVec3, i: usize) -> Vec<u32> {
        let n = bvh.nodes[i];
        let faces = if n.count > 0 {
            let first = n.right_or_first as usize;
            bvh.order[first..first + n.count as usize].to_vec()
        } else {
            let mut f = faces_below(bvh, scene, origin, i + 1);
            f.extend(faces_below(bvh, scene, origin, n.right_or_first as usize));
            f
        };
        for &f in &faces {
            let b = scene.faces[f as usize].bounds().relative_to(origin);
            let inside = b.lo.cmpge(n.lo.as_dvec3()).all() && b.hi.cmple(n.hi.as_dvec3()).all();
            assert!(inside, "face {f} ({b:?}) is outside node {i}'s box {:?} .. {:?}", n.lo, n.hi);
        }
        faces
    }

    /// A random boxes scene whose last box moves by 3 along x. Claim: the refitted BVH keeps
    /// the tree and the face order, every box holds the faces below it again, and an unmoved
    /// scene refits to the built leaf boxes.
    #[test]
    fn a_refitted_bvh_bounds_the_moved_faces() {
        let scene = crate::segment::testing::boxes_scene(3, 12, 3);
        let origin = scene.camera.eye;
        let bvh = Bvh::build(&scene, origin);
        let same = bvh.refit(&scene, origin).expect("same faces");
        let leaves =
            |b: &Bvh| b.nodes.iter().filter(|n| n.count > 0).map(|n| (n.lo, n.hi)).collect::<Vec<_>>();
        assert_eq!(leaves(&same), leaves(&bvh), "an unmoved scene refits to other leaf boxes");
        let mut moved = scene.clone();
        let o = scene.objects.iter().rfind(|o| o.face_count == 6).expect("a box");
        let t = DVec3::new(3.0, 0.0, 0.0);
        for f in &mut moved.faces[o.first_face..o.first_face + o.face_count] {
            f.vertices.iter_mut().for_each(|v| *v += t);
        }
        let refit = bvh.refit(&moved, origin).expect("same faces");
        assert_eq!(
            (refit.order.clone(), refit.depth, refit.nodes.len()),
            (bvh.order.clone(), bvh.depth, bvh.nodes.len())
        );
        let mut all = faces_below(&refit, &moved, origin, 0);
        all.sort_unstable();
        assert_eq!(all, (0..moved.faces.len() as u32).collect::<Vec<_>>(), "the tree lost or doubled faces");
        let mut fewer = moved.clone();
        fewer.faces.pop();
        assert!(bvh.refit(&fewer, origin).is_none(), "a refit over other faces");
    }
}
