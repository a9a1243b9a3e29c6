//! `beamseg export --format json`: the scene for peer renderers. It must say everything the
//! reference tracer uses, so that a peer can render the same picture.

use crate::common;

use beamseg::scene::json::{from_json, to_json};
use beamseg::scene::{load_scene, Effects};
use common::shipped_scenes;
use std::process::Command;

/// Every shipped scene (and the mesh scene), exported and read back. Claim: the same camera,
/// settings, lights, materials, faces (vertices and planes bit for bit) and objects, and the level
/// it was exported for.
#[test]
fn the_export_round_trips_every_shipped_scene() {
    let mut scenes = shipped_scenes();
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mesh/torus-mirror.toml");
    scenes.push(("torus-mirror".into(), load_scene(&mesh).expect("mesh scene")));
    for (name, scene) in scenes {
        let effects = Effects::of(&scene, scene.settings.max_level);
        let text = to_json(&scene, &effects);
        let (back, level) = from_json(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(level, effects.level, "{name}: level");
        assert_eq!(back.camera, scene.camera, "{name}: camera");
        assert_eq!(back.settings, scene.settings, "{name}: settings");
        assert_eq!(back.lights, scene.lights, "{name}: lights");
        assert_eq!(back.materials, scene.materials, "{name}: materials");
        assert_eq!(back.objects, scene.objects, "{name}: objects");
        assert_eq!(back.faces.len(), scene.faces.len(), "{name}: face count");
        for (i, (a, b)) in back.faces.iter().zip(&scene.faces).enumerate() {
            assert_eq!(a, b, "{name}: face {i}");
        }
    }
}

/// Malformed files. Claim: each is refused with a message naming what is wrong.
#[test]
fn a_malformed_export_is_refused_with_the_element_named() {
    let scene = shipped_scenes().into_iter().find(|(n, _)| n == "cube-mirror").expect("cube-mirror").1;
    let good = to_json(&scene, &Effects::of(&scene, 2));
    let v: serde_json::Value = serde_json::from_str(&good).unwrap();
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (
            {
                let mut w = v.clone();
                w["format"] = "other".into();
                w
            },
            "format",
        ),
        (
            {
                let mut w = v.clone();
                w["faces"][3]["id"] = 7.into();
                w
            },
            "faces[3]",
        ),
        (
            {
                let mut w = v.clone();
                w["faces"][2]["vertices"] = serde_json::json!([[0, 0, 0]]);
                w
            },
            "faces[2]",
        ),
        (
            {
                let mut w = v.clone();
                w["faces"][1]["material"] = 99.into();
                w
            },
            "faces[1]",
        ),
        (
            {
                let mut w = v.clone();
                w["extra"] = 1.into();
                w
            },
            "extra",
        ),
    ];
    for (bad, want) in cases {
        let err = from_json(&bad.to_string()).err().unwrap_or_else(|| panic!("{want}: accepted"));
        assert!(err.contains(want), "message {err:?} does not name {want:?}");
    }
}

/// The command: `beamseg export SCENE --out F.json`. Claim: it writes the file (which reads back
/// to the scene's face count) and refuses to overwrite its own input.
#[test]
fn the_export_command_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.json");
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/boxes-40.toml");
    let st = Command::new(env!("CARGO_BIN_EXE_beamseg"))
        .args(["export", scene.to_str().unwrap(), "--format", "json", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(st.status.success(), "export failed: {}", String::from_utf8_lossy(&st.stderr));
    let (back, level) = from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let orig = load_scene(&scene).unwrap();
    assert_eq!(
        (back.faces.len(), level),
        (orig.faces.len(), Effects::of(&orig, orig.settings.max_level).level)
    );
    let st = Command::new(env!("CARGO_BIN_EXE_beamseg"))
        .args(["export", scene.to_str().unwrap(), "--out", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!st.status.success(), "export overwrote its own input");
}

/// One XML element: its tag, attributes (unescaped) and child elements.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: Vec<(String, String)>,
    children: Vec<Element>,
}

impl Element {
    /// The value of attribute `name`.
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    /// The children with tag `tag` (and, if given, `type`).
    fn all<'a>(&'a self, tag: &'a str, kind: Option<&'a str>) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.tag == tag && (kind.is_none() || c.attr("type") == kind))
    }

    /// The one child with tag `tag` and attribute `name` = `name` (as `<rgb name="radiance"/>`).
    fn named(&self, tag: &str, name: &str) -> &Element {
        let found: Vec<&Element> =
            self.children.iter().filter(|c| c.tag == tag && c.attr("name") == Some(name)).collect();
        assert_eq!(
            found.len(),
            1,
            "<{} type={:?}>: {} <{tag} name={name:?}>",
            self.tag,
            self.attr("type"),
            found.len()
        );
        found[0]
    }

    /// The numbers of attribute `attr` ("1.5, 2, 3" or "1.5 2 3").
    fn numbers(&self, attr: &str) -> Vec<f64> {
        let v = self.attr(attr).unwrap_or_else(|| panic!("<{}> has no {attr}", self.tag));
        v.split([',', ' '])
            .filter(|t| !t.is_empty())
            .map(|t| t.parse().unwrap_or_else(|_| panic!("<{}>: {t:?} in {v:?} is not a number", self.tag)))
            .collect()
    }
}

/// Parses `xml` strictly enough for the export (tags balanced and nested, attributes quoted,
/// comments and the declaration skipped, no text content): the root element.
fn parse_xml(xml: &str) -> Result<Element, String> {
    let mut stack: Vec<Element> =
        vec![Element { tag: String::new(), attrs: Vec::new(), children: Vec::new() }];
    let mut rest = xml;
    while let Some(i) = rest.find('<') {
        if !rest[..i].trim().is_empty() {
            return Err(format!("text {:?} outside a tag", rest[..i].trim()));
        }
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").ok_or("unclosed comment")? + 3..];
            continue;
        }
        let end = rest.find('>').ok_or("unclosed tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let done =
                stack.pop().filter(|_| !stack.is_empty()).ok_or(format!("</{name}> closes nothing"))?;
            if done.tag != name.trim() {
                return Err(format!("<{}> closed by </{name}>", done.tag));
            }
            stack.last_mut().expect("the root").children.push(done);
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let (name, mut attrs_text) = body.split_once(char::is_whitespace).unwrap_or((body, ""));
        if name.is_empty() {
            return Err("empty tag".into());
        }
        let mut attrs = Vec::new();
        loop {
            attrs_text = attrs_text.trim_start();
            if attrs_text.is_empty() {
                break;
            }
            let (key, after) =
                attrs_text.split_once("=\"").ok_or(format!("unquoted attribute in <{body}>"))?;
            let (value, after) = after.split_once('"').ok_or(format!("unbalanced quotes in <{body}>"))?;
            let value =
                value.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&");
            attrs.push((key.trim().to_string(), value));
            attrs_text = after;
        }
        let element = Element { tag: name.to_string(), attrs, children: Vec::new() };
        if self_closing {
            stack.last_mut().expect("the root").children.push(element);
        } else {
            stack.push(element);
        }
    }
    if !rest.trim().is_empty() {
        return Err(format!("text {:?} after the last tag", rest.trim()));
    }
    let mut root = stack.pop().expect("the root");
    if !stack.is_empty() {
        return Err(format!("<{}> never closed", root.tag));
    }
    if root.children.len() != 1 {
        return Err(format!("{} root elements", root.children.len()));
    }
    Ok(root.children.remove(0))
}

/// The `type` of every element of `xml`, in document order, as `tag:type`.
fn xml_elements(xml: &str) -> Result<Vec<String>, String> {
    fn walk(e: &Element, out: &mut Vec<String>) {
        out.push(format!("{}:{}", e.tag, e.attr("type").unwrap_or("")));
        e.children.iter().for_each(|c| walk(c, out));
    }
    let mut out = Vec::new();
    walk(&parse_xml(xml)?, &mut out);
    Ok(out)
}

/// `export --format mitsuba` of cube-mirror (two diffuse materials with faces, one mirror, one
/// light). Claim: well-formed XML naming a perspective sensor with the scene's fov, a point and a
/// constant emitter, one `obj` shape per material with faces (diffuse, diffuse, conductor), whose
/// files hold each material's faces fan-triangulated.
#[test]
fn the_mitsuba_export_is_well_formed_and_complete() {
    let scene = shipped_scenes().into_iter().find(|(n, _)| n == "cube-mirror").expect("cube-mirror").1;
    let effects = Effects::of(&scene, 2);
    let (xml, meshes) = beamseg::scene::mitsuba::to_mitsuba(&scene, &effects, 64, 48, "cube.xml");
    let elements = xml_elements(&xml).unwrap_or_else(|e| panic!("malformed XML: {e}\n{xml}"));
    let count = |k: &str| elements.iter().filter(|e| *e == k).count();
    assert_eq!(count("sensor:perspective"), 1, "{elements:?}");
    assert_eq!(count("emitter:point"), scene.lights.len());
    assert_eq!(count("emitter:constant"), 1);
    assert_eq!(count("shape:obj"), meshes.len());
    let used: Vec<usize> =
        (0..scene.materials.len()).filter(|&k| scene.faces.iter().any(|f| f.material == k)).collect();
    assert_eq!(meshes.len(), used.len());
    let mirrors = used.iter().filter(|&&k| scene.materials[k].is_mirror()).count();
    assert_eq!((count("bsdf:conductor"), count("bsdf:diffuse")), (mirrors, used.len() - mirrors));
    assert!(xml.contains(&format!("value=\"{:?}\"", scene.camera.fov_y_deg)), "fov missing");
    assert!(xml.contains("name=\"width\" value=\"64\"") && xml.contains("name=\"height\" value=\"48\""));
    for (m, &k) in meshes.iter().zip(&used) {
        let want: usize = scene.faces.iter().filter(|f| f.material == k).map(|f| f.vertices.len() - 2).sum();
        let got = m.text.lines().filter(|l| l.starts_with("f ")).count();
        assert_eq!(got, want, "{}: triangles", m.name);
        assert!(xml.contains(&format!("value=\"{}\"", m.name)), "{} not referenced", m.name);
    }
    assert!(
        xml_elements("<a><b></a></b>").is_err() && xml_elements("<a x=\"1>").is_err(),
        "the checker can fail"
    );
}

/// A scene in which every number the Mitsuba export carries is told apart from the others: an
/// eye, target and up with no two coordinates alike, lights of different intensities per channel,
/// diffuse materials with `kd` below 1 and a tinted mirror, and faces whose y and z differ.
const DISTINCT_SCENE: &str = r#"
[camera]
eye = [4.5, 2.25, 7.75]
look_at = [-0.5, 0.75, -1.25]
up = [0.125, 1.0, 0.25]
fov = 41.5

[render]
max_level = 3
ambient = [0.1, 0.1, 0.1]
background = [0.03, 0.05, 0.07]

[[light]]
position = [3.0, 6.5, 2.0]
intensity = [40.0, 25.0, 10.0]

[[light]]
position = [-2.0, 1.5, 5.5]
intensity = [4.0, 8.0, 12.0]
shadows = true

[material.clay]
type = "diffuse"
color = [0.8, 0.4, 0.2]
kd = 0.55

[material.ground]
type = "diffuse"
color = [0.3, 0.6, 0.9]
kd = 0.8

[material.glass]
type = "mirror"
ks = 0.75
tint = [0.9, 0.8, 1.0]

[[object]]
type = "box"
name = "block"
material = "clay"
min = [-1.0, 0.5, -2.0]
max = [1.5, 1.25, 3.0]

[[object]]
type = "quad"
name = "ground"
material = "ground"
vertices = [[-4.0, 0.0, 5.0], [4.0, 0.0, 5.0], [4.0, 0.0, -6.0], [-4.0, 0.0, -6.0]]

[[object]]
type = "quad"
name = "mirror"
material = "glass"
vertices = [[-3.0, 0.25, 2.5], [-3.0, 0.25, -2.0], [-3.0, 3.5, -2.0], [-3.0, 3.5, 2.5]]
"#;

/// [`DISTINCT_SCENE`] written as `DIR/distinct.toml`, and loaded.
fn distinct_scene(dir: &std::path::Path) -> (std::path::PathBuf, beamseg::scene::Scene) {
    let path = dir.join("distinct.toml");
    std::fs::write(&path, DISTINCT_SCENE).unwrap();
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    (path, scene)
}

fn close(a: &[f64], b: [f64; 3]) -> bool {
    a.len() == 3 && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + y.abs()))
}

/// `export --format mitsuba` of [`DISTINCT_SCENE`] at 64x48. Claims, each against the scene's own
/// numbers: the sensor looks from the eye (`origin`) at the target with the scene's up and
/// vertical fov; the film is 64x48; the path depth is the level + 1; each point emitter is a light
/// at its position with π times its intensity, so that Mitsuba's diffuse BSDF (reflectance / π)
/// lit by it gives beamseg's Lambert term `color * kd * intensity * cos / d²`; the background is a
/// constant emitter; a diffuse material's reflectance is `color * kd`, a mirror's specular
/// reflectance `tint * ks`.
#[test]
fn the_mitsuba_export_carries_the_camera_lights_and_materials() {
    let dir = tempfile::tempdir().unwrap();
    let (_, scene) = distinct_scene(dir.path());
    let effects = Effects::of(&scene, scene.settings.max_level);
    assert!(effects.reflection && effects.lambert, "the scene shows its mirror and is lit: {effects:?}");
    let (xml, meshes) = beamseg::scene::mitsuba::to_mitsuba(&scene, &effects, 64, 48, "y.xml");
    let root = parse_xml(&xml).unwrap_or_else(|e| panic!("malformed XML: {e}\n{xml}"));
    let c = &scene.camera;

    let sensors: Vec<&Element> = root.all("sensor", Some("perspective")).collect();
    assert_eq!(sensors.len(), 1, "one perspective sensor");
    let sensor = sensors[0];
    let lookat = sensor.named("transform", "to_world").all("lookat", None).next().expect("a <lookat>");
    for (attr, want) in [("origin", c.eye), ("target", c.look_at), ("up", c.up)] {
        let got = lookat.numbers(attr);
        assert!(close(&got, want.to_array()), "lookat {attr} = {got:?}, the scene's is {want}");
    }
    let fov = sensor.named("float", "fov").numbers("value");
    assert_eq!(fov, [c.fov_y_deg], "fov: the scene's vertical fov is {}", c.fov_y_deg);
    assert_eq!(sensor.named("string", "fov_axis").attr("value"), Some("y"), "the fov is vertical");
    let film = sensor.all("film", None).next().expect("a film");
    assert_eq!(
        (film.named("integer", "width").numbers("value"), film.named("integer", "height").numbers("value")),
        (vec![64.0], vec![48.0]),
        "film size"
    );
    let depth = root.all("integrator", Some("path")).next().expect("a path integrator");
    assert_eq!(depth.named("integer", "max_depth").numbers("value"), [f64::from(effects.level + 1)]);

    let points: Vec<&Element> = root.all("emitter", Some("point")).collect();
    assert_eq!(points.len(), scene.lights.len(), "one point emitter per light");
    for (i, (e, l)) in points.iter().zip(&scene.lights).enumerate() {
        let position = e.named("point", "position").numbers("value");
        assert!(
            close(&position, l.position.to_array()),
            "light {i}: position {position:?}, the scene's is {}",
            l.position
        );
        let intensity = e.named("rgb", "intensity").numbers("value");
        let want = l.intensity * std::f64::consts::PI;
        assert!(
            close(&intensity, want.to_array()),
            "light {i}: intensity {intensity:?}, want π x the scene's {} = {want}",
            l.intensity
        );
        // What the factor is for: a diffuse point at distance d, lit at cosine `cos`.
        let (d2, cos) = (9.0, 0.6);
        for m in scene.materials.iter().filter(|m| !m.is_mirror()) {
            for (k, exported) in intensity.iter().enumerate() {
                let mitsuba = m.color[k] * m.kd / std::f64::consts::PI * exported * cos / d2;
                let beamseg = m.color[k] * m.kd * l.intensity[k] * cos / d2;
                assert!(
                    (mitsuba - beamseg).abs() <= 1e-12 * beamseg,
                    "light {i}, `{}`, channel {k}: Mitsuba {mitsuba} vs beamseg {beamseg}",
                    m.name
                );
            }
        }
    }
    let constants: Vec<&Element> = root.all("emitter", Some("constant")).collect();
    assert_eq!(constants.len(), 1, "one constant emitter");
    let bg = constants[0].named("rgb", "radiance").numbers("value");
    assert!(
        close(&bg, scene.settings.background.to_array()),
        "background {bg:?}, the scene's is {}",
        scene.settings.background
    );

    let shapes: Vec<&Element> = root.all("shape", Some("obj")).collect();
    assert_eq!(shapes.len(), meshes.len(), "one shape per mesh file");
    assert_eq!(shapes.len(), scene.materials.len(), "every material of the scene has faces");
    for shape in shapes {
        let file = shape.named("string", "filename").attr("value").expect("a file name");
        let k: usize = file
            .strip_prefix("y-")
            .and_then(|f| f.strip_suffix(".obj"))
            .and_then(|k| k.parse().ok())
            .unwrap_or_else(|| panic!("mesh file {file:?} is not y-K.obj"));
        let m = &scene.materials[k];
        let bsdfs: Vec<&Element> = shape.all("bsdf", None).collect();
        assert_eq!(bsdfs.len(), 1, "{file}: one bsdf");
        if m.is_mirror() {
            assert_eq!(bsdfs[0].attr("type"), Some("conductor"), "{file}: mirror `{}`", m.name);
            assert_eq!(bsdfs[0].named("string", "material").attr("value"), Some("none"), "a perfect mirror");
            let got = bsdfs[0].named("rgb", "specular_reflectance").numbers("value");
            let want = m.tint * m.ks;
            assert!(
                close(&got, want.to_array()),
                "{file}: specular {got:?}, want tint {} x ks {} = {want}",
                m.tint,
                m.ks
            );
        } else {
            assert_eq!(bsdfs[0].attr("type"), Some("diffuse"), "{file}: diffuse `{}`", m.name);
            let got = bsdfs[0].named("rgb", "reflectance").numbers("value");
            let want = m.color * m.kd;
            assert!(
                close(&got, want.to_array()),
                "{file}: reflectance {got:?}, want color {} x kd {} = {want}",
                m.color,
                m.kd
            );
        }
    }
}

/// The vertices and triangles of an OBJ that the export wrote (`v x y z` and `f a b c` lines;
/// comments skipped, anything else refused).
fn read_obj(text: &str) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let mut words = line.split_whitespace();
        let kind = words.next();
        let rest: Vec<&str> = words.collect();
        match (kind, rest.len()) {
            (Some("v"), 3) => {
                v.push([0, 1, 2].map(|i| rest[i].parse::<f64>().unwrap_or_else(|e| panic!("{line:?}: {e}"))))
            }
            (Some("f"), 3) => f.push(
                [0, 1, 2].map(|i| rest[i].parse::<usize>().unwrap_or_else(|e| panic!("{line:?}: {e}"))),
            ),
            _ => panic!("unexpected OBJ line {line:?}"),
        }
    }
    (v, f)
}

/// The command, end to end: `beamseg export distinct.toml --format mitsuba --size 64x48 --out
/// y.xml`. Claims: it writes the XML (the same text as `to_mitsuba`, whose numbers the test above
/// checks) and every mesh file it references, beside it; the files together hold every face of the
/// scene once, under its material, with its vertices as the scene has them (x, y, z, in order, bit
/// for bit) and fan-triangulated.
#[test]
fn the_mitsuba_export_command_writes_the_faces_as_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let (path, scene) = distinct_scene(dir.path());
    let xml_path = dir.path().join("y.xml");
    let (code, err) = common::beamseg(&[
        "export",
        path.to_str().unwrap(),
        "--format",
        "mitsuba",
        "--size",
        "64x48",
        "--out",
        xml_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "export failed: {err}");
    let xml = std::fs::read_to_string(&xml_path).unwrap();
    let effects = Effects::of(&scene, scene.settings.max_level);
    let (want_xml, _) = beamseg::scene::mitsuba::to_mitsuba(&scene, &effects, 64, 48, "y.xml");
    assert_eq!(xml, want_xml, "the command wrote other XML than to_mitsuba gives");
    let root = parse_xml(&xml).unwrap_or_else(|e| panic!("malformed XML: {e}\n{xml}"));
    let mut seen = vec![0usize; scene.faces.len()];
    for shape in root.all("shape", Some("obj")) {
        let file = shape.named("string", "filename").attr("value").expect("a file name");
        let k: usize = file
            .strip_prefix("y-")
            .and_then(|f| f.strip_suffix(".obj"))
            .and_then(|k| k.parse().ok())
            .unwrap();
        let text = std::fs::read_to_string(dir.path().join(file))
            .unwrap_or_else(|e| panic!("{file}, referenced by the XML, was not written beside it: {e}"));
        let (vertices, triangles) = read_obj(&text);
        let (mut want_v, mut want_f) = (Vec::new(), Vec::new());
        for (i, face) in scene.faces.iter().enumerate().filter(|(_, f)| f.material == k) {
            seen[i] += 1;
            let base = want_v.len() + 1;
            want_v.extend(face.vertices.iter().map(|p| p.to_array()));
            want_f.extend((1..face.vertices.len() - 1).map(|j| [base, base + j, base + j + 1]));
        }
        assert_eq!(
            vertices.len(),
            want_v.len(),
            "{file}: vertex count of material `{}`",
            scene.materials[k].name
        );
        for (j, (got, want)) in vertices.iter().zip(&want_v).enumerate() {
            assert_eq!(got, want, "{file}: vertex {} is {got:?}, the scene's is {want:?}", j + 1);
        }
        assert_eq!(triangles, want_f, "{file}: the faces' fan triangles");
    }
    assert!(seen.iter().all(|&n| n == 1), "faces in how many mesh files: {seen:?}");
}

/// The identifier ending at byte `end` of `text` (letters, digits, `_`), if any.
fn ident_before(text: &str, end: usize) -> Option<&str> {
    let start = text[..end].rfind(|c: char| !(c.is_alphanumeric() || c == '_')).map_or(0, |i| i + 1);
    (start < end).then(|| &text[start..end])
}

/// The quoted key at the start of `text` (`"eye"]...` or `'id']...`): the key.
fn quoted(text: &str) -> Option<&str> {
    let q = text.chars().next().filter(|c| *c == '"' || *c == '\'')?;
    let rest = &text[1..];
    rest.find(q).map(|i| &rest[..i])
}

/// Every `NAME["key"]` and `NAME.get("key")` of `code`: (NAME, key, what follows).
fn subscripts(code: &str) -> Vec<(&str, &str, &str, bool)> {
    let mut out = Vec::new();
    for (at, skip) in
        code.match_indices('[').map(|(i, _)| (i, 1)).chain(code.match_indices(".get(").map(|(i, _)| (i, 5)))
    {
        if let (Some(name), Some(key)) = (ident_before(code, at), quoted(&code[at + skip..])) {
            let after = &code[at + skip + key.len() + 2..];
            // `.get("key", default)`: a field the file may leave out.
            let optional = skip == 5 && after.starts_with(',');
            out.push((name, key, after.trim_start_matches([']', ')']).trim_start(), optional));
        }
    }
    out
}

/// The fields of the exported JSON that the Mitsuba peer reads, found textually in its
/// `load_scene`, as paths (`camera.eye`, `lights[].position`), with the literal it compares a
/// field with, if any (`data.get("format") != "beamseg-scene"`). A name is bound to a path by
/// `NAME = BASE["key"]` or by a loop `for [i, ]NAME in [enumerate(]BASE["key"]`; the file's root
/// is `data`. Every subscript's base must be bound, except the dict the function builds itself
/// (`render`), so that a new way of reading the file fails here instead of going unchecked.
fn fields_the_peer_reads() -> Vec<(String, Option<String>, bool)> {
    let script =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/bench/peers/mitsuba_whitted.py"))
            .expect("the Mitsuba peer's script");
    let start = script.find("\ndef load_scene(").expect("the peer's load_scene");
    let code = &script[start..];
    let code = &code[..code[1..].find("\ndef ").map_or(code.len(), |i| i + 1)];
    let mut paths: std::collections::BTreeMap<&str, String> = [("data", String::new())].into();
    // Bindings, until no new one is found (a comprehension names its loop after its body).
    loop {
        let mut new = Vec::new();
        for line in code.lines() {
            let t = line.trim();
            if let Some((name, rhs)) = t.split_once(" = ") {
                if let [(base, key, "", _)] = subscripts(rhs)[..] {
                    if rhs == format!("{base}[\"{key}\"]") {
                        new.push((name, base, key.to_string()));
                    }
                }
            }
        }
        for (at, _) in code.match_indices("for ") {
            let rest = &code[at + 4..];
            let Some((names, iter)) = rest.split_once(" in ") else { continue };
            let name = names.rsplit(',').next().unwrap().trim();
            let iter = iter.strip_prefix("enumerate(").unwrap_or(iter);
            if let Some(&(base, key, ..)) = subscripts(iter).first().filter(|(b, ..)| iter.starts_with(b)) {
                new.push((name, base, format!("{key}[]")));
            }
        }
        let before = paths.len();
        for (name, base, key) in new {
            if let Some(p) = paths.get(base).cloned() {
                let path = if p.is_empty() { key } else { format!("{p}.{key}") };
                let old = paths.insert(name, path.clone());
                assert!(
                    old.is_none() || old.as_ref() == Some(&path),
                    "`{name}` is bound to {old:?} and {path}"
                );
            }
        }
        if paths.len() == before {
            break;
        }
    }
    let mut out = Vec::new();
    for (base, key, after, optional) in subscripts(code) {
        let Some(p) = paths.get(base) else {
            assert_eq!(base, "render", "load_scene reads `{base}[{key:?}]`, of no known part of the export");
            continue;
        };
        let path = if p.is_empty() { key.to_string() } else { format!("{p}.{key}") };
        // A comparison with a literal (a string or a number; not with a variable).
        let literal = after
            .strip_prefix("!= ")
            .map(|v| v.split([' ', ':']).next().unwrap().to_string())
            .filter(|v| v.starts_with(['"', '\'']) || v.parse::<f64>().is_ok());
        out.push((path, literal, optional));
    }
    out.sort();
    out.dedup();
    out
}

/// The values at `path` of `v` (`a.b[].c`: field c of every element of the array a.b).
fn at_path<'a>(v: &'a serde_json::Value, path: &str) -> Vec<Option<&'a serde_json::Value>> {
    let mut here = vec![Some(v)];
    for part in path.split('.') {
        let (key, each) = part.strip_suffix("[]").map_or((part, false), |k| (k, true));
        here = here
            .into_iter()
            .flat_map(|x| {
                let field = x.and_then(|x| x.get(key));
                match (each, field.and_then(|f| f.as_array())) {
                    (true, Some(items)) => items.iter().map(Some).collect(),
                    (true, None) => vec![None],
                    (false, _) => vec![field],
                }
            })
            .collect();
    }
    here
}

/// The JSON export against its reader, `bench/peers/mitsuba_whitted.py` (which no test can run
/// without Mitsuba). Claim: every field the peer's `load_scene` reads is in the export of
/// cube-mirror (in every light, material and face), but for those it reads with a default
/// (the glass fields), which are in the export of glass-prism (in its glass material, and the
/// effects); and the fields it compares (`format`, `version`) have the values it wants; renaming
/// a field on either side fails this test.
#[test]
fn the_json_export_has_every_field_the_mitsuba_peer_reads() {
    let read = fields_the_peer_reads();
    let names: Vec<&str> = read.iter().map(|(p, ..)| p.as_str()).collect();
    for must in [
        "format",
        "version",
        "camera.eye",
        "render.effects.shadows",
        "lights[].intensity",
        "materials[].kd",
        "faces[].vertices",
    ] {
        assert!(
            names.contains(&must),
            "the peer's load_scene no longer reads {must} (or this parser missed it); it reads {names:?}"
        );
    }
    let scene = common::shipped_scene("cube-mirror");
    let export: serde_json::Value = serde_json::from_str(&to_json(&scene, &Effects::of(&scene, 3))).unwrap();
    let glass = common::shipped_scene("glass-prism");
    let glass_export: serde_json::Value =
        serde_json::from_str(&to_json(&glass, &Effects::of(&glass, 6))).unwrap();
    assert!(read.iter().any(|(p, _, optional)| p == "materials[].ior" && *optional), "the peer reads no ior");
    for (path, literal, optional) in &read {
        if *optional {
            let values = at_path(&glass_export, path);
            assert!(
                values.iter().any(Option::is_some),
                "the peer reads `{path}`, which the glass scene's export lacks: {values:?}"
            );
            continue;
        }
        let values = at_path(&export, path);
        assert!(
            !values.is_empty() && values.iter().all(Option::is_some),
            "the peer reads `{path}`, which the export lacks: {values:?}"
        );
        if let Some(want) = literal {
            let got = values[0].unwrap().to_string();
            assert_eq!(
                &got,
                &want.replace('\'', "\""),
                "the peer wants `{path}` {want}; the export has {got}"
            );
        }
    }
}
