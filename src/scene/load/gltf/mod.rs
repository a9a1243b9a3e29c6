//! glTF 2.0 input (`.gltf` with embedded, external or data-URI buffers, and `.glb`): the default
//! scene's triangles in world space, its materials, its first perspective camera and its
//! `KHR_lights_punctual` lights. The mapping is documented in docs/scene-format.md ("glTF 2.0").
//!
//! The `gltf` crate parses and validates the JSON; the GLB container, the buffers and the
//! accessors are read here, so that every size claimed by the file is checked against the bytes
//! that are really there before anything is allocated from it.

mod extras;
mod nodes;
mod primitive;

use super::mesh::{Closure, Mesh, OWN_MATERIAL};
use crate::scene::error::write_located;
use crate::scene::{Camera, Light, Material, SceneError, SceneErrorKind, MAX_FACES};
use base64::Engine as _;
use glam::DVec3;
use gltf::mesh::Mode;
use nodes::Instance;
use std::path::{Path, PathBuf};

/// Most vertices (summed over every mesh instance) a glTF file may bring: three per face of the
/// face limit. More can only be vertices that no face uses, and each costs a transform and memory.
pub(super) const MAX_GLTF_VERTICES: usize = 3 * MAX_FACES;

/// How much farther than the scene's radius a directional light's stand-in point light is put:
/// far enough that its rays are parallel to a thousandth of a radian across the scene.
const DIRECTIONAL_DISTANCE: f64 = 1000.0;

/// metallic ≥ this and roughness ≤ [`MIRROR_ROUGHNESS`] makes a glTF material a mirror.
const MIRROR_METALLIC: f32 = 0.9;

/// See [`MIRROR_METALLIC`].
const MIRROR_ROUGHNESS: f32 = 0.05;

/// `KHR_materials_transmission`'s factor from which a glTF material is glass: at least half of
/// the light passes, so the surface reads as transparent rather than as a coated diffuse one.
const GLASS_TRANSMISSION: f32 = 0.5;

/// Camera, lights and bookkeeping of a glTF file, besides its geometry.
#[derive(Clone, Debug, Default)]
pub(super) struct GltfExtras {
    /// The first perspective camera of the default scene, in world space.
    pub camera: Option<Camera>,
    /// The punctual lights, converted to beamseg point lights.
    pub lights: Vec<Light>,
    /// Findings to pass on (ignored textures, skipped primitives, converted lights).
    pub warnings: Vec<String>,
    /// External buffer files the glTF read (outputs must never replace them).
    pub files: Vec<PathBuf>,
}

/// Reads the glTF file at `path`. Faces refer to the file's own materials as `OWN_MATERIAL + k`
/// (in `mesh.own_materials`); primitives without a material get `fallback` when given, else a
/// default white diffuse material (glTF's default material).
pub(super) fn read(path: &Path, fallback: Option<usize>) -> Result<(Mesh, GltfExtras), SceneError> {
    let bytes = super::read_input(path, super::MAX_MESH_BYTES).map_err(|e| {
        SceneError::new(path, SceneErrorKind::Io, format!("cannot read glTF file `{}`: {e}", path.display()))
    })?;
    let r = Reader { path, dir: path.parent().map(Path::to_path_buf).unwrap_or_default() };
    let (json, bin) = r.split_glb(&bytes)?;
    let doc = r.parse(json, bin.is_none())?;
    let mut extras = GltfExtras::default();
    let buffers = r.buffers(&doc, bin, &mut extras.files)?;
    let instances = r.instances(&doc)?;
    r.check_counts(&doc, &instances)?;
    let mut materials = r.materials(&doc, &mut extras.warnings)?;
    let mut default_material = None;
    let mut mesh =
        Mesh { vertices: Vec::new(), faces: Vec::new(), closure: Closure::Open, own_materials: Vec::new() };
    for inst in &instances {
        let node = doc.nodes().nth(inst.node).expect("instance nodes come from the document");
        let node_el = format!("nodes[{}]", inst.node);
        if let Some(cam) = node.camera() {
            r.camera(&cam, inst, &node_el, &mut extras)?;
        }
        if let Some(light) = node.light() {
            extras.lights.push(r.light(&light, inst, &node_el, &mut extras.warnings)?);
        }
        let Some(m) = node.mesh() else { continue };
        if node.skin().is_some() {
            extras.warnings.push(r.warning(
                &node_el,
                &format!("meshes[{}] is skinned; skins are not supported, the mesh is skipped", m.index()),
            ));
            continue;
        }
        for prim in m.primitives() {
            let el = format!("meshes[{}].primitives[{}]", m.index(), prim.index());
            let material = match prim.material().index() {
                Some(k) => OWN_MATERIAL + k,
                None => match fallback {
                    Some(f) => f,
                    None => *default_material.get_or_insert_with(|| {
                        materials.push(default_white(r.path));
                        OWN_MATERIAL + materials.len() - 1
                    }),
                },
            };
            let double = prim.material().double_sided();
            r.primitive(
                &prim,
                &buffers,
                inst,
                &el,
                &node_el,
                material,
                double,
                &mut mesh,
                &mut extras.warnings,
            )?;
        }
    }
    mesh.own_materials = materials;
    // Directional lights stand in as far point lights, placed from the geometry's extent.
    let bounds = crate::geometry::Aabb::of_points(&mesh.vertices);
    if !bounds.is_empty() {
        let crate::geometry::Aabb { lo, hi } = bounds;
        let centre = 0.5 * (lo + hi);
        let far = DIRECTIONAL_DISTANCE * (0.5 * (hi - lo).length()).max(1.0);
        for (l, dir) in extras.lights.iter_mut().zip(&directional_dirs(&doc, &instances)) {
            if let Some(d) = dir {
                l.position = centre - *d * far;
                l.intensity *= far * far;
            }
        }
    }
    Ok((mesh, extras))
}

/// glTF's default material: white, metallic 1, roughness 1, so diffuse by beamseg's rule.
fn default_white(path: &Path) -> Material {
    Material::diffuse(format!("default ({})", file_name(path)), DVec3::ONE)
}

/// The last path component, for material names.
fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// For each light in instance order: the unit direction its light travels if it is directional.
fn directional_dirs(doc: &gltf::Document, instances: &[Instance]) -> Vec<Option<DVec3>> {
    use gltf::khr_lights_punctual::Kind;
    instances
        .iter()
        .filter_map(|inst| {
            let light = doc.nodes().nth(inst.node)?.light()?;
            Some(match light.kind() {
                Kind::Directional => Some(inst.world.transform_vector3(DVec3::NEG_Z).normalize()),
                _ => None,
            })
        })
        .collect()
}

/// What the reading steps share: the file (for messages) and its directory (for buffer URIs).
struct Reader<'p> {
    /// The glTF file.
    path: &'p Path,
    /// Its directory.
    dir: PathBuf,
}

impl Reader<'_> {
    /// An error about glTF element `element`.
    fn err(&self, kind: SceneErrorKind, element: &str, msg: impl Into<String>) -> SceneError {
        SceneError::new(self.path, kind, msg).with_element(element)
    }

    /// A warning line `FILE: ELEMENT: message`.
    fn warning(&self, element: &str, msg: &str) -> String {
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = write_located(&mut out, self.path, None, None, Some(element), msg);
        out
    }

    /// The JSON and the BIN chunk of a GLB file, or the whole file as JSON. The container is
    /// parsed here because every length in it must be checked against the file (the `gltf`
    /// crate's parser subtracts before it checks).
    fn split_glb<'b>(&self, bytes: &'b [u8]) -> Result<(&'b [u8], Option<&'b [u8]>), SceneError> {
        if !bytes.starts_with(b"glTF") {
            return Ok((bytes, None));
        }
        let bad = |msg: String| self.err(SceneErrorKind::Syntax, "GLB container", msg);
        let u32_at = |at: usize| -> Option<usize> {
            bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        };
        let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
            return Err(bad(format!("truncated: {} bytes, shorter than the 12-byte header", bytes.len())));
        };
        if version != 2 {
            return Err(bad(format!("version {version}; beamseg reads glTF 2 (GLB version 2)")));
        }
        if length < 12 {
            return Err(bad(format!("the header says {length} bytes, less than the header itself (12)")));
        }
        if length > bytes.len() {
            return Err(bad(format!(
                "truncated: the header says {length} bytes, the file has {}",
                bytes.len()
            )));
        }
        let body = &bytes[..length];
        let mut at = 12;
        let mut chunks: Vec<(&[u8], &[u8])> = Vec::new();
        while at < body.len() {
            let (Some(len), Some(ty)) = (u32_at(at), body.get(at + 4..at + 8)) else {
                return Err(bad(format!("truncated chunk header at byte {at}")));
            };
            let data = at.checked_add(8 + len).and_then(|end| body.get(at + 8..end)).ok_or_else(|| {
                bad(format!("chunk at byte {at} claims {len} bytes, beyond the file's end"))
            })?;
            chunks.push((ty, data));
            at += 8 + len;
        }
        let json = match chunks.first() {
            Some((ty, data)) if *ty == b"JSON" => *data,
            _ => return Err(bad("the first chunk is not a JSON chunk".into())),
        };
        // Chunks of other types are to be ignored (glTF 2.0 §4.4.3).
        let bin = chunks.get(1).filter(|(ty, _)| *ty == b"BIN\0").map(|(_, d)| *d);
        Ok((json, bin))
    }

    /// The validated document.
    fn parse(&self, json: &[u8], plain: bool) -> Result<gltf::Document, SceneError> {
        let root = gltf::json::Root::from_slice(json).map_err(|e| self.not_gltf(e, plain))?;
        // glTF 2.0 §3.2: a reader refuses an asset of another major version (1.0 and 3.0 parse
        // here, and would be read as 2.0).
        let version = &root.asset.version;
        let major = version.split('.').next().unwrap_or("");
        if major != "2" || !version.split('.').all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
        {
            return Err(self.err(
                SceneErrorKind::InvalidValue,
                "asset.version",
                format!("glTF version {version:?}: beamseg reads glTF 2.x"),
            ));
        }
        // gltf-json 1.4.1's validation indexes `accessors` with a primitive's POSITION before
        // checking the index (a panic found by fuzzing): check those first.
        self.check_attribute_accessors(&root)?;
        match gltf::Document::from_json(root) {
            Ok(doc) => Ok(doc),
            Err(gltf::Error::Deserialize(e)) => Err(self.not_gltf(e, plain)),
            Err(gltf::Error::Validation(errors)) => {
                let (p, e) = &errors[0];
                let more = match errors.len() {
                    1 => String::new(),
                    n => format!(" (and {} more problem{})", n - 1, if n == 2 { "" } else { "s" }),
                };
                let kind = match e {
                    gltf::json::validation::Error::IndexOutOfBounds => SceneErrorKind::BadIndex,
                    gltf::json::validation::Error::Missing => SceneErrorKind::MissingKey,
                    _ => SceneErrorKind::InvalidValue,
                };
                Err(self.err(kind, p.as_str(), format!("{e}{more}")))
            }
            Err(e) => {
                Err(self.err(SceneErrorKind::Syntax, "JSON", format!("not a valid glTF document: {e}")))
            }
        }
    }

    /// The error for a file that does not deserialise as glTF JSON.
    fn not_gltf(&self, e: gltf::json::Error, plain: bool) -> SceneError {
        let mut err = self.err(SceneErrorKind::Syntax, "JSON", format!("not a valid glTF document: {e}"));
        err.element = None;
        // serde's line and column count in the JSON, which is the file for a `.gltf`.
        if plain && e.line() > 0 {
            err.line = Some(e.line());
            err.column = Some(e.column());
        }
        err
    }

    /// Every primitive attribute names an accessor that exists.
    fn check_attribute_accessors(&self, root: &gltf::json::Root) -> Result<(), SceneError> {
        for (m, mesh) in root.meshes.iter().enumerate() {
            for (k, prim) in mesh.primitives.iter().enumerate() {
                for (semantic, index) in &prim.attributes {
                    if index.value() >= root.accessors.len() {
                        let name = match semantic {
                            gltf::json::validation::Checked::Valid(s) => s.to_string(),
                            gltf::json::validation::Checked::Invalid => "an invalid semantic".into(),
                        };
                        return Err(self.err(
                            SceneErrorKind::BadIndex,
                            &format!("meshes[{m}].primitives[{k}].attributes.{name}"),
                            format!(
                                "accessor {} does not exist: the file has {} accessors",
                                index.value(),
                                root.accessors.len()
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Every buffer's bytes, each at least as long as its `byteLength`.
    fn buffers<'b>(
        &self,
        doc: &gltf::Document,
        bin: Option<&'b [u8]>,
        files: &mut Vec<PathBuf>,
    ) -> Result<Vec<std::borrow::Cow<'b, [u8]>>, SceneError> {
        use std::borrow::Cow;
        let mut out = Vec::new();
        for b in doc.buffers() {
            let el = format!("buffers[{}]", b.index());
            let data: Cow<'b, [u8]> = match b.source() {
                gltf::buffer::Source::Bin => Cow::Borrowed(bin.ok_or_else(|| {
                    self.err(
                        SceneErrorKind::MissingKey,
                        &el,
                        "has no `uri` and the file has no GLB binary chunk to stand for it",
                    )
                })?),
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => Cow::Owned(
                    self.data_uri(uri).map_err(|why| self.err(SceneErrorKind::InvalidValue, &el, why))?,
                ),
                gltf::buffer::Source::Uri(uri) => {
                    let rel = percent_decode(uri)
                        .map_err(|why| self.err(SceneErrorKind::InvalidValue, &el, why))?;
                    if rel.contains("://") || Path::new(&rel).is_absolute() {
                        return Err(self.err(
                            SceneErrorKind::InvalidValue,
                            &el,
                            format!(
                                "`uri` {uri:?}: only data URIs and paths relative to the glTF file are read"
                            ),
                        ));
                    }
                    let file = self.dir.join(&rel);
                    let bytes = super::read_input(&file, super::MAX_MESH_BYTES).map_err(|e| {
                        self.err(
                            SceneErrorKind::Io,
                            &el,
                            format!("cannot read buffer file `{}`: {e}", file.display()),
                        )
                    })?;
                    files.push(file);
                    Cow::Owned(bytes)
                }
            };
            if data.len() < b.length() {
                return Err(self.err(
                    SceneErrorKind::OutOfRange,
                    &el,
                    format!("`byteLength` says {} bytes, but its data holds only {}", b.length(), data.len()),
                ));
            }
            out.push(data);
        }
        Ok(out)
    }

    /// The bytes of a base64 data URI.
    fn data_uri(&self, uri: &str) -> Result<Vec<u8>, String> {
        let Some((head, payload)) = uri.split_once(',') else {
            return Err("data URI without a `,`".into());
        };
        if !head.ends_with(";base64") {
            return Err(format!("data URI `{head},…` is not base64; beamseg reads base64 data URIs only"));
        }
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim_end())
            .map_err(|e| format!("data URI is not valid base64: {e}"))
    }

    /// Refuses files beyond the face or vertex limit from the accessor counts, before any
    /// geometry is read.
    fn check_counts(&self, doc: &gltf::Document, instances: &[Instance]) -> Result<(), SceneError> {
        let (mut faces, mut vertices) = (0u64, 0u64);
        for inst in instances {
            let node = doc.nodes().nth(inst.node).expect("instance nodes come from the document");
            let Some(m) = node.mesh() else { continue };
            if node.skin().is_some() {
                continue;
            }
            for prim in m.primitives() {
                let Some(pos) = prim.get(&gltf::Semantic::Positions) else { continue };
                let n = prim.indices().map_or(pos.count(), |a| a.count()) as u64;
                let tris = match prim.mode() {
                    Mode::Triangles => n / 3,
                    Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
                    _ => 0,
                };
                if tris == 0 {
                    continue;
                }
                faces += tris * if prim.material().double_sided() { 2 } else { 1 };
                vertices += pos.count() as u64;
                let el = format!("nodes[{}] meshes[{}].primitives[{}]", inst.node, m.index(), prim.index());
                if faces > MAX_FACES as u64 {
                    return Err(self.err(
                        SceneErrorKind::TooManyFaces,
                        &el,
                        format!(
                            "the file has more than {MAX_FACES} triangles (counted from its accessors, \
                             double-sided ones twice) by here; beamseg refuses scenes that large"
                        ),
                    ));
                }
                if vertices > MAX_GLTF_VERTICES as u64 {
                    return Err(self.err(
                        SceneErrorKind::TooManyFaces,
                        &el,
                        format!(
                            "the file's mesh instances have more than {MAX_GLTF_VERTICES} vertices by here"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Decodes `%XX` escapes of a relative URI reference.
fn percent_decode(uri: &str) -> Result<String, String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            let v = hex
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad escape in `uri` {uri:?}"))?;
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("`uri` {uri:?} is not UTF-8 once decoded"))
}
