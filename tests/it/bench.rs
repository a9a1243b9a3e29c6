//! `beamseg bench` on a tiny configuration: well-formed CSV and JSON, consistent numbers.

use crate::gpu_common;

use beamseg::bench::{run, BenchConfig};
use beamseg::render::renderer::Mode;
use beamseg::scene::load_scene;
use gpu_common::with_gpu;
use std::path::{Path, PathBuf};

#[test]
fn tiny_bench_writes_consistent_csv_json_and_plots() {
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let config = BenchConfig {
        modes: vec![Mode::Flat, Mode::Exact, Mode::ExactAa, Mode::Reference, Mode::ReferenceAa],
        sizes: vec![(32, 32), (48, 32)],
        levels: vec![2],
        repeat: 2,
        aa: 2,
        all_effects: false,
        min_piece_px: beamseg::segment::DEFAULT_MIN_PIECE_PX,
        peer: None,
        exact_route: Default::default(),
        bins: true,
    };
    let report = with_gpu(|gpu| {
        let mut calls = 0;
        let r = run(gpu, &[("cube-mirror".into(), scene.clone())], &config, |_| calls += 1).unwrap();
        assert_eq!(calls, 2 * 5 * 3, "one progress call per warm-up and repeat");
        r
    });
    assert_eq!(report.records.len(), 2 * 5, "one record per size and mode");
    for r in &report.records {
        assert!(
            r.time_ms.median > 0.0 && r.gpu_ms.min > 0.0,
            "{} {}x{}: non-positive time {:?}",
            r.mode,
            r.width,
            r.height,
            r.time_ms
        );
        assert!(r.time_ms.min <= r.time_ms.median && r.time_ms.median <= r.time_ms.max);
        assert_eq!(r.repeats, 2);
        match r.mode {
            // The ground truths are not scored against themselves; the AA truth is timed
            // against the reference and costs more.
            "reference" | "reference-aa" => {
                assert!(
                    r.error.is_none(),
                    "{}: a ground truth has no error of its own: {:?}",
                    r.mode,
                    r.error
                );
                assert_eq!(r.ground_truth, "reference");
                if r.mode == "reference" {
                    assert!((r.speedup - 1.0).abs() < 1e-12);
                } else {
                    // Its speed-up is a measured ratio (no timing claim here); its rays are exact:
                    // 2 x 2 primary samples per pixel.
                    assert!(r.speedup.is_finite() && r.speedup > 0.0, "reference-aa speed-up {}", r.speedup);
                    let plain = report
                        .records
                        .iter()
                        .find(|q| q.mode == "reference" && (q.width, q.height) == (r.width, r.height))
                        .expect("the reference row");
                    assert_eq!(r.rays[0], 4 * plain.rays[0], "reference-aa primary rays at 2x2");
                }
            }
            mode => {
                let e = r.error.unwrap_or_else(|| panic!("{mode}: no error measured"));
                let want = if mode == "exact-aa" { "reference-aa" } else { "reference" };
                assert_eq!(r.ground_truth, want, "{mode}: scored against the wrong truth");
                match mode {
                    // exact and exact-aa equal their truths up to rounding at a few boundary pixels.
                    "exact" | "exact-aa" => assert!(
                        e.frac_off <= 0.01 && e.mean_abs < 0.2,
                        "{mode} {}x{}: {:.2}% of pixels off by > 1/255 (mean {:.3}) vs {want}",
                        r.width,
                        r.height,
                        100.0 * e.frac_off,
                        e.mean_abs
                    ),
                    // flat paints one colour per region: visibly off where the lighting varies in
                    // a region (the cube's faces), but not garbage.
                    "flat" => assert!(
                        e.mean_abs > 0.2 && e.psnr_db.is_some_and(|p| p > 15.0),
                        "flat {}x{}: error {e:?} is not that of a flat-shaded image",
                        r.width,
                        r.height
                    ),
                    _ => {}
                }
            }
        }
        assert!(r.rays[0] > 0, "{}: no primary rays", r.mode);
        // Rays per second: each kind's count over the render's time, and all four together.
        let per_s = |n: u64| n as f64 / (r.time_ms.median * 1e3);
        let want = [
            per_s(r.rays[0]),
            per_s(r.rays[1]),
            per_s(r.rays[2]),
            per_s(r.rays[3]),
            per_s(r.rays.iter().sum()),
        ];
        for (k, (got, want)) in r.mrays_per_s.iter().zip(want).enumerate() {
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1.0),
                "{} {}x{}: Mrays/s [{k}] is {got}, rays over time give {want}",
                r.mode,
                r.width,
                r.height
            );
        }
    }
    let rays_table = report.to_rays_markdown();
    let truths = report.records.iter().filter(|r| r.mode.starts_with("reference")).count();
    assert_eq!(
        rays_table.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| scene")).count(),
        truths,
        "{rays_table}"
    );
    let csv = report.to_csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + report.records.len());
    let columns = lines[0].split(',').count();
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), columns, "ragged CSV line: {l}");
    }
    let json: serde_json::Value = serde_json::from_str(&serde_json::to_string(&report).unwrap()).unwrap();
    assert_eq!(json["records"].as_array().map(Vec::len), Some(report.records.len()));
    assert!(report.to_markdown().lines().count() >= 2 + report.records.len());
    // The host's steal: read from /proc/stat on Linux, a share of the run's CPU time, and named
    // in the report beside the configurations that lost over 5% of it. A configuration timed
    // within one tick of the kernel's clock (10 ms) has none.
    for r in &report.records {
        assert!(r.host_steal_share.is_none_or(|s| (0.0..=1.0).contains(&s)), "{r:?}");
    }
    if cfg!(target_os = "linux") {
        let share = report.host_steal_share;
        assert!(share.is_some_and(|s| (0.0..=1.0).contains(&s)), "the run's steal share {share:?}");
        assert!(report.to_markdown().contains("Host: "), "{}", report.to_markdown());
    }
    let mut noisy = report.clone();
    noisy.host_steal_share = Some(0.03);
    for r in &mut noisy.records {
        r.host_steal_share = Some(0.01);
    }
    assert!(!noisy.host_note().contains("over 5%"), "{}", noisy.host_note());
    noisy.records[1].host_steal_share = Some(0.12);
    let (r, note) = (&noisy.records[1], noisy.host_note());
    let named = format!("{} L{} {}x{} {} (12%)", r.scene, r.level, r.width, r.height, r.mode);
    assert!(note.starts_with("Host: 3.0% ") && note.contains(&named), "{note} does not name {named}");
    noisy.host_steal_share = None;
    assert_eq!(noisy.host_note(), "", "no host line where the system does not say");
}

/// `beamseg bench` on two sizes: the binary writes the tables and the two plots (time against
/// size, error against time) that docs/performance.md shows, each a readable PNG.
#[test]
fn bench_command_writes_tables_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_beamseg"))
        .args([
            "bench",
            "scenes/cube-mirror.toml",
            "--modes",
            "flat,exact,reference",
            "--sizes",
            "32x32,48x32",
        ])
        .args(["--repeat", "1", "--out"])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs");
    assert!(out.status.success(), "bench failed: {}", String::from_utf8_lossy(&out.stderr));
    for table in ["bench.csv", "bench.json", "bench.md"] {
        let len = std::fs::metadata(dir.path().join(table)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{table} missing or empty");
    }
    if cfg!(target_os = "linux") {
        let md = std::fs::read_to_string(dir.path().join("bench.md")).unwrap();
        assert!(md.contains("Host: "), "bench.md says nothing of the host's steal:\n{md}");
    }
    // The figures depend on the driver's release (lavapipe's Mesa): both tables name it.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap()).unwrap();
    let driver = json["driver"].as_str().unwrap_or_default();
    assert!(!driver.is_empty(), "bench.json names no driver: {}", json["device"]);
    let md = std::fs::read_to_string(dir.path().join("bench.md")).unwrap();
    assert!(md.contains(&format!("({driver})")), "bench.md does not name the driver {driver:?}:\n{md}");
    let mut plots: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    plots.sort();
    assert_eq!(plots.len(), 2, "a time-vs-size and an error-vs-time plot: {plots:?}");
    for f in plots {
        let img = image::open(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(img.width() > 100 && img.height() > 100, "{}: {}x{}", f.display(), img.width(), img.height());
    }
}

/// `beamseg bench` whose output directory holds one of its scene's inputs under a table's name
/// (an OBJ mesh saved as `bench.csv`). Claim: it is refused before any work, naming the file as an
/// input, and the mesh is left as it was; with another `--out` the same run writes its tables.
#[test]
fn bench_replaces_no_input_of_its_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    std::fs::write(dir.path().join("bench.csv"), mesh).unwrap();
    let scene = dir.path().join("scene.toml");
    let cube =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-mirror.toml")).unwrap();
    std::fs::write(
        &scene,
        format!(
            "{cube}\n[[object]]\ntype = \"mesh\"\nfile = \"bench.csv\"\nmaterial = \"{}\"\n",
            first_material(&cube)
        ),
    )
    .unwrap();
    let run = |out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_beamseg"))
            .arg("bench")
            .arg(&scene)
            .args(["--modes", "flat", "--sizes", "16x16", "--repeat", "1", "--out"])
            .arg(out)
            .output()
            .expect("the binary runs")
    };
    let out = run(dir.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "bench wrote over its scene's mesh");
    assert!(err.contains("bench.csv") && err.contains("input"), "the error does not name the input: {err}");
    assert_eq!(std::fs::read_to_string(dir.path().join("bench.csv")).unwrap(), mesh, "the mesh was replaced");
    let other = dir.path().join("out");
    let out = run(&other);
    assert!(out.status.success(), "bench into another directory: {}", String::from_utf8_lossy(&out.stderr));
    assert!(other.join("bench.csv").is_file(), "no table written");
}

/// The name of the first `[material.NAME]` of a scene's text.
fn first_material(text: &str) -> &str {
    let start = text.find("[material.").expect("a material") + "[material.".len();
    &text[start..start + text[start..].find(']').unwrap()]
}

/// Modes whose ground truths were not asked for. Claim: bench renders the truths anyway (rows of
/// their own), so every mode is scored: no missing errors, no 0.0x speed-ups.
#[test]
fn bench_renders_the_ground_truths_it_was_not_asked_for() {
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let config = small_config(vec![Mode::Exact, Mode::ExactAa], None);
    let report = with_gpu(|gpu| run(gpu, &[("cube-mirror".into(), scene)], &config, |_| {}).unwrap());
    let mut modes: Vec<&str> = report.records.iter().map(|r| r.mode).collect();
    modes.sort();
    assert_eq!(modes, ["exact", "exact-aa", "reference", "reference-aa"]);
    for r in report.records.iter().filter(|r| r.mode.starts_with("exact")) {
        assert!(
            r.error.is_some() && r.speedup > 0.0,
            "{}: error {:?}, speed-up {}",
            r.mode,
            r.error,
            r.speedup
        );
    }
}

/// A peer renderer through the `--peer` protocol, played by a shell script that reports two times
/// and writes, as the protocol says (f32 RGB rows, the top row first), beamseg's own reference
/// image of the cell, rendered here beforehand; and a peer whose script is missing. Claim: the
/// first gives a `peer` row with its median time, an error of zero against the reference (so the
/// bench reads the rows in the protocol's order: the same image upside down is far off, as checked
/// here too), and every mode's speed-up over it; the second is left out with a note, and the modes
/// are still measured.
#[test]
fn a_peer_renderer_is_timed_and_scored_and_a_missing_one_is_left_out() {
    use beamseg::bench::{image_error, peer::Peer};
    use beamseg::render::renderer::{RenderOptions, Renderer};
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // The reference of small_config's one cell: 32x32 at level 2.
    let (w, h) = (32usize, 32usize);
    let effects = beamseg::scene::Effects::of(&scene, 2);
    let reference = with_gpu(|gpu| {
        let mut r = Renderer::new(gpu, &scene, effects).unwrap();
        r.render(Mode::Reference, w as u32, h as u32, &RenderOptions { aa: 2, ..RenderOptions::default() })
            .unwrap()
            .pixels
            .colors
    });
    let flipped: Vec<[f32; 4]> = reference.chunks(w).rev().flatten().copied().collect();
    let upside_down = image_error(&flipped, &reference);
    assert!(upside_down.frac_off > 0.2, "the reference looks alike upside down: {upside_down:?}");
    let image = dir.path().join("reference.f32");
    let bytes: Vec<u8> = reference.iter().flat_map(|c| c[..3].iter().flat_map(|x| x.to_le_bytes())).collect();
    assert_eq!(bytes.len(), w * h * 12);
    std::fs::write(&image, bytes).unwrap();
    let script = dir.path().join("peer.sh");
    // Arguments: SCENE --size WxH --repeat N --out IMAGE.
    std::fs::write(
        &script,
        format!(
            "cp '{}' \"$7\"\n\
             echo '{{\"peer\": \"fake\", \"version\": \"0\", \"variant\": \"sh\", \"threads\": 1, \"times_ms\": [4.0, 6.0]}}'\n",
            image.display()
        ),
    )
    .unwrap();
    let fake = Peer { name: "fake", script, python: "/bin/sh".into() };
    let missing = Peer { name: "gone", script: dir.path().join("nothing.py"), python: "/bin/sh".into() };
    for (peer, works) in [(fake, true), (missing, false)] {
        let config = small_config(vec![Mode::Exact], Some((peer, dir.path().to_path_buf())));
        let report =
            with_gpu(|gpu| run(gpu, &[("cube-mirror".into(), scene.clone())], &config, |_| {}).unwrap());
        let rows: Vec<_> = report.records.iter().filter(|r| r.peer).collect();
        assert!(report.records.iter().any(|r| r.mode == "exact"), "the modes are measured either way");
        if works {
            assert_eq!(rows.len(), 1, "one peer row: {:?}", report.records);
            let p = rows[0];
            assert_eq!((p.mode, p.time_ms.median, p.repeats), ("fake", 5.0, 2));
            let e = p.error.expect("scored against the reference");
            assert!(
                e.frac_off == 0.0 && e.max_abs <= 1,
                "the peer's image is the reference, top row first, but scores {e:?} (upside down: {upside_down:?})"
            );
            let exact = report.records.iter().find(|r| r.mode == "exact").unwrap();
            let want = 5.0 / exact.time_ms.median;
            assert!(
                (exact.speedup_vs_peer.unwrap() - want).abs() < 1e-9,
                "{:?} vs {want}",
                exact.speedup_vs_peer
            );
            assert!(report.to_peer_markdown().contains("| cube-mirror |"), "{}", report.to_peer_markdown());
        } else {
            assert!(rows.is_empty());
            assert!(
                report.peer_notes.iter().any(|n| n.contains("no script") && n.contains("goes on without it")),
                "{:?}",
                report.peer_notes
            );
            assert!(report.to_peer_markdown().is_empty());
        }
    }
}

/// A peer that exits with [`EXIT_MISSING`](beamseg::bench::peer::EXIT_MISSING) (3: its
/// dependencies are missing, as the Mitsuba script does without `mitsuba` or `numpy`), beside one
/// that fails otherwise (exit 1). Claim: the first is unavailable, reported with what it said on
/// stderr (`bench` goes on without it); the second is a failure naming its exit status.
#[test]
fn a_peer_missing_its_dependencies_is_unavailable_and_one_that_fails_is_a_failure() {
    use beamseg::bench::peer::{self, Peer, PeerError};
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let effects = beamseg::scene::Effects::of(&scene, 2);
    let dir = tempfile::tempdir().unwrap();
    let said = "mitsuba_whitted: mitsuba is not installed (No module named 'mitsuba')";
    for (code, unavailable) in [(peer::EXIT_MISSING, true), (1, false)] {
        let script = dir.path().join(format!("exit{code}.sh"));
        std::fs::write(&script, format!("echo \"{said}\" >&2\nexit {code}\n")).unwrap();
        let p = Peer { name: "fake", script, python: "/bin/sh".into() };
        let e = peer::run(&p, &scene, &effects, 8, 8, 1, dir.path()).expect_err("the peer gave no image");
        let msg = e.to_string();
        match (unavailable, &e) {
            (true, PeerError::Unavailable(_)) => {
                assert_eq!(msg, format!("peer fake: {said}"), "exit {code}: the message")
            }
            (false, PeerError::Failed(_)) => {
                assert!(msg.contains("exit status: 1") && msg.contains(said), "exit {code}: {msg}")
            }
            _ => panic!("exit {code}: want unavailable = {unavailable}, got {e:?}"),
        }
    }
}

/// A one-repeat bench of `modes` at 32x32, level 2, `--aa 2`, beside `peer` (and its folder) if any.
fn small_config(modes: Vec<Mode>, peer: Option<(beamseg::bench::peer::Peer, PathBuf)>) -> BenchConfig {
    BenchConfig {
        modes,
        sizes: vec![(32, 32)],
        levels: vec![2],
        repeat: 1,
        aa: 2,
        all_effects: false,
        min_piece_px: beamseg::segment::DEFAULT_MIN_PIECE_PX,
        peer,
        exact_route: Default::default(),
        bins: true,
    }
}

/// Peers that misbehave: times that are no durations (1e308, negative, zero) and images that are
/// no image (a link to /dev/zero, a file larger than the image can be). Claim: each is refused
/// with a note naming the problem, quickly (the image is never read past its size), and the
/// bench's own modes are still measured.
#[test]
fn a_misbehaving_peer_is_refused_with_a_note() {
    use beamseg::bench::peer::Peer;
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let image = "w=${3%x*}; h=${3#*x}; head -c $((w * h * 12)) /dev/zero > \"$7\"\n";
    let report = |times: &str| {
        format!("echo '{{\"peer\": \"bad\", \"version\": \"0\", \"variant\": \"sh\", \"threads\": 1, \"times_ms\": [{times}]}}'\n")
    };
    let cases = [
        (format!("{image}{}", report("1e308")), "not a duration"),
        (format!("{image}{}", report("-4.0, 6.0")), "not a duration"),
        (format!("{image}{}", report("0")), "not a duration"),
        (format!("ln -sf /dev/zero \"$7\"\n{}", report("4.0")), "not a regular file"),
        (
            format!(
                "w=${{3%x*}}; h=${{3#*x}}; head -c $((w * h * 24)) /dev/zero > \"$7\"\n{}",
                report("4.0")
            ),
            "more than the limit",
        ),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let script = dir.path().join(format!("peer{i}.sh"));
        std::fs::write(&script, format!("rm -f \"$7\"\n{body}")).unwrap();
        let peer = Peer { name: "bad", script, python: "/bin/sh".into() };
        let config = small_config(vec![Mode::Flat], Some((peer, dir.path().to_path_buf())));
        let t0 = std::time::Instant::now();
        let report =
            with_gpu(|gpu| run(gpu, &[("cube-mirror".into(), scene.clone())], &config, |_| {}).unwrap());
        assert!(t0.elapsed().as_secs() < 60, "case {i}: the bench took {:?}", t0.elapsed());
        assert!(
            report.records.iter().all(|r| !r.peer),
            "case {i}: a peer row was made: {:?}",
            report.records
        );
        assert!(report.records.iter().any(|r| r.mode == "flat"), "case {i}: the modes are measured");
        assert!(
            report.peer_notes.iter().any(|n| n.contains(want) && n.contains("goes on without it")),
            "case {i}: no note saying {want:?}: {:?}",
            report.peer_notes
        );
    }
}

/// cube-mirror's reference at 32x32, with the bins (the default) and without (`--no-bins`).
/// Claim: the bench times the pass each asks for (`trace_visible`, `trace_reference`), and
/// `exact` scores the same against either ground truth, which are the same image.
#[test]
fn bench_without_bins_times_the_bvh_walk_of_the_same_reference() {
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml")).unwrap();
    let mut errors = Vec::new();
    for (bins, pass) in [(true, "trace_visible"), (false, "trace_reference")] {
        let config = BenchConfig { bins, ..small_config(vec![Mode::Reference, Mode::Exact], None) };
        let report =
            with_gpu(|gpu| run(gpu, &[("cube-mirror".into(), scene.clone())], &config, |_| {}).unwrap());
        let reference = report.records.iter().find(|r| r.mode == "reference").expect("a reference row");
        let passes: Vec<&str> = reference.passes.keys().map(String::as_str).collect();
        assert_eq!(passes, [pass], "bins {bins}: the reference's passes");
        let exact = report.records.iter().find(|r| r.mode == "exact").expect("an exact row");
        errors.push(format!("{:?}", exact.error));
    }
    assert_eq!(errors[0], errors[1], "exact's error against the binned and the walked reference");
}
