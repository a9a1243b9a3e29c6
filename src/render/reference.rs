//! `reference` mode: the per-pixel compute ray tracer (`shaders/trace_reference.comp`).

use super::layout::{GpuCounters, GpuFrame};
use super::{check_size, spec_constants, GpuScene, RayCounts, RenderError};
use crate::gpu::{Gpu, Pass, PassTiming};
use crate::scene::{Effects, Scene};

/// A rendered image with its per-pixel path hashes and what it cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGBA per pixel, row-major from the top.
    pub colors: Vec<[f32; 4]>,
    /// Path hash per pixel (see `crate::path`).
    pub path_ids: Vec<u32>,
    /// Rays traced.
    pub rays: RayCounts,
    /// GPU time per pass.
    pub passes: Vec<PassTiming>,
}

/// Most samples one invocation of the tracer traces per pixel in one dispatch: on lavapipe a
/// longer loop of traced samples lost its tail (`reference-aa` at `--aa 9` and above rendered too
/// few shadow rays: 29% of boxes-40's pixels wrong at `--aa 16`); 64 (8 x 8) was measured right.
pub const SAMPLES_PER_BAND: u32 = 64;

/// Renders `scene` with `samples` x `samples` rays per pixel (1: one ray through the centre),
/// simulating `effects` down to `effects.level`.
pub fn render_reference(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    width: u32,
    height: u32,
    samples: u32,
    effects: &Effects,
) -> Result<Rendered, RenderError> {
    let max_level = effects.level;
    check_size(gpu, width, height, 16)?;
    let view = scene.camera.view(width as f64 / height as f64);
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, width, height, max_level)])?;
    let pixels = u64::from(width) * u64::from(height);
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let path_ids = gpu.buffer("path ids", 4 * pixels)?;
    let counters = GpuCounters::buffer(gpu, "counters")?;
    let pipeline = gpu.pipeline("trace_reference", &spec_constants(scene, effects))?;
    let buffers =
        gscene.bind(&frame, &[("Colors", &colors), ("PathIds", &path_ids), ("Counters", &counters)]);
    let n = samples.max(1);
    // Bands of sample rows, each at most SAMPLES_PER_BAND samples per pixel.
    let rows = (SAMPLES_PER_BAND / n).max(1);
    let pushes: Vec<[u32; 3]> = (0..n).step_by(rows as usize).map(|first| [n, first, rows]).collect();
    let bands: Vec<Pass> = pushes
        .iter()
        .map(|push| Pass {
            name: "trace_reference",
            pipeline: &pipeline,
            buffers: &buffers,
            push: bytemuck::cast_slice(push),
            threads: [width, height, 1],
        })
        .collect();
    let passes = gpu.run(&bands)?;
    let c = GpuCounters::read(&counters);
    Ok(Rendered {
        width,
        height,
        colors: colors.read(),
        path_ids: path_ids.read(),
        rays: RayCounts {
            primary: pixels * u64::from(samples.max(1)).pow(2),
            reflection: u64::from(c.reflection),
            shadow: u64::from(c.shadow),
        },
        passes,
    })
}
