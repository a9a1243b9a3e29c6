//! A glTF primitive's triangles: its accessors read and checked (in range of their views and
//! buffers, of the types beamseg takes), its positions moved to world space, its index list
//! turned into counter-clockwise triangles.

use super::nodes::Instance;
use super::Reader;
use crate::scene::load::mesh::{Label, Mesh, MeshFace};
use crate::scene::{SceneError, SceneErrorKind};
use glam::{DVec3, DVec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

/// An accessor's bytes, checked to lie inside its buffer view and buffer.
struct Elements<'b> {
    /// The bytes from the first element's start on.
    bytes: &'b [u8],
    /// Distance between element starts.
    stride: usize,
    /// Number of elements.
    count: usize,
    /// Component type.
    ty: DataType,
}

impl Elements<'_> {
    /// Bytes of element `i`, component `c` (of `size` bytes each).
    fn component(&self, i: usize, c: usize, size: usize) -> &[u8] {
        let at = i * self.stride + c * size;
        &self.bytes[at..at + size]
    }
}

impl Reader<'_> {
    /// Appends one primitive's triangles (both windings where double-sided) to `mesh`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn primitive(
        &self,
        prim: &gltf::Primitive,
        buffers: &[std::borrow::Cow<'_, [u8]>],
        inst: &Instance,
        el: &str,
        node_el: &str,
        material: usize,
        double: bool,
        mesh: &mut Mesh,
        warnings: &mut Vec<String>,
    ) -> Result<(), SceneError> {
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            warnings
                .push(self.warning(el, &format!("mode {mode:?}: beamseg renders triangles only; skipped")));
            return Ok(());
        }
        if prim.morph_targets().next().is_some() {
            warnings.push(self.warning(el, "morph targets are not supported: the base shape is used"));
        }
        let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
            return Err(self.err(SceneErrorKind::MissingKey, el, "has no POSITION attribute"));
        };
        let acc_el = format!("{el} POSITION accessors[{}]", pos_acc.index());
        let pos = self.elements(&pos_acc, buffers, &acc_el)?;
        if pos_acc.dimensions() != Dimensions::Vec3 || pos.ty != DataType::F32 {
            return Err(self.err(
                SceneErrorKind::InvalidValue,
                &acc_el,
                format!(
                    "POSITION must be VEC3 of FLOAT (5126), not {:?} of {:?}",
                    pos_acc.dimensions(),
                    pos.ty
                ),
            ));
        }
        let base = mesh.vertices.len();
        let flip = inst.world.determinant() < 0.0;
        self.push_positions(&pos, inst, &acc_el, node_el, mesh)?;
        let indices = match prim.indices() {
            Some(ia) => self.indices(&ia, buffers, el, pos.count)?,
            None => (0..pos.count).collect(),
        };
        let tris = triangles(mode, &indices);
        for (t, tri) in tris.iter().enumerate() {
            let mut idx: Vec<usize> = tri.iter().map(|&i| base + i).collect();
            // A mirroring node transform turns counter-clockwise into clockwise (glTF 2.0 §3.5.3).
            if flip {
                idx.reverse();
            }
            let label = format!("{node_el} {el} triangle {t}");
            if double {
                let back: Vec<usize> = idx.iter().rev().copied().collect();
                mesh.faces.push(MeshFace {
                    idx: back,
                    material,
                    label: Label::Text(format!("{label} back")),
                    span: None,
                });
            }
            mesh.faces.push(MeshFace { idx, material, label: Label::Text(label), span: None });
        }
        Ok(())
    }

    /// Appends a primitive's positions to `mesh`, in world space; each must be finite and within
    /// the coordinate range.
    fn push_positions(
        &self,
        pos: &Elements<'_>,
        inst: &Instance,
        acc_el: &str,
        node_el: &str,
        mesh: &mut Mesh,
    ) -> Result<(), SceneError> {
        mesh.vertices.reserve(pos.count);
        for i in 0..pos.count {
            let c = |k| f64::from(f32::from_le_bytes(pos.component(i, k, 4).try_into().expect("4 bytes")));
            let local = DVec3::new(c(0), c(1), c(2));
            if !local.is_finite() {
                return Err(self.err(
                    SceneErrorKind::InvalidNumber,
                    acc_el,
                    format!("vertex {i} is {local}: not a finite number"),
                ));
            }
            let world = inst.world * DVec4::new(local.x, local.y, local.z, 1.0);
            let world = world.truncate() / world.w;
            if !world.is_finite() || world.abs().max_element() > crate::scene::load::MAX_COORD {
                return Err(self.err(
                    SceneErrorKind::OutOfRange,
                    &format!("{node_el} {acc_el}"),
                    format!(
                        "vertex {i} lies at {world} after the node transforms; beamseg supports coordinates \
                         within ±{:e}",
                        crate::scene::load::MAX_COORD
                    ),
                ));
            }
            mesh.vertices.push(world);
        }
        Ok(())
    }

    /// A primitive's indices, each checked against its `count` vertices.
    fn indices(
        &self,
        ia: &gltf::Accessor,
        buffers: &[std::borrow::Cow<'_, [u8]>],
        el: &str,
        count: usize,
    ) -> Result<Vec<usize>, SceneError> {
        let idx_el = format!("{el} indices accessors[{}]", ia.index());
        // The type first: an accessor of another type is refused for what it is, not for the
        // bytes its elements would take.
        let size = match (ia.dimensions(), ia.data_type()) {
            (Dimensions::Scalar, DataType::U8) => 1,
            (Dimensions::Scalar, DataType::U16) => 2,
            (Dimensions::Scalar, DataType::U32) => 4,
            (d, t) => {
                return Err(self.err(
                    SceneErrorKind::InvalidValue,
                    &idx_el,
                    format!(
                        "indices must be SCALAR of UNSIGNED_BYTE (5121), UNSIGNED_SHORT (5123) or \
                         UNSIGNED_INT (5125), not {d:?} of {t:?} ({})",
                        t.as_gl_enum()
                    ),
                ))
            }
        };
        let e = self.elements(ia, buffers, &idx_el)?;
        let mut out = Vec::with_capacity(e.count);
        for i in 0..e.count {
            let b = e.component(i, 0, size);
            let v = match size {
                1 => usize::from(b[0]),
                2 => usize::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
            };
            if v >= count {
                return Err(self.err(
                    SceneErrorKind::BadIndex,
                    &idx_el,
                    format!("index {v} (element {i}) is out of range: POSITION has {count} vertices"),
                ));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// An accessor's elements, after checking that they lie inside its view and its buffer.
    fn elements<'b>(
        &self,
        acc: &gltf::Accessor,
        buffers: &'b [std::borrow::Cow<'_, [u8]>],
        el: &str,
    ) -> Result<Elements<'b>, SceneError> {
        if acc.sparse().is_some() {
            return Err(self.err(SceneErrorKind::InvalidValue, el, "sparse accessors are not supported"));
        }
        let Some(view) = acc.view() else {
            return Err(self.err(SceneErrorKind::MissingKey, el, "has no bufferView"));
        };
        let view_el = format!("{el} bufferViews[{}]", view.index());
        let buffer = &buffers[view.buffer().index()];
        let declared = view.buffer().length().min(buffer.len());
        let view_end =
            view.offset().checked_add(view.length()).filter(|&e| e <= declared).ok_or_else(|| {
                self.err(
                    SceneErrorKind::OutOfRange,
                    &view_el,
                    format!(
                        "bytes {}..{}+{} lie beyond the end of buffers[{}] ({declared} bytes)",
                        view.offset(),
                        view.offset(),
                        view.length(),
                        view.buffer().index()
                    ),
                )
            })?;
        let view_bytes = &buffer[view.offset()..view_end];
        let ty = acc.data_type();
        let elem = ty.size() * acc.dimensions().multiplicity();
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(
                SceneErrorKind::InvalidValue,
                &view_el,
                format!("byteStride {stride} is shorter than one element ({elem} bytes)"),
            ));
        }
        let count = acc.count();
        let needed = match count {
            0 => Some(0),
            n => (n - 1)
                .checked_mul(stride)
                .and_then(|b| b.checked_add(elem))
                .and_then(|b| b.checked_add(acc.offset())),
        };
        match needed {
            Some(end) if end <= view_bytes.len() => {
                Ok(Elements { bytes: &view_bytes[acc.offset()..], stride, count, ty })
            }
            _ => Err(self.err(
                SceneErrorKind::OutOfRange,
                el,
                format!(
                    "{count} elements of {elem} bytes (stride {stride}) from byte {} do not fit in its \
                     bufferView of {} bytes",
                    acc.offset(),
                    view_bytes.len()
                ),
            )),
        }
    }
}

/// The triangles of a primitive's index list, counter-clockwise as glTF defines them.
fn triangles(mode: Mode, indices: &[usize]) -> Vec<[usize; 3]> {
    match mode {
        Mode::Triangles => indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        // Every other strip triangle runs the other way round; swapping its first two keeps
        // them all counter-clockwise (glTF 2.0 §3.7.2.1).
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i + 1], indices[i], indices[i + 2]]
                }
            })
            .collect(),
        _ => (1..indices.len().saturating_sub(1)).map(|i| [indices[0], indices[i], indices[i + 1]]).collect(),
    }
}
