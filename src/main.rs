//! `beamseg`: the command-line front end. Errors carry context naming the file or step.

use anyhow::{bail, Context, Result};
use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::output::{install_signal_cleanup, ImageFormat, Outputs};
use beamseg::render::image::{atomic_write_bytes, id_color, stage_color_image, stage_rgba8};
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::scene::{load_scene, Effects, Scene};
use beamseg::segment::export::{region_map_rgba, write_svg};
use beamseg::segment::{segment, SegmentParams};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;

/// The segmentation makes and frees millions of small polygons and constraint lists; mimalloc's
/// thread-local free lists make that about a third cheaper than glibc's allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Largest region map `segment --png` makes (CPU memory: 4 bytes a pixel plus the ids): 8k x 8k.
const MAX_REGION_MAP_PIXELS: u64 = 8192 * 8192;

/// Deepest ray-tree level any command accepts (the scene format's limit too).
const MAX_LEVEL: u32 = 64;

#[derive(Parser)]
#[command(
    name = "beamseg",
    version,
    about = "Recursive region segmentation for beam tracing, on Vulkan compute"
)]
struct Cli {
    /// Use the first Vulkan device whose name contains this (case-insensitive); also BEAMSEG_DEVICE.
    #[arg(long, global = true)]
    device: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the Vulkan device, driver, version and the limits beamseg uses.
    Info {
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Load and validate a scene; print its faces, mirrors, lights and bounding box.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
        /// Level to decide the effects for (default: the scene's max_level).
        #[arg(long)]
        level: Option<u32>,
    },
    /// Render a scene to an image.
    Render(RenderArgs),
    /// Segment the screen into regions (CPU only) and export the region map.
    Segment(SegmentArgs),
    /// Time every mode against its ground truth: bench.csv, bench.json, bench.md and plots.
    Bench(BenchArgs),
    /// Generate a closed triangle mesh as OBJ (and optionally a scene around it) for benchmarks.
    Mesh(MeshArgs),
    /// Write the loaded scene (every face, the camera, lights, materials and the effects simulated)
    /// for other renderers: JSON in beamseg's shading model (see `bench --peer`).
    Export(ExportArgs),
}

#[derive(clap::Args)]
struct ExportArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Output format: json (beamseg's model, for `bench --peer`), or mitsuba (a Mitsuba 3 XML
    /// scene with one OBJ per material next to it, named OUT-STEM-K.obj).
    #[arg(long, value_parser = ["json", "mitsuba"], default_value = "json")]
    format: String,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
    /// Image size of the Mitsuba scene's film, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Level to export the effects for (default: the scene's max_level).
    #[arg(long)]
    level: Option<u32>,
    /// Which effects to simulate: those the scene calls for, or all.
    #[arg(long, value_enum, default_value = "auto")]
    effects: EffectsChoice,
}

#[derive(clap::Args)]
struct MeshArgs {
    /// Shape: sphere (UV sphere), torus, or boxes (a 3x3x3 grid of tessellated cubes).
    #[arg(value_parser = ["sphere", "torus", "boxes"])]
    shape: String,
    /// Target triangle count (the count made is within a few percent; printed).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(12..=4_000_000))]
    triangles: u64,
    /// Output OBJ file.
    #[arg(long)]
    out: PathBuf,
    /// Also write the mesh-scale scene (the mesh on a floor beside a mirror wall) here, as TOML.
    #[arg(long)]
    scene: Option<PathBuf>,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Scene files (TOML).
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Modes to time, comma separated.
    #[arg(
        long,
        value_enum,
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
    /// Also time a peer renderer on the same scenes in beamseg's shading model and score it
    /// against the reference: `mitsuba` (Mitsuba 3 through bench/peers/mitsuba_whitted.py; needs
    /// Python with `mitsuba` and `numpy`, else the bench says so and goes on without it).
    #[arg(long, value_parser = ["mitsuba"])]
    peer: Option<String>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct SegmentArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Deepest ray-tree level; default: the scene's max_level (capped at the reachable level).
    #[arg(long)]
    level: Option<u32>,
    /// Write segmentation statistics as JSON here.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Write the region map as SVG (screen coordinates, resolution independent).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Write the region map as a false-colour PNG of --size.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Size of the PNG (and the aspect ratio of the segmentation), WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Use every level asked for even where no path can reach it (for comparison).
    #[arg(long, value_enum, default_value = "auto")]
    effects: EffectsChoice,
    /// Most pieces the segmentation may make (its memory: up to about 3 KB a piece); past it the
    /// deeper mirror levels are left unsegmented, with a warning.
    #[arg(long, default_value_t = beamseg::segment::DEFAULT_MAX_PIECES)]
    max_pieces: usize,
    /// The segmentation's floor: open pieces smaller than this many pixels (of --size) are not cut further but traced per pixel (0: no floor).
    #[arg(long, default_value_t = beamseg::segment::DEFAULT_MIN_PIECE_PX, value_parser = parse_min_piece_px)]
    min_piece_px: f64,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Render mode (default: exact, the method: segmented, every pixel shaded along its region's
    /// known path).
    #[arg(long, value_enum, default_value = "exact")]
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
    #[arg(long, value_enum, default_value = "auto")]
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

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum EffectsChoice {
    /// Only what the scene calls for (see `beamseg check`).
    Auto,
    /// Every effect on at the requested level.
    All,
}

impl EffectsChoice {
    fn effects(self, scene: &Scene, level: u32) -> Effects {
        match self {
            EffectsChoice::Auto => Effects::of(scene, level),
            EffectsChoice::All => Effects::all(level),
        }
    }
}

fn parse_min_piece_px(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|e| format!("{s:?} is not a number ({e})"))?;
    if !v.is_finite() || !(0.0..=1e6).contains(&v) {
        return Err(format!("{s:?}: the floor must be between 0 and 1000000 pixels"));
    }
    Ok(v)
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("size {s:?} is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| {
        v.trim().parse::<u32>().map_err(|e| format!("size {s:?}: {v:?} is not a whole number ({e})"))
    };
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 {
        return Err(format!("size {s:?}: width and height must be at least 1"));
    }
    Ok((w, h))
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,naga=error")).init();
    let cli = Cli::parse();
    install_signal_cleanup();
    quiet_broken_pipe();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Output piped into a reader that stops early (`beamseg check big.toml | head`) ends the run
/// quietly, as with other command-line tools, instead of `println!`'s panic on a closed pipe.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if text.contains("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

fn gpu_options(cli_device: &Option<String>) -> GpuOptions {
    let mut options = GpuOptions::from_env();
    if let Some(d) = cli_device {
        options.device = Some(d.clone());
    }
    options
}

fn open_gpu(cli_device: &Option<String>) -> Result<Gpu> {
    Gpu::new(&gpu_options(cli_device)).context("cannot open a Vulkan device")
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Info { json } => {
            let gpu = open_gpu(&cli.device)?;
            let info = gpu.info();
            if json {
                println!("{}", serde_json::to_string_pretty(info)?);
            } else {
                println!("device:   {} ({})", info.name, info.device_type);
                println!("driver:   {}", info.driver);
                println!("vulkan:   {}", info.api_version);
                println!("max storage buffer range: {} bytes", info.max_storage_buffer_range);
                println!("max memory allocation:    {} bytes", info.max_memory_allocation_size);
                println!("max workgroups:           {:?}", info.max_compute_work_group_count);
                println!("max push constants:       {} bytes", info.max_push_constants_size);
                match info.timestamp_period_ns {
                    Some(p) => println!("timestamps:               {p} ns per tick"),
                    None => println!("timestamps:               unsupported (passes timed on the CPU)"),
                }
                println!("validation:               {}", if info.validation { "on" } else { "off" });
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { scene, json, level } => check(&scene, json, level),
        Command::Render(args) => render(&cli.device, args),
        Command::Segment(args) => segment_command(args),
        Command::Bench(args) => bench_command(&cli.device, args),
        Command::Mesh(args) => mesh_command(args),
        Command::Export(args) => export_command(args),
    }
}

fn mesh_command(args: MeshArgs) -> Result<ExitCode> {
    use beamseg::meshgen::{scene_toml, Mesh, Shape};
    let shape = Shape::parse(&args.shape).context("unknown shape")?;
    let mesh = Mesh::generate(shape, args.triangles as usize);
    atomic_write_bytes(&args.out, mesh.to_obj().as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    if let Some(scene) = &args.scene {
        // The scene names the OBJ relative to its own directory.
        let dir = scene.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let obj = relative_to(&args.out, dir);
        atomic_write_bytes(scene, scene_toml(&obj).as_bytes())
            .with_context(|| format!("cannot write {}", scene.display()))?;
    }
    println!(
        "{} {}: {} vertices, {} triangles",
        args.shape,
        args.out.display(),
        mesh.vertices.len(),
        mesh.triangles()
    );
    Ok(ExitCode::SUCCESS)
}

/// `path` as seen from directory `dir` (absolute if they share no prefix).
fn relative_to(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (p, d) = (abs(path), abs(dir));
    let common = p.components().zip(d.components()).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return p.display().to_string();
    }
    let mut rel = PathBuf::new();
    for _ in d.components().skip(common) {
        rel.push("..");
    }
    for c in p.components().skip(common) {
        rel.push(c);
    }
    rel.display().to_string()
}

fn check(path: &Path, json: bool, level: Option<u32>) -> Result<ExitCode> {
    let scene = match load_scene(path) {
        Ok(s) => s,
        Err(e) => {
            if json {
                println!(
                    "{}",
                    json!({ "ok": false, "error": e.to_string(), "kind": format!("{:?}", e.kind) })
                );
            } else {
                eprintln!("error: {e}");
            }
            return Ok(ExitCode::FAILURE);
        }
    };
    let (lo, hi) = scene.bounds();
    let effects = Effects::of(&scene, level_of(&scene, level)?);
    if json {
        let v = json!({
            "ok": true,
            "faces": scene.faces.len(),
            "mirrors": scene.mirror_count(),
            "lights": scene.lights.len(),
            "shadow_lights": scene.lights.iter().filter(|l| l.shadows).count(),
            "materials": scene.materials.len(),
            "objects": scene.objects.iter().map(|o| json!({"name": o.name, "kind": o.kind, "faces": o.face_count})).collect::<Vec<_>>(),
            "max_level": scene.settings.max_level,
            "bounds": { "min": lo.to_array(), "max": hi.to_array() },
            "warnings": scene.warnings,
            "effects": effects,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
        println!("{}: ok", path.display());
        println!("faces:     {}", scene.faces.len());
        println!("mirrors:   {} faces", scene.mirror_count());
        println!(
            "lights:    {} ({} with shadows)",
            scene.lights.len(),
            scene.lights.iter().filter(|l| l.shadows).count()
        );
        println!("objects:   {}", scene.objects.len());
        println!("max_level: {}", scene.settings.max_level);
        println!("bounds:    {:?} .. {:?}", lo.to_array(), hi.to_array());
        println!(
            "effects:   {} (level {} of {})",
            effects.enabled().join(", "),
            effects.level,
            effects.requested_level
        );
        for r in &effects.reasons {
            println!("  - {r}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn load(path: &Path) -> Result<Scene> {
    let scene = load_scene(path).map_err(anyhow::Error::new)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

fn level_of(scene: &Scene, level: Option<u32>) -> Result<u32> {
    let level = level.unwrap_or(scene.settings.max_level);
    if level == 0 || level > MAX_LEVEL {
        bail!("--level {level}: the level must be between 1 (primary rays only) and {MAX_LEVEL}");
    }
    Ok(level)
}

/// `out` for one of several sizes: `NAME-WxH.EXT`; the name itself for a single size.
fn sized_path(out: &Path, w: u32, h: u32, several: bool) -> PathBuf {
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

fn render(device: &Option<String>, args: RenderArgs) -> Result<ExitCode> {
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
    // Every output of the run is checked before any GPU work, and all are committed together at
    // the end (beamseg::output): a failure leaves every existing file as it was.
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
        let path = sized_path(&args.out, width, height, several);
        match mode {
            Mode::Regions => stage_rgba8(&mut outputs, &path, width, height, out.rgba8.clone())?,
            Mode::Flat if !out.rgba8.is_empty() && ImageFormat::of(&path)? == ImageFormat::Png => {
                stage_rgba8(&mut outputs, &path, width, height, out.rgba8.clone())?
            }
            _ => stage_color_image(&mut outputs, &path, width, height, &out.colors)?,
        }
        if let Some(p) = &args.path_ids {
            let ids: Vec<u8> = out.ids.iter().flat_map(|&i| id_color(i)).collect();
            stage_rgba8(&mut outputs, &sized_path(p, width, height, several), width, height, ids)?;
        }
        if let Some(cov) = &out.coverage {
            let never = cov.iter().filter(|&&c| c == 0).count();
            let twice = cov.iter().filter(|&&c| c > 1).count();
            if never + twice > 0 {
                bail!("coverage check failed at {width}x{height}: {never} pixels never written, {twice} written more than once");
            }
            eprintln!("coverage check: all {} pixels written exactly once", cov.len());
        }
        let st = &out.stats;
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
        let mut comparison = None;
        if args.compare_reference && mode.ground_truth() != mode {
            let truth = mode.ground_truth();
            let opts = RenderOptions {
                check_coverage: false,
                aa: args.aa,
                allow_fallback: false,
                exact_route: args.exact_route,
            };
            let r = renderer.render(truth, width, height, &opts).with_context(|| {
                format!("rendering {} at {width}x{height} for --compare-reference", truth.name())
            })?;
            let (ms, truth_ms) = (st.total_ms, r.stats.total_ms);
            let error = beamseg::bench::image_error(&out.colors, &r.colors);
            eprintln!(
                "{} {width}x{height}: {truth_ms:.1} ms; {} is {:.1}x faster, {:.3}% of the pixels off by more than 1/255",
                truth.name(),
                st.mode,
                truth_ms / ms.max(1e-9),
                100.0 * error.frac_off
            );
            comparison = Some(json!({
                "mode": truth.name(),
                "total_ms": truth_ms,
                "speedup": truth_ms / ms.max(1e-9),
                "error": error,
            }));
        }
        all_stats.push((out.stats, comparison));
    }
    if let Some(p) = &args.stats {
        let one = |(st, cmp): &(beamseg::render::renderer::RenderStats, Option<serde_json::Value>)| {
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
    }
    outputs.commit()?;
    Ok(ExitCode::SUCCESS)
}

fn export_command(args: ExportArgs) -> Result<ExitCode> {
    let scene = load(&args.scene)?;
    let level = level_of(&scene, args.level)?;
    let effects = args.effects.effects(&scene, level);
    let mut outputs = Outputs::new(&scene.sources);
    outputs.plan(&args.out)?;
    if args.format == "mitsuba" {
        let stem =
            args.out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
        let dir = args.out.parent().map(Path::to_path_buf).unwrap_or_default();
        let (width, height) = args.size;
        let (xml, meshes) = beamseg::scene::mitsuba::to_mitsuba(&scene, &effects, width, height, &stem);
        for m in &meshes {
            outputs.plan(&dir.join(&m.name))?;
        }
        outputs.stage(&args.out, |tmp| std::fs::write(tmp, &xml))?;
        for m in &meshes {
            outputs.stage(&dir.join(&m.name), |tmp| std::fs::write(tmp, &m.text))?;
        }
    } else {
        let text = beamseg::scene::json::to_json(&scene, &effects);
        outputs.stage(&args.out, |tmp| std::fs::write(tmp, &text))?;
    }
    outputs.commit()?;
    println!(
        "{}: {} faces, {} lights, level {} -> {} ({})",
        args.scene.display(),
        scene.faces.len(),
        scene.lights.len(),
        effects.level,
        args.out.display(),
        args.format
    );
    Ok(ExitCode::SUCCESS)
}

fn segment_command(args: SegmentArgs) -> Result<ExitCode> {
    let scene = load(&args.scene)?;
    let level = level_of(&scene, args.level)?;
    let effects = args.effects.effects(&scene, level);
    let (width, height) = args.size;
    let params = SegmentParams {
        max_pieces: args.max_pieces,
        ..SegmentParams::new(f64::from(width) / f64::from(height), effects.level)
    }
    .with_floor(args.min_piece_px, width, height);
    let mut outputs = Outputs::new(&scene.sources);
    for p in [&args.svg, &args.png, &args.stats].into_iter().flatten() {
        outputs.plan(p)?;
    }
    if let Some(p) = &args.png {
        ImageFormat::of(p)?;
        // The region map is made on the CPU: bound it as the renderer's buffers are bounded.
        if u64::from(width) * u64::from(height) > MAX_REGION_MAP_PIXELS {
            bail!("--size {width}x{height}: a region map of more than {MAX_REGION_MAP_PIXELS} pixels is refused");
        }
    }
    if let Some(why) = beamseg::render::renderer::too_large_to_segment(scene.faces.len(), args.max_pieces) {
        bail!("{}: {why}", args.scene.display());
    }
    let tree = segment(&scene, &params);
    let st = &tree.stats;
    if let Some(why) = &st.truncated {
        eprintln!("warning: the segmentation {why} (--max-pieces)");
    }
    if let Some(p) = &args.svg {
        let mut svg = Vec::new();
        write_svg(&tree, &mut svg).with_context(|| format!("writing {}", p.display()))?;
        outputs.stage(p, |tmp| std::fs::write(tmp, &svg))?;
    }
    if let Some(p) = &args.png {
        stage_rgba8(&mut outputs, p, width, height, region_map_rgba(&tree, width, height))?;
    }
    if let Some(p) = &args.stats {
        let mut v = serde_json::to_value(st)?;
        v["scene"] = json!(args.scene.display().to_string());
        v["level"] = json!(level);
        v["level_used"] = json!(effects.level);
        v["aspect"] = json!(params.aspect);
        v["area_threshold"] = json!(params.area_threshold);
        v["min_piece_px"] = json!(args.min_piece_px);
        v["faces"] = json!(scene.faces.len());
        let text = serde_json::to_string_pretty(&v)?;
        outputs.stage(p, |tmp| std::fs::write(tmp, &text))?;
    }
    outputs.commit()?;
    println!(
        "{}: {} leaves ({} pieces, {} traced leaves of {} pieces, {:.3}% of the screen), regions per level {:?}, max level reached {}, refused splits {} (area {:.3e}), {:.2} ms",
        args.scene.display(),
        st.leaves,
        st.leaf_pieces,
        st.traced_leaves,
        st.traced_pieces,
        100.0 * st.traced_area,
        st.regions_per_level,
        st.max_level_reached,
        st.refused_splits,
        st.refused_split_area,
        st.total_ms
    );
    // The process ends here: freeing millions of pieces and faces one by one took 0.3-0.4 s of a
    // 1M-face run, for memory the exit returns anyway.
    std::mem::forget(tree);
    std::mem::forget(scene);
    Ok(ExitCode::SUCCESS)
}

fn bench_command(device: &Option<String>, args: BenchArgs) -> Result<ExitCode> {
    let mut scenes = Vec::new();
    for p in &args.scenes {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        scenes.push((name, load(p)?));
    }
    for &l in &args.levels {
        if l == 0 || l > MAX_LEVEL {
            bail!("--levels {l}: levels must be between 1 and {MAX_LEVEL}");
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let gpu = open_gpu(device)?;
    let mut report = beamseg::bench::BenchReport {
        device: String::new(),
        repeat: 0,
        aa: 0,
        records: Vec::new(),
        peer_notes: Vec::new(),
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
        };
        let one = beamseg::bench::run(&gpu, &[(name.clone(), scene.clone())], &config, |msg| {
            bar.set_message(msg.to_owned());
            bar.inc(1);
        })
        .with_context(|| format!("benchmarking {name}"))?;
        report.device = one.device;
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
    let mut md = report.to_markdown();
    let peer_md = report.to_peer_markdown();
    if !peer_md.is_empty() {
        md.push('\n');
        md.push_str(&peer_md);
        atomic_write_bytes(&args.out.join("peer.md"), peer_md.as_bytes())?;
    }
    atomic_write_bytes(&args.out.join("bench.csv"), report.to_csv().as_bytes())?;
    atomic_write_bytes(&args.out.join("bench.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    atomic_write_bytes(&args.out.join("bench.md"), md.as_bytes())?;
    let plots = beamseg::bench::plot::write_plots(&report, &args.out).map_err(anyhow::Error::msg)?;
    println!("{md}");
    eprintln!("wrote bench.csv, bench.json, bench.md and {} plots to {}", plots.len(), args.out.display());
    Ok(ExitCode::SUCCESS)
}
