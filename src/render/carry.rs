//! What one frame of an animation leaves for the next: its segmentations, occluder lists, scene
//! tables and the world BSP of the objects that did not move.

use super::GpuScene;
use crate::occluders::{CarriedLists, OccluderLists};
use crate::scene::{Effects, Scene};
use crate::segment::bsp::WorldBsp;
use crate::segment::RegionTree;

/// The world BSP of the objects of an animation that have not moved since it was built, kept
/// from frame to frame: a frame's tree is it with the other objects' faces put in, so that a
/// static scene's tree is built once and only the moving objects' faces are placed per frame.
pub(super) struct CarriedBsp {
    /// Per object, whether it is in the tree.
    pub(super) still: Vec<bool>,
    /// The tree.
    pub(super) bsp: WorldBsp,
}

/// What one frame of an animation carries to the next: the scene it was rendered from (`S`),
/// and per aspect its segmentation and occluder lists, its scene tables and its static world BSP.
/// A renderer ends by leaving a `Carry<()>` ([`Renderer::keep`]: it only borrowed its scene),
/// which [`with_scene`](Carry::with_scene) completes. A renderer made from a `Carry`
/// ([`Renderer::after`]) refits its BVH and copies the occluder lists whose inputs did not change.
pub struct Carry<S = Scene> {
    pub(super) scene: S,
    pub(super) effects: Effects,
    pub(super) segmentations: Vec<(u64, RegionTree, Option<OccluderLists>)>,
    pub(super) gscene: GpuScene,
    pub(super) bsp: Option<CarriedBsp>,
}

impl Carry<()> {
    /// This carry with the scene its frame was rendered from.
    pub fn with_scene(self, scene: Scene) -> Carry {
        let Carry { effects, segmentations, gscene, bsp, .. } = self;
        Carry { scene, effects, segmentations, gscene, bsp }
    }
}

impl Carry {
    /// The scene of that frame.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Its lists for images of `aspect` (cache key `key`), if it made any.
    pub(super) fn previous(&self, key: u64, aspect: f64) -> Option<CarriedLists<'_>> {
        let (_, tree, lists) = self.segmentations.iter().find(|(k, _, _)| *k == key)?;
        Some(CarriedLists {
            scene: &self.scene,
            tree,
            view: self.scene.camera.view(aspect),
            origin: super::layout::gpu_origin(&self.scene),
            effects: &self.effects,
            lists: lists.as_ref()?,
        })
    }
}
