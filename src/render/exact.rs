//! `exact` and `exact-aa` modes: every pixel shaded along its leaf's known path (no BVH search,
//! shadow rays only for lights that cast them), then for `exact-aa` a second pass that
//! supersamples the pixels on region edges (known exactly from the ID buffer) and shadow edges.

use super::layout::GpuFrame;
use super::segmented::GpuRegions;
use super::spans::{shade_jobs, span_threads, JOBS_PER_ROW};
use super::{check_size, spec_constants, GpuScene, RayCounts, RenderError};
use crate::gpu::{Gpu, Pass, PassTiming};
use crate::scene::{Effects, Scene};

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
    width: u32,
    height: u32,
    aa: Option<u32>,
    effects: &Effects,
) -> Result<ExactImage, RenderError> {
    check_size(gpu, width, height, 16)?;
    let pixels = u64::from(width) * u64::from(height);
    let view = scene.camera.view(f64::from(width) / f64::from(height));
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, width, height, effects.level)])?;
    let jobs = shade_jobs(&regions.tables.pieces, width, height);
    let job_buf = gpu.upload("span jobs", &jobs)?;
    let colors = gpu.buffer("colors", 16 * pixels)?;
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let masks = gpu.buffer("shadow masks", 4 * pixels)?;
    let counters = gpu.buffer("counters", 16)?;
    let spec = spec_constants(effects);
    let exact = gpu.pipeline("shade_exact", &spec)?;
    let job_count = jobs.len() as u32;
    let push_exact = [job_count, JOBS_PER_ROW];
    let exact_buffers = gscene.bind(
        &frame,
        &[
            &regions.lines,
            &regions.pieces,
            &regions.constraints,
            &job_buf,
            &regions.leaves,
            &regions.paths,
            &colors,
            &ids,
            &masks,
            &counters,
        ],
    );
    let mut passes = vec![Pass {
        name: "shade_exact",
        pipeline: &exact,
        buffers: &exact_buffers,
        push: bytemuck::cast_slice(&push_exact),
        threads: span_threads(job_count),
    }];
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
