//! `beamseg render`: one segmentation per aspect ratio, each size rendered and written.

use crate::{level_of, load, open_gpu, parse_min_piece_px, parse_size, EffectsChoice};
use anyhow::{bail, Context, Result};
use beamseg::output::{ImageFormat, Outputs};
use beamseg::render::image::{id_color, stage_color_image, stage_rgba8};
use beamseg::render::renderer::{Mode, Output, RenderOptions, RenderStats, Renderer};
use beamseg::scene::Scene;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Render mode (default: exact, the method: segmented, every pixel shaded along its region's
    /// known path).
    #[arg(long, value_parser = super::mode_parser(), default_value = "exact")]
    mode: Mode,
    /// Also render the mode's ground truth (reference, or reference-aa) at each size and report
    /// its time and the speed-up (on stderr and in --stats).
    #[arg(long)]
    compare_reference: bool,
    /// Image size WIDTHxHEIGHT, or several separated by commas: one segmentation per aspect ratio serves them,
    /// and each size gets its own file (NAME-WxH.png).
    #[arg(long, default_value = "512x512", value_parser = parse_size, value_delimiter = ',')]
    size: Vec<(u32, u32)>,
    /// Output image: .png (8-bit sRGB), .exr (linear float) or .jpg (8-bit sRGB, quality 95).
    #[arg(long, default_value = "out.png")]
    out: PathBuf,
    /// Count the span pass's writes per pixel and fail unless every pixel is written exactly once.
    #[arg(long)]
    check_coverage: bool,
    /// Samples per pixel side for the -aa modes (N x N).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=16))]
    aa: u32,
    /// Deepest ray-tree level (1 = primary rays only); default: the scene's max_level.
    #[arg(long)]
    level: Option<u32>,
    /// Write statistics as JSON here.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Write the per-pixel path ids as a false-colour PNG here.
    #[arg(long)]
    path_ids: Option<PathBuf>,
    /// Which effects to simulate: those the scene calls for, or all (for comparison).
    #[arg(long, value_enum, default_value = "auto")]
    effects: EffectsChoice,
    /// Segment even where the leaf pieces are so many that tracing every pixel is cheaper (by
    /// default such renders trace, and say so on stderr and in the stats' `fallback`).
    #[arg(long)]
    no_fallback: bool,
    /// How `exact` and `exact-aa` shade: `auto` takes the closed-form span pass where the pieces
    /// are large (at least 2,048 pixels on average) and the scene has at most 4 lights, else the
    /// per-pixel pass.
    #[arg(long, value_parser = super::exact_route_parser(), default_value = "auto")]
    exact_route: beamseg::render::renderer::ExactRoute,
    /// Most pieces a segmentation may make (its memory: up to about 3 KB a piece); past it the
    /// deeper mirror levels are not segmented and the render traces every pixel instead.
    #[arg(long, default_value_t = beamseg::segment::DEFAULT_MAX_PIECES)]
    max_pieces: usize,
    /// The segmentation's floor: open pieces smaller than this many pixels (of the largest size
    /// asked for) are not cut further but traced per pixel (0: no floor).
    #[arg(long, default_value_t = beamseg::segment::DEFAULT_MIN_PIECE_PX, value_parser = parse_min_piece_px)]
    min_piece_px: f64,
}

/// `out` for one of several sizes: `NAME-WxH.EXT`; the name itself for a single size.
pub fn sized_path(out: &Path, w: u32, h: u32, several: bool) -> PathBuf {
    if !several {
        return out.to_owned();
    }
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match out.extension() {
        Some(e) => format!("{stem}-{w}x{h}.{}", e.to_string_lossy()),
        None => format!("{stem}-{w}x{h}"),
    };
    out.with_file_name(name)
}

/// Renders every size asked for and writes the images (and stats) together at the end.
pub fn render(device: &Option<String>, args: RenderArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let scene = load(&args.scene)?;
    let level = level_of(&scene, args.level)?;
    let mode = args.mode;
    if args.check_coverage && !matches!(mode, Mode::Flat | Mode::Regions) {
        bail!("--check-coverage checks the span pass of the flat and regions modes");
    }
    if args.path_ids.is_some() && mode != Mode::Reference {
        bail!("--path-ids is written by the reference tracer; use --mode regions for the region map");
    }
    let mut outputs = plan_outputs(&args, &scene)?;
    let gpu = open_gpu(device)?;
    for &(width, height) in &args.size {
        beamseg::render::check_size(&gpu, width, height, mode.bytes_per_pixel())
            .with_context(|| format!("--size {width}x{height}"))?;
    }
    let effects = args.effects.effects(&scene, level);
    let mut renderer = Renderer::new(&gpu, &scene, effects).context("uploading the scene")?;
    renderer.set_max_pieces(args.max_pieces);
    // One segmentation per aspect serves every size of it: its floor is in pixels of the largest.
    let largest = args.size.iter().copied().max_by_key(|&(w, h)| u64::from(w) * u64::from(h));
    renderer.set_floor(args.min_piece_px, largest);
    let mut all_stats = Vec::new();
    for &(width, height) in &args.size {
        let out = renderer
            .render(
                mode,
                width,
                height,
                &RenderOptions {
                    check_coverage: args.check_coverage,
                    aa: args.aa,
                    allow_fallback: !args.no_fallback && !args.check_coverage,
                    exact_route: args.exact_route,
                },
            )
            .with_context(|| format!("rendering {} at {width}x{height}", args.scene.display()))?;
        if let Some(why) = &out.stats.fallback {
            eprintln!("note: {why} (--no-fallback segments anyway)");
        }
        let path = stage_images(&args, &mut outputs, &out, (width, height))?;
        let st = &out.stats;
        print_summary(mode, st, (width, height), &path);
        let comparison = if args.compare_reference && mode.ground_truth() != mode {
            Some(compare_with_truth(&args, &mut renderer, &out, (width, height))?)
        } else {
            None
        };
        all_stats.push((out.stats, comparison));
    }
    if let Some(p) = &args.stats {
        stage_stats(&args, &mut outputs, p, &all_stats, start)?;
    }
    outputs.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// Every output of the run, checked before any GPU work; all are committed together at the end
/// (beamseg::output), so a failure leaves every existing file as it was.
fn plan_outputs(args: &RenderArgs, scene: &Scene) -> Result<Outputs> {
    let several = args.size.len() > 1;
    let mut outputs = Outputs::new(&scene.sources);
    for &(width, height) in &args.size {
        let path = sized_path(&args.out, width, height, several);
        outputs.plan(&path)?;
        ImageFormat::of(&path)?;
        if let Some(p) = &args.path_ids {
            let q = sized_path(p, width, height, several);
            outputs.plan(&q)?;
            if ImageFormat::of(&q)? != ImageFormat::Png {
                bail!("--path-ids {}: the path-id map is a false-colour PNG", q.display());
            }
        }
    }
    if let Some(p) = &args.stats {
        outputs.plan(p)?;
    }
    Ok(outputs)
}

/// Stages the image of one size (and its path-id map), and checks its coverage if asked.
fn stage_images(
    args: &RenderArgs,
    outputs: &mut Outputs,
    out: &Output,
    (width, height): (u32, u32),
) -> Result<PathBuf> {
    let several = args.size.len() > 1;
    let mode = args.mode;
    let path = sized_path(&args.out, width, height, several);
    match mode {
        Mode::Regions => stage_rgba8(outputs, &path, width, height, out.rgba8.clone())?,
        Mode::Flat if !out.rgba8.is_empty() && ImageFormat::of(&path)? == ImageFormat::Png => {
            stage_rgba8(outputs, &path, width, height, out.rgba8.clone())?
        }
        _ => stage_color_image(outputs, &path, width, height, &out.colors)?,
    }
    if let Some(p) = &args.path_ids {
        let ids: Vec<u8> = out.ids.iter().flat_map(|&i| id_color(i)).collect();
        stage_rgba8(outputs, &sized_path(p, width, height, several), width, height, ids)?;
    }
    if let Some(cov) = &out.coverage {
        let never = cov.iter().filter(|&&c| c == 0).count();
        let twice = cov.iter().filter(|&&c| c > 1).count();
        if never + twice > 0 {
            bail!("coverage check failed at {width}x{height}: {never} pixels never written, {twice} written more than once");
        }
        eprintln!("coverage check: all {} pixels written exactly once", cov.len());
    }
    Ok(path)
}

/// The one-line summary of a render on stderr.
fn print_summary(mode: Mode, st: &RenderStats, (width, height): (u32, u32), path: &Path) {
    let gpu_ms: f64 = st.passes.iter().map(|p| p.ms).sum();
    eprintln!(
        "{} {width}x{height} level {}/{}: {gpu_ms:.1} ms GPU, {:.1} ms total{} -> {}",
        st.mode,
        st.level_used,
        st.level,
        st.total_ms,
        if mode.is_segmented() && st.fallback.is_none() {
            format!(
                " (segmentation {:.1} ms), {} regions, {} leaves, {} pieces, {:.2}% of the pixels in traced \
                 leaves, {} representative mismatches",
                st.segment_ms,
                st.regions,
                st.leaves,
                st.pieces,
                100.0 * st.traced_share,
                st.representative_mismatches
            )
        } else {
            format!(", {} rays", st.rays.primary + st.rays.reflection + st.rays.shadow)
        },
        path.display()
    );
}

/// `--compare-reference`: renders the mode's ground truth at the same size and reports the
/// speed-up and the error, for the stats.
fn compare_with_truth(
    args: &RenderArgs,
    renderer: &mut Renderer,
    out: &Output,
    (width, height): (u32, u32),
) -> Result<serde_json::Value> {
    let (mode, st) = (args.mode, &out.stats);
    let truth = mode.ground_truth();
    let opts = RenderOptions {
        check_coverage: false,
        aa: args.aa,
        allow_fallback: false,
        exact_route: args.exact_route,
    };
    let r = renderer
        .render(truth, width, height, &opts)
        .with_context(|| format!("rendering {} at {width}x{height} for --compare-reference", truth.name()))?;
    let (ms, truth_ms) = (st.total_ms, r.stats.total_ms);
    let error = beamseg::bench::image_error(&out.colors, &r.colors);
    eprintln!(
        "{} {width}x{height}: {truth_ms:.1} ms; {} is {:.1}x faster, {:.3}% of the pixels off by more than 1/255",
        truth.name(),
        st.mode,
        truth_ms / ms.max(1e-9),
        100.0 * error.frac_off
    );
    Ok(json!({
        "mode": truth.name(),
        "total_ms": truth_ms,
        "speedup": truth_ms / ms.max(1e-9),
        "error": error,
    }))
}

/// `--stats`: the first render's statistics at the top level, every render's under `renders`.
fn stage_stats(
    args: &RenderArgs,
    outputs: &mut Outputs,
    p: &Path,
    all_stats: &[(RenderStats, Option<serde_json::Value>)],
    start: Instant,
) -> Result<()> {
    let several = args.size.len() > 1;
    let one = |(st, cmp): &(RenderStats, Option<serde_json::Value>)| {
        let mut v = serde_json::to_value(st)?;
        if let Some(c) = cmp {
            v["reference"] = c.clone();
        }
        Ok::<_, serde_json::Error>(v)
    };
    let mut v = one(&all_stats[0])?;
    v["scene"] = json!(args.scene.display().to_string());
    v["total_ms"] = json!(start.elapsed().as_secs_f64() * 1e3);
    v["gpu_ms"] = json!(all_stats.iter().flat_map(|s| &s.0.passes).map(|p| p.ms).sum::<f64>());
    if several {
        v["renders"] = serde_json::Value::Array(all_stats.iter().map(one).collect::<Result<_, _>>()?);
    }
    let text = serde_json::to_string_pretty(&v)?;
    outputs.stage(p, |tmp| std::fs::write(tmp, &text))?;
    Ok(())
}
