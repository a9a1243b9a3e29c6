//! The builder: checks a parsed scene file and assembles the [`Scene`], object by object.

use super::cache::{BuiltObject, ObjectCache};
use super::context::FileContext;
use super::limits::{MAX_COORD, MAX_FACE_VERTICES, MAX_MATERIALS, MIN_REL_FACE, PARALLEL_FACES};
use super::mesh::{Mesh, MeshFace, OWN_MATERIAL};
use super::raw::RawScene;
use super::{glass, gltf, locate, objects, polygon, winding};
use crate::scene::error::Vector;
use crate::scene::{
    faces_bounds, Camera, Face, Light, Material, ObjectInfo, Plane, Scene, SceneError, SceneErrorKind,
    Settings, MAX_FACES,
};
use glam::DVec3;
use rayon::prelude::*;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

/// What the objects have added so far.
#[derive(Default)]
struct Assembly {
    /// The scene's materials, then the objects' own.
    materials: Vec<Material>,
    /// Clean convex faces.
    faces: Vec<Face>,
    /// One per object.
    objects: Vec<ObjectInfo>,
    /// Non-fatal findings.
    warnings: Vec<String>,
}

/// Validates the raw scene and assembles the [`Scene`].
pub(super) struct Builder<'a> {
    /// Shared context.
    pub(super) ctx: FileContext<'a>,
    /// Objects built by an earlier frame of an animation, and where to keep this frame's.
    pub(super) cache: Option<&'a ObjectCache>,
}

impl<'a> Builder<'a> {
    /// A builder for `text` read from `file`.
    pub(super) fn new(text: &'a str, file: &'a Path) -> Self {
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        Builder {
            ctx: FileContext { file, text, dir, materials: HashMap::new(), named_files: Default::default() },
            cache: None,
        }
    }

    /// Runs every check and builds the scene.
    pub(super) fn build(mut self, raw: &RawScene) -> Result<Scene, SceneError> {
        let toml_camera = raw.camera.as_ref().map(|c| self.camera(c)).transpose()?;
        let settings = self.settings(raw)?;
        let mut lights = raw
            .light
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let element = locate::light_element(i);
                Ok(Light {
                    position: DVec3::from(*l.position.get_ref()),
                    intensity: self.at_least(&l.intensity, 0.0, &element, "intensity")?,
                    shadows: l.shadows,
                })
            })
            .collect::<Result<Vec<_>, SceneError>>()?;
        let materials = self.materials(raw)?;
        self.ctx.materials = materials.iter().enumerate().map(|(i, m)| (m.name.clone(), i)).collect();

        let mut asm = Assembly { materials, ..Assembly::default() };
        let mut gltf_camera = None;
        let mut gltf_lights = Vec::new();
        let mut extra_sources = Vec::new();
        for (oi, obj) in raw.object.iter().enumerate() {
            let kind = obj.kind.get_ref().clone();
            let name = obj.name.as_ref().map_or_else(|| format!("{kind}#{oi}"), |n| n.get_ref().clone());
            let element = locate::object_element(Some(&name), None, oi);
            let kept =
                self.cache.and_then(|c| c.get(oi)).filter(|b| b.materials_before == asm.materials.len());
            let (x, before) = match kept {
                Some(b) => {
                    let first_face = asm.faces.len();
                    asm.materials.extend(b.own_materials.iter().cloned());
                    asm.warnings.extend(b.warnings.iter().cloned());
                    asm.faces.extend(b.faces.iter().cloned());
                    self.check_face_count(&asm, &element)?;
                    asm.objects.push(ObjectInfo { first_face, ..b.info.clone() });
                    (b.extras.clone(), None)
                }
                None => {
                    let before = (asm.materials.len(), asm.faces.len(), asm.warnings.len());
                    let (mesh, extras) = objects::build(&self.ctx, obj, &element)?;
                    if let Some(x) = &extras {
                        asm.warnings.extend(x.warnings.iter().cloned());
                    }
                    self.add_object(&mut asm, mesh, name, kind, Some(obj.kind.span()), &element)?;
                    (extras, Some(before))
                }
            };
            if let (Some(cache), Some((materials, faces, warnings))) = (self.cache, before) {
                cache.keep(oi, || BuiltObject {
                    materials_before: materials,
                    own_materials: asm.materials[materials..].to_vec(),
                    faces: asm.faces[faces..].to_vec(),
                    warnings: asm.warnings[warnings..].to_vec(),
                    info: asm.objects[oi].clone(),
                    extras: x.clone(),
                });
            }
            if let Some(x) = x {
                // The TOML's own camera and lights win; a glTF object's fill in where it has none.
                if gltf_camera.is_none() {
                    gltf_camera = x.camera;
                }
                gltf_lights.extend(x.lights);
                extra_sources.extend(x.files);
            }
        }
        let camera =
            match toml_camera.or(gltf_camera) {
                Some(c) => c,
                None => return Err(SceneError::new(
                    self.ctx.file,
                    SceneErrorKind::MissingKey,
                    "missing field `camera`: the scene needs a `[camera]` table (or a glTF object with a \
                     perspective camera)",
                )),
            };
        if lights.is_empty() {
            lights = gltf_lights;
        }
        let mut scene = self.finish(asm, camera, settings, lights)?;
        scene.sources.extend(
            raw.object.iter().filter_map(|o| o.file.as_ref().map(|f| self.ctx.dir.join(f.get_ref()))),
        );
        scene.sources.extend(extra_sources);
        scene.sources.extend(self.ctx.named_files.take());
        Ok(scene)
    }

    /// A bare glTF file as the whole scene: its camera (required), its lights (or one at the eye),
    /// its materials and the TOML defaults for everything else.
    pub(super) fn build_gltf(self) -> Result<Scene, SceneError> {
        let (mesh, extras) = gltf::read(self.ctx.file, None)?;
        let Some(camera) = extras.camera else {
            return Err(SceneError::new(
                self.ctx.file,
                SceneErrorKind::MissingKey,
                "the glTF file has no perspective camera in its default scene; write a TOML scene with a \
                 `[camera]` table and the file as an object (`type = \"gltf\"`, `file = \"...\"`)",
            ));
        };
        let mut asm = Assembly { warnings: extras.warnings, ..Assembly::default() };
        let name =
            self.ctx.file.file_stem().map_or_else(|| "gltf".into(), |s| s.to_string_lossy().into_owned());
        let element = locate::object_element(Some(&name), None, 0);
        self.add_object(&mut asm, mesh, name, "gltf".into(), None, &element)?;
        let mut lights = extras.lights;
        if lights.is_empty() {
            // A light at the eye leaves nothing it lights in shadow, and with intensity d² it
            // gives a white face at the scene's centre, facing the eye, the value 1.
            let crate::geometry::Aabb { lo, hi } = faces_bounds(&asm.faces);
            let d2 = camera.eye.distance_squared(0.5 * (lo + hi)).max(f64::MIN_POSITIVE);
            lights.push(Light { position: camera.eye, intensity: DVec3::splat(d2), shadows: false });
            asm.warnings.push(self.ctx.warning(
                "KHR_lights_punctual",
                None,
                &format!("the glTF file has no lights: one is put at the camera, of intensity {d2:.4}"),
            ));
        }
        let settings = Settings { max_level: 3, ambient: DVec3::splat(0.1), background: DVec3::ZERO };
        let mut scene = self.finish(asm, camera, settings, lights)?;
        scene.sources.extend(extras.files);
        Ok(scene)
    }

    /// Turns an object's polygons into clean convex faces and records the object: its own
    /// materials join the scene's, closed solids have their winding checked, and the face limit
    /// holds after it.
    fn add_object(
        &self,
        asm: &mut Assembly,
        mut mesh: Mesh,
        name: String,
        kind: String,
        span: Option<Range<usize>>,
        element: &str,
    ) -> Result<(), SceneError> {
        let oi = asm.objects.len();
        self.join_materials(asm, &mut mesh, element, span.clone())?;
        let closure = winding::check_winding(&self.ctx, &mesh, element, span.clone())?;
        glass::check_closed(&self.ctx, &mesh, closure, &asm.materials, element, span.clone())?;
        let closed = closure.is_closed();
        let first_face = asm.faces.len();
        // Faces are cleaned on all cores (a million-face mesh spent most of its load here), then
        // taken in order, so that the first bad face is the one reported. A small object stays on
        // this thread: handing six faces to the pool cost more than cleaning them (a box scene's
        // frames spent most of their scene build waking the pool).
        let clean = |f: &MeshFace| {
            (f.idx.len() <= MAX_FACE_VERTICES).then(|| {
                let pts: Vec<DVec3> = f.idx.iter().map(|&i| mesh.vertices[i]).collect();
                polygon::clean_face(&pts)
            })
        };
        let cleaned: Vec<Option<Result<polygon::Cleaned, polygon::FaceIssue>>> =
            if mesh.faces.len() >= PARALLEL_FACES {
                mesh.faces.par_iter().map(clean).collect()
            } else {
                mesh.faces.iter().map(clean).collect()
            };
        for (f, outcome) in mesh.faces.iter().zip(cleaned) {
            let span = f.span.clone().or_else(|| span.clone());
            let Some(outcome) = outcome else {
                return Err(self.ctx.err(
                    SceneErrorKind::OutOfRange,
                    &format!("{element} face {}", f.label),
                    span,
                    format!(
                        "a face of {} vertices; beamseg accepts at most {MAX_FACE_VERTICES} per face \
                         (split it, or give the mesh as triangles)",
                        f.idx.len()
                    ),
                ));
            };
            match outcome {
                Ok(c) => asm.faces.extend(c.pieces.into_iter().map(|vertices| Face {
                    plane: Plane { normal: c.normal, d: c.normal.dot(vertices[0]) },
                    vertices,
                    material: f.material,
                    object: oi,
                })),
                Err(issue) => {
                    let face_el = format!("{element} face {}", f.label);
                    asm.warnings.push(self.face_issue(issue, &face_el, span)?);
                }
            }
        }
        self.check_face_count(asm, element)?;
        let convex_solid = closed && is_convex_solid(&asm.faces[first_face..]);
        asm.objects.push(ObjectInfo {
            name,
            kind,
            first_face,
            face_count: asm.faces.len() - first_face,
            convex_solid,
        });
        Ok(())
    }

    /// The error for a scene of more than [`MAX_FACES`] faces once `element` is in.
    fn check_face_count(&self, asm: &Assembly, element: &str) -> Result<(), SceneError> {
        if asm.faces.len() > MAX_FACES {
            return Err(self.ctx.err(
                SceneErrorKind::TooManyFaces,
                element,
                None,
                format!(
                    "the scene has more than {MAX_FACES} faces after this object; beamseg refuses \
                     scenes that large (their GPU tables would exceed the per-buffer limit)"
                ),
            ));
        }
        Ok(())
    }

    /// An object's own materials (an OBJ's MTL, a glTF's) join the scene's, numbered after them.
    fn join_materials(
        &self,
        asm: &mut Assembly,
        mesh: &mut Mesh,
        element: &str,
        span: Option<Range<usize>>,
    ) -> Result<(), SceneError> {
        if mesh.own_materials.is_empty() {
            return Ok(());
        }
        if asm.materials.len() + mesh.own_materials.len() > MAX_MATERIALS {
            return Err(self.ctx.err(
                SceneErrorKind::TooManyFaces,
                element,
                span,
                format!("more than {MAX_MATERIALS} materials with this object's own"),
            ));
        }
        let base = asm.materials.len();
        asm.materials.append(&mut mesh.own_materials);
        for f in &mut mesh.faces {
            if f.material >= OWN_MATERIAL {
                f.material = base + (f.material - OWN_MATERIAL);
            }
        }
        Ok(())
    }

    /// What a face that cannot be taken as it is means: a degenerate one is dropped with the
    /// warning returned, the others are errors naming the face.
    fn face_issue(
        &self,
        issue: polygon::FaceIssue,
        face_el: &str,
        span: Option<Range<usize>>,
    ) -> Result<String, SceneError> {
        let (kind, message) = match issue {
            polygon::FaceIssue::Degenerate(why) => {
                return Ok(self.ctx.warning(face_el, span, &format!("dropped degenerate face: {why}")))
            }
            polygon::FaceIssue::NonPlanar { deviation, tolerance } => (
                SceneErrorKind::NonPlanarFace,
                format!(
                    "face is not planar: a vertex lies {deviation:.3e} from the face's plane \
                     (tolerance {tolerance:.3e} = {:e} x face diameter)",
                    polygon::PLANAR_REL
                ),
            ),
            polygon::FaceIssue::SelfIntersecting(why) => (
                SceneErrorKind::SelfIntersectingFace,
                format!("face boundary is not a simple polygon: {why}"),
            ),
            polygon::FaceIssue::NonFinite => (
                SceneErrorKind::InvalidNumber,
                "vertex coordinates are too large to compute with (they overflow f64)".to_owned(),
            ),
        };
        Err(self.ctx.err(kind, face_el, span, message))
    }

    /// The checks on the whole scene (some face, the `f32` range) and the [`Scene`]; its sources
    /// start with the scene file.
    fn finish(
        &self,
        asm: Assembly,
        camera: Camera,
        settings: Settings,
        lights: Vec<Light>,
    ) -> Result<Scene, SceneError> {
        let Assembly { materials, faces, objects, warnings } = asm;
        if faces.is_empty() {
            return Err(SceneError::new(
                self.ctx.file,
                SceneErrorKind::EmptyScene,
                format!(
                    "the scene has no faces ({} object{}, {} degenerate face{} dropped)",
                    objects.len(),
                    if objects.len() == 1 { "" } else { "s" },
                    warnings.len(),
                    if warnings.len() == 1 { "" } else { "s" },
                ),
            ));
        }
        self.check_range(&camera, &lights, &faces, &objects)?;
        glass::check_scene(&self.ctx, &camera, &faces, &objects, &materials)?;
        // The files this scene was read from: outputs must never replace them.
        let sources = vec![self.ctx.file.to_owned()];
        Ok(Scene { camera, settings, lights, materials, faces, objects, warnings, sources })
    }

    /// The dynamic range `f32` GPU arithmetic supports: every coordinate within [`MAX_COORD`],
    /// and every face at least [`MIN_REL_FACE`] of the scene's size seen from the eye.
    fn check_range(
        &self,
        camera: &Camera,
        lights: &[Light],
        faces: &[Face],
        objects: &[ObjectInfo],
    ) -> Result<(), SceneError> {
        let far = |v: DVec3| v.abs().max_element() > MAX_COORD;
        let range_err = |element: &str, what: String| {
            self.ctx.err(
                SceneErrorKind::OutOfRange,
                element,
                None,
                format!("{what}; beamseg computes in f32 on the GPU and supports coordinates within ±{MAX_COORD:e}"),
            )
        };
        if far(camera.eye) || far(camera.look_at) {
            return Err(range_err(
                "camera",
                format!("eye {} / look_at {} is too far out", Vector(camera.eye), Vector(camera.look_at)),
            ));
        }
        for (i, l) in lights.iter().enumerate() {
            if far(l.position) {
                return Err(range_err(
                    &locate::light_element(i),
                    format!("position {} is too far out", Vector(l.position)),
                ));
            }
        }
        let crate::geometry::Aabb { lo, hi } = crate::scene::faces_bounds(faces);
        let face_name = |f: &Face| locate::object_element(Some(&objects[f.object].name), None, f.object);
        if let Some(f) = faces.iter().find(|f| f.vertices.iter().any(|&v| far(v))) {
            return Err(range_err(&face_name(f), "a vertex is too far out (after the transform)".into()));
        }
        // The scene's size seen from the eye: the faces' box, plus how far the eye is from it.
        let extent = (hi - lo).length();
        let eye_gap = (camera.eye - camera.eye.clamp(lo, hi)).length();
        let size = extent + eye_gap;
        let min_face = MIN_REL_FACE * size;
        if let Some(f) = faces.iter().find(|f| polygon::diameter(&f.vertices) < min_face) {
            return Err(self.ctx.err(
                SceneErrorKind::OutOfRange,
                &face_name(f),
                None,
                format!(
                    "a face {:.3e} across is too small beside a scene {size:.3e} across seen from the eye \
                     (f32 keeps about 7 digits: faces must be at least {MIN_REL_FACE:e} of that); scale the \
                     small object up or move the eye closer",
                    polygon::diameter(&f.vertices)
                ),
            ));
        }
        Ok(())
    }
}

/// Objects with more faces than this are not checked for convexity (the check is quadratic).
const CONVEX_CHECK_MAX_FACES: usize = 256;

/// Whether the faces of a closed, outward solid bound a convex one: every vertex on or behind
/// every face's plane (to 1e-9 of the solid's size).
fn is_convex_solid(faces: &[Face]) -> bool {
    if faces.is_empty() || faces.len() > CONVEX_CHECK_MAX_FACES {
        return false;
    }
    let crate::geometry::Aabb { lo, hi } = faces_bounds(faces);
    let tol = 1e-9 * (hi - lo).length();
    faces.iter().all(|f| faces.iter().flat_map(|g| &g.vertices).all(|&v| f.plane.distance(v) <= tol))
}
