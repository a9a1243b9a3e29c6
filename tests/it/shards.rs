//! Shards (docs/scale-out.md): a render split into bands with `render --shard I/N` and put
//! back with `beamseg merge` is the unsharded render bit for bit, in every mode, PNG and EXR,
//! tiled or not; `animate --shard` blocks are the unsharded frames, block starts included;
//! merge refuses a missing, duplicate, overlapping or mismatched shard, naming the shard and
//! the field, and writes nothing then; bad `--shard` values fail before any GPU work.

use beamseg::render::renderer::Mode;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs the binary in the repository root with the validation layer on, `env` set and no job
/// array's variables inherited: its exit code and stderr.
fn run(args: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_beamseg"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR")).env("BEAMSEG_VALIDATION", "1");
    for v in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "JOB_COMPLETION_INDEX"]
    {
        cmd.env_remove(v);
    }
    cmd.envs(env.iter().copied());
    let out = cmd.output().expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("] vulkan: "), "beamseg {args:?}: validation messages:\n{stderr}");
    (out.status.code().unwrap_or(-1), stderr)
}

/// [`run`], which must succeed.
fn ok(args: &[&str]) {
    let (code, err) = run(args, &[]);
    assert_eq!(code, 0, "beamseg {args:?}:\n{err}");
}

/// [`run`], which must fail saying each of `says`.
fn refused(args: &[&str], env: &[(&str, &str)], says: &[&str]) -> String {
    let (code, err) = run(args, env);
    assert_ne!(code, 0, "beamseg {args:?} succeeded");
    for s in says {
        assert!(err.contains(s), "beamseg {args:?}: the error does not say {s:?}:\n{err}");
    }
    err
}

/// The decoded size and pixels (as float bits; 8-bit channels map one to one onto them).
fn pixels(p: &Path) -> ((u32, u32), Vec<u32>) {
    let image = image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).into_rgba32f();
    (image.dimensions(), image.into_raw().into_iter().map(f32::to_bits).collect())
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temporary path")
}

/// Renders `scene` with `extra` options unsharded and in 1, 2, 3 and 7 shards merged, into
/// `dir`, and fails unless every merge decodes to the unsharded image.
fn check_merges(dir: &Path, scene: &str, extra: &[&str], ext: &str) {
    let whole = dir.join(format!("whole.{ext}"));
    let with = |more: &[&str]| ok(&[&["render", scene][..], extra, more].concat());
    with(&["--out", s(&whole)]);
    for count in [1u32, 2, 3, 7] {
        let shards: Vec<PathBuf> =
            (0..count).map(|i| dir.join(format!("shard-{i}-of-{count}.{ext}"))).collect();
        for (i, p) in shards.iter().enumerate() {
            with(&["--shard", &format!("{i}/{count}"), "--out", s(p)]);
        }
        let merged = dir.join(format!("merged-{count}.{ext}"));
        // In reverse order: merge puts the bands in their places whatever the order given.
        let mut args = vec!["merge"];
        args.extend(shards.iter().rev().map(|p| s(p)));
        args.extend(["--out", s(&merged)]);
        ok(&args);
        assert!(pixels(&merged) == pixels(&whole), "{scene} {extra:?} in {count} shards: the merge differs");
    }
}

/// Every mode, boxes-40 (shadows, mirrors, traced leaves) at 64x56: the regions image's
/// boundaries and `exact-aa`'s edge samples next to a band edge see the neighbouring band's rows.
#[test]
fn every_mode_in_1_2_3_and_7_shards_merges_into_the_unsharded_image() {
    for mode in Mode::ALL {
        let dir = tempfile::tempdir().unwrap();
        check_merges(
            dir.path(),
            "scenes/boxes-40.toml",
            &["--mode", mode.name(), "--size", "64x56", "--aa", "2"],
            "png",
        );
    }
}

/// EXR shards (linear floats), and a render in 37 x 29 tiles, whose bands are whole tile rows.
#[test]
fn exr_and_tiled_shards_merge_into_the_unsharded_image() {
    let dir = tempfile::tempdir().unwrap();
    check_merges(dir.path(), "scenes/boxes-40.toml", &["--mode", "exact", "--size", "64x56"], "exr");
    for mode in ["exact-aa", "regions", "exact"] {
        let dir = tempfile::tempdir().unwrap();
        let opts = ["--mode", mode, "--size", "96x80", "--tile", "37x29", "--aa", "2"];
        check_merges(dir.path(), "scenes/boxes-40.toml", &opts, "png");
    }
}

/// The off-screen caster of `common::OFF_SCREEN_CASTER` keyed to move, so that a block's first
/// frame follows frames whose BVH, world BSP and occluder lists the unsharded run hands on.
fn keyed_scene(dir: &Path) -> PathBuf {
    let text = format!(
        "{}\n[[keyframe]]\nframe = 0\nobjects = {{ caster = {{ translate = [0.0, 0.0, 0.0] }} }}\n\n\
         [[keyframe]]\nframe = 5\nobjects = {{ caster = {{ translate = [0.0, 0.0, 1.5] }}, slab = {{ translate = [0.3, 0.0, 0.0] }} }}\n",
        crate::common::OFF_SCREEN_CASTER
    );
    let p = dir.join("keyed.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Blocks of a camera orbit and of a moving scene, in the modes whose pixels depend most on the
/// segmentation handed on (flat's one ray a region, regions' ids) and in exact: every frame of
/// every block is the unsharded run's, the first frame of each block included.
#[test]
fn animate_blocks_are_the_unsharded_frames_block_starts_included() {
    let dir = tempfile::tempdir().unwrap();
    let keyed = keyed_scene(dir.path());
    let runs: [(&str, &[&str]); 2] =
        [("scenes/cube-mirror.toml", &["--frames", "12", "--orbit", "90"]), (s(&keyed), &["--frames", "8"])];
    for (scene, motion) in runs {
        for mode in ["flat", "regions", "exact"] {
            let all = dir.path().join(format!("all-{mode}"));
            let blocks = dir.path().join(format!("blocks-{mode}"));
            let base = [&["animate", scene, "--mode", mode, "--size", "64x48"][..], motion].concat();
            ok(&[&base[..], &["--out", s(&all)]].concat());
            for i in 0..3 {
                ok(&[&base[..], &["--shard", &format!("{i}/3"), "--out", s(&blocks)]].concat());
            }
            let frames = if motion[1] == "12" { 12 } else { 8 };
            for f in 0..frames {
                let name = format!("frame-{f:04}.png");
                assert!(
                    pixels(&all.join(&name)) == pixels(&blocks.join(&name)),
                    "{scene} {mode}: {name} of the blocks differs (blocks start at 0, {}, {})",
                    frames / 3,
                    2 * frames / 3
                );
            }
            assert_eq!(
                std::fs::read_dir(&blocks).unwrap().count(),
                frames,
                "{scene} {mode}: files of the blocks"
            );
            std::fs::remove_dir_all(&all).unwrap();
            std::fs::remove_dir_all(&blocks).unwrap();
        }
    }
}

/// Bad `--shard` values and too many shards fail with what is wrong before any GPU work (the
/// device named does not exist, so opening one would fail otherwise).
#[test]
fn bad_shards_are_refused_before_any_gpu_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let render = |shard: &str, size: &str| {
        [
            "--device",
            "no-such-device",
            "render",
            "scenes/cube-mirror.toml",
            "--size",
            size,
            "--out",
            s(&out),
            "--shard",
            shard,
        ]
        .map(String::from)
    };
    for (shard, says) in [
        ("4/4", "numbered 0 to 3"),
        ("0/0", "at least 1"),
        ("-1/3", "\"-1\" is not a whole number"),
        ("a/b", "\"a\" is not a whole number"),
    ] {
        let args = render(shard, "32x32");
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[], &[says]);
    }
    let args = render("0/9", "32x8");
    refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[], &["9 shards of an image of 8 rows"]);
    let args = render("auto", "32x8");
    refused(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        &[],
        &["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"],
    );
    refused(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        &[("JOB_COMPLETION_INDEX", "1")],
        &["--shards N"],
    );
    let jpg = dir.path().join("x.jpg");
    let args = [
        "render",
        "scenes/cube-mirror.toml",
        "--out",
        s(&jpg),
        "--shard",
        "0/2",
        "--device",
        "no-such-device",
    ];
    refused(&args, &[], &["a shard is a PNG or an EXR"]);
    let frames = dir.path().join("frames");
    let args = [
        "--device",
        "no-such-device",
        "animate",
        "scenes/cube-mirror.toml",
        "--frames",
        "3",
        "--out",
        s(&frames),
        "--shard",
        "0/4",
    ];
    refused(&args, &[], &["4 shards of 3 frames"]);
    assert!(!out.exists() && !jpg.exists(), "a refused shard left a file");
}

/// `--shard auto` takes I and N from a Slurm job array or an Indexed Job: the shards it writes
/// merge with those given as I/N.
#[test]
fn auto_shards_from_slurm_and_an_indexed_job_merge_with_fixed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    let base = ["render", "scenes/cube-mirror.toml", "--size", "40x30", "--out"];
    ok(&[&base[..], &[s(&p("whole.png"))]].concat());
    ok(&[&base[..], &[s(&p("0.png")), "--shard", "0/3"]].concat());
    let slurm =
        [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "3"), ("SLURM_ARRAY_TASK_MIN", "1")];
    let (code, err) = run(&[&base[..], &[s(&p("1.png")), "--shard", "auto"]].concat(), &slurm);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("shard 1/3"), "SLURM_ARRAY_TASK_ID 2 of an array from 1 is shard 1: {err}");
    let k8s = [("JOB_COMPLETION_INDEX", "2")];
    let (code, err) = run(&[&base[..], &[s(&p("2.png")), "--shard", "auto", "--shards", "3"]].concat(), &k8s);
    assert_eq!(code, 0, "{err}");
    ok(&["merge", s(&p("2.png")), s(&p("0.png")), s(&p("1.png")), "--out", s(&p("merged.png"))]);
    assert!(pixels(&p("merged.png")) == pixels(&p("whole.png")), "the auto shards' merge differs");
}

/// `shard` with its manifest's version replaced by `version`, written to `to` (the pixels and
/// every other field kept).
fn with_version(shard: &Path, version: &str, to: &Path) {
    let mut reader =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(shard).unwrap())).read_info().unwrap();
    let mut data = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut data).unwrap();
    let info = reader.info();
    let text =
        info.uncompressed_latin1_text.iter().find(|t| t.keyword == "beamseg-shard").unwrap().text.clone();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["version"] = version.into();
    let mut enc = png::Encoder::new(std::fs::File::create(to).unwrap(), info.width, info.height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.add_text_chunk("beamseg-shard".into(), m.to_string()).unwrap();
    enc.write_header().unwrap().write_image_data(&data).unwrap();
}

/// Merge refuses every set of shards that is not one render's bands, naming the shard and the
/// field (both scene hashes for shards of two scenes), and leaves no output, an existing one as
/// it was.
#[test]
fn merge_refuses_bad_shard_sets_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    let shard = |scene: &str, size: &str, mode: &str, shard: &str, out: &str, extra: &[&str]| {
        let out = p(out);
        let args = [
            &["render", scene, "--size", size, "--mode", mode, "--shard", shard, "--out", s(&out)][..],
            extra,
        ]
        .concat();
        ok(&args);
    };
    let cube = "scenes/cube-mirror.toml";
    for i in 0..3 {
        shard(cube, "40x30", "exact", &format!("{i}/3"), &format!("{i}.png"), &[]);
    }
    shard("scenes/boxes-40.toml", "40x30", "exact", "1/3", "other-scene.png", &[]);
    shard(cube, "40x31", "exact", "1/3", "other-size.png", &[]);
    shard(cube, "40x30", "flat", "1/3", "other-mode.png", &[]);
    shard(cube, "40x30", "exact", "1/2", "half-1.png", &[]);
    shard(cube, "40x30", "exact", "0/2", "half-0-small-tiles.png", &["--tile", "40x4"]);
    shard(cube, "40x30", "exact", "0/3", "0.exr", &[]);
    with_version(&p("1.png"), "0.0.0-other", &p("other-version.png"));
    let hash = |f: &str| {
        let text = std::fs::read(p(f)).unwrap();
        let text = String::from_utf8_lossy(&text).into_owned();
        let at = text.find("\"scene_hash\":\"").unwrap() + 14;
        text[at..at + 64].to_string()
    };
    let (cube_hash, boxes_hash) = (hash("0.png"), hash("other-scene.png"));
    assert_ne!(cube_hash, boxes_hash);
    let existing = p("existing.png");
    std::fs::write(&existing, b"the user's file").unwrap();
    let cases: [(&[&str], &[&str]); 10] = [
        (&["0.png", "1.png"], &["shard 2/3 missing"]),
        (&["0.png", "1.png", "1.png", "2.png"], &["1.png", "shard: 1/3 again"]),
        (
            &["0.png", "other-scene.png", "2.png"],
            &["other-scene.png", "scene_hash (another scene)", &boxes_hash, &cube_hash],
        ),
        (&["0.png", "other-size.png", "2.png"], &["other-size.png", "size: 40x31", "40x30"]),
        (&["0.png", "other-mode.png", "2.png"], &["other-mode.png", "mode: flat", "exact"]),
        (&["0.png", "other-version.png", "2.png"], &["other-version.png", "version: 0.0.0-other"]),
        (&["0.png", "half-1.png", "2.png"], &["half-1.png", "shard count: 2"]),
        (&["half-0-small-tiles.png", "half-1.png"], &["half-1.png", "rows: 15..30 of shard 1/2 overlap"]),
        (&["0.exr", "1.png", "2.png"], &["1.png", "format: png"]),
        (&["0.png", "missing.png", "2.png"], &["missing.png"]),
    ];
    for (files, says) in cases {
        for out in [p("merged.png"), existing.clone()] {
            let mut args = vec!["merge".to_string()];
            args.extend(files.iter().map(|f| s(&p(f)).to_string()));
            args.extend(["--out".to_string(), s(&out).to_string()]);
            refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[], says);
        }
        assert!(!p("merged.png").exists(), "{files:?}: a refused merge wrote its output");
        assert_eq!(
            std::fs::read(&existing).unwrap(),
            b"the user's file",
            "{files:?}: the existing output changed"
        );
    }
    let shards = [p("0.png"), p("1.png"), p("2.png")];
    let all = shards.each_ref().map(|q| s(q));
    refused(
        &[&["merge"][..], &all, &["--out", s(&p("m.exr"))]].concat(),
        &[],
        &["the shards are PNG images"],
    );
    refused(&[&["merge"][..], &all, &["--out", s(&p("1.png"))]].concat(), &[], &["is an input of this run"]);
    ok(&[&["merge"][..], &all, &["--out", s(&p("merged.png"))]].concat());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporaries left: {leftovers:?}");
}

/// A shard killed while it writes (SIGTERM, as `scancel` sends) leaves no temporary and the
/// shard file that was there as it was, so its task can run again.
#[test]
fn a_shard_killed_mid_write_leaves_no_partial_file() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shard-1.png");
    std::fs::write(&out, b"old").unwrap();
    let args = ["render", "scenes/boxes-40.toml", "--mode", "reference", "--size", "2048x2048"];
    let mut child = Command::new(env!("CARGO_BIN_EXE_beamseg"))
        .args(args)
        .args(["--tile", "2048x128", "--shard", "1/2", "--out", s(&out)])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let written = |d: &Path| {
        std::fs::read_dir(d).unwrap().filter_map(|e| e.ok()).any(|e| {
            e.file_name().to_string_lossy().contains(".tmp-") && e.metadata().is_ok_and(|m| m.len() > 0)
        })
    };
    let t0 = std::time::Instant::now();
    while !written(dir.path()) {
        assert!(t0.elapsed().as_secs() < 60, "the shard's temporary never appeared");
        assert!(child.try_wait().unwrap().is_none(), "the shard finished before it could be killed");
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
    let _ = Command::new("sh").args(["-c", &format!("kill -TERM {}", child.id())]).status();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "killed mid-write: {status}");
    assert_eq!(std::fs::read(&out).unwrap(), b"old", "the shard file there before changed");
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["shard-1.png"], "files left by the killed shard");
}
