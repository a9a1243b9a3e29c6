//! `flat` and `regions` modes: the paper's image synthesis on the GPU. The leaf tables of a
//! [`RegionTree`] are uploaded once; one representative ray per leaf is traced once
//! ([`shade_leaves`]); then each image size is one span pass ([`raster_regions`]) that writes the
//! leaf id of every pixel, and `flat` looks each pixel's colour up in the leaf table.

use super::layout::{GpuCounters, GpuFrame};
use super::spans::{span_jobs, span_push, span_threads};
use super::tile::Tile;
use super::{check_size, spec_constants, GpuScene, RayCounts, RenderError};
use crate::gpu::{Binding, Buffer, ComputePipeline, Gpu, Pass, SpecValue};
use crate::scene::{Effects, Scene};
use crate::segment::tables::{pack, GpuTables};
use crate::segment::RegionTree;
use std::sync::Arc;

/// Specialisation constants of `raster_regions.comp`: count writes per pixel, write piece
/// indices instead of leaf slots.
const SPEC_CHECK_COVERAGE: &str = "CHECK_COVERAGE";
const SPEC_WRITE_PIECE: &str = "WRITE_PIECE";

/// The leaf tables of a segmentation, packed and uploaded.
pub struct GpuRegions {
    /// The packed tables (kept for CPU-side checks and job generation).
    pub tables: GpuTables,
    pub(crate) lines: Buffer,
    pub(crate) pieces: Buffer,
    pub(crate) constraints: Buffer,
    pub(crate) leaves: Buffer,
    pub(crate) nodes: Buffer,
    pub(crate) paths: Buffer,
}

impl GpuRegions {
    /// Packs and uploads the leaves of `tree`.
    pub fn upload(gpu: &Gpu, tree: &RegionTree) -> Result<Self, RenderError> {
        let tables = pack(tree);
        Ok(Self {
            lines: gpu.upload("cut lines", &tables.lines)?,
            pieces: gpu.upload("pieces", &tables.pieces)?,
            constraints: gpu.upload("constraints", &tables.constraints)?,
            leaves: gpu.upload("leaves", &tables.leaves)?,
            nodes: gpu.upload("cut nodes", &tables.nodes)?,
            paths: gpu.upload("paths", &tables.paths)?,
            tables,
        })
    }

    /// Number of leaf regions.
    pub fn leaf_count(&self) -> usize {
        self.tables.leaves.len()
    }
}

/// The representative ray of every leaf: its colour and the path it really took.
pub struct LeafShading {
    /// Linear colour per leaf.
    pub colors: Vec<[f32; 4]>,
    /// Hash of the path each representative ray took.
    pub traced_hashes: Vec<u32>,
    /// Leaves whose representative ray took another path than the leaf's own.
    pub mismatches: usize,
    /// Rays traced.
    pub rays: RayCounts,
    /// GPU milliseconds of the pass.
    pub ms: f64,
    /// 8-bit sRGB RGBA per leaf, packed as the GPU packs it (`flat` resolves its pixels from it).
    pub rgba8: Vec<u32>,
}

/// Traces one ray per leaf through its interior point with the tracer's own `trace_path`.
pub fn shade_leaves(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    regions: &GpuRegions,
    aspect: f64,
    effects: &Effects,
) -> Result<LeafShading, RenderError> {
    let n = regions.leaf_count() as u64;
    let view = scene.camera.view(aspect);
    let frame = gpu.upload("frame", &[GpuFrame::new(scene, &view, 1, 1, effects.level)])?;
    let color = gpu.buffer("leaf colors", 16 * n)?;
    let rgba8 = gpu.buffer("leaf rgba8", 4 * n)?;
    let hashes = gpu.buffer("leaf hashes", 4 * n)?;
    let counters = GpuCounters::buffer(gpu, "counters")?;
    let pipeline = gpu.pipeline("shade_leaves", &spec_constants(scene, effects))?;
    let buffers = gscene.bind(
        &frame,
        &[
            ("Leaves", &regions.leaves),
            ("LeafColor", &color),
            ("LeafRgba", &rgba8),
            ("LeafHash", &hashes),
            ("Counters", &counters),
        ],
    );
    let push = [n as u32];
    let t = gpu.run(&[Pass {
        name: "shade_leaves",
        pipeline: &pipeline,
        buffers: &buffers,
        push: bytemuck::cast_slice(&push),
        threads: [n as u32, 1, 1],
    }])?;
    let traced_hashes: Vec<u32> = hashes.read_first(n as usize);
    // A traced leaf's path is unknown below its mirrors: its pixels are traced, not represented.
    let mismatches = regions
        .tables
        .leaves
        .iter()
        .zip(&traced_hashes)
        .filter(|(l, h)| l.face != crate::path::TRACED && l.path_hash != **h)
        .count();
    let c = GpuCounters::read(&counters);
    let colors: Vec<[f32; 4]> = color.read_first(n as usize);
    let rgba8: Vec<u32> = rgba8.read_first(n as usize);
    Ok(LeafShading { colors, traced_hashes, mismatches, rays: c.rays(n), ms: t[0].ms, rgba8 })
}

/// Name of the span pass (its shader and its timings).
pub const SPAN_PASS: &str = "raster_regions";

/// The span pass for one image size, ready to record: its specialised pipeline, the (piece, row)
/// jobs and the push constants. `flat` and `regions` run it alone; the exact modes record it
/// (writing piece indices) before their shading passes.
pub(crate) struct SpanPass {
    pipeline: Arc<ComputePipeline>,
    jobs: Buffer,
    job_count: u32,
    push: [u32; 10],
}

impl SpanPass {
    /// The pass for `tile` of a `width` x `height` image: counting writes per pixel
    /// (`check_coverage`), writing piece indices instead of leaf slots (`write_piece`).
    pub(crate) fn new(
        gpu: &Gpu,
        regions: &GpuRegions,
        (width, height): (u32, u32),
        tile: &Tile,
        check_coverage: bool,
        write_piece: bool,
    ) -> Result<Self, RenderError> {
        let jobs = span_jobs(&regions.tables.pieces, (width, height), tile);
        let spec = [
            (SPEC_CHECK_COVERAGE, SpecValue::Bool(check_coverage)),
            (SPEC_WRITE_PIECE, SpecValue::Bool(write_piece)),
        ];
        let job_count = jobs.len() as u32;
        Ok(Self {
            pipeline: gpu.pipeline(SPAN_PASS, &spec)?,
            jobs: gpu.upload("span jobs", &jobs)?,
            job_count,
            push: span_push(width, height, tile, job_count),
        })
    }

    /// Its buffers: the region tables, then the id and coverage outputs (an unused coverage
    /// buffer may be any buffer).
    pub(crate) fn buffers<'a>(
        &'a self,
        regions: &'a GpuRegions,
        ids: &'a Buffer,
        coverage: &'a Buffer,
    ) -> [Binding<'a>; 6] {
        [
            ("Lines", &regions.lines),
            ("Pieces", &regions.pieces),
            ("Constraints", &regions.constraints),
            ("Jobs", &self.jobs),
            ("Ids", ids),
            ("Coverage", coverage),
        ]
    }

    /// The pass with `buffers` (from [`SpanPass::buffers`]).
    pub(crate) fn pass<'a>(&'a self, buffers: &'a [Binding<'a>]) -> Pass<'a> {
        Pass {
            name: SPAN_PASS,
            pipeline: &self.pipeline,
            buffers,
            push: bytemuck::cast_slice(&self.push),
            threads: span_threads(self.job_count),
        }
    }
}

/// What the span pass wrote for one image size (or one tile of it).
#[derive(Clone, Debug, PartialEq)]
pub struct Rasterized {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels below: the whole image, or the tile asked for.
    pub tile: Tile,
    /// Leaf slot per pixel (index into the packed leaves).
    pub ids: Vec<u32>,
    /// 8-bit sRGB RGBA per pixel (flat colour; zero when colour was not written).
    pub rgba8: Vec<u8>,
    /// Writes per pixel (only with `check_coverage`).
    pub coverage: Option<Vec<u32>>,
    /// Number of (piece, row) jobs.
    pub jobs: usize,
    /// GPU milliseconds of the pass.
    pub ms: f64,
}

/// Options of the span pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterOptions {
    /// Count writes per pixel (the `--check-coverage` build).
    pub check_coverage: bool,
    /// Rasterize only this tile of the image (`None`: all of it).
    pub tile: Option<Tile>,
}

/// Rasterizes every leaf piece into a `width` x `height` ID buffer (or its `options.tile`), with
/// the flat colour of each leaf when `shading` is given.
pub fn raster_regions(
    gpu: &Gpu,
    regions: &GpuRegions,
    shading: Option<&LeafShading>,
    width: u32,
    height: u32,
    options: RasterOptions,
) -> Result<Rasterized, RenderError> {
    let tile = options.tile.unwrap_or(Tile::whole(width, height));
    check_size(gpu, tile.width, tile.height, 4)?;
    let pixels = tile.pixels();
    let ids = gpu.buffer("ids", 4 * pixels)?;
    let coverage = gpu.buffer("coverage", if options.check_coverage { 4 * pixels } else { 0 })?;
    let span = SpanPass::new(gpu, regions, (width, height), &tile, options.check_coverage, false)?;
    let buffers = span.buffers(regions, &ids, &coverage);
    let t = gpu.run(&[span.pass(&buffers)])?;
    let ids_v: Vec<u32> = ids.read_first(pixels as usize);
    // The flat colour per pixel, gathered here from the leaf table: on llvmpipe a second store
    // per pixel in the span pass cost 2-5x the pass itself (see `raster_regions.comp`).
    let rgba8 = match shading {
        Some(s) => {
            ids_v.iter().flat_map(|&l| s.rgba8.get(l as usize).copied().unwrap_or(0).to_le_bytes()).collect()
        }
        None => vec![0; 4 * pixels as usize],
    };
    Ok(Rasterized {
        width,
        height,
        tile,
        ids: ids_v,
        rgba8,
        coverage: options.check_coverage.then(|| coverage.read_first::<u32>(pixels as usize)),
        jobs: span.job_count as usize,
        ms: t[0].ms,
    })
}
