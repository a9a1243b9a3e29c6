//! What one frame of an animation leaves for the next: its segmentations, occluder lists, scene
//! tables and the world BSP of the objects that did not move.

use super::GpuScene;
use crate::occluders::{OccluderLists, Previous};
use crate::scene::{Effects, Scene};
use crate::segment::bsp::WorldBsp;
use crate::segment::RegionTree;

/// The world BSP of the objects of an animation that have not moved since it was built, kept
/// from frame to frame: a frame's tree is it with the other objects' faces put in, so that a
/// static scene's tree is built once and only the moving objects' faces are placed per frame.
pub(super) struct StaticBsp {
    /// Per object, whether it is in the tree.
    pub(super) still: Vec<bool>,
    /// The tree.
    pub(super) bsp: WorldBsp,
}

/// What a renderer leaves for the next frame's ([`Renderer::keep`]): per aspect, its
/// segmentation and occluder lists.
pub struct Kept {
    pub(super) effects: Effects,
    pub(super) segmentations: Vec<(u64, RegionTree, Option<OccluderLists>)>,
    pub(super) gscene: GpuScene,
    pub(super) static_bsp: Option<StaticBsp>,
}

/// A previous frame: [`Kept`] with the scene it was rendered from. A renderer made from one
/// ([`Renderer::after`]) refits its BVH and copies the occluder lists whose inputs did not change.
pub struct Carry {
    pub(super) scene: Scene,
    pub(super) kept: Kept,
}

impl Carry {
    /// The previous frame's scene and what its renderer kept.
    pub fn new(scene: Scene, kept: Kept) -> Carry {
        Carry { scene, kept }
    }

    /// The scene of that frame.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Its lists for images of `aspect` (cache key `key`), if it made any.
    pub(super) fn previous(&self, key: u64, aspect: f64) -> Option<Previous<'_>> {
        let (_, tree, lists) = self.kept.segmentations.iter().find(|(k, _, _)| *k == key)?;
        Some(Previous {
            scene: &self.scene,
            tree,
            view: self.scene.camera.view(aspect),
            origin: super::layout::gpu_origin(&self.scene),
            effects: &self.kept.effects,
            lists: lists.as_ref()?,
        })
    }
}
