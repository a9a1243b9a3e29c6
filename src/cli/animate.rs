//! `beamseg animate`: a scene's frames (its keyframes, and an optional camera orbit), each
//! segmented and rendered like a still into `DIR/frame-NNNN.png`. Every frame's scene is built
//! before the first is rendered, and the frames, `--stats` and `--apng` are put in place together
//! once all are written: a run that fails leaves DIR as it was.

use crate::{level_of, open_gpu, parse_size};
use anyhow::{bail, Context, Result};
use beamseg::output::Outputs;
use beamseg::render::image::to_srgb8;
use beamseg::render::renderer::{BspSource, Carry, Mode, RenderOptions, RenderStats, Renderer};
use beamseg::render::stream::{ImageStream, PngEncoding};
use beamseg::render::Stopwatch;
use beamseg::scene::{Animation, Effects, Scene};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct AnimateArgs {
    /// Scene file (TOML, with `[[keyframe]]`s or not; or glTF).
    scene: PathBuf,
    /// Render mode.
    #[arg(long, value_parser = super::mode_parser(), default_value = "exact")]
    mode: Mode,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Number of frames (default: up to the last keyframe).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(beamseg::scene::MAX_FRAMES)))]
    frames: Option<u32>,
    /// Output directory: frame-0000.png, frame-0001.png, ... (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Turn the camera about its look-at point, around the up axis, by this many degrees over
    /// the frames (frame i at i/N of it, so that 360 loops).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::parse_orbit)]
    orbit: Option<f64>,
    /// Write per-frame statistics, the totals and fps as JSON here.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Deepest ray-tree level; default: the scene's max_level.
    #[arg(long)]
    level: Option<u32>,
    /// Samples per pixel side for the -aa modes (N x N).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=16))]
    aa: u32,
    /// Also write the frames as one animated PNG (APNG, looping, 24 frames a second) here.
    #[arg(long)]
    apng: Option<PathBuf>,
    /// Rebuild everything for every frame whose scene changed, copying nothing from the frame
    /// before, every object built anew (to measure what reuse saves; the frames are the same).
    #[arg(long)]
    no_reuse: bool,
    #[command(flatten)]
    shard: super::shard::ShardArgs,
}

/// Frames a second of the `--apng` file.
const APNG_FPS: u16 = 24;

/// The `--apng` file, written frame by frame to its temporary.
struct Apng {
    writer: png::Writer<std::io::BufWriter<std::fs::File>>,
}

impl Apng {
    fn create(tmp: &Path, (w, h): (u32, u32), frames: u32) -> Result<Apng> {
        let file = beamseg::output::open_temp(tmp)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(frames, 0)?;
        enc.set_frame_delay(1, APNG_FPS)?;
        Ok(Apng { writer: enc.write_header()? })
    }
}

/// One frame's figures in `--stats`.
#[derive(Serialize)]
struct FrameStats {
    frame: u32,
    /// Building the frame's scene from the parsed file (keyframes applied, faces built).
    scene_ms: f64,
    /// Uploading its tables and building the BVH (0 when the previous frame's were reused).
    upload_ms: f64,
    segment_ms: f64,
    occluders_ms: f64,
    /// CPU time of the frame's own CPU work (scene, upload, segmentation and occluder lists),
    /// summed over the cores: what reuse saves shows here, whatever the phases' parallelism.
    cpu_ms: f64,
    gpu_ms: f64,
    /// The render call, segmentation and passes included, encoding excluded.
    render_ms: f64,
    encode_ms: f64,
    regions: usize,
    pieces: usize,
    /// What was not rebuilt: "everything" (the scene equals the previous frame's, so its tables,
    /// segmentation, lists and shaded leaves were reused), "lists" (some occluder lists were
    /// copied from the previous frame's, see `lists_reused`), or "none".
    reused: &'static str,
    /// Occluder lists made (`exact`), and how many of them were copied from the previous frame.
    lists: usize,
    lists_reused: usize,
    /// Whether the BVH was refitted from the previous frame's instead of built.
    bvh_refitted: bool,
    /// Where the world BSP came from: "built" whole, or the tree of the objects that did not
    /// move, "static_built" for this frame or "static_kept" from the previous one, with the
    /// moving objects' faces put in.
    bsp: BspSource,
}

/// Refuses a `--stats` or `--apng` file that is one of this run's frames (`DIR/frame-NNNN.png`
/// for a frame it renders) or the other one: the run would replace its own output.
fn check_named_once(args: &AnimateArgs, frames: u32) -> Result<()> {
    let dir = std::fs::canonicalize(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    let canonical = |p: &Path| -> Option<PathBuf> {
        let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Some(std::fs::canonicalize(parent).ok()?.join(p.file_name()?))
    };
    let named = [("--stats", &args.stats), ("--apng", &args.apng)];
    for (flag, path) in named.iter().filter_map(|(f, p)| Some((*f, p.as_ref()?))) {
        let Some(target) = canonical(path) else { continue };
        let frame = target
            .strip_prefix(&dir)
            .ok()
            .and_then(|rest| rest.to_str())
            .and_then(|name| name.strip_prefix("frame-")?.strip_suffix(".png"))
            .and_then(|digits| digits.parse::<u32>().ok().filter(|n| format!("{n:04}") == digits))
            .filter(|&n| n < frames);
        if let Some(n) = frame {
            bail!(
                "{flag} {}: is frame {n} of this run (--out {}); name another file",
                path.display(),
                args.out.display()
            );
        }
    }
    if let (Some(a), Some(b)) = (&args.stats, &args.apng) {
        if canonical(a).is_some_and(|t| Some(t) == canonical(b)) {
            bail!("--stats and --apng name the same file {}", a.display());
        }
    }
    Ok(())
}

/// Checks every frame's scene (its build and its level) before the GPU is opened: a keyframe that
/// makes frame 400 invalid fails the run before a frame is rendered. `first` is frame 0's,
/// already built; the others are built here (a scene without keyframes has no others: all its
/// frames are frame 0's).
fn check_frames(animation: &Animation, args: &AnimateArgs, first: &Scene, frames: u32) -> Result<()> {
    level_of(first, args.level).context("frame 0")?;
    let count = if animation.keyframes() > 0 { frames } else { 1 };
    for f in 1..count {
        let scene =
            animation.scene_at(f).map_err(anyhow::Error::new).with_context(|| format!("frame {f}"))?;
        level_of(&scene, args.level).with_context(|| format!("frame {f}"))?;
    }
    Ok(())
}

/// Renders every frame, then puts the frames, `--stats` and `--apng` in place together.
pub fn animate(device: &Option<String>, args: AnimateArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let animation = Animation::load(&args.scene).map_err(anyhow::Error::new)?;
    let frames = animation.frame_count(args.frames).map_err(anyhow::Error::msg)?;
    let shard = args.shard.resolve()?;
    // The frames this run writes: a shard's block, or all.
    let block = match shard {
        Some(s) => s.block(frames)?,
        None => 0..frames,
    };
    if let (Some(s), Some(p)) = (shard, &args.apng) {
        bail!("--shard {s}: --apng {} needs every frame; make it from the frames of all blocks", p.display());
    }
    beamseg::render::check_image(args.size.0, args.size.1)
        .with_context(|| format!("--size {}x{}", args.size.0, args.size.1))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create --out {}", args.out.display()))?;
    check_named_once(&args, frames)?;
    // Every file frame 0 is read from (the scene, its meshes, their material libraries, a glTF's
    // buffers): no output of the run may replace one.
    let first = animation.scene_at(0).map_err(anyhow::Error::new).context("frame 0")?;
    check_frames(&animation, &args, &first, frames)?;
    let inputs = first.sources;
    // All of the run's files are staged here and put in place together once every frame is
    // written: a run that fails leaves DIR as it was.
    let mut outputs = Outputs::new(&inputs);
    if let Some(p) = &args.stats {
        outputs.plan(p)?;
    }
    let mut apng = match &args.apng {
        Some(p) => Some(Apng::create(&outputs.begin(p)?, args.size, frames)?),
        None => None,
    };
    let gpu = open_gpu(device)?;
    let bar = indicatif::ProgressBar::new(block.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed_precise} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut all = Vec::with_capacity(frames as usize);
    // The scene, and its build's wall and CPU milliseconds.
    let build = |f: u32| -> Result<(Scene, (f64, f64))> {
        let t = Stopwatch::start();
        let scene = if args.no_reuse { animation.scene_at_from_scratch(f) } else { animation.scene_at(f) };
        let mut scene = scene.with_context(|| format!("frame {f}"))?;
        if let Some(deg) = args.orbit {
            scene.camera = scene.camera.orbited(deg * (f64::from(f) / f64::from(frames)));
        }
        Ok((scene, t.ms()))
    };
    // A run of frames with equal scenes shares one renderer: its tables, segmentation, occluder
    // lists and shaded leaves.
    // A changed frame gets a new renderer, which copies from the previous frame's what did not
    // change (`Renderer::after`).
    // A block after the first starts from what the frames before it leave, as in a run of
    // all frames: those frames are segmented (and their lists made) but not rendered. Without
    // reuse nothing is handed on, and the block starts at its first frame.
    let mut f = if args.no_reuse { block.start } else { 0 };
    let mut next = Some(build(f)?);
    let mut carry: Option<Carry> = None;
    while let Some((scene, mut scene_ms)) = next.take() {
        let t = Stopwatch::start();
        let level = level_of(&scene, args.level)?;
        let effects = Effects::of(&scene, level);
        let mut r = match carry.take().filter(|_| !args.no_reuse) {
            Some(c) => Renderer::after(&gpu, &scene, effects, c),
            None => Renderer::new(&gpu, &scene, effects),
        }
        .with_context(|| format!("frame {f}: uploading"))?;
        let bvh_refitted = r.bvh_refitted();
        let mut upload_ms = t.ms();
        let mut reused = "none";
        loop {
            if f < block.start {
                replay(&mut r, &args).with_context(|| format!("frame {f}, before the block"))?;
                f += 1;
                let (s, ms) = build(f)?;
                if s != scene {
                    next = Some((s, ms));
                    break;
                }
                (scene_ms, upload_ms, reused) = (ms, (0.0, 0.0), "everything");
                continue;
            }
            let path = args.out.join(format!("frame-{f:04}.png"));
            let st = write_frame(&mut r, &args, &mut outputs, &path, apng.as_mut())
                .with_context(|| format!("frame {f}"))?;
            let (lists, lists_reused) = st.occluders.map_or((0, 0), |o| (o.lists, o.reused));
            if reused == "none" && lists_reused > 0 {
                reused = "lists";
            }
            all.push(FrameStats {
                frame: f,
                scene_ms: scene_ms.0,
                upload_ms: upload_ms.0,
                segment_ms: st.segment_ms,
                occluders_ms: st.occluders_ms,
                cpu_ms: scene_ms.1 + upload_ms.1 + st.segment_cpu_ms + st.occluders_cpu_ms,
                gpu_ms: st.passes.iter().map(|p| p.ms).sum(),
                render_ms: st.total_ms,
                encode_ms: st.output_ms,
                regions: st.regions,
                pieces: st.pieces,
                reused,
                lists,
                lists_reused,
                bvh_refitted,
                bsp: r.bsp_source(),
            });
            bar.inc(1);
            f += 1;
            if f == block.end {
                break;
            }
            let (s, ms) = build(f)?;
            if s != scene {
                next = Some((s, ms));
                break;
            }
            (scene_ms, upload_ms, reused) = (ms, (0.0, 0.0), "everything");
        }
        carry = Some(r.keep().with_scene(scene));
    }
    bar.finish_and_clear();
    if let (Some(a), Some(p)) = (apng, &args.apng) {
        a.writer.finish().with_context(|| format!("--apng {}", p.display()))?;
        outputs.finish(p)?;
    }
    let busy: f64 = all.iter().map(|s| s.scene_ms + s.upload_ms + s.render_ms).sum();
    let written = block.len() as u32;
    let fps = f64::from(written) / (busy / 1e3).max(1e-9);
    eprintln!(
        "{} frames{} of {}x{} {}: {fps:.1} fps of rendering ({:.1} ms a frame; encoding {:.1} ms a frame) -> {}",
        written,
        shard.map_or(String::new(), |s| format!(" ({}..{}, shard {s})", block.start, block.end)),
        args.size.0,
        args.size.1,
        args.mode.name(),
        busy / f64::from(written),
        all.iter().map(|s| s.encode_ms).sum::<f64>() / f64::from(written),
        args.out.display()
    );
    if let Some(p) = &args.stats {
        let v = serde_json::json!({
            "scene": args.scene.display().to_string(),
            "mode": args.mode.name(),
            "width": args.size.0,
            "height": args.size.1,
            "frames": written,
            "first_frame": block.start,
            "shard": shard.map(|s| s.to_string()),
            "orbit_degrees": args.orbit,
            "fps": fps,
            "render_ms": busy,
            "encode_ms": all.iter().map(|s| s.encode_ms).sum::<f64>(),
            "total_ms": start.elapsed().as_secs_f64() * 1e3,
            "per_frame": all,
        });
        let text = serde_json::to_string_pretty(&v)?;
        outputs.stage(p, |tmp| beamseg::output::write_temp(tmp, &text))?;
    }
    outputs.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// Segments a frame before a shard's block, with its occluder lists, for the frames after it
/// (one row of it is rendered, and not written: rows do not change what a frame hands on).
fn replay(r: &mut Renderer<'_>, args: &AnimateArgs) -> Result<()> {
    let (w, h) = args.size;
    let options = RenderOptions {
        aa: args.aa,
        rgba8: true,
        ids: false,
        rows: Some((0, 1)),
        ..RenderOptions::default()
    };
    r.render_tiles(args.mode, w, h, &options, &mut |_| Ok(()))?;
    Ok(())
}

/// Renders one frame into `path`, staged in `outputs` (put in place with the run's other files),
/// and as the next frame of `apng`.
fn write_frame(
    r: &mut Renderer<'_>,
    args: &AnimateArgs,
    outputs: &mut Outputs,
    path: &Path,
    apng: Option<&mut Apng>,
) -> Result<RenderStats> {
    let (w, h) = args.size;
    // Frames are encoded fast: at the balanced level a 1024 x 1024 frame took half as long to
    // compress as to render.
    let mut image = ImageStream::create_with(path, &outputs.begin(path)?, w, h, PngEncoding::Fast)?;
    // Frames are 8-bit PNGs: the passes' packed colours where a mode makes them.
    let options = RenderOptions { aa: args.aa, rgba8: true, ids: false, ..RenderOptions::default() };
    let mut whole = apng.as_ref().map(|_| vec![0u8; 4 * w as usize * h as usize]);
    let st = r.render_tiles(args.mode, w, h, &options, &mut |t| {
        let bytes: std::borrow::Cow<'_, [u8]> = if !t.pixels.rgba8.is_empty() {
            (&t.pixels.rgba8[..]).into()
        } else {
            to_srgb8(&t.pixels.colors).into()
        };
        if let Some(all) = &mut whole {
            t.tile.paste(&bytes, all, w, 0, 4);
        }
        image.add_rgba8(&t.tile, &bytes)
    })?;
    image.finish()?;
    outputs.finish(path)?;
    if let (Some(a), Some(all)) = (apng, whole) {
        a.writer.write_image_data(&all).context("--apng")?;
    }
    Ok(st)
}
