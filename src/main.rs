//! `beamseg`: the command-line front end. Errors carry context naming the file or step.

use anyhow::{bail, Context, Result};
use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::output::{install_signal_cleanup, Outputs};
use beamseg::render::image::atomic_write_bytes;
use beamseg::scene::{load_scene, Effects, Scene};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;

mod cli;

/// The segmentation makes and frees millions of small polygons and constraint lists; mimalloc's
/// thread-local free lists make that about a third cheaper than glibc's allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `mi_option_purge_delay` in the `mimalloc.h` of [`MIMALLOC_VERSION`] (`libmimalloc-sys` names
/// no constant for it).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// The mimalloc (3.3.2, built by `libmimalloc-sys` 0.1.49) whose option numbers these are.
const MIMALLOC_VERSION: i32 = 30302;

/// Keeps freed memory for reuse instead of returning it to the OS (unless `MIMALLOC_PURGE_DELAY`
/// says otherwise): a process here runs one job and ends, and memory handed back was faulted in
/// and zeroed by the kernel again on its next use. On a 160k-triangle segmentation: system time
/// 0.3–0.7 → 0.05–0.3 s, minor page faults 2,600–6,600 → about 430, median `total_ms` over 8
/// alternating runs 1,194 → 1,102 ms. The process then holds its peak until it ends, which it
/// reaches anyway.
fn keep_freed_memory() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() {
        return;
    }
    // SAFETY: two calls that take and return plain integers; the option is only set for the
    // mimalloc whose header gave its number.
    unsafe {
        if libmimalloc_sys::mi_version() == MIMALLOC_VERSION {
            libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1);
        }
    }
}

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
    Render(cli::render::RenderArgs),
    /// Render a scene's frames (keyframes, or a camera orbit) to DIR/frame-NNNN.png.
    Animate(cli::animate::AnimateArgs),
    /// Put the shard files of one render (`render --shard I/N`) together into its image.
    Merge(cli::shard::MergeArgs),
    /// Segment the screen into regions (CPU only) and export the region map.
    Segment(cli::segment::SegmentArgs),
    /// Time every mode against its ground truth: bench.csv, bench.json, bench.md and plots.
    Bench(cli::bench::BenchArgs),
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
    /// scene with one OBJ per material next to it, named STEM-K.obj for --out STEM.xml; an
    /// existing STEM-K.obj is replaced only if an earlier export to STEM.xml wrote it, else the
    /// export is refused and nothing is written).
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

/// `--orbit`: a finite number of degrees, at most [`MAX_ORBIT_DEGREES`] either way (`NaN`, `inf`
/// or a huge angle would make a frame's camera undefined).
fn parse_orbit(s: &str) -> Result<f64, String> {
    use beamseg::scene::MAX_ORBIT_DEGREES;
    let v: f64 = s.trim().parse().map_err(|e| format!("{s:?} is not a number ({e})"))?;
    if !v.is_finite() {
        return Err(format!("{s:?} is not a finite number"));
    }
    if v.abs() > MAX_ORBIT_DEGREES {
        return Err(format!("{s:?}: an orbit of at most {MAX_ORBIT_DEGREES} degrees either way"));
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

/// Makes the main thread worker 0 of rayon's global pool, so that the CPU work of a render
/// (segmentation, occluder lists, shadow pieces) starts on the core that asks for it instead of
/// waiting for the pool's sleeping workers: on a 2-vCPU VM, right after a GPU pass, both woken
/// workers often shared one core. boxes-40's occluder lists inside `bench` took 1.2–1.3 ms
/// (2.2 ms when a core was missing) instead of 2.4–3.0 ms.
fn use_main_thread_in_pool() {
    if let Err(e) = rayon::ThreadPoolBuilder::new().use_current_thread().build_global() {
        log::warn!("the main thread is not in the thread pool: {e}");
    }
}

fn main() -> ExitCode {
    keep_freed_memory();
    use_main_thread_in_pool();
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
        Command::Render(args) => cli::render::render(&cli.device, args),
        Command::Animate(args) => cli::animate::animate(&cli.device, args),
        Command::Merge(args) => cli::shard::merge_command(args),
        Command::Segment(args) => cli::segment::segment_command(args),
        Command::Bench(args) => cli::bench::bench_command(&cli.device, args),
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
    let beamseg::scene::Aabb { lo, hi } = scene.bounds();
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

fn export_command(args: ExportArgs) -> Result<ExitCode> {
    let scene = load(&args.scene)?;
    let level = level_of(&scene, args.level)?;
    let effects = args.effects.effects(&scene, level);
    let mut outputs = Outputs::new(&scene.sources);
    outputs.plan(&args.out)?;
    if args.format == "mitsuba" {
        use beamseg::scene::mitsuba::{mesh_stamp, to_mitsuba};
        let name = args
            .out
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene.xml".into());
        let dir = args.out.parent().map(Path::to_path_buf).unwrap_or_default();
        let (width, height) = args.size;
        let (xml, meshes) = to_mitsuba(&scene, &effects, width, height, &name);
        // The mesh files were not named on the command line: an existing one is replaced only if
        // an earlier export to this XML's name wrote it (see scene::mitsuba).
        let stamp = mesh_stamp(&name);
        for m in &meshes {
            outputs.plan_implied(&dir.join(&m.name), &stamp)?;
        }
        outputs.stage(&args.out, |tmp| beamseg::output::write_temp(tmp, &xml))?;
        for m in &meshes {
            outputs.stage(&dir.join(&m.name), |tmp| beamseg::output::write_temp(tmp, &m.text))?;
        }
    } else {
        let text = beamseg::scene::json::to_json(&scene, &effects);
        outputs.stage(&args.out, |tmp| beamseg::output::write_temp(tmp, &text))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn freed_memory_is_kept_by_the_mimalloc_whose_option_numbers_are_known() {
        // SAFETY: plain integer calls into the linked mimalloc.
        let (version, before) =
            unsafe { (libmimalloc_sys::mi_version(), libmimalloc_sys::mi_option_get(MI_OPTION_PURGE_DELAY)) };
        assert_eq!(
            version, MIMALLOC_VERSION,
            "mimalloc {version} is linked: check MI_OPTION_PURGE_DELAY against its mimalloc.h"
        );
        if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
            // mimalloc 3's default purge delay (options.c): the number names that option.
            assert_eq!(before, 1000, "option {MI_OPTION_PURGE_DELAY} is not the purge delay");
            keep_freed_memory();
            // SAFETY: as above.
            let after = unsafe { libmimalloc_sys::mi_option_get(MI_OPTION_PURGE_DELAY) };
            assert_eq!(after, -1, "the purge delay after keep_freed_memory");
        }
    }
}
