//! The objects of an animation that no keyframe names, built by the first frame and copied into
//! the others.

use super::gltf::GltfExtras;
use super::keyframes;
use super::raw::RawScene;
use crate::scene::{Face, Material, ObjectInfo};
use std::sync::{Arc, Mutex};

/// What building one object added to the scene, kept for the frames that build it the same.
#[derive(Clone, Debug)]
pub(super) struct BuiltObject {
    /// Materials the scene had before the object's own joined them.
    pub(super) materials_before: usize,
    /// The object's own materials (an OBJ's MTL, a glTF's).
    pub(super) own_materials: Vec<Material>,
    /// Its clean convex faces.
    pub(super) faces: Vec<Face>,
    /// The findings its build added (a glTF's, dropped faces).
    pub(super) warnings: Vec<String>,
    /// Its entry (`first_face` is set where it is added).
    pub(super) info: ObjectInfo,
    /// A glTF object's camera, lights and files.
    pub(super) extras: Option<GltfExtras>,
}

/// The objects of an animation that no keyframe names: the same in every frame, so built once.
#[derive(Debug, Default)]
pub(super) struct ObjectCache {
    /// Per object: whether it may be kept (no keyframe names it).
    still: Vec<bool>,
    /// Per object: its build, once made.
    built: Mutex<Vec<Option<Arc<BuiltObject>>>>,
}

impl ObjectCache {
    /// A cache for the objects of `raw` that no keyframe names.
    pub(super) fn new(raw: &RawScene) -> ObjectCache {
        let still: Vec<bool> = keyframes::keyed_objects(raw).into_iter().map(|k| !k).collect();
        let built = Mutex::new(vec![None; still.len()]);
        ObjectCache { still, built }
    }

    /// The build of object `oi`, if kept.
    pub(super) fn get(&self, oi: usize) -> Option<Arc<BuiltObject>> {
        self.built.lock().unwrap_or_else(|e| e.into_inner()).get(oi)?.clone()
    }

    /// Keeps the build of object `oi`, if it may be kept.
    pub(super) fn keep(&self, oi: usize, built: impl FnOnce() -> BuiltObject) {
        if self.still.get(oi) == Some(&true) {
            let mut all = self.built.lock().unwrap_or_else(|e| e.into_inner());
            all[oi] = Some(Arc::new(built()));
        }
    }

    /// How many objects are kept.
    pub(super) fn kept(&self) -> usize {
        self.built.lock().unwrap_or_else(|e| e.into_inner()).iter().filter(|b| b.is_some()).count()
    }
}
