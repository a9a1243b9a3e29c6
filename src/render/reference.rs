//! `reference` mode: the per-pixel compute ray tracer (`shaders/trace_reference.comp`).

use super::layout::GpuCounters;
use super::{check_size, FrameContext, RayCounts, RenderError, Shaded};
use crate::gpu::Pass;

/// Most samples one invocation of the tracer traces per pixel in one dispatch: on lavapipe a
/// longer loop of traced samples lost its tail (`reference-aa` at `--aa 9` and above rendered too
/// few shadow rays: 29% of boxes-40's pixels wrong at `--aa 16`); 64 (8 x 8) was measured right.
pub const SAMPLES_PER_BAND: u32 = 64;

/// Renders the frame with `samples` x `samples` rays per pixel (1: one ray through the centre);
/// its `ids` are the path hashes.
pub fn render_reference(ctx: &FrameContext<'_>, samples: u32) -> Result<Shaded, RenderError> {
    let FrameContext { gpu, gscene, width, height, .. } = *ctx;
    check_size(gpu, width, height, 16)?;
    let frame = ctx.upload_frame()?;
    let pixels = ctx.pixels();
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let path_ids = gpu.buffer("path ids", 4 * pixels)?;
    let counters = GpuCounters::buffer(gpu, "counters")?;
    let pipeline = gpu.pipeline("trace_reference", &ctx.spec_constants())?;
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
    Ok(Shaded {
        colors: colors.read(),
        ids: path_ids.read(),
        rays: RayCounts {
            primary: pixels * u64::from(samples.max(1)).pow(2),
            reflection: u64::from(c.reflection),
            shadow: u64::from(c.shadow),
        },
        passes,
        ..Shaded::default()
    })
}
