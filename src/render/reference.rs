//! `reference` mode: the per-pixel compute ray tracer (`shaders/include/reference.glsl`, in the
//! modules `trace_reference.comp`, `trace_visible.comp` with its first level from bins of
//! projected faces, and, for glass, `trace_reference_glass.comp`).

use super::layout::GpuCounters;
use super::visible::{bin_faces, FaceBins};
use super::{check_size, FrameContext, Pixels, RenderError, Shaded};
use crate::gpu::{Binding, Pass};
use crate::scene::Effects;
use std::time::Instant;

/// Width and height of the block of pixels one invocation of the tracer traces as a packet
/// (`PACKET` = `REFERENCE_PACKET_RAYS` rays in `shaders/include/packet.glsl`), and the side of the
/// square packets of `exact`'s passes: on lavapipe, loading a BVH node or a face once for the
/// rays of a packet made the reference 1.9–3.1x faster at 1024² (2 x 2), and 10–25% faster again
/// (4 x 2), with the same images. The values are in [`crate::glsl_constants`], which also writes
/// the shaders' copy.
pub use crate::glsl_constants::{PACKET_SIDE, REFERENCE_PACKET, REFERENCE_PACKET_RAYS};

/// Most samples one invocation of the tracer traces per pixel in one dispatch: on lavapipe a
/// longer loop of traced samples lost its tail (`reference-aa` at `--aa 9` and above rendered too
/// few shadow rays: 29% of boxes-40's pixels wrong at `--aa 16`); 64 (8 x 8) was measured right.
pub const SAMPLES_PER_BAND: u32 = 64;

/// Sample-levels one invocation traces per dispatch: llvmpipe stops an invocation's loops after
/// 65,535 iterations in all, and every level of a sample walks the BVH. Measured on the level-64
/// mirror box (`stab-mirror-box`, `--aa 4`): bands of 16 samples lost 1,331 of its 2,007,033 rays
/// (18 pixels wrong, and which ones depended on how pixels were grouped into SIMD lanes: a tiled
/// render differed from an untiled one); bands of 8 lost none.
pub const SAMPLE_LEVELS_PER_BAND: u32 = 512;

/// Rays of one glass ray tree that [`sample_levels`] counts per level: a split spawns two rays,
/// but the weight cut ends most branches within a level or two (the periscope traces about 2 rays
/// per level); 4 leaves room.
pub const GLASS_RAYS_PER_LEVEL: u32 = 4;

/// The levels one sample may walk the BVH for, for sizing sample bands: the level, or with glass
/// [`GLASS_RAYS_PER_LEVEL`] rays of its tree per level.
pub fn sample_levels(effects: &crate::scene::Effects) -> u32 {
    if effects.refraction {
        effects.level.saturating_mul(GLASS_RAYS_PER_LEVEL)
    } else {
        effects.level
    }
}

/// Samples per pixel that one dispatch traces at `level`: [`SAMPLES_PER_BAND`] down to level 8,
/// fewer below, at least 1.
pub fn samples_per_band(level: u32) -> u32 {
    (SAMPLE_LEVELS_PER_BAND / level.max(1)).clamp(1, SAMPLES_PER_BAND)
}

/// Samples per pixel that one dispatch of the packet tracer traces at `level`: a packet walks for
/// all its rays, so its loops may run up to as many times a ray's as it has rays (boxes-40 at
/// `--aa 16` lost 5% of its shadow rays with bands of [`samples_per_band`] and packets of four);
/// that share of it, at least 1.
pub fn packet_samples_per_band(level: u32) -> u32 {
    (samples_per_band(level) / REFERENCE_PACKET_RAYS).max(1)
}

/// The bands of an n x n sample grid, `per_band` samples at most in each, as `[first, count]` of
/// the samples in row-major order; bands hold whole rows of samples where a row fits.
pub fn sample_bands(n: u32, per_band: u32) -> Vec<[u32; 2]> {
    let per_band = if per_band >= n { per_band / n * n } else { per_band.max(1) };
    (0..n * n).step_by(per_band as usize).map(|first| [first, per_band.min(n * n - first)]).collect()
}

/// The reference tracer's module for `effects`: the one with the glass path only where glass is
/// simulated, as the driver translates every line of a module when it makes the pipeline.
pub fn reference_shader(effects: &Effects) -> &'static str {
    if effects.refraction {
        "trace_reference_glass"
    } else {
        "trace_reference"
    }
}

/// Renders the frame's tile with `samples` x `samples` rays per pixel (1: one ray through the centre);
/// its `ids` are the path hashes.
pub fn render_reference(ctx: &FrameContext<'_>, samples: u32) -> Result<Shaded, RenderError> {
    render_reference_in_bands(ctx, samples, band_size(ctx))
}

/// Samples a pixel in each of the tracer's dispatches for `ctx` (its effects' levels, or the
/// frame's forced band).
fn band_size(ctx: &FrameContext<'_>) -> u32 {
    ctx.band_of(packet_samples_per_band(sample_levels(ctx.effects)))
}

/// The tracer's push constants for `n` x `n` samples a pixel, a block per band of at most
/// `per_band` ([`sample_bands`]): `[n, first, count]`, then `tail`.
fn band_pushes(n: u32, per_band: u32, tail: &[u32]) -> Vec<Vec<u32>> {
    sample_bands(n, per_band)
        .into_iter()
        .map(|[first, count]| [&[n, first, count][..], tail].concat())
        .collect()
}

/// [`render_reference`] with at most `per_band` samples per pixel in each dispatch (see
/// [`sample_bands`]): the same image for any `per_band`, as long as the driver runs each band's loops
/// to their end.
pub fn render_reference_in_bands(
    ctx: &FrameContext<'_>,
    samples: u32,
    per_band: u32,
) -> Result<Shaded, RenderError> {
    let n = samples.max(1);
    let pushes = band_pushes(n, per_band, &[]);
    run_tracer(ctx, reference_shader(ctx.effects), "trace_reference", &[], &pushes, n)
}

/// The passes of tracer module `module` (pass `name`) over the frame's tile, one dispatch a push
/// constant block of `pushes`, with `samples` x `samples` samples a pixel: the scene's tables
/// bound with the pass's colours, path ids and counters and `extra` (which replaces a binding of
/// the scene's of the same name).
fn run_tracer(
    ctx: &FrameContext<'_>,
    module: &str,
    name: &'static str,
    extra: &[Binding<'_>],
    pushes: &[Vec<u32>],
    samples: u32,
) -> Result<Shaded, RenderError> {
    let FrameContext { gpu, gscene, tile, .. } = *ctx;
    check_size(gpu, tile.width, tile.height, 16)?;
    let frame = ctx.upload_frame()?;
    let pixels = tile.pixels();
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let path_ids = gpu.buffer("path ids", 4 * pixels)?;
    let counters = GpuCounters::buffer(gpu, "counters")?;
    let pipeline = gpu.pipeline(module, &ctx.spec_constants())?;
    let own = [("Colors", &colors), ("PathIds", &path_ids), ("Counters", &counters)];
    let mut buffers: Vec<Binding<'_>> = gscene.bind(&frame, &own);
    buffers.retain(|b| !extra.iter().any(|e| e.0 == b.0));
    buffers.extend_from_slice(extra);
    let bands: Vec<Pass> = pushes
        .iter()
        .map(|push| Pass {
            name,
            pipeline: &pipeline,
            buffers: &buffers,
            push: bytemuck::cast_slice(push),
            threads: [tile.width.div_ceil(REFERENCE_PACKET[0]), tile.height.div_ceil(REFERENCE_PACKET[1]), 1],
        })
        .collect();
    let passes = gpu.run(&bands)?;
    let c = GpuCounters::read(&counters);
    Ok(Shaded {
        pixels: Pixels { colors: colors.read(), ids: path_ids.read(), ..Pixels::default() },
        rays: c.rays(pixels * u64::from(samples).pow(2)),
        sample_bands: bands.len(),
        passes,
        ..Shaded::default()
    })
}

/// The ground truth's image, and what a segmented mode renders when it traces every pixel
/// instead (the trace fallback), with `samples` x `samples` rays a pixel: without glass, the first
/// level from the bins of projected faces ([`render_visible`]), else [`render_reference`]'s walks;
/// the same bits either way. The binning's CPU time is added to `bin_ms`.
pub fn render_traced(ctx: &FrameContext<'_>, samples: u32, bin_ms: &mut f64) -> Result<Shaded, RenderError> {
    if ctx.effects.refraction {
        return render_reference(ctx, samples);
    }
    let start = Instant::now();
    let bins = bin_faces(ctx.scene, &ctx.view(), (ctx.width, ctx.height), &ctx.tile, samples);
    *bin_ms += start.elapsed().as_secs_f64() * 1e3;
    render_visible(ctx, &bins, samples)
}

/// Renders the frame's tile as [`render_reference`] does with `samples` x `samples` rays a pixel,
/// the first level from `bins` (the faces each pixel block may see first, [`super::visible`], made
/// for as many samples) instead of the BVH: the same image bit for bit. For scenes without glass.
/// The samples are banded as the reference bands them: a bin costs a block's rays at most
/// [`super::visible::BIN_LOOP_BUDGET`] loop iterations a sample, a quarter of the 65,535 / 64
/// that the packet bands' sizes leave each of a sample's levels.
pub fn render_visible(ctx: &FrameContext<'_>, bins: &FaceBins, samples: u32) -> Result<Shaded, RenderError> {
    let gpu = ctx.gpu;
    // The bins' faces follow the BVH's face order in one buffer, so that the walk loads a face id
    // from one place whether it comes from a leaf or from a bin.
    let order = &ctx.gscene.bvh.order;
    let base = order.len() as u32;
    let mut listed: Vec<u32> = order.iter().chain(&bins.faces).copied().collect();
    if listed.is_empty() {
        listed.push(0); // a scene without faces: nothing is read, but a buffer is bound
    }
    let ranges: Vec<[u32; 2]> = bins.ranges.iter().map(|&[first, count]| [base + first, count]).collect();
    let face_order = gpu.upload("face order and bins", &listed)?;
    let bin_buffer = gpu.upload("bins", &ranges)?;
    let extra = [("FaceOrder", &face_order), ("Bins", &bin_buffer)];
    let n = samples.max(1);
    let pushes = band_pushes(n, band_size(ctx), &[bins.per_row]);
    run_tracer(ctx, "trace_visible", "trace_visible", &extra, &pushes, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tracers_pack_the_pixels_the_dispatch_gives_them() {
        assert_eq!(PACKET_SIDE, 2, "shade_exact maps a packet to 2 x 2 pixels");
        let exact = include_str!("../../shaders/shade_exact.comp");
        assert!(
            exact.contains("block * 2u + uvec2(r & 1, r >> 1)"),
            "shade_exact maps a packet to 2 x 2 pixels"
        );
        // The reference's block is REFERENCE_PACKET_WIDTH wide, its rows PACKET / that many.
        let reference = include_str!("../../shaders/include/reference.glsl");
        for text in [
            "#define PACKET REFERENCE_PACKET_RAYS",
            "block * uvec2(w, uint(PACKET) / w) + uvec2(uint(r) % w, uint(r) / w)",
        ] {
            assert!(reference.contains(text), "trace_reference maps a packet by `{text}`");
        }
        let gen = crate::glsl_constants::glsl_header();
        let [w, h] = REFERENCE_PACKET;
        assert_eq!(REFERENCE_PACKET_RAYS, w * h);
        assert!(gen.contains(&format!("const int REFERENCE_PACKET_RAYS = {};", w * h)), "{gen}");
        assert!(gen.contains(&format!("const uint REFERENCE_PACKET_WIDTH = {w}u;")), "{gen}");
    }

    #[test]
    fn bands_cover_every_sample_once_in_whole_rows_where_they_fit() {
        let cases: [(u32, u32, &[[u32; 2]]); 4] = [
            (4, 64, &[[0, 16]]),
            (16, 64, &[[0, 64], [64, 64], [128, 64], [192, 64]]),
            (4, 8, &[[0, 8], [8, 8]]),
            (3, 8, &[[0, 6], [6, 3]]),
        ];
        for (n, per, want) in cases {
            let bands = sample_bands(n, per);
            assert_eq!(bands, want, "n = {n}, {per} a band");
        }
        let bands = sample_bands(16, 5);
        let covered: Vec<u32> = bands.iter().flat_map(|&[f, c]| f..f + c).collect();
        assert_eq!(covered, (0..256).collect::<Vec<_>>(), "16 x 16 in bands of 5: {bands:?}");
        assert_eq!(samples_per_band(3), 64);
        assert_eq!(samples_per_band(64), 8);
        assert_eq!(packet_samples_per_band(3), 8);
        assert_eq!(packet_samples_per_band(64), 1);
    }
}
