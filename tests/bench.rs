//! `beamseg bench` on a tiny configuration: well-formed CSV and JSON, consistent numbers.

mod gpu_common;

use beamseg::bench::{plot::write_plots, run, BenchConfig};
use beamseg::render::renderer::Mode;
use beamseg::scene::load_scene;
use gpu_common::with_gpu;
use std::path::Path;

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
        let e = r.error.expect("every mode here has a ground truth");
        if r.mode == "reference" || r.mode == "reference-aa" || r.mode == "exact" {
            // The ground truths against themselves, and exact against the reference at 32x32
            // (a handful of boundary pixels may differ by rounding).
            if r.mode != "exact" {
                assert!(
                    e.psnr_db.is_none() && e.mean_abs == 0.0 && e.max_abs == 0,
                    "{}: error vs itself {e:?}",
                    r.mode
                );
                assert!((r.speedup - 1.0).abs() < 1e-12);
            }
        }
        if r.mode == "exact-aa" {
            assert_eq!(r.ground_truth, "reference-aa");
        }
        assert!(r.rays[0] > 0, "{}: no primary rays", r.mode);
    }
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
    let dir = tempfile::tempdir().unwrap();
    let files = write_plots(&report, dir.path()).unwrap();
    assert_eq!(files.len(), 2, "a time-vs-size and an error-vs-time plot: {files:?}");
    for f in files {
        let img = image::open(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(img.width() > 100 && img.height() > 100);
    }
}
