//! Bounding-volume hierarchy over the scene's faces: binned SAH build on the CPU, flattened to
//! the array layout the GPU traversal (`shaders/include/trace.glsl`) walks.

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

/// The largest f32 not above `x`.
fn next_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) <= x {
        f
    } else {
        f.next_down()
    }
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
}
