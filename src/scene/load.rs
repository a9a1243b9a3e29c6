//! Scene file loading: TOML → validated [`Scene`] with planar convex faces.
//!
//! Three passes over the text: a spanned syntax tree (syntax errors, NaN/Inf literals, and naming
//! the element behind any later serde error), serde into [`raw`] structs that keep spans, and
//! validation that builds the scene and points at the offending value on failure.

//!
//! This file is the entry and the file I/O; `animation` builds a file's frames (with `cache`, the
//! objects built once for all of them), `builder` checks and assembles a scene (`tables` its
//! camera, settings and materials), `objects` builds each object into a `mesh` (`shapes` the
//! built-in kinds, `obj` and `gltf` the files), and `limits` holds what the loader accepts.

mod animation;
mod builder;
mod cache;
mod context;
mod glass;
mod gltf;
mod keyframes;
mod limits;
mod locate;
mod mesh;
mod obj;
mod objects;
mod polygon;
mod raw;
mod shapes;
mod tables;
mod winding;

pub use animation::Animation;
pub use limits::{
    MAX_COORD, MAX_FACE_VERTICES, MAX_FOV, MAX_FRAMES, MAX_MATERIALS, MAX_MESH_BYTES, MAX_OBJECTS,
    MAX_SCENE_BYTES, MIN_REL_FACE,
};

use super::*;
use builder::Builder;
use raw::RawScene;
use std::path::Path;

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
