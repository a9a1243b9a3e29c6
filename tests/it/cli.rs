//! Bad input on the command line: a clear message, a non-zero exit, no panic, no file left behind.

use std::path::Path;
use std::process::Command;

/// Runs the binary with the validation layer on and fails on any validation message it logs
/// (except where `env` points the loader at a broken driver on purpose: the loader's own complaints
/// are then the point); returns its exit code and stderr.
fn beamseg(args: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_beamseg"));
    cmd.args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("BEAMSEG_VALIDATION", "1")
        .env("RUST_LOG", "warn,naga=error");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let broken_driver = env.iter().any(|(k, _)| *k == "VK_ICD_FILENAMES");
    assert!(
        broken_driver || !stderr.contains("] vulkan: "),
        "beamseg {args:?}: validation messages on stderr:\n{stderr}"
    );
    (out.status.code().unwrap_or(-1), stderr)
}

const SCENE: &str = "scenes/cube-mirror.toml";

/// (arguments, extra environment, text the error must contain).
type Case<'a> = (&'a [&'a str], &'a [(&'a str, &'a str)], &'a str);

/// Each bad invocation exits non-zero with a message naming the problem, and writes nothing.
#[test]
fn bad_invocations_fail_clearly_without_partial_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.png");
    let out_s = out.to_str().unwrap();
    let cases: &[Case] = &[
        (&["render", SCENE, "--size", "0x0", "--out", out_s], &[], "at least 1"),
        (&["render", SCENE, "--size", "100000x100000", "--out", out_s], &[], "at most 65536x65536 pixels"),
        (
            &["render", SCENE, "--mode", "flat", "--size", "65537x16", "--out", out_s],
            &[],
            "--size 65537x16: image size 65537x16: beamseg renders at most 65536x65536 pixels",
        ),
        (
            &["render", SCENE, "--tile", "20000x20000", "--out", out_s],
            &[],
            "MiB limit per buffer (use smaller --tile)",
        ),
        (&["render", SCENE, "--level", "0", "--out", out_s], &[], "between 1"),
        (&["render", SCENE, "--level", "1000", "--out", out_s], &[], "between 1"),
        (&["render", "scenes/no-such-scene.toml", "--out", out_s], &[], "no-such-scene.toml"),
        (
            &["render", SCENE, "--size", "16x16", "--out", "/nonexistent-dir/out.png"],
            &[],
            "output `/nonexistent-dir/out.png`: its directory `/nonexistent-dir` is not usable",
        ),
        (
            &["render", SCENE, "--size", "16x16", "--out", out_s],
            &[("VK_ICD_FILENAMES", "/nonexistent.json")],
            "mesa-vulkan-drivers",
        ),
        (
            &["render", SCENE, "--size", "16x16", "--out", out_s, "--device", "no-such-gpu"],
            &[],
            "no-such-gpu",
        ),
        // A camera orbit of NaN or infinite degrees would render frames of the background only.
        (&["animate", SCENE, "--out", out_s, "--orbit", "NaN"], &[], "\"NaN\" is not a finite number"),
        (&["animate", SCENE, "--out", out_s, "--orbit", "inf"], &[], "\"inf\" is not a finite number"),
        (&["animate", SCENE, "--out", out_s, "--orbit=-inf"], &[], "\"-inf\" is not a finite number"),
        // Found by fuzzing: a finite but huge orbit overflowed to a NaN camera in later frames.
        (&["animate", SCENE, "--out", out_s, "--orbit=-1.7e308"], &[], "an orbit of at most 1000000 degrees"),
    ];
    for (args, env, want) in cases {
        let (code, stderr) = beamseg(args, env);
        assert_ne!(code, 0, "{args:?} succeeded");
        assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
        assert!(stderr.contains(want), "{args:?}: message does not mention {want:?}:\n{stderr}");
        assert!(!out.exists(), "{args:?} left {} behind", out.display());
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(leftovers.is_empty(), "{args:?} left temporary files: {leftovers:?}");
    }
    assert!(!Path::new("/nonexistent-dir").exists());
}

/// A good invocation writes the image and valid statistics.
#[test]
fn render_writes_image_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cube.png");
    let stats = dir.path().join("stats.json");
    let (code, stderr) = beamseg(
        &[
            "render",
            SCENE,
            "--mode",
            "flat",
            "--size",
            "32x24",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(code, 0, "{stderr}");
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (32, 24));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["mode"], "flat");
    assert_eq!(v["representative_mismatches"], 0);
    assert!(v["segment_ms"].as_f64().unwrap() > 0.0);
}

/// `--png fast` on cube-mirror at 96x64, against the default (`balanced`). Claim: the two files
/// decode to the same pixels, and they are not the same bytes (the fast deflate was used).
#[test]
fn png_fast_writes_the_same_pixels_in_another_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let balanced = dir.path().join("balanced.png");
    let fast = dir.path().join("fast.png");
    for (out, extra) in [(&balanced, &[][..]), (&fast, &["--png", "fast"][..])] {
        let mut args = vec!["render", SCENE, "--size", "96x64", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (code, stderr) = beamseg(&args, &[]);
        assert_eq!(code, 0, "{args:?}: {stderr}");
    }
    let (a, b) = (image::open(&balanced).unwrap().to_rgba8(), image::open(&fast).unwrap().to_rgba8());
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert_eq!(differ, 0, "{differ} of {} pixels differ between the encodings", a.pixels().len());
    let (sa, sb) = (std::fs::read(&balanced).unwrap(), std::fs::read(&fast).unwrap());
    assert_ne!(sa, sb, "--png fast wrote the balanced file's bytes ({} bytes)", sa.len());
}

/// The reference of boxes-40 at 96x64, with and without `--no-bins`. Claim: by default its pass is
/// `trace_visible` (first hits from the bins) with the binning's time in `bin_ms`, with
/// `--no-bins` it is `trace_reference` with no binning, and the two PNGs are the same bytes.
#[test]
fn no_bins_traces_the_same_reference_through_the_bvh_alone() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (name, extra, pass) in
        [("bins", &[][..], "trace_visible"), ("walk", &["--no-bins"][..], "trace_reference")]
    {
        let (png, json) = (dir.path().join(format!("{name}.png")), dir.path().join(format!("{name}.json")));
        let mut args = vec!["render", "scenes/boxes-40.toml", "--mode", "reference", "--size", "96x64"];
        args.extend_from_slice(&["--out", png.to_str().unwrap(), "--stats", json.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let (code, stderr) = beamseg(&args, &[]);
        assert_eq!(code, 0, "{args:?}: {stderr}");
        let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        let passes: Vec<&str> =
            stats["passes"].as_array().unwrap().iter().filter_map(|p| p["name"].as_str()).collect();
        assert_eq!(passes, [pass], "{name}: passes");
        let bin_ms = stats["bin_ms"].as_f64().unwrap();
        assert_eq!(bin_ms > 0.0, name == "bins", "{name}: bin_ms {bin_ms}");
        files.push(std::fs::read(&png).unwrap());
    }
    assert!(files[0] == files[1], "the PNGs differ ({} and {} bytes)", files[0].len(), files[1].len());
}

/// `exact` on a scene with shadow-casting lights reports its occluder lists in the statistics:
/// how long they took on the CPU and how many there are of each kind.
#[test]
fn exact_stats_report_the_occluder_lists() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("boxes.png");
    let stats = dir.path().join("stats.json");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/boxes-40.toml");
    let args = ["render", scene, "--mode", "exact", "--size", "48x32", "--out", out.to_str().unwrap()];
    let (code, stderr) = beamseg(&[&args[..], &["--stats", stats.to_str().unwrap()]].concat(), &[]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["mode"], "exact");
    assert!(v["occluders_ms"].as_f64().unwrap() > 0.0, "{v}");
    let o = &v["occluders"];
    let lists = o["lists"].as_u64().unwrap();
    let kinds =
        o["empty"].as_u64().unwrap() + o["shadowed"].as_u64().unwrap() + o["walk_bvh"].as_u64().unwrap();
    assert!(lists > 0 && kinds <= lists && o["faces"].as_u64().unwrap() > 0, "occluders: {o}");
}

/// A driver manifest that is not one (garbage JSON) is named in the message, not reported as a
/// host memory allocation failure.
#[test]
fn a_garbage_driver_manifest_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let icd = dir.path().join("garbage.json");
    std::fs::write(&icd, "{garbage").unwrap();
    let icd_s = icd.to_str().unwrap();
    let (code, stderr) = beamseg(&["info"], &[("VK_ICD_FILENAMES", icd_s)]);
    assert_ne!(code, 0);
    assert!(stderr.contains(icd_s) && stderr.contains("driver manifest"), "{stderr}");
    assert!(!stderr.contains("host memory"), "{stderr}");
}

/// The README's first command, as written there (its `render` part, with the output moved to a
/// temporary folder). Claim: it renders with the method (`exact`), and its summary line names the
/// segmentation's time, regions, leaves and pieces; `--compare-reference` adds the reference's time
/// and the speed-up.
#[test]
fn the_readme_first_command_renders_with_the_method() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let line = readme
        .lines()
        .find(|l| l.contains("cargo run --release -- render"))
        .expect("a render in the quick start");
    let args: Vec<&str> = line.split("cargo run --release -- ").nth(1).unwrap().split_whitespace().collect();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("first.png");
    let mut argv: Vec<&str> = args.clone();
    let at = argv.iter().position(|a| *a == "--out").expect("--out in the first command");
    argv[at + 1] = out.to_str().unwrap();
    let (code, err) = beamseg(&argv, &[]);
    assert_eq!(code, 0, "the README's first command failed: {err}");
    assert!(out.is_file(), "no image written");
    let summary =
        err.lines().find(|l| l.contains("->")).unwrap_or_else(|| panic!("no summary line in {err:?}"));
    assert!(summary.starts_with("exact "), "the default mode is not the method: {summary}");
    for word in ["segmentation", "regions", "leaves", "pieces"] {
        assert!(summary.contains(word), "the summary {summary:?} does not name the {word}");
    }
    argv.push("--compare-reference");
    let (code, err) = beamseg(&argv, &[]);
    assert_eq!(code, 0, "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("reference ") && (l.contains("x faster") || l.contains("x slower")))
        .unwrap_or_else(|| panic!("no comparison in {err:?}"));
    // "N.Nx faster" or "N.Nx slower", N at least 1: a factor below 1 is said the other way round.
    let factor: f64 = line
        .split(" is ")
        .nth(1)
        .and_then(|rest| rest.split('x').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no factor in {line:?}"));
    assert!(factor >= 1.0, "the comparison says a factor below 1: {line:?}");
}

/// `--compare-reference` says "slower" where the mode is slower than its ground truth: a 16x16
/// `exact` render in a fresh process (its segmentation, lists and pipelines against one reference
/// pass) is, and so it must not read "0.3x faster".
#[test]
fn compare_reference_says_slower_where_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiny.png");
    let (code, err) = beamseg(
        &[
            "render",
            "scenes/boxes-40.toml",
            "--size",
            "16x16",
            "--compare-reference",
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let line = err.lines().find(|l| l.starts_with("reference ")).unwrap_or_else(|| panic!("{err}"));
    let (exact_ms, truth_ms) = {
        let summary = err.lines().find(|l| l.starts_with("exact ")).unwrap_or_else(|| panic!("{err}"));
        let ms = |text: &str, after: &str| -> f64 {
            let t = text.split(after).next().unwrap();
            t.rsplit(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("no time in {text:?}"))
        };
        (ms(summary, " ms total"), ms(line.split(';').next().unwrap(), " ms"))
    };
    let want = if truth_ms >= exact_ms { "faster" } else { "slower" };
    assert!(line.contains(want), "exact {exact_ms} ms, reference {truth_ms} ms, but: {line:?}");
}

/// Names in `dir`, sorted.
fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `export --format mitsuba --out y.xml` writes its meshes as `y-K.obj` beside the XML, files the
/// user never named. The rule: an existing `y-K.obj` is replaced only if an export to `y.xml`
/// wrote it (its first line is the stamp that names `y.xml`). Claim: a user's own `y-0.obj`, an
/// export's mesh for another XML (`z.xml`'s, renamed), and the scene's own OBJ input of that name
/// are each refused with a message naming the file, before anything is written (no `y.xml`, no
/// temporary, every file byte for byte as it was); a second export to `y.xml` replaces the first
/// one's meshes.
#[test]
fn the_mitsuba_export_replaces_no_mesh_file_it_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("y.xml");
    let mesh = dir.path().join("y-0.obj");
    let export = |scene: &str, out: &Path| {
        beamseg(&["export", scene, "--format", "mitsuba", "--out", out.to_str().unwrap()], &[])
    };
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-mirror.toml");

    // A file of the user's.
    let mine = "# my own mesh\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    std::fs::write(&mesh, mine).unwrap();
    let (code, err) = export(scene, &xml);
    assert_ne!(code, 0, "the export replaced {}", mesh.display());
    assert!(
        err.contains(&format!("output `{}`", mesh.display())) && err.contains("refusing to replace it"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&mesh).unwrap(), mine, "{} was changed", mesh.display());
    assert_eq!(names_in(dir.path()), ["y-0.obj"], "the refused export wrote something");

    // A mesh another export wrote, for z.xml, renamed to y-0.obj.
    std::fs::remove_file(&mesh).unwrap();
    let (code, err) = export(scene, &dir.path().join("z.xml"));
    assert_eq!(code, 0, "{err}");
    let z0 = std::fs::read_to_string(dir.path().join("z-0.obj")).unwrap();
    std::fs::rename(dir.path().join("z-0.obj"), &mesh).unwrap();
    let (code, err) = export(scene, &xml);
    assert!(code != 0 && err.contains(&format!("output `{}`", mesh.display())), "{err}");
    assert_eq!(std::fs::read_to_string(&mesh).unwrap(), z0, "{} was changed", mesh.display());
    assert!(!xml.exists(), "the refused export wrote {}", xml.display());

    // Its own meshes: the second export to y.xml replaces the first's.
    std::fs::remove_file(&mesh).unwrap();
    let (code, err) = export(scene, &xml);
    assert_eq!(code, 0, "{err}");
    let first = std::fs::read_to_string(&mesh).unwrap();
    assert!(first.starts_with("# beamseg export --format mitsuba: a mesh of y.xml\n"), "{first}");
    std::fs::write(&mesh, first.replace("\nv ", "\n# edited\nv ")).unwrap();
    let (code, err) = export(scene, &xml);
    assert_eq!(code, 0, "the export refused its own mesh: {err}");
    assert_eq!(std::fs::read_to_string(&mesh).unwrap(), first, "y-0.obj was not replaced");
    assert!(!names_in(dir.path()).iter().any(|n| n.contains(".tmp")), "{:?}", names_in(dir.path()));

    // The scene's own mesh, of the name the export would give its material 0.
    let input = tempfile::tempdir().unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    std::fs::write(input.path().join("s-0.obj"), obj).unwrap();
    let s = input.path().join("s.toml");
    std::fs::write(
        &s,
        "[camera]\neye = [0.5, 0.5, 3.0]\nlook_at = [0.5, 0.5, 0.0]\nfov = 60.0\n\
         [material.grey]\ntype = \"diffuse\"\n\
         [[object]]\ntype = \"mesh\"\nmaterial = \"grey\"\nfile = \"s-0.obj\"\n",
    )
    .unwrap();
    let (code, err) = export(s.to_str().unwrap(), &input.path().join("s.xml"));
    assert!(code != 0 && err.contains("s-0.obj") && err.contains("input of this run"), "{err}");
    assert_eq!(std::fs::read_to_string(input.path().join("s-0.obj")).unwrap(), obj);
    assert_eq!(names_in(input.path()), ["s-0.obj", "s.toml"]);
}
