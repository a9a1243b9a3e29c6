//! CPU twins of the GPU structs in `shaders/include/scene.glsl` (`#[repr(C)]`, std430) and the
//! packing of a [`Scene`] into them. `tests/it/gpu_layout.rs` checks sizes and offsets against naga.
//!
//! Every position sent to the GPU is relative to the camera's eye ([`gpu_origin`]): the
//! subtraction is done in `f64` before rounding to `f32`, so precision follows the distance from
//! the eye, not from the world origin (a scene translated by 1e5 renders like the original).

use crate::bvh::Bvh;
use crate::gpu::{Buffer, Gpu, GpuError};
use crate::render::tile::Tile;
use crate::scene::{Scene, View};
use bytemuck::{Pod, Zeroable};

/// Shadow-ray margin (fraction of the segment to the light), the same as the CPU twin's.
pub const SHADOW_EPS: f32 = crate::trace::SHADOW_EPS as f32;

/// How far a ray leaving a mirror must rise above the mirror's plane before a hit counts, as a
/// share of the size of its (f32) coordinates: 2^-18, 32 units in the last place, past the
/// rounding of a hit point and of a reversed twin face's plane (see `leave_t_min` in trace.glsl;
/// the CPU twin's is [`crate::trace::LEAVE_TOLERANCE`]).
pub const LEAVE_TOLERANCE: f32 = 1.0 / 262_144.0;

/// Face flag: the reflection uses Schlick's Fresnel.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::FACE_FRESNEL;
/// Face flag: glass (`FACE_GLASS` in scene.glsl).
pub use crate::glsl_constants::FACE_GLASS;
/// Face flag: the material reflects.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::FACE_MIRROR;

/// Per-render constants (`Frame` in scene.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFrame {
    /// Eye position.
    pub eye: [f32; 4],
    /// Camera right times the screen half-width.
    pub right: [f32; 4],
    /// Camera up times the screen half-height.
    pub up: [f32; 4],
    /// Unit view direction.
    pub forward: [f32; 4],
    /// Ambient intensity.
    pub ambient: [f32; 4],
    /// Background colour.
    pub background: [f32; 4],
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Deepest level a path may reach.
    pub max_level: u32,
    /// Number of lights (the shaders' `LIGHT_COUNT` too).
    pub light_count: u32,
    /// 1 / width, rounded to f32 here so that every shader uses the same value.
    pub inv_width: f32,
    /// 1 / height.
    pub inv_height: f32,
    /// How far along a shadow ray starts ([`SHADOW_EPS`]).
    pub shadow_eps: f32,
    /// How far above its mirror's plane, relative to the size of its coordinates, a reflected
    /// ray's first hit must be ([`LEAVE_TOLERANCE`]).
    pub leave_tolerance: f32,
    /// First column of the pass's tile (see [`crate::render::tile`]).
    pub tile_x: u32,
    /// First row of the tile.
    pub tile_y: u32,
    /// Columns of the tile.
    pub tile_w: u32,
    /// Rows of the tile.
    pub tile_h: u32,
}

/// A convex face (`Face` in scene.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFace {
    /// Unit normal and offset: `n · x = w`.
    pub plane: [f32; 4],
    /// First vertex in the vertex table.
    pub first_vertex: u32,
    /// Number of vertices.
    pub vertex_count: u32,
    /// Material index.
    pub material: u32,
    /// `FACE_MIRROR | FACE_FRESNEL | FACE_GLASS`.
    pub flags: u32,
}

/// A material (`Material` in scene.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Base colour and kd.
    pub color_kd: [f32; 4],
    /// Reflection tint and ks; for glass, the transmittance and the index of refraction.
    pub tint_ks: [f32; 4],
}

/// A point light (`Light` in scene.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// Position.
    pub position: [f32; 3],
    /// 1 when the light casts shadows.
    pub shadows: u32,
    /// Intensity (rgb).
    pub intensity: [f32; 4],
}

/// An inner node of the BVH as the GPU walks it (`BvhNode` in scene.glsl): the boxes of its two
/// children and a reference to each ([`child_ref`]), so that a step tests both children from one
/// load and goes on to a child already known to be entered. Node 0 is the root.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBvhNode {
    /// First (lower-side) child's box minimum.
    pub lo_a: [f32; 3],
    /// First child's reference.
    pub ref_a: u32,
    /// First child's box maximum.
    pub hi_a: [f32; 3],
    /// Second child's reference.
    pub ref_b: u32,
    /// Second child's box minimum.
    pub lo_b: [f32; 3],
    /// The node's split axis (0, 1, 2): the walk visits the child nearer along the ray first.
    pub axis: u32,
    /// Second child's box maximum.
    pub hi_b: [f32; 3],
    /// Unused (keeps the node four texels).
    pub pad: u32,
}

/// How a GPU node refers to its child `child` of `bvh`: a leaf by [`BVH_LEAF`], its face count
/// and first face slot; an inner node by its index among the inner nodes (`inner[child]`).
pub fn child_ref(bvh: &Bvh, inner: &[u32], child: usize) -> u32 {
    let n = &bvh.nodes[child];
    if n.count == 0 {
        inner[child]
    } else {
        BVH_LEAF | n.count << BVH_LEAF_SHIFT | n.right_or_first
    }
}

/// The GPU nodes of `bvh`: one per inner node, in its depth-first order. A tree that is a single
/// leaf (or empty) gets one node with that leaf and an empty one as its children.
pub fn gpu_nodes(bvh: &Bvh) -> Vec<GpuBvhNode> {
    let mut inner = vec![u32::MAX; bvh.nodes.len()];
    let mut count = 0;
    for (i, n) in bvh.nodes.iter().enumerate() {
        if n.count == 0 {
            inner[i] = count;
            count += 1;
        }
    }
    if count == 0 {
        let (lo, hi, leaf) = bvh.nodes.first().map_or(([0.0; 3], [0.0; 3], BVH_LEAF), |n| {
            (n.lo.to_array(), n.hi.to_array(), child_ref(bvh, &inner, 0))
        });
        let empty = BVH_LEAF;
        return vec![GpuBvhNode {
            lo_a: lo,
            ref_a: leaf,
            hi_a: hi,
            ref_b: empty,
            lo_b: lo,
            axis: 0,
            hi_b: hi,
            pad: 0,
        }];
    }
    bvh.nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.count == 0)
        .map(|(i, n)| {
            let (a, b) = (i + 1, n.right_or_first as usize);
            GpuBvhNode {
                lo_a: bvh.nodes[a].lo.to_array(),
                ref_a: child_ref(bvh, &inner, a),
                hi_a: bvh.nodes[a].hi.to_array(),
                ref_b: child_ref(bvh, &inner, b),
                lo_b: bvh.nodes[b].lo.to_array(),
                axis: u32::from(n.axis),
                hi_b: bvh.nodes[b].hi.to_array(),
                pad: 0,
            }
        })
        .collect()
}

/// The ray counters a tracing pass adds to (`RayCounters` in counters.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuCounters {
    /// Reflected rays traced.
    pub reflection: u32,
    /// Shadow rays traced.
    pub shadow: u32,
    /// Pixels supersampled (the anti-aliasing edge pass only).
    pub supersampled: u32,
    /// Pixels of traced leaves traced (the traced leaves' pass only): their primary rays.
    pub traced_pixels: u32,
    /// Refracted rays traced (glass).
    pub refraction: u32,
    /// Pixels (primary rays) whose ray tree met glass.
    pub glass_pixels: u32,
}

impl GpuCounters {
    /// A zeroed counters buffer for one pass (or several that add to the same counts).
    pub fn buffer(gpu: &Gpu, name: &str) -> Result<Buffer, GpuError> {
        gpu.buffer(name, std::mem::size_of::<GpuCounters>() as u64)
    }

    /// The counts in `buffer` (made by [`GpuCounters::buffer`]).
    pub fn read(buffer: &Buffer) -> GpuCounters {
        buffer.read::<GpuCounters>()[0]
    }

    /// These counts as the render's ray counts, with `primary` primary rays (which the passes do
    /// not count: the CPU knows them).
    pub fn rays(self, primary: u64) -> super::RayCounts {
        super::RayCounts {
            primary,
            reflection: u64::from(self.reflection),
            shadow: u64::from(self.shadow),
            refraction: u64::from(self.refraction),
            glass_pixels: u64::from(self.glass_pixels),
        }
    }
}

/// The leaf flag of a GPU node's child reference, and where its face count sits. The values are in
/// [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::{BVH_LEAF, BVH_LEAF_SHIFT};

// A leaf's first face slot and a node's index fit below the count (there are fewer nodes than
// faces).
const _: () = assert!(crate::scene::MAX_FACES < 1 << BVH_LEAF_SHIFT);

/// All scene tables, ready to upload (bindings 1..=6 of every tracing shader).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneTables {
    /// Faces.
    pub faces: Vec<GpuFace>,
    /// Vertices (w = 1).
    pub vertices: Vec<[f32; 4]>,
    /// Materials.
    pub materials: Vec<GpuMaterial>,
    /// Lights.
    pub lights: Vec<GpuLight>,
    /// BVH nodes.
    pub nodes: Vec<GpuBvhNode>,
    /// Face ids in BVH leaf order.
    pub face_order: Vec<u32>,
}

/// The world point that is the GPU's coordinate origin: the eye.
pub fn gpu_origin(scene: &Scene) -> glam::DVec3 {
    scene.camera.eye
}

fn v4(v: glam::DVec3, w: f32) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w]
}

impl SceneTables {
    /// Packs the scene and its BVH (built relative to [`gpu_origin`]).
    pub fn new(scene: &Scene, bvh: &Bvh) -> Self {
        let origin = gpu_origin(scene);
        let mut vertices = Vec::new();
        let faces = scene
            .faces
            .iter()
            .map(|f| {
                let first = vertices.len() as u32;
                vertices.extend(f.vertices.iter().map(|v| v4(*v - origin, 1.0)));
                let m = &scene.materials[f.material];
                let flags = if m.is_mirror() { FACE_MIRROR } else { 0 }
                    | if m.fresnel { FACE_FRESNEL } else { 0 }
                    | if m.is_glass() { FACE_GLASS } else { 0 };
                GpuFace {
                    plane: v4(f.plane.normal, (f.plane.d - f.plane.normal.dot(origin)) as f32),
                    first_vertex: first,
                    vertex_count: f.vertices.len() as u32,
                    material: f.material as u32,
                    flags,
                }
            })
            .collect();
        let materials = scene
            .materials
            .iter()
            .map(|m| {
                let (tint, k) = m.glass.map_or((m.tint, m.ks), |g| (g.tint, g.ior));
                GpuMaterial { color_kd: v4(m.color, m.kd as f32), tint_ks: v4(tint, k as f32) }
            })
            .collect();
        let lights = scene
            .lights
            .iter()
            .map(|l| GpuLight {
                position: (l.position - origin).as_vec3().to_array(),
                shadows: u32::from(l.shadows),
                intensity: v4(l.intensity, 0.0),
            })
            .collect();
        let nodes = gpu_nodes(bvh);
        Self { faces, vertices, materials, lights, nodes, face_order: bvh.order.clone() }
    }
}

impl GpuFrame {
    /// Frame constants for a `width` x `height` render of `scene` down to `max_level`.
    pub fn new(scene: &Scene, view: &View, width: u32, height: u32, max_level: u32) -> Self {
        Self {
            eye: v4(view.eye - gpu_origin(scene), 0.0),
            right: v4(view.right * view.half_w, 0.0),
            up: v4(view.up * view.half_h, 0.0),
            forward: v4(view.forward, 0.0),
            ambient: v4(scene.settings.ambient, 0.0),
            background: v4(scene.settings.background, 0.0),
            width,
            height,
            max_level,
            light_count: scene.lights.len() as u32,
            inv_width: 1.0 / width as f32,
            inv_height: 1.0 / height as f32,
            shadow_eps: SHADOW_EPS,
            leave_tolerance: LEAVE_TOLERANCE,
            tile_x: 0,
            tile_y: 0,
            tile_w: width,
            tile_h: height,
        }
    }

    /// The same constants for the passes over `tile` of the image.
    pub fn with_tile(self, tile: &Tile) -> Self {
        Self { tile_x: tile.x, tile_y: tile.y, tile_w: tile.width, tile_h: tile.height, ..self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_node_of_the_tree_is_reached_once_from_the_gpu_root() {
        // Following the GPU references from node 0 must meet every inner node once and every
        // leaf's faces once, with each child's own box, and each inner node's axis.
        // No face, a tree that is one leaf, and trees of several levels.
        for faces in [0, 1, 3, 30, 200] {
            let mut scene = crate::segment::testing::boxes_scene(7, 40, 3);
            assert!(scene.faces.len() >= faces, "the test scene has only {} faces", scene.faces.len());
            scene.faces.truncate(faces);
            let bvh = crate::bvh::Bvh::build(&scene, gpu_origin(&scene));
            let nodes = gpu_nodes(&bvh);
            let mut seen_nodes = vec![0u32; nodes.len()];
            let mut seen_slots = vec![0u32; bvh.order.len()];
            let mut todo = vec![0u32];
            while let Some(k) = todo.pop() {
                seen_nodes[k as usize] += 1;
                let n = nodes[k as usize];
                assert!(n.axis < 3, "node {k}: axis {}", n.axis);
                for r in [n.ref_a, n.ref_b] {
                    if r & BVH_LEAF != 0 {
                        let count = (r & !BVH_LEAF) >> BVH_LEAF_SHIFT;
                        let first = r & ((1 << BVH_LEAF_SHIFT) - 1);
                        assert!(count <= 8, "node {k}: a leaf of {count} faces");
                        for s in first..first + count {
                            seen_slots[s as usize] += 1;
                        }
                    } else {
                        todo.push(r);
                    }
                }
            }
            assert!(seen_nodes.iter().all(|&c| c == 1), "{faces} faces: nodes reached {seen_nodes:?}");
            assert!(seen_slots.iter().all(|&c| c == 1), "{faces} faces: face slots reached {seen_slots:?}");
            assert_eq!(bvh.order.len(), scene.faces.len(), "{faces} faces");
        }
    }
}
