//! Geometry that knows nothing of scenes, the bottom layer: oriented planes ([`plane`]), boxes
//! ([`aabb`]), 2D cut
//! lines and the side function ([`mod@line`]), 2D convex polygon clipping ([`polygon`]), and 3D
//! polygons with edge supports and plane splitting ([`clip3d`]).
//!
//! Tolerances: 3D plane tests take theirs from the caller (the world BSP passes
//! `segment::bsp::REL_TOL_3D` times `Scene::extent()`); 2D decisions are
//! made by the segmentation's area threshold, relative to the screen (see `segment::SegmentParams`).
//! Comparisons are by sign or cross-multiplication; the only divisions have denominators that are
//! nonzero by construction (a difference of values of strictly opposite sign, or a length that was
//! checked), so no Inf or NaN can arise from finite input.

pub mod aabb;
pub mod clip3d;
pub mod line;
pub mod plane;
pub mod polygon;

pub use aabb::Aabb;
pub use clip3d::Poly3;
pub use line::{line_through, pixel_centre_f32, screen_line, side, CutLine, LineTable, ScreenLine};
pub use plane::Plane;
