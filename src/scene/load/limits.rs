//! What the loader accepts: the largest files, scenes, faces and coordinates, each with why.

/// Most frames one animation run renders, given or counted from the keyframes.
pub const MAX_FRAMES: u32 = 100_000;

/// Objects with at least this many faces are checked and cleaned on all cores.
pub(crate) const PARALLEL_FACES: usize = 1024;

/// Most vertices one face may have: the loader's convex splitting and the segmentation's clipping
/// cost grows with it (a 10,000-vertex quad took 1 GB and a concave one over a minute).
pub const MAX_FACE_VERTICES: usize = 4096;

/// Widest vertical field of view accepted, in degrees.
pub const MAX_FOV: f64 = 179.0;

/// Largest coordinate magnitude accepted anywhere (vertices after transforms, camera, lights):
/// beyond it `f32` arithmetic on the GPU (squared distances, plane offsets) would overflow or lose
/// every digit.
pub const MAX_COORD: f64 = 1e12;

/// Smallest face diameter accepted, relative to the scene's size seen from the eye (the extent of
/// the faces' box plus the eye's distance from it): below it the face is narrower than `f32`
/// rounding of the positions around it, and neither the segmentation nor the GPU could place it.
pub const MIN_REL_FACE: f64 = 1e-6;

/// Largest scene file read (TOML): 32 MiB (parsing TOML with spans costs tens of times its size;
/// large geometry belongs in OBJ files).
pub const MAX_SCENE_BYTES: u64 = 32 << 20;

/// Largest mesh file read (OBJ): 2 GiB (a 2,000,000-face OBJ, the face limit, is about 100 MB).
pub const MAX_MESH_BYTES: u64 = 2 << 30;

/// Most `[[object]]`s a scene file may have (each costs kilobytes to build; meshes hold faces).
pub const MAX_OBJECTS: usize = 100_000;

/// Most materials a scene file may define.
pub const MAX_MATERIALS: usize = 10_000;
