//! The mesh every object builder produces (built-in kinds, OBJ, glTF) and the scene builder
//! takes: indexed polygons in world space, before clean-up into convex faces.

use glam::DVec3;
use std::ops::Range;

/// One polygon of an object before clean-up: indices into [`Mesh::vertices`].
#[derive(Debug, Clone)]
pub(super) struct MeshFace {
    /// Vertex indices, counter-clockwise seen from the front.
    pub idx: Vec<usize>,
    /// Material index.
    pub material: usize,
    /// How messages name this face within its object (`3`, `+y`, `top`).
    pub label: Label,
    /// Where in the TOML the face comes from, if anywhere more precise than the object.
    pub span: Option<Range<usize>>,
}

/// A face's name in messages: its number in a file, or a word. Numbers are formatted only when a
/// message needs them (a million-face mesh made a million strings that no message used).
#[derive(Debug, Clone)]
pub(super) enum Label {
    /// The face's index in its file or list.
    Index(usize),
    /// A name (`+y`, `top`, `side 3`, a glTF triangle).
    Text(String),
}

impl std::fmt::Display for Label {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Label::Index(i) => write!(f, "{i}"),
            Label::Text(t) => f.write_str(t),
        }
    }
}

/// Whether an object's faces must bound a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Closure {
    /// A generated solid (box, thick plate, prism): must be closed and outward.
    Solid,
    /// User geometry (polyhedron, mesh): checked only if every edge has exactly two faces.
    IfClosed,
    /// Single faces (quad, thin plate): never checked.
    Open,
}

/// An object's polygons in world space.
#[derive(Debug)]
pub(super) struct Mesh {
    /// Vertex positions (world space once `objects::transform` has run).
    pub vertices: Vec<DVec3>,
    /// Polygons.
    pub faces: Vec<MeshFace>,
    /// Which orientation check applies.
    pub closure: Closure,
    /// Materials of the object's own (an OBJ's MTL with `obj_materials`), referred to by faces as
    /// `OWN_MATERIAL + k`; the builder appends them to the scene's and renumbers.
    pub own_materials: Vec<crate::scene::Material>,
}

/// Material indices from here on refer to [`Mesh::own_materials`].
pub(super) const OWN_MATERIAL: usize = usize::MAX / 2;
