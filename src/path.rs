//! Ray-tree paths and their 32-bit hash: the quantity the segmentation is checked against.
//!
//! A path is the ordered list of faces a ray hits: every mirror it reflects off, then the terminal
//! face (a diffuse face, or a mirror at the deepest level), or [`BACKGROUND`] when the last ray
//! misses. Its length is the level the path reaches.

use crate::scene::FaceId;

/// Path entry for a ray that hits nothing.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::BACKGROUND;

/// Last entry of the path of a *traced* leaf region (see `segment::SegmentParams::min_piece_area`):
/// the mirrors before it are known, and from this level on every pixel is traced. Never the
/// entry of a ray's own path.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::TRACED;

use crate::glsl_constants::{FNV_OFFSET, FNV_PRIME};

/// Start value of an incremental path hash (the hash of the empty path).
pub fn path_hash_start() -> u32 {
    FNV_OFFSET
}

/// Extends a path hash by one face id; `shaders/include/path.glsl` does the same word-wise FNV-1a.
pub fn path_hash_push(h: u32, face: FaceId) -> u32 {
    (h ^ face).wrapping_mul(FNV_PRIME)
}

/// Hash of a whole path.
pub fn path_hash(path: &[FaceId]) -> u32 {
    path.iter().fold(path_hash_start(), |h, &f| path_hash_push(h, f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_matters_and_background_differs() {
        assert_ne!(path_hash(&[1, 2]), path_hash(&[2, 1]));
        assert_ne!(path_hash(&[1]), path_hash(&[1, BACKGROUND]));
        assert_eq!(path_hash(&[]), FNV_OFFSET);
    }
}
