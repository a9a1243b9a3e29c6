//! Per-pixel passes over chosen pieces (`shaders/include/walk_pass.glsl`, in the modules
//! `shade_exact_walk.comp` and `trace_leaves.comp`): the BVH shadow walk of the
//! pieces whose occluder lists left a test to the BVH (`exact`), and the tracing of the traced
//! leaves (every segmented mode): pixels whose path the segmentation left unknown below its floor
//! (`segment::Region::is_traced`) are traced from where their known path ends, as the reference
//! does.

use super::layout::GpuCounters;
use super::segmented::GpuRegions;
use super::spans::{piece_columns, span_jobs_of, span_threads, JOBS_PER_ROW};
use super::tile::Tile;
use super::FrameContext;
use super::{GpuScene, RayCounts, RenderError};
use crate::geometry::line::pixel_centre_f32;
use crate::geometry::side;
use crate::gpu::{Binding, Buffer, ComputePipeline, Pass, Spec, SpecValue};
use crate::path::TRACED;
use crate::segment::tables::{GpuPiece, GpuTables};

/// Name of the walk pass's shader.
pub const WALK_SHADER: &str = "shade_exact_walk";

/// Name of the traced leaves' pass: its shader and its timings.
pub const TRACED_PASS: &str = "trace_leaves";

/// Specialisation constant of `aa_boundary.comp`: trace the tails of traced leaves (the walk
/// passes take a module each instead).
pub const SPEC_TRACE_TAIL: &str = "TRACE_TAIL";

/// Pixel columns per job of the walk passes. On lavapipe a span loop whose pixels each walk the
/// BVH lost the tail of long spans (the pixels kept the lit placeholder of the first pass: 2,118
/// wrong pixels of the shipped torus scene's shadow at 1024x1024), as the first exact pass did
/// before it went per pixel; short chunks keep every loop short.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::WALK_CHUNK;

/// Jobs of a walk pass: for every piece in `walk` and pixel row of `tile` its box meets, one job
/// per [`WALK_CHUNK`] columns its box meets, as `[piece, row | chunk << 16]` (rows and chunk
/// counts stay below 65536: `tile::MAX_SIDE`).
pub fn walk_jobs_of(pieces: &[GpuPiece], walk: &[u32], size: (u32, u32), tile: &Tile) -> Vec<[u32; 2]> {
    chunk_jobs_of(pieces, walk, size, tile, WALK_CHUNK)
}

/// Jobs for the pieces `which`: one per pixel row of `tile` and `chunk` columns that each piece's
/// box meets (with a pixel of margin) within the tile, as `[piece, row | chunk index << 16]`
/// (chunks counted from the image's first column).
pub fn chunk_jobs_of(
    pieces: &[GpuPiece],
    which: &[u32],
    (width, height): (u32, u32),
    tile: &Tile,
    chunk: u32,
) -> Vec<[u32; 2]> {
    let columns = tile.columns();
    let mut jobs = Vec::new();
    for [p, row] in span_jobs_of(pieces, which.iter().copied(), (width, height), tile) {
        let (first, last) = piece_columns(&pieces[p as usize], width);
        let first = first.clamp(i64::from(columns.start), i64::from(columns.end) - 1) as u32;
        let last = last.clamp(i64::from(columns.start), i64::from(columns.end) - 1) as u32;
        jobs.extend((first / chunk..=last / chunk).map(|c| [p, row | (c << 16)]));
    }
    jobs
}

/// Whether a pixel centre of walk job `[piece, row | chunk << 16]` satisfies every constraint of
/// its piece, by the GPU's own `f32` side function: the pixels the job's span may hold are among
/// them (the span's window only narrows them further). A traced leaf's pieces are below a pixel,
/// so most of their jobs (the rows and columns of margin around each) hold none; leaving those out
/// spares the pass most of its invocations.
fn job_has_pixel(tables: &GpuTables, [p, packed]: [u32; 2], (width, height): (u32, u32)) -> bool {
    let piece = &tables.pieces[p as usize];
    let (row, chunk) = (packed & 0xffff, packed >> 16);
    let (first, last) = piece_columns(piece, width);
    let columns = (i64::from(chunk * WALK_CHUNK)).max(first).max(0)
        ..=(i64::from((chunk + 1) * WALK_CHUNK) - 1).min(last).min(i64::from(width) - 1);
    let constraints = &tables.constraints
        [piece.first_constraint as usize..(piece.first_constraint + piece.constraint_count) as usize];
    columns.into_iter().any(|i| {
        let (x, y) = pixel_centre_f32(i as u32, row, width, height);
        constraints.iter().all(|&c| side(&tables.lines[(c >> 1) as usize], x, y) == (c & 1 != 0))
    })
}

/// Whether leaf slot `slot` of `tables` is a traced leaf.
pub fn is_traced_slot(tables: &GpuTables, slot: u32) -> bool {
    tables.leaves[slot as usize].face == TRACED
}

/// The rays of the traced leaves' pixels of an image: one primary per pixel whose slot in `ids`
/// is a traced leaf (without ids: per pixel the traced pass counted), and the reflected and
/// shadow rays the traced pass counted (`counters`).
pub fn traced_rays(tables: &GpuTables, ids: Option<&[u32]>, counters: &GpuCounters) -> RayCounts {
    let primary = match ids {
        Some(ids) => ids.iter().filter(|&&slot| is_traced_slot(tables, slot)).count() as u64,
        None => u64::from(counters.traced_pixels),
    };
    counters.rays(primary)
}

/// Pieces of the traced leaves.
pub fn traced_pieces(tables: &GpuTables) -> Vec<u32> {
    (0..tables.pieces.len() as u32)
        .filter(|&p| is_traced_slot(tables, tables.pieces[p as usize].leaf))
        .collect()
}

/// One walk pass, ready to record: its pipeline, jobs and push constants.
pub(crate) struct WalkPass {
    name: &'static str,
    pipeline: std::sync::Arc<ComputePipeline>,
    jobs: Buffer,
    push: [u32; 2],
    count: u32,
}

impl WalkPass {
    /// The pass over `pieces` for `ctx`'s tile: the BVH shadow walk, or with `trace_tail` the
    /// traced leaves' tracing. `None` without jobs (no pieces, or no traced job with a pixel).
    pub(crate) fn new(
        ctx: &FrameContext<'_>,
        tables: &GpuTables,
        pieces: &[u32],
        trace_tail: bool,
        packed: bool,
    ) -> Result<Option<Self>, RenderError> {
        let size = (ctx.width, ctx.height);
        let mut jobs = walk_jobs_of(&tables.pieces, pieces, size, &ctx.tile);
        if trace_tail {
            jobs.retain(|&job| job_has_pixel(tables, job, size));
        }
        Self::with_jobs(ctx, &jobs, trace_tail, packed)
    }

    /// The shader and specialisation constants of the pass's pipeline (for `Gpu::prepare`).
    pub(crate) fn pipeline_request(
        ctx: &FrameContext<'_>,
        trace_tail: bool,
        packed: bool,
    ) -> (&'static str, Vec<Spec>) {
        let mut spec = ctx.spec_constants();
        spec.push((super::SPEC_STORE_RGBA8, SpecValue::Bool(packed)));
        (if trace_tail { TRACED_PASS } else { WALK_SHADER }, spec)
    }

    /// The pass over `jobs` (as [`walk_jobs_of`] makes them, or some of them); `None` without.
    pub(crate) fn with_jobs(
        ctx: &FrameContext<'_>,
        jobs: &[[u32; 2]],
        trace_tail: bool,
        packed: bool,
    ) -> Result<Option<Self>, RenderError> {
        if jobs.is_empty() {
            return Ok(None);
        }
        let count = jobs.len() as u32;
        let (shader, spec) = Self::pipeline_request(ctx, trace_tail, packed);
        Ok(Some(Self {
            name: if trace_tail { TRACED_PASS } else { WALK_SHADER },
            pipeline: ctx.gpu.pipeline(shader, &spec)?,
            jobs: ctx.gpu.upload("walk jobs", jobs)?,
            push: [count, JOBS_PER_ROW],
            count,
        }))
    }

    /// Its buffers: the scene and frame, the region tables, then the outputs.
    pub(crate) fn buffers<'a>(
        &'a self,
        gscene: &'a GpuScene,
        frame: &'a Buffer,
        regions: &'a GpuRegions,
        (colors, rgba8): (&'a Buffer, &'a Buffer),
        masks: &'a Buffer,
        counters: &'a Buffer,
    ) -> Vec<Binding<'a>> {
        gscene.bind(
            frame,
            &[
                ("Lines", &regions.lines),
                ("Pieces", &regions.pieces),
                ("Constraints", &regions.constraints),
                ("Jobs", &self.jobs),
                ("Leaves", &regions.leaves),
                ("Paths", &regions.paths),
                ("Colors", colors),
                ("Rgba8", rgba8),
                ("Masks", masks),
                ("Counters", counters),
            ],
        )
    }

    /// The pass with `buffers` (from [`WalkPass::buffers`]).
    pub(crate) fn pass<'a>(&'a self, buffers: &'a [Binding<'a>]) -> Pass<'a> {
        Pass {
            name: self.name,
            pipeline: &self.pipeline,
            buffers,
            push: bytemuck::cast_slice(&self.push),
            threads: span_threads(self.count),
        }
    }
}

/// What tracing the traced leaves of one tile gave.
pub struct TracedPixels {
    /// Linear colour per pixel of the tile (meaningful at the traced leaves' pixels only).
    pub colors: Vec<[f32; 4]>,
    /// Rays: one primary per traced pixel, and the reflected and shadow rays of their paths.
    pub rays: RayCounts,
    /// GPU milliseconds of the pass.
    pub ms: f64,
}

/// Traces the pixels of `ctx`'s tile in the traced leaves of `regions` alone (for `flat`, whose
/// own pass writes no linear colour buffer); `None` when there are none. `exact` and `interp`
/// record the same pass behind their own.
pub fn trace_leaves(
    ctx: &FrameContext<'_>,
    regions: &GpuRegions,
) -> Result<Option<TracedPixels>, RenderError> {
    let gpu = ctx.gpu;
    let pieces = traced_pieces(&regions.tables);
    let Some(walk) = WalkPass::new(ctx, &regions.tables, &pieces, true, false)? else {
        return Ok(None);
    };
    let pixels = ctx.tile.pixels();
    let frame = ctx.upload_frame()?;
    let colors = gpu.buffer("traced colors", 16 * pixels)?;
    let unpacked = gpu.buffer("no rgba8 colours", 0)?;
    let masks = gpu.buffer("traced masks", 4 * pixels)?;
    let counters = GpuCounters::buffer(gpu, "traced counters")?;
    let buffers = walk.buffers(ctx.gscene, &frame, regions, (&colors, &unpacked), &masks, &counters);
    let t = gpu.run(&[walk.pass(&buffers)])?;
    let c = GpuCounters::read(&counters);
    let colors: Vec<[f32; 4]> = colors.read_first(pixels as usize);
    Ok(Some(TracedPixels { colors, rays: c.rays(0), ms: t[0].ms }))
}
