//! `beamseg bench`: its arguments and its handler (the runner itself is the library's `bench`).

use crate::{load, open_gpu, parse_min_piece_px, parse_size, EffectsChoice, MAX_LEVEL};
use anyhow::{bail, Context, Result};
use beamseg::output::Outputs;
use beamseg::render::renderer::Mode;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scene files (TOML).
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Modes to time, comma separated.
    #[arg(
        long,
        value_parser = super::mode_parser(),
        value_delimiter = ',',
        default_value = "flat,interp,exact,exact-aa,reference,reference-aa"
    )]
    modes: Vec<Mode>,
    /// Image sizes, comma separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_size, default_value = "256x256,512x512,1024x1024")]
    sizes: Vec<(u32, u32)>,
    /// Levels to request, comma separated (default: each scene's max_level).
    #[arg(long, value_delimiter = ',')]
    levels: Vec<u32>,
    /// Timed repeats per configuration, after one warm-up (at least 1).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1000))]
    repeat: u64,
    /// Samples per pixel side for the -aa modes.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=16))]
    aa: u32,
    /// Which effects to simulate: those the scene calls for, or all (for comparison).
    #[arg(long, value_enum, default_value = "auto")]
    effects: EffectsChoice,
    /// The segmentation's floor: open pieces smaller than this many pixels (of each size) are not cut further but traced per pixel (0: no floor).
    #[arg(long, default_value_t = beamseg::segment::DEFAULT_MIN_PIECE_PX, value_parser = parse_min_piece_px)]
    min_piece_px: f64,
    /// How `exact` and `exact-aa` shade (see `beamseg render --exact-route`).
    #[arg(long, value_parser = super::exact_route_parser(), default_value = "auto")]
    exact_route: beamseg::render::renderer::ExactRoute,
    /// Every ray walks the BVH: no first level from the bins of projected faces (see `beamseg
    /// render --no-bins`).
    #[arg(long)]
    no_bins: bool,
    /// Also time a peer renderer on the same scenes in beamseg's shading model and score it
    /// against the reference: `mitsuba` (Mitsuba 3 through bench/peers/mitsuba_whitted.py; needs
    /// Python with `mitsuba` and `numpy`, else the bench says so and goes on without it).
    #[arg(long, value_parser = ["mitsuba"])]
    peer: Option<String>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

pub fn bench_command(device: &Option<String>, args: BenchArgs) -> Result<ExitCode> {
    let mut scenes = Vec::new();
    for p in &args.scenes {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        scenes.push((name, load(p)?));
    }
    // Every file a scene was read from: no table or plot of the run may replace one, and the
    // fixed tables are checked before any work.
    let inputs: Vec<PathBuf> =
        scenes.iter().flat_map(|(_, s): &(String, beamseg::scene::Scene)| s.sources.clone()).collect();
    let mut outputs = Outputs::new(&inputs);
    for &l in &args.levels {
        if l == 0 || l > MAX_LEVEL {
            bail!("--levels {l}: levels must be between 1 and {MAX_LEVEL}");
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    for name in ["bench.csv", "bench.json", "bench.md"] {
        outputs.plan(&args.out.join(name))?;
    }
    let gpu = open_gpu(device)?;
    let mut report = beamseg::bench::BenchReport {
        device: String::new(),
        driver: String::new(),
        repeat: 0,
        aa: 0,
        records: Vec::new(),
        peer_notes: Vec::new(),
        host_steal_share: None,
    };
    // The peer's script is looked for in the current directory's checkout, then in this build's.
    let root = if Path::new("bench/peers").is_dir() {
        PathBuf::from(".")
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    };
    let mut peer = match args.peer.as_deref() {
        Some("mitsuba") => {
            let dir = args.out.join("peer");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            Some((beamseg::bench::peer::Peer::mitsuba(&root), dir))
        }
        _ => None,
    };
    let configs: usize = scenes.len() * args.levels.len().max(1) * args.sizes.len() * args.modes.len();
    let bar = indicatif::ProgressBar::new((configs as u64) * (args.repeat.max(1) + 1));
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed_precise} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let start = beamseg::bench::host::cpu_ticks();
    for (name, scene) in &scenes {
        let levels =
            if args.levels.is_empty() { vec![scene.settings.max_level] } else { args.levels.clone() };
        let config = beamseg::bench::BenchConfig {
            modes: args.modes.clone(),
            sizes: args.sizes.clone(),
            levels,
            repeat: args.repeat as usize,
            aa: args.aa,
            all_effects: args.effects == EffectsChoice::All,
            min_piece_px: args.min_piece_px,
            peer: peer.clone(),
            exact_route: args.exact_route,
            bins: !args.no_bins,
        };
        let one = beamseg::bench::run(&gpu, &[(name.clone(), scene.clone())], &config, |msg| {
            bar.set_message(msg.to_owned());
            bar.inc(1);
        })
        .with_context(|| format!("benchmarking {name}"))?;
        report.device = one.device;
        report.driver = one.driver;
        report.repeat = one.repeat;
        report.aa = one.aa;
        report.records.extend(one.records);
        for note in one.peer_notes {
            if note.contains("goes on without it") {
                eprintln!("warning: {note}");
                peer = None;
            }
            if !report.peer_notes.contains(&note) {
                report.peer_notes.push(note);
            }
        }
    }
    bar.finish_and_clear();
    report.host_steal_share = beamseg::bench::host::steal_share(start, beamseg::bench::host::cpu_ticks());
    write_report(&report, &args.out, outputs)?;
    Ok(ExitCode::SUCCESS)
}

/// The tables (CSV, JSON, Markdown, and the peer's), printed and written to `out`, and the plots,
/// staged in `outputs` and put in place together.
fn write_report(report: &beamseg::bench::BenchReport, out: &Path, mut outputs: Outputs) -> Result<()> {
    let mut md = report.to_markdown();
    let peer_md = report.to_peer_markdown();
    let text = |s: &str| {
        let bytes = s.as_bytes().to_vec();
        move |tmp: &Path| beamseg::output::write_temp(tmp, bytes)
    };
    if !peer_md.is_empty() {
        md.push('\n');
        md.push_str(&peer_md);
        outputs.stage(&out.join("peer.md"), text(&peer_md))?;
    }
    outputs.stage(&out.join("bench.csv"), text(&report.to_csv()))?;
    outputs.stage(&out.join("bench.json"), text(&serde_json::to_string_pretty(report)?))?;
    outputs.stage(&out.join("bench.md"), text(&md))?;
    let plots = super::plot::write_plots(report, out, &mut outputs).map_err(anyhow::Error::msg)?;
    outputs.commit()?;
    println!("{md}");
    eprintln!("wrote bench.csv, bench.json, bench.md and {} plots to {}", plots.len(), out.display());
    Ok(())
}
