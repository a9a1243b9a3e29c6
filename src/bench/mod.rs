//! `beamseg bench`: what each accuracy level costs in time. For every scene, level, size and
//! mode: a warm-up render, then N timed repeats (each with a fresh segmentation, so its CPU cost is
//! measured too), GPU timestamps per pass, rays traced, and the error against the mode's ground
//! truth. Results go to `bench.csv`, `bench.json`, a Markdown table and plots.

pub mod host;
pub mod peer;
mod report;

use crate::gpu::Gpu;
use crate::render::image::to_srgb8;
use crate::render::renderer::{Mode, Output, RenderOptions, Renderer};
use crate::render::RenderError;
use crate::scene::{Effects, Scene};
use serde::Serialize;
use std::collections::BTreeMap;

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    /// Modes to time.
    pub modes: Vec<Mode>,
    /// Image sizes.
    pub sizes: Vec<(u32, u32)>,
    /// Levels to request (the reachable level is used, as in `render`).
    pub levels: Vec<u32>,
    /// Timed repeats per configuration (after one warm-up).
    pub repeat: usize,
    /// n for the n x n supersampling of the -aa modes.
    pub aa: u32,
    /// Force every effect on (`--effects all`) instead of those the scene calls for.
    pub all_effects: bool,
    /// The segmentation's floor in pixels of each size (see `Renderer::set_floor`).
    pub min_piece_px: f64,
    /// A peer renderer to time beside the modes (`--peer`), with a folder for its files.
    pub peer: Option<(peer::Peer, std::path::PathBuf)>,
    /// How `exact` and `exact-aa` shade (`--exact-route`).
    pub exact_route: crate::render::renderer::ExactRoute,
    /// First levels from the bins of projected faces where they apply (off: `--no-bins`, every
    /// ray walks the BVH; see `RenderOptions::bins`).
    pub bins: bool,
}

/// `rays` traced in `ms` milliseconds, in millions per second: primary, reflection, shadow,
/// refraction and all four.
fn per_second(rays: &crate::render::RayCounts, ms: f64) -> [f64; 5] {
    let rate = |n: u64| n as f64 / (ms.max(1e-9) * 1e3);
    [rate(rays.primary), rate(rays.reflection), rate(rays.shadow), rate(rays.refraction), rate(rays.total())]
}

/// Error of an image against a ground truth, on 8-bit sRGB values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ImageError {
    /// Peak signal-to-noise ratio in dB; `None` when the images are identical (infinite).
    pub psnr_db: Option<f64>,
    /// Mean absolute error per channel, in units of 1/255.
    pub mean_abs: f64,
    /// Largest absolute error of any channel, in units of 1/255.
    pub max_abs: u8,
    /// Fraction of pixels with some channel off by more than 1/255.
    pub frac_off: f64,
}

/// Compares two linear images after 8-bit sRGB encoding. Images of different lengths compare
/// over the longer: every pixel one of them lacks counts as off by 255 in each channel (a short or
/// empty image must not score as a perfect one).
pub fn image_error(image: &[[f32; 4]], truth: &[[f32; 4]]) -> ImageError {
    let (a, b) = (to_srgb8(image), to_srgb8(truth));
    let missing = image.len().abs_diff(truth.len());
    let (mut se, mut sa, mut max, mut off) = (0.0f64, 0.0f64, 0u8, 0usize);
    if missing > 0 {
        se += 3.0 * 255.0 * 255.0 * missing as f64;
        sa += 3.0 * 255.0 * missing as f64;
        max = 255;
        off += missing;
    }
    for (pa, pb) in a.chunks(4).zip(b.chunks(4)) {
        let mut pixel_off = false;
        for k in 0..3 {
            let d = pa[k].abs_diff(pb[k]);
            se += f64::from(d) * f64::from(d);
            sa += f64::from(d);
            max = max.max(d);
            pixel_off |= d > 1;
        }
        off += usize::from(pixel_off);
    }
    let pixels = image.len().max(truth.len()).max(1) as f64;
    let mse = se / (3.0 * pixels);
    ImageError {
        psnr_db: (mse > 0.0).then(|| 10.0 * (255.0 * 255.0 / mse).log10()),
        mean_abs: sa / (3.0 * pixels),
        max_abs: max,
        frac_off: off as f64 / pixels,
    }
}

/// Median, minimum and maximum of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Spread {
    /// The spread of `v` (empty gives zeros).
    pub fn of(v: &[f64]) -> Self {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        if s.is_empty() {
            return Self::default();
        }
        let m = s.len() / 2;
        let median = if s.len() % 2 == 1 { s[m] } else { 0.5 * (s[m - 1] + s[m]) };
        Self { median, min: s[0], max: s[s.len() - 1] }
    }
}

/// One measured configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchRecord {
    /// Scene name.
    pub scene: String,
    /// Mode name.
    pub mode: &'static str,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Level requested.
    pub level: u32,
    /// Level simulated.
    pub level_used: u32,
    /// Effects simulated, joined by `+`.
    pub effects: String,
    /// Timed repeats.
    pub repeats: usize,
    /// GPU milliseconds (sum of the passes' timestamps).
    pub gpu_ms: Spread,
    /// CPU milliseconds: the segmentation, the occluder lists for the `exact` modes, and the bins
    /// of projected faces for the traced renders (the ground truths' first level, the fallback's).
    pub cpu_ms: Spread,
    /// GPU + CPU milliseconds (`gpu_ms` + `cpu_ms`): the figure modes are compared by.
    pub time_ms: Spread,
    /// Median GPU milliseconds per pass.
    pub passes: BTreeMap<String, f64>,
    /// Rays traced: primary (pixels, samples or representative rays), reflection, shadow,
    /// refraction.
    pub rays: [u64; 4],
    /// Millions of rays per second of the render's time (`time_ms`): primary, reflection,
    /// shadow, refraction, and all four (0 for the peer, whose rays are not counted).
    pub mrays_per_s: [f64; 5],
    /// Leaf regions (segmented modes).
    pub leaves: usize,
    /// Whether the mode fell back to tracing every pixel (segmenting would have cost more).
    pub traced: bool,
    /// Share of the pixels traced per pixel: in traced leaves (below the segmentation's floor),
    /// or below glass.
    pub traced_share: f64,
    /// The ground-truth mode the error is measured against (for a ground truth itself: the
    /// reference, which its speed-up is measured against).
    pub ground_truth: &'static str,
    /// Error against the ground truth (`None` for the ground truths themselves, which are not
    /// measured against anything, and for `regions`, whose colours are false).
    pub error: Option<ImageError>,
    /// Error against the best image measured (reference-aa if benchmarked, else reference): puts
    /// every mode on one scale for the error-vs-time plot.
    pub error_vs_best: Option<ImageError>,
    /// Speed-up over the ground truth's `time_ms` (median over median); for `reference-aa`, over
    /// the reference (below 1: what supersampling the truth costs); 1 for the reference.
    pub speedup: f64,
    /// Speed-up over the peer renderer's time for the same scene, level and size, if one ran.
    pub speedup_vs_peer: Option<f64>,
    /// Whether this row is the peer renderer's (`--peer`), not a beamseg mode's.
    pub peer: bool,
    /// The share of the machine's CPU time other guests of its hypervisor took during the
    /// timed repeats (Linux's `steal`; `None` where the system does not say).
    pub host_steal_share: Option<f64>,
}

/// Everything `bench` measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchReport {
    /// Device name.
    pub device: String,
    /// Driver name and version (lavapipe's speed depends on its Mesa release).
    pub driver: String,
    /// Repeats per configuration.
    pub repeat: usize,
    /// Supersampling n of the -aa modes.
    pub aa: u32,
    /// The records.
    pub records: Vec<BenchRecord>,
    /// What the peer renderer was (version, variant, threads), or why it did not run.
    pub peer_notes: Vec<String>,
    /// The share of the machine's CPU time other guests of its hypervisor took during the whole
    /// run (see [`host`]; `None` where the system does not say).
    pub host_steal_share: Option<f64>,
}

/// Renders once with a fresh renderer (so the segmentation is redone and timed).
fn render_once(
    gpu: &Gpu,
    scene: &Scene,
    effects: &Effects,
    mode: Mode,
    size: (u32, u32),
    config: &BenchConfig,
) -> Result<Output, RenderError> {
    let mut r = Renderer::new(gpu, scene, effects.clone())?;
    r.set_floor(config.min_piece_px, None);
    let options = RenderOptions {
        check_coverage: false,
        aa: config.aa,
        allow_fallback: true,
        exact_route: config.exact_route,
        bins: config.bins,
        // Timed as a render to a file makes it: no per-pixel ids, which only checks read.
        ids: false,
        ..RenderOptions::default()
    };
    r.render(mode, size.0, size.1, &options)
}

/// Runs the benchmark; `progress` is called after every render with a short description.
pub fn run(
    gpu: &Gpu,
    scenes: &[(String, Scene)],
    config: &BenchConfig,
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, RenderError> {
    let start = host::cpu_ticks();
    let mut records = Vec::new();
    let mut peer_notes = Vec::new();
    let mut peer_ok = true;
    for (name, scene) in scenes {
        for &level in &config.levels {
            let effects = if config.all_effects { Effects::all(level) } else { Effects::of(scene, level) };
            for &size in &config.sizes {
                let mut truths: BTreeMap<&'static str, (Output, f64)> = BTreeMap::new();
                let mut group = Vec::new();
                let cell = Cell { name, scene, level, size, effects: &effects };
                for mode in mode_order(&config.modes) {
                    let (record, out) = time_mode(gpu, &cell, mode, config, &mut progress)?;
                    if matches!(mode, Mode::Reference | Mode::ReferenceAa) {
                        truths.insert(mode.name(), (out, record.time_ms.median));
                        group.push((record, None));
                    } else {
                        group.push((record, Some(out)));
                    }
                }
                let best = ["reference-aa", "reference"].into_iter().find(|k| truths.contains_key(k));
                let first = records.len();
                records.extend(
                    group.into_iter().map(|(record, out)| score(record, out.as_ref(), &truths, best)),
                );
                if let Some((p, dir)) = config.peer.as_ref().filter(|_| peer_ok) {
                    match peer::run(p, scene, &effects, size.0, size.1, config.repeat.max(1), dir) {
                        Ok(run) => {
                            if !peer_notes.contains(&run.about) {
                                peer_notes.push(run.about.clone());
                            }
                            let record = peer_record(p.name, &cell, &run, &truths, best);
                            for r in &mut records[first..] {
                                r.speedup_vs_peer = Some(record.time_ms.median / r.time_ms.median.max(1e-9));
                            }
                            records.push(record);
                        }
                        Err(e) => {
                            // Missing or broken, the peer is left out of the rest of the run.
                            peer_notes.push(format!("{e}; the benchmark goes on without it"));
                            peer_ok = false;
                        }
                    }
                    progress(&format!("{name} L{level} {}x{} {}", size.0, size.1, p.name));
                }
            }
        }
    }
    Ok(BenchReport {
        device: gpu.info().name.clone(),
        driver: gpu.info().driver.clone(),
        repeat: config.repeat,
        aa: config.aa,
        records,
        peer_notes,
        host_steal_share: host::steal_share(start, host::cpu_ticks()),
    })
}

/// The modes to time: those asked for, plus every one's ground truth and the reference (a row
/// of their own), the truths first, so every mode's error can be measured as it is timed.
fn mode_order(modes: &[Mode]) -> Vec<Mode> {
    let mut order: Vec<Mode> = modes.to_vec();
    for m in modes {
        for t in [m.ground_truth(), Mode::Reference] {
            if !order.contains(&t) {
                order.push(t);
            }
        }
    }
    order.sort_by_key(|m| !matches!(m, Mode::Reference | Mode::ReferenceAa));
    order
}

/// Where in the benchmark's table a measurement sits: the scene, the level asked for, the image
/// size, and the effects simulated there.
struct Cell<'a> {
    name: &'a str,
    scene: &'a Scene,
    level: u32,
    size: (u32, u32),
    effects: &'a Effects,
}

/// One mode in one cell: a warm-up render, then the timed repeats; the record (not yet scored)
/// and the last output.
fn time_mode(
    gpu: &Gpu,
    cell: &Cell<'_>,
    mode: Mode,
    config: &BenchConfig,
    progress: &mut impl FnMut(&str),
) -> Result<(BenchRecord, Output), RenderError> {
    let Cell { name, scene, level, size, effects } = *cell;
    let label = &format!("{name} L{level} {}x{} {}", size.0, size.1, mode.name());
    render_once(gpu, scene, effects, mode, size, config)?;
    progress(label);
    let (mut gpu_ms, mut cpu_ms, mut time_ms) = (Vec::new(), Vec::new(), Vec::new());
    let mut passes: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut last = None;
    let start = host::cpu_ticks();
    for _ in 0..config.repeat.max(1) {
        let out = render_once(gpu, scene, effects, mode, size, config)?;
        let g: f64 = out.stats.passes.iter().map(|p| p.ms).sum();
        gpu_ms.push(g);
        let cpu = out.stats.segment_ms + out.stats.occluders_ms + out.stats.bin_ms;
        cpu_ms.push(cpu);
        time_ms.push(g + cpu);
        // A pass may run as several dispatches (tiles, groups of jobs): its time is their sum.
        let mut sums: BTreeMap<&str, f64> = BTreeMap::new();
        for p in &out.stats.passes {
            *sums.entry(&p.name).or_default() += p.ms;
        }
        for (name, ms) in sums {
            passes.entry(name.to_owned()).or_default().push(ms);
        }
        last = Some(out);
        progress(label);
    }
    let out = last.expect("at least one repeat");
    let record = BenchRecord {
        scene: name.to_owned(),
        mode: mode.name(),
        width: size.0,
        height: size.1,
        level,
        level_used: out.stats.level_used,
        effects: out.stats.effects.join("+"),
        repeats: gpu_ms.len(),
        gpu_ms: Spread::of(&gpu_ms),
        cpu_ms: Spread::of(&cpu_ms),
        time_ms: Spread::of(&time_ms),
        passes: passes.into_iter().map(|(k, v)| (k, Spread::of(&v).median)).collect(),
        rays: [
            out.stats.rays.primary,
            out.stats.rays.reflection,
            out.stats.rays.shadow,
            out.stats.rays.refraction,
        ],
        mrays_per_s: per_second(&out.stats.rays, Spread::of(&time_ms).median),
        leaves: out.stats.leaves,
        traced: out.stats.fallback.is_some(),
        traced_share: out.stats.traced_share,
        ground_truth: mode.ground_truth().name(),
        error: None,
        error_vs_best: None,
        speedup: 0.0,
        speedup_vs_peer: None,
        peer: false,
        host_steal_share: host::steal_share(start, host::cpu_ticks()),
    };
    Ok((record, out))
}

/// A record's speed-up and errors against the ground truths of its group (`out` is `None` for a
/// ground truth itself: no error against itself, timed against the reference).
fn score(
    mut record: BenchRecord,
    out: Option<&Output>,
    truths: &BTreeMap<&'static str, (Output, f64)>,
    best: Option<&str>,
) -> BenchRecord {
    let colors = match out {
        Some(o) => &o.pixels.colors,
        None => &truths[record.mode].0.pixels.colors,
    };
    match out {
        None => {
            record.ground_truth = "reference";
            record.speedup = truths["reference"].1 / record.time_ms.median.max(1e-9);
        }
        Some(_) => {
            let (truth, truth_ms) = &truths[record.ground_truth];
            record.speedup = truth_ms / record.time_ms.median.max(1e-9);
            if record.mode != "regions" {
                record.error = Some(image_error(colors, &truth.pixels.colors));
            }
        }
    }
    if record.mode != "regions" {
        record.error_vs_best = best.map(|b| image_error(colors, &truths[b].0.pixels.colors));
    }
    record
}

/// The peer renderer's row: its time, and its error against the reference (and the best truth).
fn peer_record(
    peer_name: &'static str,
    cell: &Cell<'_>,
    run: &peer::PeerRun,
    truths: &BTreeMap<&'static str, (Output, f64)>,
    best: Option<&str>,
) -> BenchRecord {
    let Cell { name, level, size, effects, .. } = *cell;
    let time = Spread::of(&run.times_ms);
    let (truth, truth_ms) = &truths["reference"];
    BenchRecord {
        scene: name.to_owned(),
        mode: peer_name,
        width: size.0,
        height: size.1,
        level,
        level_used: effects.level,
        effects: effects.enabled().join("+"),
        repeats: run.times_ms.len(),
        gpu_ms: Spread::default(),
        cpu_ms: time,
        time_ms: time,
        passes: BTreeMap::new(),
        rays: [0; 4],
        mrays_per_s: [0.0; 5],
        leaves: 0,
        traced: false,
        traced_share: 0.0,
        ground_truth: "reference",
        error: Some(image_error(&run.colors, &truth.pixels.colors)),
        error_vs_best: best.map(|b| image_error(&run.colors, &truths[b].0.pixels.colors)),
        speedup: truth_ms / time.median.max(1e-9),
        speedup_vs_peer: Some(1.0),
        peer: true,
        host_steal_share: run.host_steal_share,
    }
}

#[cfg(test)]
mod tests {
    use super::image_error;

    /// A short or empty image is far from its ground truth, not equal to it: the pixels it lacks
    /// count as off by 255 (zipping the two scored a short image by its first pixels only).
    #[test]
    fn a_short_or_empty_image_is_off_where_it_has_no_pixels() {
        let grey = [[0.5f32, 0.5, 0.5, 1.0]; 8];
        let same = image_error(&grey, &grey);
        assert_eq!((same.frac_off, same.max_abs, same.psnr_db), (0.0, 0, None));
        let short = image_error(&grey[..6], &grey);
        assert_eq!((short.frac_off, short.max_abs), (0.25, 255), "{short:?}");
        let empty = image_error(&[], &grey);
        assert_eq!((empty.frac_off, empty.max_abs, empty.mean_abs), (1.0, 255, 255.0), "{empty:?}");
        assert_eq!(image_error(&grey, &[]).frac_off, 1.0, "an empty ground truth");
    }
}
