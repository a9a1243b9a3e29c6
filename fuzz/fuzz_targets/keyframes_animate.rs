//! A scene's `[[keyframe]]`s and `animate`'s arguments from arbitrary bytes: the first 12 bytes
//! give `--frames` (absent when the high bit of the first byte is clear) and `--orbit` (an `f64`,
//! applied as `animate` takes it: finite and within `MAX_ORBIT_DEGREES`), the rest is keyframe
//! TOML appended to a fixed scene.
//! The animation is loaded, its frame count found as `animate` finds it, and a few frames built
//! with the orbit applied: `Ok` or `Err`, never a panic; a count is within 1..=MAX_FRAMES, and a
//! built frame's vertices, lights and camera are finite.
#![no_main]

use beamseg::scene::{Animation, MAX_COORD, MAX_FRAMES, MAX_ORBIT_DEGREES};
use libfuzzer_sys::fuzz_target;

const SCENE: &str = "[camera]\neye = [6.5, 3.6, 4.0]\nlook_at = [-1.1, 1.1, 0.2]\nfov = 35.0\n\
[[light]]\nposition = [5.0, 8.0, 4.0]\nintensity = [90.0, 90.0, 90.0]\n\
[material.orange]\ntype = \"diffuse\"\ncolor = [0.85, 0.45, 0.15]\n\
[material.silver]\ntype = \"mirror\"\nks = 0.9\n\
[[object]]\ntype = \"box\"\nname = \"cube\"\nmaterial = \"orange\"\nmin = [-1.0, 0.0, -1.0]\nmax = [1.0, 2.0, 1.0]\n\
[[object]]\ntype = \"box\"\nname = \"plate\"\nmaterial = \"silver\"\nmin = [-3.4, -0.3, -2.5]\nmax = [-3.0, 2.8, 2.2]\n";

fuzz_target!(|data: &[u8]| {
    if data.len() < 12 {
        return;
    }
    let frames_word = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
    let given = (frames_word & 0x8000_0000 != 0).then_some(frames_word & 0x7fff_ffff);
    let orbit = f64::from_le_bytes(data[4..12].try_into().unwrap());
    let text = format!("{SCENE}\n{}", String::from_utf8_lossy(&data[12..]));
    let dir = std::env::temp_dir().join(format!("beamseg-fuzz-keys-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("keys.toml");
    if std::fs::write(&path, text).is_err() {
        return;
    }
    let Ok(animation) = Animation::load(&path) else {
        return;
    };
    let Ok(frames) = animation.frame_count(given) else {
        return;
    };
    assert!((1..=MAX_FRAMES).contains(&frames), "{frames} frames");
    let last = frames - 1;
    for f in [0, last / 3, last / 2, last, animation.last_keyframe().min(last)] {
        let Ok(mut scene) = animation.scene_at(f) else {
            continue;
        };
        if orbit.is_finite() && orbit.abs() <= MAX_ORBIT_DEGREES {
            scene.camera = scene.camera.orbited(orbit * (f64::from(f) / f64::from(frames)));
        }
        let c = &scene.camera;
        assert!(c.eye.is_finite() && c.look_at.is_finite() && c.up.is_finite(), "frame {f}: camera {c:?}");
        for face in &scene.faces {
            for v in &face.vertices {
                assert!(v.is_finite() && v.abs().max_element() <= MAX_COORD, "frame {f}: vertex {v}");
            }
        }
        for l in &scene.lights {
            assert!(l.position.is_finite() && l.intensity.is_finite(), "frame {f}: light {l:?}");
        }
    }
});
