//! Arbitrary bytes as an OBJ mesh, loaded through a fixed scene that references it (the loader's
//! own pre-scan, tobj, welding, winding and range checks): `Ok` or `Err`, never a panic, and an
//! accepted scene has only finite, in-range vertices.
#![no_main]

use libfuzzer_sys::fuzz_target;

const SCENE: &str = "[camera]\neye = [4.0, 3.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 45.0\n\
[material.red]\ntype = \"diffuse\"\ncolor = [0.8, 0.2, 0.2]\n\
[[object]]\ntype = \"mesh\"\nmaterial = \"red\"\nfile = \"m.obj\"\n";

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("beamseg-fuzz-obj-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    if std::fs::write(dir.join("m.obj"), data).is_err() || std::fs::write(dir.join("s.toml"), SCENE).is_err() {
        return;
    }
    if let Ok(scene) = beamseg::scene::load_scene(&dir.join("s.toml")) {
        for f in &scene.faces {
            for v in &f.vertices {
                assert!(v.is_finite() && v.abs().max_element() <= beamseg::scene::MAX_COORD, "vertex {v}");
            }
        }
    }
});
