//! `beamseg`: the command-line front end. Errors carry context naming the file or step.

use anyhow::{bail, Context, Result};
use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::render::image::{atomic_write_bytes, write_color_image, write_id_image};
use beamseg::render::reference::render_reference;
use beamseg::render::GpuScene;
use beamseg::scene::{load_scene, Effects, Scene};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Deepest ray-tree level any command accepts (the scene format's limit too).
const MAX_LEVEL: u32 = 64;

#[derive(Parser)]
#[command(name = "beamseg", version, about = "Recursive region segmentation for beam tracing, on Vulkan compute")]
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
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// Per-pixel compute ray tracer: the ground truth.
    Reference,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Reference => "reference",
        }
    }
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Render mode.
    #[arg(long, value_enum, default_value = "reference")]
    mode: Mode,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Output image: .png (8-bit sRGB) or .exr (linear float).
    #[arg(long, default_value = "out.png")]
    out: PathBuf,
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

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("size {s:?} is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("size {s:?}: {v:?} is not a whole number ({e})"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 {
        return Err(format!("size {s:?}: width and height must be at least 1"));
    }
    Ok((w, h))
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,naga=error")).init();
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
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
    }
}

fn check(path: &Path, json: bool, level: Option<u32>) -> Result<ExitCode> {
    let scene = match load_scene(path) {
        Ok(s) => s,
        Err(e) => {
            if json {
                println!("{}", json!({ "ok": false, "error": e.to_string(), "kind": format!("{:?}", e.kind) }));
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
        println!("effects:   {} (level {} of {})", effects.enabled().join(", "), effects.level, effects.requested_level);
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

fn render(device: &Option<String>, args: RenderArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let scene = load(&args.scene)?;
    let level = level_of(&scene, args.level)?;
    let (width, height) = args.size;
    let gpu = open_gpu(device)?;
    let gscene = GpuScene::upload(&gpu, &scene).context("uploading the scene")?;
    let effects = args.effects.effects(&scene, level);
    let out = match args.mode {
        Mode::Reference => render_reference(&gpu, &gscene, &scene, width, height, &effects)
            .with_context(|| format!("rendering {}", args.scene.display()))?,
    };
    write_color_image(&args.out, width, height, &out.colors)?;
    if let Some(p) = &args.path_ids {
        write_id_image(p, width, height, &out.path_ids)?;
    }
    let total_ms = start.elapsed().as_secs_f64() * 1e3;
    let gpu_ms: f64 = out.passes.iter().map(|p| p.ms).sum();
    if let Some(p) = &args.stats {
        let stats = json!({
            "mode": args.mode.name(),
            "scene": args.scene.display().to_string(),
            "width": width,
            "height": height,
            "level": level,
            "level_used": effects.level,
            "effects": effects.enabled(),
            "device": gpu.info().name,
            "rays": out.rays,
            "passes": out.passes,
            "gpu_ms": gpu_ms,
            "total_ms": total_ms,
        });
        atomic_write_bytes(p, serde_json::to_string_pretty(&stats)?.as_bytes())?;
    }
    eprintln!(
        "{} {}x{} level {level}: {:.1} ms GPU, {:.1} ms total, {} rays -> {}",
        args.mode.name(),
        width,
        height,
        gpu_ms,
        total_ms,
        out.rays.primary + out.rays.reflection + out.rays.shadow,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
