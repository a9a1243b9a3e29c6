//! Scene file loading: TOML → validated [`Scene`] with planar convex faces.
//!
//! Three passes over the text: a spanned syntax tree (syntax errors, NaN/Inf literals, and naming
//! the element behind any later serde error), serde into [`raw`] structs that keep spans, and
//! validation that builds the scene and points at the offending value on failure.

mod gltf;
mod keyframes;
mod locate;
mod obj;
mod objects;
mod polygon;
mod raw;
mod tables;
mod winding;

use super::error::write_located;
use super::*;
use glam::DVec3;
use raw::{RawScene, Str};
use rayon::prelude::*;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Reads and parses the scene file at `path`: a TOML scene (relative OBJ and glTF paths are
/// resolved against its directory), or a bare glTF 2.0 file (`.gltf`, `.glb`) with the defaults
/// of docs/scene-format.md.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    if is_gltf(path) {
        return Builder::new("", path).build_gltf();
    }
    parse_scene(&read_scene_text(path)?, path)
}

/// Whether `path` names a bare glTF file (`.gltf`, `.glb`).
fn is_gltf(path: &Path) -> bool {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    matches!(ext.as_deref(), Some("gltf" | "glb"))
}

/// The text of the TOML scene file at `path` (a regular file of at most `MAX_SCENE_BYTES`).
fn read_scene_text(path: &Path) -> Result<String, SceneError> {
    let bytes = read_input(path, MAX_SCENE_BYTES).map_err(|e| {
        SceneError::new(path, SceneErrorKind::Io, format!("cannot read scene file `{}`: {e}", path.display()))
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        SceneError::new(
            path,
            SceneErrorKind::Io,
            format!("scene file `{}` is not UTF-8 text: {e}", path.display()),
        )
    })?;
    Ok(text)
}

/// Most frames one animation run renders, given or counted from the keyframes.
pub const MAX_FRAMES: u32 = 100_000;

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

/// What building one object added to the scene, kept for the frames that build it the same.
#[derive(Clone, Debug)]
struct BuiltObject {
    /// Materials the scene had before the object's own joined them.
    materials_before: usize,
    /// The object's own materials (an OBJ's MTL, a glTF's).
    own_materials: Vec<Material>,
    /// Its clean convex faces.
    faces: Vec<Face>,
    /// The findings its build added (a glTF's, dropped faces).
    warnings: Vec<String>,
    /// Its entry (`first_face` is set where it is added).
    info: ObjectInfo,
    /// A glTF object's camera, lights and files.
    extras: Option<gltf::GltfExtras>,
}

/// The objects of an animation that no keyframe names: the same in every frame, so built once.
#[derive(Debug, Default)]
struct ObjectCache {
    /// Per object: whether it may be kept (no keyframe names it).
    still: Vec<bool>,
    /// Per object: its build, once made.
    built: std::sync::Mutex<Vec<Option<std::sync::Arc<BuiltObject>>>>,
}

impl ObjectCache {
    /// A cache for the objects of `raw` that no keyframe names.
    fn new(raw: &RawScene) -> ObjectCache {
        let still: Vec<bool> = keyframes::keyed_objects(raw).into_iter().map(|k| !k).collect();
        let built = std::sync::Mutex::new(vec![None; still.len()]);
        ObjectCache { still, built }
    }

    /// The build of object `oi`, if kept.
    fn get(&self, oi: usize) -> Option<std::sync::Arc<BuiltObject>> {
        self.built.lock().unwrap_or_else(|e| e.into_inner()).get(oi)?.clone()
    }

    /// Keeps the build of object `oi`, if it may be kept.
    fn keep(&self, oi: usize, built: impl FnOnce() -> BuiltObject) {
        if self.still.get(oi) == Some(&true) {
            let mut all = self.built.lock().unwrap_or_else(|e| e.into_inner());
            all[oi] = Some(std::sync::Arc::new(built()));
        }
    }

    /// How many objects are kept.
    fn kept(&self) -> usize {
        self.built.lock().unwrap_or_else(|e| e.into_inner()).iter().filter(|b| b.is_some()).count()
    }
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

/// Reads an input file: only a regular file (after symlinks), and at most `limit` bytes, so that
/// `/dev/zero`, a FIFO or a growing file never hangs or exhausts memory.
pub(crate) fn read_input(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file (a device, FIFO or directory): refused".into());
    }
    if meta.len() > limit {
        return Err(format!("{} bytes, more than the limit of {limit}", meta.len()));
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(format!("grew past the limit of {limit} bytes while being read"));
    }
    Ok(bytes)
}

/// Parses scene text; `file` names it in messages and anchors relative OBJ paths. A scene with
/// `[[keyframe]]`s is built at frame 0 (see [`Animation`]).
pub fn parse_scene(text: &str, file: &Path) -> Result<Scene, SceneError> {
    let raw = parse_raw(text, file)?;
    if raw.keyframe.is_empty() {
        return Builder::new(text, file).build(&raw);
    }
    Builder::new(text, file).build(&keyframes::apply(&raw, 0.0))
}

/// Parses and checks scene text into the file's structs, keyframes included.
fn parse_raw(text: &str, file: &Path) -> Result<RawScene, SceneError> {
    let doc = toml::de::DeTable::parse(text).map_err(|e| {
        let mut msg = e.message().trim().to_string();
        // toml says "duplicate key" without the key: name it from the text it points at.
        if msg.starts_with("duplicate key") {
            if let Some(key) = e.span().and_then(|r| text.get(r)).map(|k| {
                k.split(['=', '\n']).next().unwrap_or("").trim().trim_matches(['[', ']']).trim().to_string()
            }) {
                if !key.is_empty() {
                    msg = format!("duplicate key `{key}`");
                }
            }
        }
        SceneError::new(file, SceneErrorKind::Syntax, msg).at_span(text, e.span())
    })?;
    // serde hands NaN and Inf over like any other number, so they are caught on the syntax tree.
    if let Some(nf) = locate::first_non_finite(&doc) {
        let mut err = SceneError::new(
            file,
            SceneErrorKind::InvalidNumber,
            format!("`{}` = {} is not a finite number", locate::path_string(&nf.path), nf.text),
        )
        .at_offset(text, nf.span.start);
        err.element = locate::element_of(&doc, &nf.path);
        return Err(err);
    }
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let message = e.message().trim().to_string();
        let kind = if message.starts_with("unknown field") {
            SceneErrorKind::UnknownKey
        } else if message.starts_with("missing field") {
            SceneErrorKind::MissingKey
        } else {
            SceneErrorKind::InvalidValue
        };
        // An empty span at offset 0 is how serde blames the document as a whole (a missing
        // top-level table): there is no line to show and no element to name.
        let span = e.span().filter(|s| !(s.start == 0 && s.is_empty()));
        let mut err = SceneError::new(file, kind, message).at_span(text, span.clone());
        err.element = span.and_then(|s| locate::element_of(&doc, &locate::path_at(&doc, s.start)));
        err
    })?;
    for (what, count, limit) in
        [("objects", raw.object.len(), MAX_OBJECTS), ("materials", raw.material.len(), MAX_MATERIALS)]
    {
        if count > limit {
            return Err(SceneError::new(
                file,
                SceneErrorKind::TooManyFaces,
                format!(
                    "the scene has {count} {what}, more than the limit of {limit}: put large geometry in \
                     OBJ meshes (one object each), whose faces count towards the {MAX_FACES}-face limit"
                ),
            ));
        }
    }
    keyframes::check(&raw, text, file)?;
    Ok(raw)
}

/// Most `[[object]]`s a scene file may have (each costs kilobytes to build; meshes hold faces).
pub const MAX_OBJECTS: usize = 100_000;

/// Most materials a scene file may define.
pub const MAX_MATERIALS: usize = 10_000;

/// What the object builders need to name materials and report errors.
struct FileContext<'a> {
    /// The scene file, for messages.
    file: &'a Path,
    /// Its text, for turning spans into line:column.
    text: &'a str,
    /// Directory that relative OBJ paths start from.
    dir: PathBuf,
    /// Material name → index into the scene's materials.
    materials: HashMap<String, usize>,
    /// Files its objects name beyond their own `file` (an OBJ's `mtllib` libraries, read or not):
    /// inputs that no output may replace, added to the scene's sources.
    named_files: std::cell::RefCell<Vec<PathBuf>>,
}

impl FileContext<'_> {
    /// An error about `element` located at `span`.
    fn err(
        &self,
        kind: SceneErrorKind,
        element: &str,
        span: Option<Range<usize>>,
        msg: impl Into<String>,
    ) -> SceneError {
        SceneError::new(self.file, kind, msg).with_element(element).at_span(self.text, span)
    }

    /// A warning line in the same `FILE:LINE:COL: ELEMENT: message` form as errors.
    fn warning(&self, element: &str, span: Option<Range<usize>>, msg: &str) -> String {
        let (line, column) = match span {
            Some(s) => {
                let (l, c) = super::error::line_column(self.text, s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = write_located(&mut out, self.file, line, column, Some(element), msg);
        out
    }

    /// Index of the material called `name`, or an UnknownMaterial error at its span.
    fn material(&self, name: &Str, element: &str) -> Result<usize, SceneError> {
        self.materials.get(name.get_ref()).copied().ok_or_else(|| {
            let mut known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
            known.sort_unstable();
            let defined = if known.is_empty() { "none".to_string() } else { known.join(", ") };
            self.err(
                SceneErrorKind::UnknownMaterial,
                element,
                Some(name.span()),
                format!("unknown material `{}` (defined: {defined})", name.get_ref()),
            )
        })
    }
}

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
struct Builder<'a> {
    /// Shared context.
    ctx: FileContext<'a>,
    /// Objects built by an earlier frame of an animation, and where to keep this frame's.
    cache: Option<&'a ObjectCache>,
}

impl<'a> Builder<'a> {
    /// A builder for `text` read from `file`.
    fn new(text: &'a str, file: &'a Path) -> Self {
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        Builder {
            ctx: FileContext { file, text, dir, materials: HashMap::new(), named_files: Default::default() },
            cache: None,
        }
    }

    /// Runs every check and builds the scene.
    fn build(mut self, raw: &RawScene) -> Result<Scene, SceneError> {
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
    fn build_gltf(self) -> Result<Scene, SceneError> {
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
        mut mesh: objects::Mesh,
        name: String,
        kind: String,
        span: Option<Range<usize>>,
        element: &str,
    ) -> Result<(), SceneError> {
        let oi = asm.objects.len();
        self.join_materials(asm, &mut mesh, element, span.clone())?;
        let closed = winding::check_winding(&self.ctx, &mesh, element, span.clone())?;
        let first_face = asm.faces.len();
        // Faces are cleaned on all cores (a million-face mesh spent most of its load here), then
        // taken in order, so that the first bad face is the one reported. A small object stays on
        // this thread: handing six faces to the pool cost more than cleaning them (a box scene's
        // frames spent most of their scene build waking the pool).
        let clean = |f: &objects::MeshFace| {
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
        mesh: &mut objects::Mesh,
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
            if f.material >= objects::OWN_MATERIAL {
                f.material = base + (f.material - objects::OWN_MATERIAL);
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
                format!("eye {} / look_at {} is too far out", camera.eye, camera.look_at),
            ));
        }
        for (i, l) in lights.iter().enumerate() {
            if far(l.position) {
                return Err(range_err(
                    &locate::light_element(i),
                    format!("position {} is too far out", l.position),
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
