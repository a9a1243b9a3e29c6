//! `beamseg render`: one segmentation per aspect ratio, each size rendered and written.

use crate::{level_of, load, open_gpu, parse_min_piece_px, parse_size, EffectsChoice};
use anyhow::{bail, Context, Result};
use beamseg::output::{ImageFormat, Outputs};
use beamseg::render::image::id_color;
use beamseg::render::renderer::{Mode, Output, RenderOptions, RenderStats, Renderer};
use beamseg::render::stream::{ImageStream, PngEncoding};
use beamseg::scene::Scene;
use beamseg::shard::manifest::{scene_hash, Manifest};
use beamseg::shard::Shard;
use serde_json::json;
use std::ops::Range;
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
    /// How a PNG is compressed (the pixels are the same): balanced, the smaller file, or fast,
    /// 1.5-2x the bytes written 5-8x faster (a 1024x1024 frame: about 40 ms less).
    #[arg(long, value_parser = super::png_encoding_parser(), default_value = "balanced")]
    png: PngEncoding,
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
    /// Trace every ray through the BVH: the reference's (and the trace fallback's) first level
    /// then does not come from the bins of projected faces. The same image bit for bit, slower.
    #[arg(long)]
    no_bins: bool,
    /// How `exact` and `exact-aa` shade: `auto` takes the closed-form span passes where the scene
    /// has at most 4 lights and the pieces average at least 256 pixels with few pixels left to
    /// per-pixel shadow lists (at most 5% of the screen), or at least 2,048 pixels; else the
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
    /// Render frame N of the scene's keyframes (see `beamseg animate`); default: frame 0.
    #[arg(long, default_value_t = 0)]
    frame: u32,
    /// Render in tiles of WIDTHxHEIGHT (default: the whole image up to 4 megapixels, else bands
    /// of the full width, at most 8192 wide, of about 4 megapixels). The image is the same
    /// whatever the tiles; the output is written as they finish.
    #[arg(long, value_parser = parse_size)]
    tile: Option<(u32, u32)>,
    #[command(flatten)]
    shard: super::shard::ShardArgs,
}

/// A shard's band of the image, and the manifest its file carries.
struct Band {
    shard: Shard,
    rows: Range<u32>,
    tile_h: u32,
    manifest: Manifest,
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

/// Renders every size asked for, streaming each image to its temporary as its tiles finish; the
/// images (and stats) replace their targets together at the end.
pub fn render(device: &Option<String>, args: RenderArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let scene = if args.frame == 0 {
        load(&args.scene)?
    } else {
        let animation = beamseg::scene::Animation::load(&args.scene).map_err(anyhow::Error::new)?;
        let scene = animation.scene_at(args.frame).with_context(|| format!("--frame {}", args.frame))?;
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
        scene
    };
    let level = level_of(&scene, args.level)?;
    let mode = args.mode;
    if args.check_coverage && !matches!(mode, Mode::Flat | Mode::Regions) {
        bail!("--check-coverage checks the span pass of the flat and regions modes");
    }
    if args.path_ids.is_some() && mode != Mode::Reference {
        bail!("--path-ids is written by the reference tracer; use --mode regions for the region map");
    }
    for &(width, height) in &args.size {
        beamseg::render::check_image(width, height).with_context(|| format!("--size {width}x{height}"))?;
    }
    let shard = args.shard.resolve()?;
    if let Some(s) = shard {
        check_shard(&args, s)?;
    }
    let mut outputs = plan_outputs(&args, &scene)?;
    let gpu = open_gpu(device)?;
    if let Some((w, h)) = args.tile {
        // A tile of the exact-aa and regions modes carries a pixel of halo on every side.
        beamseg::render::check_size(&gpu, w + 2, h + 2, mode.bytes_per_pixel())
            .with_context(|| format!("--tile {w}x{h}"))?;
    }
    let effects = args.effects.effects(&scene, level);
    let mut renderer = Renderer::new(&gpu, &scene, effects).context("uploading the scene")?;
    renderer.set_max_pieces(args.max_pieces);
    // One segmentation per aspect serves every size of it: its floor is in pixels of the largest.
    let largest = args.size.iter().copied().max_by_key(|&(w, h)| u64::from(w) * u64::from(h));
    renderer.set_floor(args.min_piece_px, largest);
    let mut all_stats = Vec::new();
    for &(width, height) in &args.size {
        let band = match shard {
            Some(s) => Some(band_of(&args, &scene, &renderer, s, (width, height), level)?),
            None => None,
        };
        let options = RenderOptions {
            check_coverage: args.check_coverage,
            aa: args.aa,
            allow_fallback: !args.no_fallback && !args.check_coverage,
            exact_route: args.exact_route,
            tile: band
                .as_ref()
                .map(|b| (renderer.tile_size(width, height, args.tile).0, b.tile_h))
                .or(args.tile),
            rows: band.as_ref().map(|b| (b.rows.start, b.rows.end)),
            rgba8: false,
            // Only --path-ids writes them (and the modes that need ids make them anyway).
            ids: args.path_ids.is_some(),
            sample_band: None,
            bins: !args.no_bins,
        };
        let (path, stats, whole) =
            stream_images(&args, &mut outputs, &mut renderer, (width, height), &options, band.as_ref())
                .with_context(|| format!("rendering {} at {width}x{height}", args.scene.display()))?;
        if let Some(why) = &stats.fallback {
            eprintln!("note: {why} (--no-fallback segments anyway)");
        }
        print_summary(mode, &stats, (width, height), &path);
        if let Some(b) = &band {
            eprintln!("shard {}: rows {}..{} of {height}", b.shard, b.rows.start, b.rows.end);
        }
        let comparison = match &whole {
            Some(out) => Some(compare_with_truth(&args, &mut renderer, out, &stats, (width, height))?),
            None => None,
        };
        all_stats.push((stats, comparison));
    }
    if let Some(p) = &args.stats {
        stage_stats(&args, &mut outputs, p, &all_stats, start)?;
    }
    outputs.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// `--shard`: one size, a PNG or EXR, no comparison or path ids, and at most one shard a row;
/// checked before any GPU work.
fn check_shard(args: &RenderArgs, shard: Shard) -> Result<()> {
    let [(_, height)] = args.size[..] else {
        bail!("--shard {shard}: one --size at a time (each size is a render of its own to shard)");
    };
    if args.compare_reference || args.path_ids.is_some() {
        bail!(
            "--shard {shard}: --compare-reference and --path-ids need the whole image; render it unsharded"
        );
    }
    if ImageFormat::of(&args.out)? == ImageFormat::Jpeg {
        bail!(
            "--shard {shard}: --out {}: a shard is a PNG or an EXR (merge writes its format)",
            args.out.display()
        );
    }
    shard.band(height, height)?;
    Ok(())
}

/// Shard `shard`'s band of the `width` x `height` image: whole rows of the tiles the render
/// takes, and its manifest.
fn band_of(
    args: &RenderArgs,
    scene: &Scene,
    renderer: &Renderer,
    shard: Shard,
    (width, height): (u32, u32),
    level: u32,
) -> Result<Band> {
    let (_, tile_h) = renderer.tile_size(width, height, args.tile);
    let (rows, tile_h) = shard.band(height, tile_h)?;
    let effects = renderer.effects();
    let manifest = Manifest {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene_hash: scene_hash(&scene.sources).context("hashing the scene's files")?,
        width,
        height,
        mode: args.mode.name().to_string(),
        level,
        effects: format!("{} (level {})", effects.enabled().join(","), effects.level),
        aa: args.aa,
        options: format!(
            "frame {}, exact route {}, floor {} px, at most {} pieces, fallback {}, bins {}",
            args.frame,
            args.exact_route.name(),
            args.min_piece_px,
            args.max_pieces,
            if args.no_fallback { "off" } else { "on" },
            if args.no_bins { "off" } else { "on" }
        ),
        format: if ImageFormat::of(&args.out)? == ImageFormat::Exr { "exr" } else { "png" }.to_string(),
        rows: [rows.start, rows.end],
        shard,
    };
    Ok(Band { shard, rows, tile_h, manifest })
}

/// Every output of the run, checked before any GPU work; all are committed together at the end
/// (beamseg::output), so a failure leaves every existing file as it was.
fn plan_outputs(args: &RenderArgs, scene: &Scene) -> Result<Outputs> {
    let several = args.size.len() > 1;
    let mut outputs = Outputs::new(&scene.sources);
    for &(width, height) in &args.size {
        let path = sized_path(&args.out, width, height, several);
        outputs.plan(&path)?;
        if ImageFormat::of(&path)? == ImageFormat::Jpeg && (width > 65535 || height > 65535) {
            bail!("{}: JPEG images are at most 65535x65535 pixels, not {width}x{height}", path.display());
        }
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

/// Renders one size tile by tile into its image (and path-id map), written as the tiles come,
/// with a progress bar by tiles on a terminal; checks the coverage if asked. With
/// `--compare-reference` the image is also kept whole, for the comparison.
fn stream_images(
    args: &RenderArgs,
    outputs: &mut Outputs,
    renderer: &mut Renderer,
    (width, height): (u32, u32),
    options: &RenderOptions,
    band: Option<&Band>,
) -> Result<(PathBuf, RenderStats, Option<Output>)> {
    let several = args.size.len() > 1;
    let mode = args.mode;
    let path = sized_path(&args.out, width, height, several);
    let tmp = outputs.begin(&path)?;
    let mut image = match band {
        Some(b) => {
            let size = (width, b.rows.len() as u32);
            ImageStream::create_shard(&path, &tmp, size, &b.manifest.to_json(), args.png)?
        }
        None => ImageStream::create_with(&path, &tmp, width, height, args.png)?,
    };
    // A shard's file holds its band: row 0 of the file is the band's first.
    let first_row = band.map_or(0, |b| b.rows.start);
    let ids_path = args.path_ids.as_ref().map(|p| sized_path(p, width, height, several));
    let mut ids = match &ids_path {
        Some(p) => Some(ImageStream::create_with(p, &outputs.begin(p)?, width, height, args.png)?),
        None => None,
    };
    // The GPU's own 8-bit colours where it wrote them and the file is 8-bit, or where they are
    // all there is (the region map).
    let exr = ImageFormat::of(&path)? == ImageFormat::Exr;
    // An 8-bit file takes the passes' packed colours, unless the comparison needs linear ones.
    let options = &RenderOptions { rgba8: !exr && !args.compare_reference, ..*options };
    let mut whole = args.compare_reference.then(|| Output::blank(width, height));
    let (mut never, mut twice, mut counted) = (0usize, 0usize, 0usize);
    let bar = indicatif::ProgressBar::hidden();
    let stats = renderer.render_tiles(mode, width, height, options, &mut |mut t| {
        t.tile.y -= first_row;
        if t.index == 0 && t.count > 1 {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_length(t.count as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} tiles {elapsed_precise} eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        if !t.pixels.rgba8.is_empty() && (!exr || t.pixels.colors.is_empty()) {
            image.add_rgba8(&t.tile, &t.pixels.rgba8)?;
        } else {
            image.add_linear(&t.tile, &t.pixels.colors)?;
        }
        if let Some(s) = &mut ids {
            let rgba: Vec<u8> = t.pixels.ids.iter().flat_map(|&i| id_color(i)).collect();
            s.add_rgba8(&t.tile, &rgba)?;
        }
        if let Some(c) = &t.pixels.coverage {
            never += c.iter().filter(|&&c| c == 0).count();
            twice += c.iter().filter(|&&c| c > 1).count();
            counted += c.len();
        }
        if let Some(w) = &mut whole {
            w.place(t);
        }
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    image.finish()?;
    outputs.finish(&path)?;
    if let (Some(s), Some(p)) = (ids, &ids_path) {
        s.finish()?;
        outputs.finish(p)?;
    }
    if args.check_coverage {
        if never + twice > 0 {
            bail!("coverage check failed at {width}x{height}: {never} pixels never written, {twice} written more than once");
        }
        eprintln!("coverage check: all {counted} pixels written exactly once");
    }
    Ok((path, stats, whole))
}

/// The one-line summary of a render on stderr.
fn print_summary(mode: Mode, st: &RenderStats, (width, height): (u32, u32), path: &Path) {
    let gpu_ms: f64 = st.passes.iter().map(|p| p.ms).sum();
    eprintln!(
        "{} {width}x{height} level {}/{}: {gpu_ms:.1} ms GPU, {:.1} ms total{}{}{} -> {}",
        st.mode,
        st.level_used,
        st.level,
        st.total_ms,
        if st.tiles > 1 {
            format!(" in {} tiles of {}x{}", st.tiles, st.tile[0], st.tile[1])
        } else {
            String::new()
        },
        if mode.is_segmented() && st.fallback.is_none() {
            format!(
                " (segmentation {:.1} ms), {} regions, {} leaves, {} pieces, {:.2}% of the pixels traced \
                 per pixel (traced leaves, glass){}",
                st.segment_ms,
                st.regions,
                st.leaves,
                st.pieces,
                100.0 * st.traced_share,
                st.representative_mismatches
                    .map_or(String::new(), |m| format!(", {m} representative mismatches"))
            )
        } else {
            format!(", {} rays", st.rays.total())
        },
        if st.output_ms > 0.0 { format!(", {:.1} ms writing", st.output_ms) } else { String::new() },
        path.display()
    );
}

/// `--compare-reference`: renders the mode's ground truth at the same size and reports the
/// speed-up and the error, for the stats.
fn compare_with_truth(
    args: &RenderArgs,
    renderer: &mut Renderer,
    out: &Output,
    st: &RenderStats,
    (width, height): (u32, u32),
) -> Result<serde_json::Value> {
    let mode = args.mode;
    let truth = mode.ground_truth();
    let opts = RenderOptions {
        check_coverage: false,
        aa: args.aa,
        allow_fallback: false,
        exact_route: args.exact_route,
        tile: args.tile,
        rows: None,
        rgba8: false,
        ids: false,
        sample_band: None,
        bins: !args.no_bins,
    };
    let r = renderer
        .render(truth, width, height, &opts)
        .with_context(|| format!("rendering {} at {width}x{height} for --compare-reference", truth.name()))?;
    let (ms, truth_ms) = (st.total_ms, r.stats.total_ms);
    let error = beamseg::bench::image_error(&out.pixels.colors, &r.pixels.colors);
    let ratio = truth_ms / ms.max(1e-9);
    let speed = if ratio >= 1.0 {
        format!("{ratio:.1}x faster")
    } else {
        format!("{:.1}x slower", 1.0 / ratio.max(1e-9))
    };
    eprintln!(
        "{} {width}x{height}: {truth_ms:.1} ms; {} is {speed}, {:.3}% of the pixels off by more than 1/255",
        truth.name(),
        st.mode,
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
    outputs.stage(p, |tmp| beamseg::output::write_temp(tmp, &text))?;
    Ok(())
}
