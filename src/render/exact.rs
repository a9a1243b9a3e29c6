//! `exact` and `exact-aa` modes: the span pass writes each pixel's piece, then every pixel is
//! shaded along its leaf's known path (no BVH search; shadow rays, only for lights that cast them,
//! test the piece's occluder list); the few pieces whose lists left a test to the BVH are
//! reshaded with it, and the pixels of traced leaves are traced (`walk`); for `exact-aa` a last
//! pass supersamples the pixels on region edges (known
//! exactly from the ID buffer) and shadow edges.

use super::layout::{gpu_origin, GpuFrame};
use super::reference::SAMPLES_PER_BAND;
use super::segmented::{GpuRegions, SpanPass};
use super::spans::{span_threads, JOBS_PER_ROW};
use super::walk::{chunk_jobs_of, traced_pieces, traced_rays, WalkPass, SPEC_TRACE_TAIL};
use super::{check_size, spec_constants, GpuScene, RayCounts, RenderError};
use crate::closed_form;
use crate::gpu::{Buffer, Gpu, Pass, PassTiming, SpecValue};
use crate::occluders::{self, OccluderLists};
use crate::scene::{Effects, Scene};
use crate::segment::RegionTree;
use std::time::Instant;

/// Specialisation constant id of `shade_exact.comp`: write the shadow masks (for `exact-aa`).
const SPEC_WRITE_MASKS: u32 = 13;

/// Specialisation constant id of `shade_spans.comp`: the levels it unrolls.
const SPEC_CF_LEVELS: u32 = 15;

/// Pixel columns per job of `shade_spans.comp` (`CF_CHUNK` there, at most 32: a job keeps its
/// shadow answers as bit masks): llvmpipe stops an invocation's loops after 65,535 iterations
/// in all, and a job loops over the occluder lists of its levels and lights, their edges and
/// its pixels (up to 6 x 4 lists of 32 faces).
pub const CF_CHUNK: u32 = 16;

/// The occluder lists of one segmentation, uploaded.
pub struct GpuOccluders {
    /// The lists (kept for their statistics).
    pub lists: OccluderLists,
    /// CPU milliseconds spent building them.
    pub ms: f64,
    /// The closed-form constants of the leaves (`closed_form`), for `exact` without AA.
    pub forms: closed_form::Forms,
    leaf_forms: Buffer,
    form_data: Buffer,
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
        let forms = closed_form::build(scene, tree, &view, gpu_origin(scene), effects);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(Self {
            leaf_forms: gpu.upload("leaf forms", &forms.leaves)?,
            form_data: gpu.upload("forms", &forms.forms)?,
            forms,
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
    /// Rays traced (primary counts one per pixel plus the extra samples), the traced leaves' included.
    pub rays: RayCounts,
    /// Rays of the traced leaves' pixels (primary: their pixels), part of `rays`.
    pub traced: RayCounts,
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
    if closed_form::suits(scene) && aa.is_none() {
        return render_closed_form(gpu, gscene, scene, regions, occluders, width, height, effects);
    }
    let pixels = u64::from(width) * u64::from(height);
    let view = scene.camera.view(f64::from(width) / f64::from(height));
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, width, height, effects.level)])?;
    let piece_ids = gpu.buffer("piece ids", 4 * pixels)?;
    let unused = gpu.buffer("unused", 0)?;
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let masks = gpu.buffer("shadow masks", 4 * pixels)?;
    let counters = gpu.buffer("counters", 16)?;
    let span = SpanPass::new(gpu, regions, width, height, false, true)?;
    let span_buffers = span.buffers(regions, &piece_ids, &unused);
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
    let tables = &regions.tables;
    let walk =
        WalkPass::new(gpu, scene, effects, tables, &occluders.lists.walk_pieces, (width, height), false)?;
    let walk_buffers = walk.as_ref().map(|w| w.buffers(gscene, &frame, regions, &colors, &masks, &counters));
    let traced = traced_pieces(tables);
    let traced_counters = gpu.buffer("traced counters", 16)?;
    let tracer = WalkPass::new(gpu, scene, effects, tables, &traced, (width, height), true)?;
    let tracer_buffers =
        tracer.as_ref().map(|w| w.buffers(gscene, &frame, regions, &colors, &masks, &traced_counters));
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
    for (w, b) in [(&walk, &walk_buffers), (&tracer, &tracer_buffers)] {
        if let (Some(w), Some(b)) = (w, b) {
            passes.push(w.pass(b));
        }
    }
    let mut aa_spec = spec.clone();
    aa_spec.push((SPEC_TRACE_TAIL, SpecValue::Bool(!traced.is_empty())));
    let aa_pipeline = match aa {
        Some(_) => Some(gpu.pipeline("aa_boundary", &aa_spec)?),
        None => None,
    };
    let n = aa.unwrap_or(1).max(1);
    // With traced leaves a sample may walk the BVH: bands, as the reference's (see aa_boundary).
    let rows = if traced.is_empty() { n } else { (SAMPLES_PER_BAND / n).max(1) };
    let push_aa: Vec<[u32; 4]> =
        (0..n).step_by(rows as usize).map(|first| [regions.tables.root, n, first, rows]).collect();
    let partial = gpu.buffer("aa partial sums", if rows < n { 16 * pixels } else { 0 })?;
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
            &partial,
        ],
    );
    if let Some(p) = &aa_pipeline {
        for push in &push_aa {
            passes.push(Pass {
                name: "aa_boundary",
                pipeline: p,
                buffers: &aa_buffers,
                push: bytemuck::cast_slice(push),
                threads: [width, height, 1],
            });
        }
    }
    let timings = gpu.run(&passes)?;
    let c: Vec<u32> = counters.read();
    let supersampled = u64::from(c[2]);
    let colors: Vec<[f32; 4]> = colors.read();
    let ids: Vec<u32> = ids.read();
    let traced = if traced.is_empty() {
        RayCounts::default()
    } else {
        traced_rays(tables, &ids[..pixels as usize], &traced_counters.read::<u32>())
    };
    Ok(ExactImage {
        colors: colors[..pixels as usize].to_vec(),
        ids: ids[..pixels as usize].to_vec(),
        supersampled,
        rays: RayCounts {
            primary: pixels + supersampled * u64::from(n * n),
            reflection: u64::from(c[0]) + traced.reflection,
            shadow: u64::from(c[1]) + traced.shadow,
        },
        traced,
        passes: timings,
    })
}

/// `exact` without anti-aliasing in closed form (`shade_spans.comp`, see `closed_form`): one
/// pass writes every pixel's leaf slot and shades the leaves in closed form; the walk pass then
/// shades the pieces the closed form leaves out and those with a shadow test left to the BVH,
/// with the reference's per-level arithmetic and BVH shadow walk, and the tracer the traced
/// leaves.
#[allow(clippy::too_many_arguments)]
fn render_closed_form(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    regions: &GpuRegions,
    occluders: &GpuOccluders,
    width: u32,
    height: u32,
    effects: &Effects,
) -> Result<ExactImage, RenderError> {
    let pixels = u64::from(width) * u64::from(height);
    let view = scene.camera.view(f64::from(width) / f64::from(height));
    let tables = &regions.tables;
    let forms = &occluders.forms;
    // Pieces shaded per pixel by the walk pass: a shadow test left to the BVH, or a leaf the
    // closed form does not suit.
    let mut skip = vec![0u32; tables.pieces.len()];
    for &p in &occluders.lists.walk_pieces {
        skip[p as usize] = 1;
    }
    let fallback_leaf: std::collections::HashSet<u32> = forms.fallback.iter().copied().collect();
    let walk_pieces: Vec<u32> = (0..tables.pieces.len() as u32)
        .filter(|&p| skip[p as usize] != 0 || fallback_leaf.contains(&tables.pieces[p as usize].leaf))
        .collect();
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, width, height, effects.level)])?;
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let masks = gpu.buffer("shadow masks", 4 * pixels)?;
    let counters = gpu.buffer("counters", 16)?;
    let all: Vec<u32> = (0..tables.pieces.len() as u32).collect();
    let jobs = chunk_jobs_of(&tables.pieces, &all, width, height, CF_CHUNK);
    let job_count = jobs.len() as u32;
    let jobs = gpu.upload("closed-form jobs", &jobs)?;
    let piece_skip = gpu.upload("piece skip", &skip)?;
    let mut spec = spec_constants(scene, effects);
    let levels = effects.level.clamp(1, closed_form::MAX_LEVELS as u32);
    spec.push((SPEC_CF_LEVELS, SpecValue::U32(levels)));
    let shade = gpu.pipeline("shade_spans", &spec)?;
    let shade_buffers = gscene.bind(
        &frame,
        &[
            &regions.lines,
            &regions.pieces,
            &regions.constraints,
            &jobs,
            &occluders.leaf_forms,
            &occluders.form_data,
            &piece_skip,
            &occluders.pieces,
            &occluders.pairs,
            &occluders.test_at,
            &occluders.tests,
            &colors,
            &ids,
            &counters,
        ],
    );
    let push = [job_count, JOBS_PER_ROW];
    let walk = WalkPass::new(gpu, scene, effects, tables, &walk_pieces, (width, height), false)?;
    let walk_buffers = walk.as_ref().map(|w| w.buffers(gscene, &frame, regions, &colors, &masks, &counters));
    let traced = traced_pieces(tables);
    let traced_counters = gpu.buffer("traced counters", 16)?;
    let tracer = WalkPass::new(gpu, scene, effects, tables, &traced, (width, height), true)?;
    let tracer_buffers =
        tracer.as_ref().map(|w| w.buffers(gscene, &frame, regions, &colors, &masks, &traced_counters));
    let mut passes = vec![Pass {
        name: "shade_spans",
        pipeline: &shade,
        buffers: &shade_buffers,
        push: bytemuck::cast_slice(&push),
        threads: span_threads(job_count),
    }];
    for (w, b) in [(&walk, &walk_buffers), (&tracer, &tracer_buffers)] {
        if let (Some(w), Some(b)) = (w, b) {
            passes.push(w.pass(b));
        }
    }
    let timings = gpu.run(&passes)?;
    let c: Vec<u32> = counters.read();
    let colors: Vec<[f32; 4]> = colors.read();
    let ids: Vec<u32> = ids.read();
    let traced = if traced.is_empty() {
        RayCounts::default()
    } else {
        traced_rays(tables, &ids[..pixels as usize], &traced_counters.read::<u32>())
    };
    Ok(ExactImage {
        colors: colors[..pixels as usize].to_vec(),
        ids: ids[..pixels as usize].to_vec(),
        supersampled: 0,
        rays: RayCounts {
            primary: pixels,
            reflection: u64::from(c[0]) + traced.reflection,
            shadow: u64::from(c[1]) + traced.shadow,
        },
        traced,
        passes: timings,
    })
}
