//! `beamseg segment`: the segmentation alone (CPU only), its statistics and region maps.

use crate::{level_of, load, parse_min_piece_px, parse_size, EffectsChoice, MAX_REGION_MAP_PIXELS};
use anyhow::{bail, Result};
use beamseg::output::{ImageFormat, Outputs};
use beamseg::render::image::stage_rgba8;
use beamseg::segment::export::{region_map_rgba, svg};
use beamseg::segment::{segment, SegmentParams};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct SegmentArgs {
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

pub fn segment_command(args: SegmentArgs) -> Result<ExitCode> {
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
        let svg = svg(&tree);
        outputs.stage(p, |tmp| beamseg::output::write_temp(tmp, &svg))?;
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
        outputs.stage(p, |tmp| beamseg::output::write_temp(tmp, &text))?;
    }
    outputs.commit()?;
    let glass = if st.glass_regions > 0 {
        format!(
            ", {} glass regions ({:.3}% of the screen, their leaves traced per pixel)",
            st.glass_regions,
            100.0 * st.glass_area
        )
    } else {
        String::new()
    };
    println!(
        "{}: {} leaves ({} pieces, {} traced leaves of {} pieces, {:.3}% of the screen){glass}, regions per level {:?}, max level reached {}, refused splits {} (area {:.3e}), {:.2} ms",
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
