//! Arbitrary bytes as an MTL material library, loaded through a fixed scene whose OBJ names it
//! (`obj_materials = true`: the loader's own MTL scan, tobj's MTL parser, the material rules):
//! `Ok` or `Err`, never a panic, and an accepted scene's materials are finite and in range.
#![no_main]

use libfuzzer_sys::fuzz_target;

const SCENE: &str = "[camera]\neye = [2.0, 0.5, 6.0]\nlook_at = [2.0, 0.5, 0.0]\nfov = 60.0\n\
[material.grey]\ntype = \"diffuse\"\ncolor = [0.5, 0.5, 0.5]\n\
[[object]]\ntype = \"mesh\"\nmaterial = \"grey\"\nfile = \"m.obj\"\nobj_materials = true\n";

const OBJ: &str = "mtllib looks.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
usemtl red\nf 1 2 3 4\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2 1 0\nusemtl chrome\nf 5 6 7 8\n";

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("beamseg-fuzz-mtl-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let written = [("looks.mtl", data), ("m.obj", OBJ.as_bytes()), ("s.toml", SCENE.as_bytes())]
        .iter()
        .all(|(name, bytes)| std::fs::write(dir.join(name), bytes).is_ok());
    if !written {
        return;
    }
    if let Ok(scene) = beamseg::scene::load_scene(&dir.join("s.toml")) {
        for m in &scene.materials {
            let unit = |v: f64| v.is_finite() && (0.0..=1.0).contains(&v);
            assert!(
                m.color.to_array().into_iter().all(unit)
                    && m.tint.to_array().into_iter().all(unit)
                    && unit(m.kd)
                    && unit(m.ks),
                "material {m:?}"
            );
        }
    }
});
