//! Arbitrary bytes as a glTF 2.0 file: the first byte picks `.glb` (odd) or `.gltf` (even), the
//! rest is the file, loaded as a scene (the container, JSON, buffers, accessors, node graph,
//! materials, camera and lights): `Ok` or `Err`, never a panic, and an accepted scene has only
//! finite, in-range vertices.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, file)) = data.split_first() else { return };
    let dir = std::env::temp_dir().join(format!("beamseg-fuzz-gltf-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(if pick & 1 == 1 { "m.glb" } else { "m.gltf" });
    if std::fs::write(&path, file).is_err() {
        return;
    }
    if let Ok(scene) = beamseg::scene::load_scene(&path) {
        for f in &scene.faces {
            for v in &f.vertices {
                assert!(v.is_finite() && v.abs().max_element() <= beamseg::scene::MAX_COORD, "vertex {v}");
            }
        }
    }
});
