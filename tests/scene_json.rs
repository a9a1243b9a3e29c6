//! `beamseg export --format json`: the scene for peer renderers. It must say everything the
//! reference tracer uses, so that a peer can render the same picture.

mod common;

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
