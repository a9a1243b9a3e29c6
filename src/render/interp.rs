//! `interp` mode: a few rays per piece (its interior point and its vertices pulled slightly
//! inside, each shaded along the leaf's known path) and colours interpolated across the piece over
//! a fan of triangles, as the paper proposes instead of one flat colour. Interpolating the final
//! colour interpolates the Fresnel-weighted reflection with it.

use super::layout::GpuCounters;
use super::reference::PACKET_SIDE;
use super::segmented::GpuRegions;
use super::spans::{span_jobs, span_push, span_threads};
use super::walk::{traced_pieces, traced_rays, WalkPass};
use super::{check_size, FrameContext, Pixels, RayCounts, RenderError, Shaded, SPEC_STORE_RGBA8};
use crate::gpu::{Binding, Buffer, Pass, SpecValue};
use crate::segment::RegionTree;
use bytemuck::{Pod, Zeroable};

/// How far each vertex sample is pulled towards the piece's centre (fraction of the distance),
/// so that it lies inside the piece rather than on a cut.
pub const PULL: f64 = 0.01;

/// Most vertex samples per piece the interpolation pass uses (`MAX_FAN` in raster_interp.comp).
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::MAX_FAN;

// raster_interp.comp unrolls the fan by hand, vertex by vertex (LOAD_FAN, WEDGE): sixteen.
const _: () = assert!(MAX_FAN == 16, "raster_interp.comp unrolls 16 fan vertices: unroll as many as MAX_FAN");

/// One sample point (`Sample` in shade_samples.comp and raster_interp.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSample {
    /// NDC position.
    pub ndc: [f32; 2],
    /// Leaf slot whose path shades it.
    pub leaf: u32,
    /// Unused.
    pub pad: u32,
}

/// Sample points of every leaf piece: the centre, then the pulled vertices (at most `MAX_FAN`).
/// Returns the samples and, per piece, (first sample, sample count).
pub fn piece_samples(tree: &RegionTree, regions: &GpuRegions) -> (Vec<GpuSample>, Vec<[u32; 2]>) {
    let mut samples = Vec::new();
    let mut ranges = Vec::with_capacity(tree.pieces.len());
    for (p, piece) in tree.pieces.iter().enumerate() {
        let leaf = regions.tables.pieces[p].leaf;
        let verts = &piece.polygon[..piece.polygon.len().min(MAX_FAN)];
        let first = samples.len() as u32;
        let centre = piece.polygon.iter().copied().sum::<glam::DVec2>() / piece.polygon.len().max(1) as f64;
        let push = |samples: &mut Vec<GpuSample>, q: glam::DVec2| {
            samples.push(GpuSample { ndc: [q.x as f32, q.y as f32], leaf, pad: 0 })
        };
        push(&mut samples, centre);
        for &v in verts {
            push(&mut samples, v + (centre - v) * PULL);
        }
        ranges.push([first, samples.len() as u32 - first]);
    }
    (samples, ranges)
}

/// The sample points of one segmentation, shaded once along their leaves' paths and kept on the
/// device for every tile and size that interpolates them.
pub struct ShadedSamples {
    samples: Buffer,
    ranges: Buffer,
    colors: Buffer,
    /// Rays the shading traced (one primary per sample).
    pub rays: RayCounts,
    /// GPU milliseconds of the shading pass.
    pub ms: f64,
}

impl ShadedSamples {
    /// Places and shades the samples of every piece of `tree` (`shade_samples.comp`).
    pub fn shade(
        ctx: &FrameContext<'_>,
        tree: &RegionTree,
        regions: &GpuRegions,
    ) -> Result<Self, RenderError> {
        let FrameContext { gpu, gscene, .. } = *ctx;
        let frame = ctx.upload_frame()?;
        let (samples, ranges) = piece_samples(tree, regions);
        let sample_buf = gpu.upload("samples", &samples)?;
        let range_buf = gpu.upload("piece samples", &ranges)?;
        let colors = gpu.buffer("sample colors", 16 * samples.len() as u64)?;
        let counters = GpuCounters::buffer(gpu, "counters")?;
        let shade = gpu.pipeline("shade_samples", &ctx.spec_constants())?;
        let buffers = gscene.bind(
            &frame,
            &[
                ("Leaves", &regions.leaves),
                ("Paths", &regions.paths),
                ("Samples", &sample_buf),
                ("SampleColors", &colors),
                ("Counters", &counters),
            ],
        );
        let n = samples.len() as u32;
        let push = [n];
        let t = gpu.run(&[Pass {
            name: "shade_samples",
            pipeline: &shade,
            buffers: &buffers,
            push: bytemuck::cast_slice(&push),
            // Packets of 2 x 2 = 4 consecutive samples per invocation (shade_samples.comp).
            threads: [n.div_ceil(PACKET_SIDE * PACKET_SIDE), 1, 1],
        }])?;
        let c = GpuCounters::read(&counters);
        Ok(ShadedSamples {
            samples: sample_buf,
            ranges: range_buf,
            colors,
            rays: c.rays(u64::from(n)),
            ms: t[0].ms,
        })
    }
}

/// Interpolates the shaded samples across every piece in one span pass over the frame's tile,
/// then traces the traced leaves' pixels there.
// Longer than most for the reason `render_exact` is: the passes borrow what they bind until the
// one `gpu.run`.
pub fn render_interp(
    ctx: &FrameContext<'_>,
    regions: &GpuRegions,
    samples: &ShadedSamples,
) -> Result<Shaded, RenderError> {
    let FrameContext { gpu, gscene, width, height, tile, .. } = *ctx;
    check_size(gpu, tile.width, tile.height, 16)?;
    let pixels = tile.pixels();
    let frame = ctx.upload_frame()?;
    let jobs = span_jobs(&regions.tables.pieces, (width, height), &tile);
    let job_buf = gpu.upload("span jobs", &jobs)?;
    let packed = ctx.rgba8;
    let colors = gpu.buffer("colors", if packed { 0 } else { 16 * pixels })?;
    let rgba8 = gpu.buffer("rgba8 colours", if packed { 4 * pixels } else { 0 })?;
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let raster = gpu.pipeline("raster_interp", &[(SPEC_STORE_RGBA8, SpecValue::Bool(packed))])?;
    let raster_buffers: [Binding<'_>; 10] = [
        ("Lines", &regions.lines),
        ("Pieces", &regions.pieces),
        ("Constraints", &regions.constraints),
        ("Jobs", &job_buf),
        ("PieceSamples", &samples.ranges),
        ("Samples", &samples.samples),
        ("SampleColors", &samples.colors),
        ("Colors", &colors),
        ("Rgba8", &rgba8),
        ("Ids", &ids),
    ];
    let job_count = jobs.len() as u32;
    let push_raster = span_push(width, height, &tile, job_count);
    // The traced leaves' pixels are traced over what the interpolation wrote there.
    let traced = traced_pieces(&regions.tables);
    let tracer = WalkPass::new(ctx, &regions.tables, &traced, true, packed)?;
    let masks = gpu.buffer("traced masks", if tracer.is_some() { 4 * pixels } else { 0 })?;
    let traced_counters = GpuCounters::buffer(gpu, "traced counters")?;
    let tracer_buffers = tracer
        .as_ref()
        .map(|w| w.buffers(gscene, &frame, regions, (&colors, &rgba8), &masks, &traced_counters));
    let mut passes = vec![Pass {
        name: "raster_interp",
        pipeline: &raster,
        buffers: &raster_buffers,
        push: bytemuck::cast_slice(&push_raster),
        threads: span_threads(job_count),
    }];
    if let (Some(w), Some(b)) = (&tracer, &tracer_buffers) {
        passes.push(w.pass(b));
    }
    let passes = gpu.run(&passes)?;
    let (colors, rgba8): (Vec<[f32; 4]>, Vec<u8>) = if packed {
        (Vec::new(), rgba8.read_first::<u8>(4 * pixels as usize))
    } else {
        (colors.read_first(pixels as usize), Vec::new())
    };
    let ids: Vec<u32> = ids.read_first(pixels as usize);
    let traced = if traced.is_empty() {
        RayCounts::default()
    } else {
        traced_rays(&regions.tables, Some(&ids), &GpuCounters::read(&traced_counters))
    };
    Ok(Shaded {
        pixels: Pixels { colors, rgba8, ids, coverage: None },
        rays: traced,
        traced,
        passes,
        sample_bands: 0,
    })
}
