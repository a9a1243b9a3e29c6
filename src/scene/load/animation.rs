//! A scene file as an animation: parsed and checked once, then built per frame.

use super::builder::Builder;
use super::cache::ObjectCache;
use super::limits::MAX_FRAMES;
use super::raw::RawScene;
use super::{is_gltf, keyframes, load_scene, parse_raw, read_scene_text};
use crate::scene::{Scene, SceneError};
use std::path::{Path, PathBuf};

/// A scene file as an animation (its `[[keyframe]]`s, see `docs/scene-format.md`): parsed and
/// checked once, built for any frame exactly as a still scene with the frame's values written in.
/// A glTF file, or a scene without keyframes, is the same scene at every frame.
pub struct Animation {
    file: PathBuf,
    text: String,
    raw: Option<RawScene>,
    still: Option<Scene>,
    /// The objects no keyframe names, as the first frame built them.
    objects: ObjectCache,
}

impl Animation {
    /// Reads and checks the scene file at `path`.
    pub fn load(path: &Path) -> Result<Animation, SceneError> {
        if is_gltf(path) {
            let still = load_scene(path)?;
            return Ok(Animation {
                file: path.to_owned(),
                text: String::new(),
                raw: None,
                still: Some(still),
                objects: ObjectCache::default(),
            });
        }
        let text = read_scene_text(path)?;
        let raw = parse_raw(&text, path)?;
        let objects = ObjectCache::new(&raw);
        Ok(Animation { file: path.to_owned(), text, raw: Some(raw), still: None, objects })
    }

    /// How many frames a run renders: `given` (at most [`MAX_FRAMES`]), else one per frame up to
    /// the last keyframe; counted in `u64`, so a keyframe at `u32::MAX` does not wrap to none. The
    /// error says why in words for the command line.
    pub fn frame_count(&self, given: Option<u32>) -> Result<u32, String> {
        match given {
            Some(n) if (1..=MAX_FRAMES).contains(&n) => Ok(n),
            Some(n) => Err(format!("--frames {n}: give 1 to {MAX_FRAMES} frames")),
            None if self.keyframes() > 0 => {
                let count = u64::from(self.last_keyframe()) + 1;
                if count > u64::from(MAX_FRAMES) {
                    return Err(format!(
                        "{}: the last keyframe is at frame {}, so the default of one frame per frame up \
                         to it would be {count} frames, more than the limit of {MAX_FRAMES}; give --frames N",
                        self.file.display(),
                        self.last_keyframe()
                    ));
                }
                Ok(count as u32)
            }
            None => Err("--frames N: the scene has no keyframes to count frames from".to_owned()),
        }
    }

    /// Number of keyframes.
    pub fn keyframes(&self) -> usize {
        self.raw.as_ref().map_or(0, |r| r.keyframe.len())
    }

    /// Frame of the last keyframe (0 without keyframes).
    pub fn last_keyframe(&self) -> u32 {
        self.raw.as_ref().map_or(0, keyframes::last_frame)
    }

    /// The scene at `frame`. The objects no keyframe names are built once, by the first frame
    /// built, and copied into the others: they are the same in every frame.
    pub fn scene_at(&self, frame: u32) -> Result<Scene, SceneError> {
        self.scene_with(frame, Some(&self.objects))
    }

    /// The scene at `frame`, every object built anew (as [`Animation::scene_at`] gives it).
    pub fn scene_at_from_scratch(&self, frame: u32) -> Result<Scene, SceneError> {
        self.scene_with(frame, None)
    }

    /// How many objects [`Animation::scene_at`] has built once and keeps.
    pub fn kept_objects(&self) -> usize {
        self.objects.kept()
    }

    fn scene_with(&self, frame: u32, cache: Option<&ObjectCache>) -> Result<Scene, SceneError> {
        match (&self.raw, &self.still) {
            (Some(raw), _) => {
                let mut builder = Builder::new(&self.text, &self.file);
                builder.cache = cache;
                builder.build(&keyframes::apply(raw, f64::from(frame)))
            }
            (None, Some(still)) => Ok(still.clone()),
            (None, None) => unreachable!("an animation holds a parsed file or a built scene"),
        }
    }
}
