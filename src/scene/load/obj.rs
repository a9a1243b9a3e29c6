//! Wavefront OBJ meshes (and their MTL materials) as scene objects: tobj parses, a line scan
//! of our own names the first line tobj would mis-read.

use super::context::{require, FileContext};
use super::mesh::{Closure, Label, Mesh, MeshFace, OWN_MATERIAL};
use super::raw::RawObject;
use crate::scene::error::Vector;
use crate::scene::{SceneError, SceneErrorKind, MAX_FACES};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// A Wavefront OBJ file, polygons kept as polygons.
pub(super) fn obj_mesh(
    ctx: &FileContext<'_>,
    obj: &RawObject,
    kind: &str,
    element: &str,
    material: usize,
) -> Result<Mesh, SceneError> {
    let file = require(ctx, &obj.file, "file", kind, element, obj)?;
    let path = ctx.dir.join(file.get_ref());
    let obj_err = |msg: String| ctx.err(SceneErrorKind::ObjFile, element, Some(file.span()), msg);
    // Materials come from the scene file unless `obj_materials` asks for the OBJ's own libraries.
    let own = obj.obj_materials.as_ref().is_some_and(|b| *b.get_ref());
    let (models, own_materials) = read_obj(&path, file.get_ref(), own, &obj_err, &ctx.named_files)?;
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = vertices.len();
        if let Some(k) = m.positions.iter().position(|v| !v.is_finite()) {
            return Err(obj_err(format!(
                "OBJ file `{}`: vertex {} of object `{}` has a coordinate that is not a finite number ({})",
                path.display(),
                vertices.len() + k / 3 + 1,
                model.name,
                m.positions[k]
            )));
        }
        vertices
            .extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        let nv = m.positions.len() / 3;
        let arities: Vec<usize> = if m.face_arities.is_empty() {
            vec![3; m.indices.len() / 3]
        } else {
            m.face_arities.iter().map(|&a| a as usize).collect()
        };
        if faces.len() + arities.len() > MAX_FACES {
            return Err(ctx.err(
                SceneErrorKind::TooManyFaces,
                element,
                Some(file.span()),
                format!(
                    "OBJ file `{}` has more than {MAX_FACES} faces; beamseg refuses scenes that large \
                     (their GPU tables would exceed the per-buffer limit)",
                    path.display()
                ),
            ));
        }
        let mut at = 0;
        for arity in arities {
            let Some(ids) = m.indices.get(at..at + arity) else {
                return Err(obj_err(format!("OBJ file `{}` has a truncated face list", path.display())));
            };
            at += arity;
            let fi = faces.len();
            if arity < 3 {
                return Err(ctx.err(
                    SceneErrorKind::BadIndex,
                    &format!("{element} face {fi}"),
                    Some(file.span()),
                    format!("OBJ file `{}`: face with {arity} vertices", path.display()),
                ));
            }
            if let Some(bad) = ids.iter().find(|&&i| i as usize >= nv) {
                return Err(ctx.err(
                    SceneErrorKind::BadIndex,
                    &format!("{element} face {fi}"),
                    Some(file.span()),
                    format!("OBJ file `{}`: vertex index {bad} out of range ({nv} vertices)", path.display()),
                ));
            }
            faces.push(MeshFace {
                idx: ids.iter().map(|&i| base + i as usize).collect(),
                material: match m.material_id {
                    Some(k) if k < own_materials.len() => OWN_MATERIAL + k,
                    _ => material,
                },
                label: Label::Index(fi),
                span: None,
            });
        }
    }
    Ok(Mesh { vertices, faces, closure: Closure::IfClosed, own_materials })
}

/// Reads and parses an OBJ file (and, with `own`, its material libraries as beamseg materials).
/// `obj_err` makes an error at the object's `file` key.
/// Every material library the OBJ names is added to `named` (read or not: outputs must not replace it).
fn read_obj(
    path: &Path,
    file_name: &str,
    own: bool,
    obj_err: &dyn Fn(String) -> SceneError,
    named: &std::cell::RefCell<Vec<PathBuf>>,
) -> Result<(Vec<tobj::Model>, Vec<crate::scene::Material>), SceneError> {
    let bytes = super::read_input(path, super::MAX_MESH_BYTES)
        .map_err(|e| obj_err(format!("cannot read OBJ file `{}`: {e}", path.display())))?;
    // tobj drops faces of fewer than 3 vertices silently and reports parse errors without a line:
    // a scan of our own names the line first. It runs beside tobj's parse (a third of a 1M-face
    // load before), and its finding wins over whatever tobj made of the file.
    // The struct update keeps this compiling when another crate turns on tobj's optional fields.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let obj_dir = path.parent().map_or_else(|| PathBuf::from("."), |d| d.to_path_buf());
    let mtl_problem: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    let libraries: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let set_problem = |why: String| *mtl_problem.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
    // A UTF-8 byte-order mark would be read as part of the first line's keyword.
    let bytes = match bytes.strip_prefix(&[0xef, 0xbb, 0xbf]) {
        Some(rest) => rest.to_vec(),
        None => bytes,
    };
    let bytes = normalised_obj(bytes);
    let (problem, parsed) = rayon::join(
        || obj_first_problem(&bytes),
        || {
            tobj::load_obj_buf(&mut bytes.as_slice(), &options, |lib| {
                let lib_path = obj_dir.join(lib);
                libraries.lock().unwrap_or_else(|e| e.into_inner()).push(lib_path.clone());
                if !own {
                    return Err(tobj::LoadError::GenericFailure);
                }
                match super::read_input(&lib_path, super::MAX_SCENE_BYTES) {
                    // tobj panics on a colour line of fewer than three numbers and names no line
                    // in its errors: our scan names the line first.
                    Ok(text) => match mtl_first_problem(&text) {
                        Some((line, why)) => {
                            set_problem(format!(
                                "material library `{}` line {line}: {why}",
                                lib_path.display()
                            ));
                            Err(tobj::LoadError::MaterialParseError)
                        }
                        None => tobj::load_mtl_buf(&mut text.as_slice()).inspect_err(|e| {
                            set_problem(format!(
                                "cannot parse material library `{}`: {e}",
                                lib_path.display()
                            ));
                        }),
                    },
                    Err(e) => {
                        set_problem(format!("cannot read material library `{}`: {e}", lib_path.display()));
                        Err(tobj::LoadError::OpenFileFailed)
                    }
                }
            })
        },
    );
    named.borrow_mut().extend(libraries.into_inner().unwrap_or_else(|e| e.into_inner()));
    if let Some((line, why)) = problem {
        return Err(obj_err(format!("OBJ file `{}` line {line}: {why}", path.display())));
    }
    let (models, mtl) =
        parsed.map_err(|e| obj_err(format!("cannot parse OBJ file `{}`: {e}", path.display())))?;
    let own_materials = if own {
        if let Some(why) = mtl_problem.into_inner().unwrap_or_else(|e| e.into_inner()) {
            return Err(obj_err(format!("OBJ file `{}` (`obj_materials = true`): {why}", path.display())));
        }
        let mtl = mtl.unwrap_or_default();
        mtl.iter().map(|m| mtl_material(m, file_name).map_err(obj_err)).collect::<Result<Vec<_>, _>>()?
    } else {
        Vec::new()
    };
    Ok((models, own_materials))
}

/// A beamseg material from an MTL material (`obj_materials = true`): `Kd` is the diffuse colour;
/// `illum` 3, 5 or 7, or `Ks` with `Ns` ≥ 1000, makes a mirror with `ks` = the largest component of
/// `Ks` and `tint` = `Ks` / `ks` (a zero `Ks` stays diffuse); `illum` 4, 6 or 7 with `Ni` makes
/// glass of that index (before the mirror rule), tinted by `Tf`. Named `NAME (FILE)`.
fn mtl_material(m: &tobj::Material, file: &str) -> Result<crate::scene::Material, String> {
    let name = format!("{} ({file})", m.name);
    let unit = |what: &str, v: [f32; 3]| -> Result<DVec3, String> {
        let d = DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
        if d.is_finite() && d.min_element() >= 0.0 && d.max_element() <= 1.0 {
            Ok(d)
        } else {
            Err(format!("material `{}` in its MTL: `{what}` {} must be in [0, 1]", m.name, Vector(d)))
        }
    };
    let color = match m.diffuse {
        Some(kd) => unit("Kd", kd)?,
        None => DVec3::splat(0.8),
    };
    // Glass: `illum` 4, 6 or 7 (the transparent models) with an index of refraction `Ni`; its
    // transmittance per crossing is `Tf` where given.
    if let (Some(4 | 6 | 7), Some(ni)) = (m.illumination_model, m.optical_density) {
        let ior = f64::from(ni);
        if !crate::scene::ior_in_range(ior) {
            return Err(format!(
                "material `{}` in its MTL: `Ni` {ior} must be in (1, {}] for glass (illum {})",
                m.name,
                crate::scene::MAX_IOR,
                m.illumination_model.unwrap_or(0)
            ));
        }
        let tint = match m.unknown_param.get("Tf") {
            Some(tf) => {
                let v: Vec<f32> = tf.split_whitespace().filter_map(|w| w.parse().ok()).collect();
                match v[..] {
                    [t] => unit("Tf", [t; 3])?,
                    [r, g, b] => unit("Tf", [r, g, b])?,
                    _ => {
                        return Err(format!(
                            "material `{}` in its MTL: `Tf` needs 1 or 3 numbers: `{tf}`",
                            m.name
                        ))
                    }
                }
            }
            None => DVec3::ONE,
        };
        return Ok(crate::scene::Material::glass(name, crate::scene::Glass { ior, tint }));
    }
    let specular = m.specular.map(|ks| unit("Ks", ks)).transpose()?.unwrap_or(DVec3::ZERO);
    let shiny = m.shininess.is_some_and(|ns| ns >= 1000.0);
    let mirror_illum = matches!(m.illumination_model, Some(3 | 5 | 7));
    let ks = specular.max_element();
    let diffuse = crate::scene::Material::diffuse(name, color);
    if (mirror_illum || shiny) && ks > 0.0 {
        Ok(crate::scene::Material { ks, tint: specular / ks, ..diffuse })
    } else {
        Ok(diffuse)
    }
}

/// The keywords whose argument tobj reads as the rest of the line after the first space (a name:
/// a library file, a material, an object or a group).
const NAME_KEYWORDS: [&str; 4] = ["mtllib", "usemtl", "o", "g"];

/// A line rewritten for tobj, or `None` where tobj reads it as it is:
/// - a texture coordinate of one number (`vt u`, valid OBJ) is given a second (`vt u 0`), which
///   tobj requires (beamseg reads no texture coordinates);
/// - a name line (`mtllib`, `usemtl`, `o`, `g`) indented or with a tab (or other whitespace than
///   one space) after its keyword becomes `KEY NAME`: tobj splits those at the first space, so
///   `usemtl<TAB>red` was a "material parse error" and `  usemtl red` asked for the material
///   `usemtl red`. OBJ allows any blanks between words;
/// - a line element (`l`) becomes an empty line: tobj reads one of three or more vertices as a
///   face (a polyline `l 1 2 3` was a triangle), and beamseg renders no lines.
fn normalised_line(line: &[u8]) -> Option<Vec<u8>> {
    // Most lines are vertices and faces: only lines that can be one of these are looked at closer.
    let start = line.trim_ascii_start();
    let candidate = match start.first() {
        Some(b'v') => start.starts_with(b"vt"),
        Some(b'm' | b'u' | b'o' | b'g' | b'l') => true,
        _ => false,
    };
    if !candidate {
        return None;
    }
    let (body, cr) = match line.strip_suffix(b"\r") {
        Some(body) => (body, &b"\r"[..]),
        None => (line, &b""[..]),
    };
    // Text that is not UTF-8 is left for the line scan to name.
    let text = std::str::from_utf8(body).ok()?;
    let key = text.split_whitespace().next()?;
    let rest = text.trim_start()[key.len()..].trim();
    let rewritten = if key == "vt" {
        let mut w = text.split('#').next().unwrap_or("").split_whitespace().skip(1);
        match (w.next(), w.next()) {
            (Some(u), None) => format!("vt {u} 0"),
            _ => return None,
        }
    } else if key == "l" {
        String::new()
    } else if NAME_KEYWORDS.contains(&key) {
        let canonical = format!("{key} {rest}");
        if canonical == text {
            return None;
        }
        canonical
    } else {
        return None;
    };
    Some([rewritten.as_bytes(), cr].concat())
}

/// `bytes` with every line that tobj would mis-read rewritten ([`normalised_line`]), one line for
/// one line, so that line numbers stay those of the file. The bytes as they are where no line
/// needs it.
fn normalised_obj(bytes: Vec<u8>) -> Vec<u8> {
    if !bytes.split(|&b| b == b'\n').any(|l| normalised_line(l).is_some()) {
        return bytes;
    }
    let mut out = Vec::with_capacity(bytes.len() + 64);
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if i > 0 {
            out.push(b'\n');
        }
        match normalised_line(line) {
            Some(new) => out.extend_from_slice(&new),
            None => out.extend_from_slice(line),
        }
    }
    out
}

/// The first line of an MTL file that tobj would refuse or panic on, and why: a colour (`Ka`,
/// `Kd`, `Ks`, `Ke`) without three numbers, a scalar (`Ns`, `Ni`, `d`) without a number, an
/// `illum` that is not a whole number, a `newmtl` without a name, or text that is not UTF-8.
fn mtl_first_problem(bytes: &[u8]) -> Option<(usize, String)> {
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let Ok(line) = std::str::from_utf8(raw) else {
            return Some((k + 1, "the line is not UTF-8 text".to_owned()));
        };
        let line = line.trim();
        let mut words = line.split_whitespace();
        let key = words.next();
        let numbers = |n: usize| {
            let w: Vec<&str> = words.clone().take(n).collect();
            w.len() == n && w.iter().all(|x| x.parse::<f32>().is_ok())
        };
        let why = match key {
            Some(c @ ("Ka" | "Kd" | "Ks" | "Ke")) if !numbers(3) => {
                format!("`{c}` needs three numbers (red, green, blue): `{line}`")
            }
            Some(c @ ("Ns" | "Ni" | "d")) if !numbers(1) => format!("`{c}` needs a number: `{line}`"),
            Some("illum") if words.next().is_none_or(|w| w.parse::<u8>().is_err()) => {
                format!("`illum` needs a whole number from 0 to 255: `{line}`")
            }
            Some("newmtl") if words.next().is_none() => format!("`newmtl` needs a name: `{line}`"),
            _ => continue,
        };
        return Some((k + 1, why));
    }
    None
}

/// The first line of an OBJ file that tobj would mis-read, refuse without a line, or drop, and
/// why: text that is not UTF-8 (UTF-16 named as such), line endings of a lone carriage return,
/// a short vertex, normal or texture coordinate, a face of fewer than 3 vertices, a face vertex
/// that is no index (or has a texture or normal part that is none) or refers to a vertex not yet
/// defined, an `mtllib` or `usemtl` without a name.
/// It reads the lines as [`normalised_obj`] leaves them (one for one: the numbers are the file's).
fn obj_first_problem(bytes: &[u8]) -> Option<(usize, String)> {
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) || bytes.contains(&0) {
        return Some((1, "the file is UTF-16 (or binary), not UTF-8 text: save it as UTF-8".to_owned()));
    }
    let mut vertices: i64 = 0;
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if raw.contains(&b'\r') {
            return Some((
                k + 1,
                "the line holds a carriage return: the file's lines end in a lone CR (old Mac \
                 style); save it with LF or CRLF line endings"
                    .to_owned(),
            ));
        }
        let Ok(line) = std::str::from_utf8(raw) else {
            return Some((k + 1, "the line is not UTF-8 text".to_owned()));
        };
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let nums: Vec<&str> = words.collect();
                if nums.len() < 3 || nums[..3].iter().any(|w| w.parse::<f64>().is_err()) {
                    return Some((k + 1, format!("vertex `{line}` does not have three numbers")));
                }
                vertices += 1;
            }
            Some("vn") => {
                let nums: Vec<&str> = words.collect();
                if nums.len() < 3 || nums[..3].iter().any(|w| w.parse::<f32>().is_err()) {
                    return Some((k + 1, format!("normal `{line}` does not have three numbers")));
                }
            }
            Some("vt") => {
                let nums: Vec<&str> = words.collect();
                if nums.is_empty() || nums.iter().take(3).any(|w| w.parse::<f32>().is_err()) {
                    return Some((
                        k + 1,
                        format!("texture coordinate `{line}` needs one to three numbers (u [v [w]])"),
                    ));
                }
            }
            Some(key @ ("mtllib" | "usemtl")) if words.next().is_none() => {
                let what = if key == "mtllib" { "a material library file" } else { "a material name" };
                return Some((k + 1, format!("`{key}` needs {what}")));
            }
            Some("f") => {
                let refs: Vec<&str> = words.collect();
                if refs.len() < 3 {
                    return Some((
                        k + 1,
                        format!("face `{line}` has {} vertices (at least 3 are needed)", refs.len()),
                    ));
                }
                if let Some(bad) = refs.iter().find(|r| !is_vertex_ref(r)) {
                    return Some((
                        k + 1,
                        format!(
                            "face vertex `{bad}` is not a vertex index (V, V/T, V//N or V/T/N, each a \
                             nonzero whole number)"
                        ),
                    ));
                }
                // An index counts the vertices defined before the face (negative: back from it).
                if let Some(bad) = refs.iter().find(|r| {
                    let i: i64 = r.split('/').next().and_then(|i| i.parse().ok()).unwrap_or(0);
                    i.unsigned_abs() > vertices.unsigned_abs()
                }) {
                    return Some((
                        k + 1,
                        format!(
                            "face vertex `{bad}` is out of bounds: {vertices} vertices are defined before it"
                        ),
                    ));
                }
            }
            _ => {}
        }
    }
    None
}

/// Whether a face vertex is `V`, `V/T`, `V//N` or `V/T/N`, each a nonzero whole number
/// (negative: counted back from the last one defined) as tobj reads them.
fn is_vertex_ref(r: &str) -> bool {
    let index = |w: &str| w.parse::<i64>().is_ok_and(|i| i != 0 && isize::try_from(i).is_ok());
    let parts: Vec<&str> = r.split('/').collect();
    parts.len() <= 3 && index(parts[0]) && parts[1..].iter().all(|p| p.is_empty() || index(p))
}
