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

/// Checks that `xml` is well-formed (tags balanced and nested, attributes quoted, comments and the
/// declaration skipped) and returns the `type` of every element, in order, as `tag:type`.
fn xml_elements(xml: &str) -> Result<Vec<String>, String> {
    let (mut stack, mut out, mut rest) = (Vec::<String>::new(), Vec::new(), xml);
    while let Some(i) = rest.find('<') {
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
            let open = stack.pop().ok_or(format!("</{name}> closes nothing"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body.split_whitespace().next().ok_or("empty tag")?.to_string();
        if body.matches('"').count() % 2 != 0 {
            return Err(format!("unbalanced quotes in <{body}>"));
        }
        let kind = body.split("type=\"").nth(1).and_then(|t| t.split('"').next()).unwrap_or("");
        out.push(format!("{name}:{kind}"));
        if !self_closing {
            stack.push(name);
        }
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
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
    let (xml, meshes) = beamseg::scene::mitsuba::to_mitsuba(&scene, &effects, 64, 48, "cube");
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
