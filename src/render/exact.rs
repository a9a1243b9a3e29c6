//! `exact` and `exact-aa` modes: the span pass writes each pixel's piece, then every pixel is
//! shaded along its leaf's known path (no BVH search; shadow rays, only for lights that cast them,
//! test the piece's occluder list); the few pieces whose lists left a test to the BVH are
//! reshaded with it; for `exact-aa` a last pass supersamples the pixels on region edges (known
//! exactly from the ID buffer) and shadow edges.

use super::layout::{gpu_origin, GpuFrame};
use super::segmented::{GpuRegions, SpanPass};
use super::spans::{span_jobs_of, span_threads, JOBS_PER_ROW};
use super::{check_size, spec_constants, GpuScene, RayCounts, RenderError};
use crate::gpu::{Buffer, Gpu, Pass, PassTiming, SpecValue};
use crate::occluders::{self, OccluderLists};
use crate::scene::{Effects, Scene};
use crate::segment::tables::GpuPiece;
use crate::segment::RegionTree;
use std::time::Instant;

/// Specialisation constant id of `shade_exact.comp`: write the shadow masks (for `exact-aa`).
const SPEC_WRITE_MASKS: u32 = 13;

/// The occluder lists of one segmentation, uploaded.
pub struct GpuOccluders {
    /// The lists (kept for their statistics).
    pub lists: OccluderLists,
    /// CPU milliseconds spent building them.
    pub ms: f64,
    pieces: Buffer,
    pairs: Buffer,
    test_at: Buffer,
    tests: Buffer,
}

impl GpuOccluders {
    /// Builds the lists of every piece of `tree` (for images of the given aspect) and uploads them.
    pub fn build(
        gpu: &Gpu,
        gscene: &GpuScene,
        scene: &Scene,
        tree: &RegionTree,
        aspect: f64,
        effects: &Effects,
    ) -> Result<Self, RenderError> {
        let start = Instant::now();
        let view = scene.camera.view(aspect);
        let lists = occluders::build(scene, tree, &view, &gscene.bvh, gpu_origin(scene), effects);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(Self {
            pieces: gpu.upload("occluder pieces", &lists.pieces)?,
            pairs: gpu.upload("occluder pairs", &lists.pairs)?,
            test_at: gpu.upload("occluder test offsets", &lists.test_at)?,
            tests: gpu.upload("occluder tests", &lists.tests)?,
            lists,
            ms,
        })
    }
}

/// An `exact` or `exact-aa` image.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactImage {
    /// Linear colour per pixel.
    pub colors: Vec<[f32; 4]>,
    /// Leaf slot per pixel.
    pub ids: Vec<u32>,
    /// Pixels that were supersampled (0 without anti-aliasing).
    pub supersampled: u64,
    /// Rays traced (primary counts one per pixel plus the extra samples).
    pub rays: RayCounts,
    /// GPU time per pass.
    pub passes: Vec<PassTiming>,
}

/// Shades every pixel along its leaf's path; with `aa = Some(n)`, supersamples edge pixels n x n.
#[allow(clippy::too_many_arguments)]
pub fn render_exact(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    regions: &GpuRegions,
    occluders: &GpuOccluders,
    width: u32,
    height: u32,
    aa: Option<u32>,
    effects: &Effects,
) -> Result<ExactImage, RenderError> {
    check_size(gpu, width, height, 16)?;
    let pixels = u64::from(width) * u64::from(height);
    let view = scene.camera.view(f64::from(width) / f64::from(height));
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, width, height, effects.level)])?;
    let piece_ids = gpu.buffer("piece ids", 4 * pixels)?;
    let unused = gpu.buffer("unused", 0)?;
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let masks = gpu.buffer("shadow masks", 4 * pixels)?;
    let counters = gpu.buffer("counters", 16)?;
    let span = SpanPass::new(gpu, regions, width, height, false, false, true)?;
    let span_buffers = span.buffers(regions, &unused, &piece_ids, &unused, &unused);
    let spec = spec_constants(scene, effects);
    let mut exact_spec = spec.clone();
    exact_spec.push((SPEC_WRITE_MASKS, SpecValue::Bool(aa.is_some())));
    let exact = gpu.pipeline("shade_exact", &exact_spec)?;
    let exact_buffers = gscene.bind(
        &frame,
        &[
            &regions.pieces,
            &regions.leaves,
            &regions.paths,
            &piece_ids,
            &occluders.pieces,
            &occluders.pairs,
            &occluders.test_at,
            &occluders.tests,
            &colors,
            &ids,
            &masks,
            &counters,
        ],
    );
    let walk_jobs = walk_jobs_of(&regions.tables.pieces, &occluders.lists.walk_pieces, width, height);
    let walk_count = walk_jobs.len() as u32;
    let walk_job_buf = gpu.upload("walk jobs", &walk_jobs)?;
    let walk = (walk_count > 0).then(|| gpu.pipeline("shade_exact_walk", &spec)).transpose()?;
    let push_walk = [walk_count, JOBS_PER_ROW];
    let walk_buffers = gscene.bind(
        &frame,
        &[
            &regions.lines,
            &regions.pieces,
            &regions.constraints,
            &walk_job_buf,
            &regions.leaves,
            &regions.paths,
            &colors,
            &masks,
            &counters,
        ],
    );
    let mut passes = vec![
        span.pass(&span_buffers),
        Pass {
            name: "shade_exact",
            pipeline: &exact,
            buffers: &exact_buffers,
            push: &[],
            threads: [width, height, 1],
        },
    ];
    if let Some(walk) = &walk {
        passes.push(Pass {
            name: "shade_exact_walk",
            pipeline: walk,
            buffers: &walk_buffers,
            push: bytemuck::cast_slice(&push_walk),
            threads: span_threads(walk_count),
        });
    }
    let aa_pipeline = match aa {
        Some(_) => Some(gpu.pipeline("aa_boundary", &spec)?),
        None => None,
    };
    let n = aa.unwrap_or(1).max(1);
    let push_aa = [regions.tables.root, n];
    let aa_buffers = gscene.bind(
        &frame,
        &[
            &regions.lines,
            &regions.nodes,
            &regions.pieces,
            &regions.leaves,
            &regions.paths,
            &ids,
            &masks,
            &colors,
            &counters,
            &occluders.pieces,
            &occluders.pairs,
            &occluders.test_at,
            &occluders.tests,
        ],
    );
    if let Some(p) = &aa_pipeline {
        passes.push(Pass {
            name: "aa_boundary",
            pipeline: p,
            buffers: &aa_buffers,
            push: bytemuck::cast_slice(&push_aa),
            threads: [width, height, 1],
        });
    }
    let timings = gpu.run(&passes)?;
    let c: Vec<u32> = counters.read();
    let supersampled = u64::from(c[2]);
    let colors: Vec<[f32; 4]> = colors.read();
    let ids: Vec<u32> = ids.read();
    Ok(ExactImage {
        colors: colors[..pixels as usize].to_vec(),
        ids: ids[..pixels as usize].to_vec(),
        supersampled,
        rays: RayCounts {
            primary: pixels + supersampled * u64::from(n * n),
            reflection: u64::from(c[0]),
            shadow: u64::from(c[1]),
        },
        passes: timings,
    })
}

/// Pixel columns per job of the BVH walk pass. On lavapipe a span loop whose pixels each walk the
/// BVH lost the tail of long spans (the pixels kept the lit placeholder of the first pass: 2,118
/// wrong pixels of the shipped torus scene's shadow at 1024x1024), as the first exact pass did
/// before it went per pixel; short chunks keep every loop short.
pub const WALK_CHUNK: u32 = 16;

/// Jobs of the walk pass: for every piece in `walk` and pixel row its box meets, one job per
/// [`WALK_CHUNK`] columns its box meets, as `[piece, row | chunk << 16]` (heights and chunk counts
/// stay below 65536: the image size limits of `render`).
fn walk_jobs_of(pieces: &[GpuPiece], walk: &[u32], width: u32, height: u32) -> Vec<[u32; 2]> {
    let w = f64::from(width);
    let mut jobs = Vec::new();
    for [p, row] in span_jobs_of(pieces, walk.iter().copied(), height) {
        let piece = &pieces[p as usize];
        // Column i has its centre at x = (2i + 1) / w - 1.
        let (x0, x1) = (f64::from(piece.bbox[0]), f64::from(piece.bbox[2]));
        let first = (((x0 + 1.0) * w * 0.5 - 0.5).floor() - 1.0).clamp(0.0, w - 1.0) as u32;
        let last = (((x1 + 1.0) * w * 0.5 - 0.5).ceil() + 1.0).clamp(0.0, w - 1.0) as u32;
        jobs.extend((first / WALK_CHUNK..=last / WALK_CHUNK).map(|c| [p, row | (c << 16)]));
    }
    jobs
}
