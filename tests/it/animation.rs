//! Moving scenes: `[[keyframe]]`s interpolate to the hand-computed transforms, a frame is built
//! exactly as the still scene with those values written in, malformed keyframes are refused with
//! their line, and `beamseg animate` writes frame 0 as `beamseg render` does and reuses everything
//! across frames of a scene that does not move.

use crate::common::{beamseg, OFF_SCREEN_CASTER};
use beamseg::scene::{parse_scene, Animation};
use std::path::Path;

/// The default scene's cube, keyed from z = -1.5 (frame 0) to z = 1.5 with a quarter turn
/// (frame 20), smoothly to frame 30 back to the start; the light moves too.
const KEYED: &str = r#"
[camera]
eye = [6.5, 3.6, 4.0]
look_at = [-1.1, 1.1, 0.2]
fov = 35.0

[[light]]
position = [5.0, 8.0, 4.0]
intensity = [90.0, 90.0, 90.0]

[material.orange]
type = "diffuse"
color = [0.85, 0.45, 0.15]

[material.silver]
type = "mirror"
ks = 0.9

[[object]]
type = "box"
name = "cube"
material = "orange"
min = [-1.0, 0.0, -1.0]
max = [1.0, 2.0, 1.0]

[[object]]
type = "box"
material = "silver"
min = [-3.4, -0.3, -2.5]
max = [-3.0, 2.8, 2.2]

[[keyframe]]
frame = 0
objects = { cube = { translate = [0.0, 0.0, -1.5], rotate = [0.0, 0.0, 0.0] } }
lights = { 0 = { position = [5.0, 8.0, 4.0] } }

[[keyframe]]
frame = 20
interpolation = "smooth"
objects = { cube = { translate = [0.0, 0.0, 1.5], rotate = [0.0, 90.0, 0.0] } }
lights = { 0 = { position = [1.0, 8.0, 4.0] } }

[[keyframe]]
frame = 30
objects = { cube = { translate = [0.0, 0.0, -1.5] } }
"#;

/// The still of `KEYED` with the keyed values `translate`, `rotate` and the light's x written in.
fn still(translate: [f64; 3], rotate: [f64; 3], light_x: f64) -> String {
    let start = KEYED.find("[[keyframe]]").unwrap();
    KEYED[..start]
        .replace(
            "name = \"cube\"\n",
            &format!("name = \"cube\"\ntranslate = {translate:?}\nrotate = {rotate:?}\n"),
        )
        .replace("position = [5.0, 8.0, 4.0]", &format!("position = [{light_x:?}, 8.0, 4.0]"))
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Claim: frame 5 is a quarter of the way (linear), frame 25 half way from frame 20 to 30 eased
/// (t = 0.5 stays 0.5; frame 22.5 would ease 0.25 to 0.15625), frame 40 holds the last keyframe,
/// and each equals the still scene written with those values, face for face.
#[test]
fn keyframes_interpolate_to_the_hand_computed_transforms() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "keyed.toml", KEYED);
    let anim = Animation::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((anim.keyframes(), anim.last_keyframe()), (3, 30));
    // Rotation keyed only at 0 and 20: it holds 90 after frame 20.
    let cases: [(u32, [f64; 3], [f64; 3], f64); 5] = [
        (0, [0.0, 0.0, -1.5], [0.0, 0.0, 0.0], 5.0),
        (5, [0.0, 0.0, -0.75], [0.0, 22.5, 0.0], 4.0),
        (20, [0.0, 0.0, 1.5], [0.0, 90.0, 0.0], 1.0),
        (25, [0.0, 0.0, 0.0], [0.0, 90.0, 0.0], 1.0),
        (40, [0.0, 0.0, -1.5], [0.0, 90.0, 0.0], 1.0),
    ];
    for (frame, t, r, lx) in cases {
        let got = anim.scene_at(frame).unwrap_or_else(|e| panic!("frame {frame}: {e}"));
        let want =
            parse_scene(&still(t, r, lx), &path).unwrap_or_else(|e| panic!("still of frame {frame}: {e}"));
        assert_eq!(
            got.faces, want.faces,
            "frame {frame}: faces differ from the still with translate {t:?}, rotate {r:?}"
        );
        assert_eq!(got.lights, want.lights, "frame {frame}: lights");
        assert_eq!(got.camera, want.camera, "frame {frame}: camera");
    }
    // Smooth from frame 20 to 30: frame 22.5 is not a frame, but frame 22 is t = 0.2 → 0.104.
    let got = anim.scene_at(22).unwrap();
    let z = 1.5 + (-1.5 - 1.5) * (0.2f64 * 0.2 * (3.0 - 2.0 * 0.2));
    let want = parse_scene(&still([0.0, 0.0, z], [0.0, 90.0, 0.0], 1.0), &path).unwrap();
    assert_eq!(got.faces, want.faces, "frame 22 (eased): translate z = {z}");
    // The file as a still is frame 0.
    assert_eq!(parse_scene(KEYED, &path).unwrap().faces, anim.scene_at(0).unwrap().faces);
}

/// Claim: each malformed keyframe is refused with its line and what is wrong.
#[test]
fn malformed_keyframes_are_refused_with_their_line() {
    let cases: [(&str, &str, &str); 6] = [
        (
            "objects = { cube = { translate = [0.0, 0.0, -1.5], rotate = [0.0, 0.0, 0.0] } }",
            "objects = { ball = { translate = [0.0, 0.0, -1.5] } }",
            "no object is named `ball`",
        ),
        (
            "objects = { cube = { translate = [0.0, 0.0, -1.5], rotate = [0.0, 0.0, 0.0] } }",
            "objects = { cube = { spin = 3.0 } }",
            "unknown field `spin`",
        ),
        ("frame = 20\n", "frame = -2\n", "frame -2 is not a frame number"),
        ("frame = 30\n", "frame = 10\n", "frame 10 is out of order"),
        (
            "lights = { 0 = { position = [5.0, 8.0, 4.0] } }",
            "lights = { 3 = { position = [5.0, 8.0, 4.0] } }",
            "`3` is not a light",
        ),
        ("interpolation = \"smooth\"", "interpolation = \"cubic\"", "interpolation `cubic`"),
    ];
    for (from, to, want) in cases {
        assert!(KEYED.contains(from), "the case's text {from:?} is not in the scene");
        let text = KEYED.replacen(from, to, 1);
        let line = text[..text.find(to).unwrap()].matches('\n').count() + 1;
        let e = parse_scene(&text, Path::new("keyed.toml")).expect_err(want).to_string();
        assert!(e.contains(want), "{to:?}: the message does not say {want:?}: {e}");
        assert!(e.starts_with(&format!("keyed.toml:{line}:")), "{to:?}: not located at line {line}: {e}");
    }
}

fn pixels(p: &Path) -> Vec<u8> {
    image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).to_rgba8().into_raw()
}

/// `beamseg animate` of the default scene without keyframes or orbit, in exact and flat.
/// Claim: frame 0 is `beamseg render`'s image bit for bit; all frames are equal; every frame
/// after the first reused everything, and its CPU work is less than frame 0's.
#[test]
fn a_still_scene_animates_into_identical_frames_that_reuse_everything() {
    let dir = tempfile::tempdir().unwrap();
    for mode in ["exact", "flat"] {
        let (out, still, stats) = (
            dir.path().join(mode),
            dir.path().join(format!("{mode}.png")),
            dir.path().join(format!("{mode}.json")),
        );
        let s = |p: &Path| p.to_string_lossy().into_owned();
        let (code, err) = beamseg(&[
            "render",
            "scenes/cube-mirror.toml",
            "--mode",
            mode,
            "--size",
            "96x64",
            "--out",
            &s(&still),
        ]);
        assert_eq!(code, 0, "{err}");
        let (code, err) = beamseg(&[
            "animate",
            "scenes/cube-mirror.toml",
            "--mode",
            mode,
            "--size",
            "96x64",
            "--frames",
            "3",
            "--out",
            &s(&out),
            "--stats",
            &s(&stats),
        ]);
        assert_eq!(code, 0, "{err}");
        let first = pixels(&out.join("frame-0000.png"));
        assert!(first == pixels(&still), "{mode}: frame 0 differs from `beamseg render`");
        for f in 1..3 {
            assert!(
                pixels(&out.join(format!("frame-{f:04}.png"))) == first,
                "{mode}: frame {f} differs from frame 0"
            );
        }
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let reused: Vec<&str> =
            v["per_frame"].as_array().unwrap().iter().map(|f| f["reused"].as_str().unwrap()).collect();
        assert_eq!(reused, ["none", "everything", "everything"], "{mode}");
        assert!(v["fps"].as_f64().unwrap() > 0.0, "{mode}: fps {}", v["fps"]);
        // CPU work: frame 0 builds, uploads and segments; the others only build their scene.
        let cpu: Vec<f64> =
            v["per_frame"].as_array().unwrap().iter().map(|f| f["cpu_ms"].as_f64().unwrap()).collect();
        assert!(
            cpu.iter().all(|c| c.is_finite() && *c >= 0.0) && cpu[1..].iter().all(|&c| c < cpu[0]),
            "{mode}: CPU ms per frame {cpu:?}"
        );
    }
}

/// The keyed scene animated to frame 5, and its still written as a plain scene. Claim: the
/// frame's image is the still's bit for bit, and frames that move differ.
#[test]
fn a_moving_objects_frames_are_the_stills_at_its_transforms() {
    let dir = tempfile::tempdir().unwrap();
    let keyed = write(dir.path(), "keyed.toml", KEYED);
    let still_scene = write(dir.path(), "still.toml", &still([0.0, 0.0, -0.75], [0.0, 22.5, 0.0], 4.0));
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let out = dir.path().join("frames");
    let (code, err) = beamseg(&[
        "animate",
        &s(&keyed),
        "--mode",
        "exact",
        "--size",
        "80x60",
        "--frames",
        "6",
        "--out",
        &s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    let still_png = dir.path().join("still.png");
    let (code, err) =
        beamseg(&["render", &s(&still_scene), "--mode", "exact", "--size", "80x60", "--out", &s(&still_png)]);
    assert_eq!(code, 0, "{err}");
    assert!(pixels(&out.join("frame-0005.png")) == pixels(&still_png), "frame 5 differs from its still");
    let framed = dir.path().join("frame5.png");
    let (code, err) = beamseg(&[
        "render",
        &s(&keyed),
        "--frame",
        "5",
        "--mode",
        "exact",
        "--size",
        "80x60",
        "--out",
        &s(&framed),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(pixels(&framed) == pixels(&still_png), "`render --frame 5` differs from the still");
    assert!(
        pixels(&out.join("frame-0000.png")) != pixels(&out.join("frame-0005.png")),
        "the cube did not move"
    );
}

/// The default scene's camera turned by 0.1° about its look-at point (under half a pixel at
/// 128 x 128), segmented before and after. Claim: the segmentation moves continuously: some
/// pixels change path, and each of them is next to a region boundary of the first frame.
#[test]
fn a_tiny_camera_move_changes_paths_only_next_to_boundaries() {
    use beamseg::geometry::pixel_centre_f32;
    use beamseg::segment::{segment, SegmentParams};
    let scene = crate::common::shipped_scene("cube-mirror");
    let mut moved = scene.clone();
    let c = &scene.camera;
    let turn = glam::DQuat::from_axis_angle(c.up.normalize(), 0.1f64.to_radians());
    moved.camera.eye = c.look_at + turn * (c.eye - c.look_at);
    let (w, h) = (128u32, 128u32);
    let paths = |s: &beamseg::scene::Scene| {
        let tree = segment(s, &SegmentParams::for_scene(s, 1.0));
        (0..h * w)
            .map(|k| {
                let (x, y) = pixel_centre_f32(k % w, k / w, w, h);
                tree.path(tree.leaf_at(x, y)).to_vec()
            })
            .collect::<Vec<_>>()
    };
    let (a, b) = (paths(&scene), paths(&moved));
    let at = |i: i64, j: i64| {
        (i >= 0 && j >= 0 && i < w as i64 && j < h as i64).then(|| &a[(j * w as i64 + i) as usize])
    };
    let mut changed = 0;
    for k in 0..(w * h) as usize {
        if a[k] == b[k] {
            continue;
        }
        changed += 1;
        let (i, j) = ((k as u32 % w) as i64, (k as u32 / w) as i64);
        let near_boundary =
            (-1..=1).any(|dj| (-1..=1).any(|di| at(i + di, j + dj).is_some_and(|p| *p != a[k])));
        assert!(
            near_boundary,
            "pixel ({i}, {j}) changed path from {:?} to {:?} away from any boundary",
            a[k], b[k]
        );
    }
    assert!(changed > 0, "a 0.1° turn changed no pixel's path: the test compares nothing");
    assert!(changed < (w * h / 20) as usize, "{changed} of {} pixels changed path", w * h);
}

/// `--apng` beside the frames, for three frames of an orbit. Claim: the file is an animated PNG
/// of three frames, each the matching `frame-NNNN.png`.
#[test]
fn the_animated_png_holds_every_frame() {
    use image::AnimationDecoder;
    let dir = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let (out, apng) = (dir.path().join("frames"), dir.path().join("orbit.png"));
    let (code, err) = beamseg(&[
        "animate",
        "scenes/cube-mirror.toml",
        "--mode",
        "flat",
        "--size",
        "64x48",
        "--frames",
        "3",
        "--orbit",
        "90",
        "--out",
        &s(&out),
        "--apng",
        &s(&apng),
    ]);
    assert_eq!(code, 0, "{err}");
    let file = std::io::BufReader::new(std::fs::File::open(&apng).unwrap());
    let decoder = image::codecs::png::PngDecoder::new(file).unwrap().apng().unwrap();
    let frames: Vec<_> = decoder.into_frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 3, "frames in the APNG");
    for (f, frame) in frames.iter().enumerate() {
        let want = pixels(&out.join(format!("frame-{f:04}.png")));
        assert!(frame.buffer().as_raw() == &want, "APNG frame {f} differs from frame-{f:04}.png");
    }
    assert!(frames[0].buffer().as_raw() != frames[2].buffer().as_raw(), "the orbit did not move the camera");
}

/// The off-screen caster (`common::OFF_SCREEN_CASTER`) with its caster keyed to move 1.5 along
/// z over frames 0 to 2 (the segmentation stays and the shadow moves).
fn keyed_caster() -> String {
    format!(
        "{OFF_SCREEN_CASTER}
[[keyframe]]
frame = 0
objects = {{ caster = {{ translate = [0.0, 0.0, 0.0] }} }}

[[keyframe]]
frame = 2
objects = {{ caster = {{ translate = [0.0, 0.0, 1.5] }} }}
"
    )
}

/// The off-screen caster animated over 3 frames in `exact`, with reuse and with `--no-reuse`
/// (every frame built as a still). Claim: the frames are the same bit for bit; with reuse the
/// moving frames refit the BVH, copy some occluder lists but not all, and put the caster into
/// the world BSP of the objects that stay (built at frame 1, kept at frame 2); without, nothing.
#[test]
fn frames_that_reuse_the_previous_frames_work_equal_frames_built_from_scratch() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "caster.toml", &keyed_caster());
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let mut runs = Vec::new();
    for reuse in [true, false] {
        let (out, stats) =
            (dir.path().join(format!("frames-{reuse}")), dir.path().join(format!("{reuse}.json")));
        let mut args = vec!["animate".to_string(), s(&scene)];
        args.extend(["--mode", "exact", "--size", "96x72", "--out"].map(String::from));
        args.extend([s(&out), "--stats".into(), s(&stats)]);
        if !reuse {
            args.push("--no-reuse".into());
        }
        let (code, err) = beamseg(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        runs.push((out, v));
    }
    for f in 0..3 {
        let name = format!("frame-{f:04}.png");
        assert!(
            pixels(&runs[0].0.join(&name)) == pixels(&runs[1].0.join(&name)),
            "{name}: reuse changed the image"
        );
    }
    assert!(
        pixels(&runs[0].0.join("frame-0000.png")) != pixels(&runs[0].0.join("frame-0002.png")),
        "the shadow did not move"
    );
    for (reuse, (_, v)) in [true, false].iter().zip(&runs) {
        for frame in &v["per_frame"].as_array().unwrap()[1..] {
            let (lists, copied) = (frame["lists"].as_u64().unwrap(), frame["lists_reused"].as_u64().unwrap());
            let refitted = frame["bvh_refitted"].as_bool().unwrap();
            if *reuse {
                assert!(
                    copied > 0 && copied < lists,
                    "frame {}: {copied} of {lists} lists copied",
                    frame["frame"]
                );
                assert!(refitted && frame["reused"] == "lists", "frame {}: {frame}", frame["frame"]);
                // The tree of the objects that stay is built at frame 1 and kept at frame 2.
                let bsp = if frame["frame"] == 1 { "static_built" } else { "static_kept" };
                assert!(
                    frame["bsp"] == bsp,
                    "frame {}: world BSP {} instead of {bsp}",
                    frame["frame"],
                    frame["bsp"]
                );
            } else {
                assert!(copied == 0 && !refitted && frame["reused"] == "none", "--no-reuse reused: {frame}");
                assert!(frame["bsp"] == "built", "--no-reuse: world BSP {}", frame["bsp"]);
            }
        }
    }
}

/// `KEYED` plus the shipped torus mesh, which no keyframe names. Claim: every frame built with
/// the objects that no keyframe names kept from the first frame built is the scene built from
/// scratch, exactly those two objects (the mirror box and the torus) are kept, and the keyed
/// cube still moves.
#[test]
fn objects_no_keyframe_names_are_built_once_and_the_frames_stay_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let torus = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/mesh/torus-20k.obj");
    let text = format!(
        "{KEYED}\n[[object]]\ntype = \"mesh\"\nname = \"torus\"\nfile = \"{torus}\"\nmaterial = \"orange\"\n\
         scale = 0.5\ntranslate = [0.0, 3.0, 0.0]\n"
    );
    let anim = Animation::load(&write(dir.path(), "keyed-mesh.toml", &text)).unwrap();
    assert_eq!(anim.kept_objects(), 0, "nothing is kept before a frame is built");
    let mut cubes = Vec::new();
    for f in [0, 7, 20, 25, 7] {
        let (kept, fresh) = (anim.scene_at(f).unwrap(), anim.scene_at_from_scratch(f).unwrap());
        assert!(kept == fresh, "frame {f}: the scene with kept objects differs from the one built anew");
        assert_eq!(anim.kept_objects(), 2, "frame {f}: objects kept");
        assert!(kept.faces.len() > 20_000, "frame {f}: {} faces", kept.faces.len());
        cubes.push(kept.faces[0].vertices.clone());
    }
    assert!(cubes[0] != cubes[1] && cubes[1] == cubes[4], "the keyed cube does not follow its keys");
}

/// A keyframe far out (frame 1e9, and u32::MAX, where one more frame would wrap to none): the
/// default count of frames (up to the last keyframe) is bounded like `--frames`, so `animate`
/// refuses at once, naming the keyframe and `--frames`, and writes no frame; `--frames 2` renders.
#[test]
fn a_far_keyframe_does_not_make_the_default_frame_count_unbounded() {
    let dir = tempfile::tempdir().unwrap();
    for far in ["1000000000", "4294967295"] {
        let text = KEYED.replacen("frame = 30", &format!("frame = {far}"), 1);
        let scene = dir.path().join("far.toml");
        std::fs::write(&scene, text).unwrap();
        let out = dir.path().join(format!("frames-{far}"));
        let t0 = std::time::Instant::now();
        let (code, err) =
            beamseg(&["animate", scene.to_str().unwrap(), "--size", "16x16", "--out", out.to_str().unwrap()]);
        assert_ne!(code, 0, "keyframe at {far}: animate ran");
        assert!(t0.elapsed().as_secs() < 30, "keyframe at {far}: refused only after {:?}", t0.elapsed());
        assert!(
            err.contains(&format!("frame {far}")) && err.contains("--frames") && err.contains("100000"),
            "keyframe at {far}: {err}"
        );
        let written = std::fs::read_dir(&out).map_or(0, |d| d.count());
        assert_eq!(written, 0, "keyframe at {far}: {written} files written");
        let (code, err) = beamseg(&[
            "animate",
            scene.to_str().unwrap(),
            "--size",
            "16x16",
            "--frames",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "keyframe at {far} with --frames 2: {err}");
    }
}

/// One `animate` run may not name a file twice: `--apng` or `--stats` onto one of the frames it
/// writes (`DIR/frame-0002.png`), or both onto one file. Claim: refused before anything is
/// written, naming the flag and the frame, and the frame of an earlier run is left as it was; a
/// name past the run's frames, or not spelled as a frame, is fine.
#[test]
fn an_animate_run_names_no_file_twice() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("keyed.toml");
    std::fs::write(&scene, KEYED).unwrap();
    let out = dir.path().join("frames");
    std::fs::create_dir_all(&out).unwrap();
    let frame2 = out.join("frame-0002.png");
    std::fs::write(&frame2, b"earlier run").unwrap();
    let base = [
        "animate",
        scene.to_str().unwrap(),
        "--size",
        "16x16",
        "--frames",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    let stats = dir.path().join("s.json");
    for (extra, want) in [
        (vec!["--apng", frame2.to_str().unwrap()], "--apng"),
        (vec!["--stats", frame2.to_str().unwrap()], "--stats"),
        (vec!["--stats", stats.to_str().unwrap(), "--apng", stats.to_str().unwrap()], "the same file"),
    ] {
        let args: Vec<&str> = base.iter().copied().chain(extra.iter().copied()).collect();
        let (code, err) = beamseg(&args);
        assert_ne!(code, 0, "{extra:?}: animate ran");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert_eq!(std::fs::read(&frame2).unwrap(), b"earlier run", "{extra:?}: frame 2 was replaced");
        assert!(!out.join("frame-0000.png").exists(), "{extra:?}: frames were written");
    }
    // Frame 7 is not one of 4 frames, and `frame-2.png` is not how a frame is named.
    for other in ["frame-0007.png", "frame-2.png"] {
        let apng = out.join(other);
        let args: Vec<&str> = base.iter().copied().chain(["--apng", apng.to_str().unwrap()]).collect();
        let (code, err) = beamseg(&args);
        assert_eq!(code, 0, "--apng {other}: {err}");
    }
}

/// `animate` is all or nothing. An earlier run left frames 0-5 in DIR. Claim: a run whose
/// keyframes make frame 4 invalid (fov 200 degrees) is refused before a frame is rendered, naming
/// frame 4 and the fov; and a run that fails while writing (frame 3's name is taken by a
/// directory) puts none of the frames it wrote before in place. Either way every frame of the
/// earlier run is left as it was, and no temporary is left behind.
#[test]
fn a_failing_animate_run_leaves_the_directory_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    std::fs::create_dir_all(&out).unwrap();
    let earlier: Vec<std::path::PathBuf> = (0..6).map(|f| out.join(format!("frame-{f:04}.png"))).collect();
    for (f, p) in earlier.iter().enumerate() {
        std::fs::write(p, format!("earlier run, frame {f}")).unwrap();
    }
    let unchanged = |case: &str| {
        for (f, p) in earlier.iter().enumerate() {
            let text = std::fs::read_to_string(p).unwrap_or_else(|e| format!("unreadable: {e}"));
            assert_eq!(text, format!("earlier run, frame {f}"), "{case}: frame {f} was replaced");
        }
        let names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.iter().all(|n| n.starts_with("frame-")), "{case}: left behind {names:?}");
    };
    let fov = KEYED.replacen(
        "[[keyframe]]\nframe = 20",
        "[[keyframe]]\nframe = 3\ncamera = { fov = 35.0 }\n\n[[keyframe]]\nframe = 4\ncamera = { fov = 200.0 }\n\n[[keyframe]]\nframe = 20",
        1,
    );
    assert_ne!(fov, KEYED, "the fov keyframes were not put in");
    let scene = write(dir.path(), "fov.toml", &fov);
    let stats = dir.path().join("stats.json");
    let run = |scene: &Path| {
        beamseg(&[
            "animate",
            scene.to_str().unwrap(),
            "--size",
            "16x16",
            "--frames",
            "6",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ])
    };
    let (code, err) = run(&scene);
    assert_ne!(code, 0, "a frame with fov 200 rendered");
    assert!(
        err.contains("frame 4") && err.contains("fov"),
        "the error names neither frame 4 nor the fov: {err}"
    );
    unchanged("fov 200 at frame 4");
    assert!(!stats.exists(), "fov 200 at frame 4: --stats was written");

    // Frames 0-2 render and are staged; frame 3 cannot be.
    std::fs::remove_file(&earlier[3]).unwrap();
    std::fs::create_dir(&earlier[3]).unwrap();
    let scene = write(dir.path(), "keyed.toml", KEYED);
    let (code, err) = run(&scene);
    assert_ne!(code, 0, "frame 3 was written over a directory");
    assert!(err.contains("frame 3"), "the error does not name frame 3: {err}");
    std::fs::remove_dir(&earlier[3]).unwrap();
    std::fs::write(&earlier[3], "earlier run, frame 3").unwrap();
    unchanged("frame 3 not writable");
    assert!(!stats.exists(), "frame 3 not writable: --stats was written");
}

/// The off-screen caster's scene, then the same scene with one thing changed that the occluder
/// lists depend on but the segmentation's pieces may not show: the shadow light moved 3 units
/// along z; or, with only the floor in view (one piece, the whole screen, in both frames), the
/// camera turned 4 degrees about its look-at point, or widened from a fov of 40 to 50 degrees
/// (each screen cell then sees more of the floor than the cell's old list was found for).
/// Claim: `exact` of the changed
/// frame rendered after the first (its renderer made with `Renderer::after`, which copies the
/// lists it may) equals, f32 for f32, the changed frame rendered as a still; and the change is
/// visible (the images of the two frames differ). A copy of lists made for the old light or the
/// old view would miss the new shadow's blockers.
#[test]
fn lists_are_not_copied_across_a_moved_light_or_camera() {
    use crate::gpu_common::with_gpu;
    use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
    use beamseg::scene::Effects;
    let caster = parse_scene(OFF_SCREEN_CASTER, Path::new("caster.toml")).unwrap();
    let mut light = caster.clone();
    light.lights[0].position.z += 3.0;
    // The floor, wider, and the caster: nothing else is in view.
    let start = OFF_SCREEN_CASTER.find("[[object]]\ntype = \"box\"\nname = \"post\"").unwrap();
    let end = OFF_SCREEN_CASTER.find("[[object]]\ntype = \"box\"\nname = \"caster\"").unwrap();
    let slab = OFF_SCREEN_CASTER.find("[[object]]\ntype = \"box\"\nname = \"slab\"").unwrap();
    let floor_only = format!("{}{}", &OFF_SCREEN_CASTER[..start], &OFF_SCREEN_CASTER[end..slab]).replace(
        "min = [-20.0, -0.5, -20.0]\nmax = [20.0, 0.0, 20.0]",
        "min = [-50.0, -0.5, -50.0]\nmax = [50.0, 0.0, 50.0]",
    );
    let floor = parse_scene(&floor_only, Path::new("floor.toml")).unwrap();
    assert_eq!(floor.objects.len(), 2, "floor and caster only");
    let mut orbit = floor.clone();
    orbit.camera = orbit.camera.orbited(4.0);
    // From the same eye, so that nothing but the view changes (the lists' error scale is the eye's).
    let mut zoom = floor.clone();
    zoom.camera.fov_y_deg = 50.0;
    let (w, h) = (96, 72);
    let options = RenderOptions { allow_fallback: false, ..RenderOptions::default() };
    with_gpu(|gpu| {
        let level = caster.settings.max_level;
        let cases = [
            ("light moved", &caster, &light),
            ("camera turned", &floor, &orbit),
            ("camera zoomed", &floor, &zoom),
        ];
        for (what, first, next) in cases {
            let mut r = Renderer::new(gpu, first, Effects::of(first, level)).unwrap();
            let before = r.render(Mode::Exact, w, h, &options).unwrap();
            let carry = r.keep().with_scene(first.clone());
            let mut after = Renderer::after(gpu, next, Effects::of(next, level), carry).unwrap();
            let reused = after.render(Mode::Exact, w, h, &options).unwrap();
            let fresh = Renderer::new(gpu, next, Effects::of(next, level))
                .unwrap()
                .render(Mode::Exact, w, h, &options)
                .unwrap();
            let changed =
                before.pixels.colors.iter().zip(&fresh.pixels.colors).filter(|(a, b)| a != b).count();
            assert!(changed > 100, "{what}: only {changed} pixels changed, the test shows nothing");
            let off: Vec<usize> = (0..fresh.pixels.colors.len())
                .filter(|&i| reused.pixels.colors[i] != fresh.pixels.colors[i])
                .collect();
            assert!(
                off.is_empty(),
                "{what}: rendered after the first frame, {} of {} pixels differ from the still \
                 (first at {:?}: {:?} instead of {:?}; {} lists copied)",
                off.len(),
                fresh.pixels.colors.len(),
                off.first().map(|&i| (i as u32 % w, i as u32 / w)),
                off.first().map(|&i| reused.pixels.colors[i]),
                off.first().map(|&i| fresh.pixels.colors[i]),
                reused.stats.occluders.map_or(0, |o| o.reused)
            );
        }
    });
}
