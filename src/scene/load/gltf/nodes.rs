//! A glTF file's node graph: the default scene's nodes in depth-first order with their world
//! matrices, the hierarchy checked to be a forest and every node transform to be
//! translation · rotation · scale.

use super::Reader;
use crate::scene::{SceneError, SceneErrorKind};
use glam::{DMat4, DQuat, DVec3};

/// How far a node matrix's last row may be from (0, 0, 0, 1), and the cosine between two of its
/// first three columns from 0, for the matrix to count as translation · rotation · scale: matrices
/// composed in f32 and written with a few decimals are off by about 1e-6.
const MATRIX_TOLERANCE: f64 = 1e-4;

/// One node of the default scene with its world matrix.
pub(super) struct Instance {
    /// Index into the document's nodes.
    pub(super) node: usize,
    /// Parent-to-child composition of the node transforms down to this node.
    pub(super) world: DMat4,
}

impl Reader<'_> {
    /// The nodes of the default scene (or the first scene; or every parentless node if there are
    /// no scenes) in depth-first order, with their world matrices. The node graph must be a forest:
    /// a cycle or a node with two parents is an error (the latter could make exponentially many
    /// instances out of a small file).
    pub(super) fn instances(&self, doc: &gltf::Document) -> Result<Vec<Instance>, SceneError> {
        let parent = self.parents(doc)?;
        let roots = self.roots(doc, &parent)?;
        let nodes: Vec<gltf::Node> = doc.nodes().collect();
        let mut out = Vec::new();
        let mut stack: Vec<(usize, DMat4)> = roots.iter().rev().map(|&r| (r, DMat4::IDENTITY)).collect();
        while let Some((i, parent_world)) = stack.pop() {
            let world = parent_world * self.local(doc, &nodes[i])?;
            if !world.is_finite() {
                return Err(self.err(
                    SceneErrorKind::InvalidNumber,
                    &format!("nodes[{i}]"),
                    "its transform, composed with its parents', is not finite",
                ));
            }
            out.push(Instance { node: i, world });
            stack.extend(nodes[i].children().collect::<Vec<_>>().iter().rev().map(|c| (c.index(), world)));
        }
        Ok(out)
    }

    /// Each node's parent, once the hierarchy is checked to be a tree: no node with two parents,
    /// no cycle.
    fn parents(&self, doc: &gltf::Document) -> Result<Vec<Option<usize>>, SceneError> {
        let n = doc.nodes().len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for node in doc.nodes() {
            for c in node.children() {
                if let Some(p) = parent[c.index()] {
                    return Err(self.err(
                        SceneErrorKind::InvalidValue,
                        &format!("nodes[{}]", c.index()),
                        format!(
                            "is a child of both nodes[{p}] and nodes[{}]: a glTF node hierarchy must be a tree",
                            node.index()
                        ),
                    ));
                }
                parent[c.index()] = Some(node.index());
            }
        }
        // With one parent each, a cycle is a parent chain that comes back to where it started.
        let mut state = vec![0u8; n]; // 0 unseen, 1 on the chain being walked, 2 done
        for start in 0..n {
            let mut chain = Vec::new();
            let mut at = Some(start);
            while let Some(i) = at {
                match state[i] {
                    2 => break,
                    1 => {
                        let from = chain.iter().position(|&c| c == i).unwrap_or(0);
                        let cycle: Vec<String> =
                            chain[from..].iter().chain([&i]).map(|c| format!("nodes[{c}]")).collect();
                        return Err(self.err(
                            SceneErrorKind::InvalidValue,
                            &format!("nodes[{i}]"),
                            format!("the node hierarchy has a cycle: {}", cycle.join(" → ")),
                        ));
                    }
                    _ => {
                        state[i] = 1;
                        chain.push(i);
                        at = parent[i];
                    }
                }
            }
            for c in chain {
                state[c] = 2;
            }
        }
        Ok(parent)
    }

    /// The root nodes of the scene shown (the default one, else the first; with none, every
    /// parentless node), each listed once and parentless.
    fn roots(&self, doc: &gltf::Document, parent: &[Option<usize>]) -> Result<Vec<usize>, SceneError> {
        let n = doc.nodes().len();
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => {
                let el = format!("scenes[{}]", s.index());
                let mut seen = vec![false; n];
                let mut roots = Vec::new();
                for r in s.nodes() {
                    if let Some(p) = parent[r.index()] {
                        return Err(self.err(
                            SceneErrorKind::InvalidValue,
                            &el,
                            format!("lists nodes[{}] as a root, but it is a child of nodes[{p}]", r.index()),
                        ));
                    }
                    if std::mem::replace(&mut seen[r.index()], true) {
                        return Err(self.err(
                            SceneErrorKind::InvalidValue,
                            &el,
                            format!("lists nodes[{}] twice", r.index()),
                        ));
                    }
                    roots.push(r.index());
                }
                roots
            }
            None => (0..n).filter(|&i| parent[i].is_none()).collect(),
        };
        Ok(roots)
    }

    /// A node's own transform, in f64. A `matrix` must not come with `translation`, `rotation` or
    /// `scale`, and must decompose into them (glTF 2.0, "Transformations", and its node schema):
    /// no projection, no shear. The `gltf` crate would take the matrix and drop the rest silently.
    fn local(&self, doc: &gltf::Document, node: &gltf::Node) -> Result<DMat4, SceneError> {
        let f = |v: [f32; 3]| DVec3::new(v[0].into(), v[1].into(), v[2].into());
        let el = match node.name() {
            Some(name) => format!("nodes[{}] {name:?}", node.index()),
            None => format!("nodes[{}]", node.index()),
        };
        let json = &doc.as_json().nodes[node.index()];
        if json.matrix.is_some() {
            let trs: Vec<&str> = [
                ("translation", json.translation.is_some()),
                ("rotation", json.rotation.is_some()),
                ("scale", json.scale.is_some()),
            ]
            .iter()
            .filter_map(|&(key, given)| given.then_some(key))
            .collect();
            if !trs.is_empty() {
                return Err(self.err(
                    SceneErrorKind::InvalidValue,
                    &el,
                    format!(
                        "has both `matrix` and `{}`: a glTF node gives its transform as a matrix or as \
                         translation, rotation and scale, not both",
                        trs.join("`, `")
                    ),
                ));
            }
        }
        match node.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                let m = DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)));
                self.check_trs_matrix(&m, &el)?;
                Ok(m)
            }
            gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                let q = DQuat::from_xyzw(
                    rotation[0].into(),
                    rotation[1].into(),
                    rotation[2].into(),
                    rotation[3].into(),
                );
                if !(q.length() > 0.0 && q.is_finite()) {
                    return Err(self.err(
                        SceneErrorKind::InvalidValue,
                        &format!("nodes[{}].rotation", node.index()),
                        format!("{rotation:?} is not a unit quaternion"),
                    ));
                }
                Ok(DMat4::from_scale_rotation_translation(f(scale), q.normalize(), f(translation)))
            }
        }
    }

    /// A node matrix decomposes into translation, rotation and scale: its last row is (0, 0, 0, 1)
    /// (no projection) and its first three columns are orthogonal (no shear), to
    /// [`MATRIX_TOLERANCE`]. `el` names the node.
    fn check_trs_matrix(&self, m: &DMat4, el: &str) -> Result<(), SceneError> {
        let last = m.row(3);
        // Written so that a NaN is refused too.
        let off = (last - glam::DVec4::W).abs().max_element();
        if off.is_nan() || off > MATRIX_TOLERANCE {
            return Err(self.err(
                SceneErrorKind::InvalidValue,
                el,
                format!(
                    "its `matrix` has the last row ({}, {}, {}, {}), not (0, 0, 0, 1): it is projective; \
                     a node matrix must decompose into translation, rotation and scale",
                    last.x, last.y, last.z, last.w
                ),
            ));
        }
        let cols = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let (a, b) = (cols[i], cols[j]);
            // A zero column (scale 0) is orthogonal to anything.
            if a.dot(b).abs() > MATRIX_TOLERANCE * a.length() * b.length() {
                let angle = a.angle_between(b).to_degrees();
                return Err(self.err(
                    SceneErrorKind::InvalidValue,
                    el,
                    format!(
                        "its `matrix` has columns {i} and {j} at {angle:.4}°, not 90°: it shears; a \
                         node matrix must decompose into translation, rotation and scale"
                    ),
                ));
            }
        }
        Ok(())
    }
}
