//! `exact` and `exact-aa` modes: every pixel is shaded along its leaf's known path (no BVH
//! search). On the closed-form route the lean span pass shades the pieces whose lights are decided
//! as a whole (a light mask, from the occluder lists or from shadow pieces: `shadow`) and the
//! listed pass the others (shadow rays tested against the piece's occluder list); on the
//! per-pixel route a span pass writes each pixel's piece and a per-pixel pass shades it. The few
//! pieces whose lists left a test to the BVH are reshaded with it, and the pixels of traced leaves
//! are traced (`walk`); for `exact-aa` a last pass supersamples the pixels on region edges (known
//! exactly from the ID buffer) and shadow edges (from the masks the shading passes write).

mod route;
mod tables;

pub use route::{may_take_closed_form, takes_closed_form, ExactRoute, MAX_LISTED_SHARE};
pub use tables::{cf_chunk, GpuForms, GpuOccluders, GpuShadowPieces};

use super::layout::GpuCounters;
use super::reference::{sample_bands, sample_levels, samples_per_band, PACKET_SIDE};
use super::segmented::{GpuRegions, SpanPass};
use super::spans::{span_threads, JOBS_PER_ROW};
use super::walk::{
    chunk_jobs_of, traced_pieces, traced_rays, walk_jobs_of, WalkPass, SPEC_TRACE_TAIL, WALK_CHUNK,
};
use super::{
    check_size, FrameContext, GpuScene, Pixels, RayCounts, RenderError, Shaded, SPEC_STORE_RGBA8,
    SPEC_WRITE_IDS,
};
use crate::closed_form;
use crate::gpu::{Binding, Buffer, Pass, Spec, SpecValue};
use crate::occluders::{cell_of, OccluderLists, PieceCells};
use crate::segment::tables::{GpuPiece, GpuTables};
use crate::shadow::ShadowPieces;

/// Specialisation constant of `shade_exact.comp` and `shade_spans.comp`: write the shadow masks
/// (for `exact-aa`).
const SPEC_WRITE_MASKS: &str = "WRITE_MASKS";

/// Specialisation constant of `shade_spans_listed.comp`: the levels it unrolls.
const SPEC_CF_LEVELS: &str = "CF_LEVELS";

/// Specialisation constant of `shade_spans_listed.comp`: its columns per job.
const SPEC_CF_CHUNK: &str = "CF_CHUNK";

/// Specialisation constant of `shade_spans.comp`: the faces on the paths of a dispatch's leaves.
const SPEC_HITS: &str = "HITS";

/// Specialisation constant of `shade_spans.comp`: write only the leaf slots.
const SPEC_IDS_ONLY: &str = "IDS_ONLY";

/// Specialisation constant of `shade_spans.comp`: its columns per job ([`LEAN_CHUNK`]).
const SPEC_CHUNK: &str = "CHUNK";

/// The buffers that every pass of one exact render shares: the frame block, the image (linear
/// colours or packed 8-bit ones, leaf slots, shadow masks) and the ray counters.
struct Targets {
    frame: Buffer,
    piece_ids: Buffer,
    unused: Buffer,
    /// Whether the passes store packed 8-bit sRGB (`rgba8`) instead of linear colours (`colors`).
    packed: bool,
    /// Whether the span passes store each pixel's leaf slot in `ids` (else it is empty).
    has_ids: bool,
    colors: Buffer,
    rgba8: Buffer,
    ids: Buffer,
    masks: Buffer,
    counters: Buffer,
    traced_counters: Buffer,
}

impl Targets {
    /// Allocates them for `ctx`'s size (piece ids only on the per-pixel route, the colours
    /// packed where `packed`, leaf slots only where `ids`).
    fn new(ctx: &FrameContext<'_>, closed: bool, packed: bool, ids: bool) -> Result<Self, RenderError> {
        let (gpu, pixels) = (ctx.gpu, ctx.tile.pixels());
        Ok(Targets {
            frame: ctx.upload_frame()?,
            piece_ids: gpu.buffer("piece ids", if closed { 0 } else { 4 * pixels })?,
            unused: gpu.buffer("unused", 0)?,
            packed,
            has_ids: ids,
            colors: gpu.buffer("colors", if packed { 0 } else { 16 * pixels })?,
            rgba8: gpu.buffer("rgba8 colours", if packed { 4 * pixels } else { 0 })?,
            ids: gpu.buffer("ids", if ids { 4 * pixels } else { 0 })?,
            masks: gpu.buffer("shadow masks", 4 * pixels)?,
            counters: GpuCounters::buffer(gpu, "counters")?,
            traced_counters: GpuCounters::buffer(gpu, "traced counters")?,
        })
    }

    /// The bindings of a shading pass (shade_exact, shade_spans_listed, aa_boundary): the
    /// scene, the pass's own buffers, the shared image and counters, and the occluder tables;
    /// `Rgba8` for the passes that store a final colour (`store`: all but aa_boundary).
    fn bind<'a>(
        &'a self,
        gscene: &'a GpuScene,
        occluders: &'a GpuOccluders,
        own: &[Binding<'a>],
        store: bool,
    ) -> Vec<Binding<'a>> {
        let shared = [
            ("Colors", &self.colors),
            ("Ids", &self.ids),
            ("Masks", &self.masks),
            ("Counters", &self.counters),
        ];
        let rgba8 = store.then_some(("Rgba8", &self.rgba8));
        let rest: Vec<Binding<'a>> =
            own.iter().copied().chain(shared).chain(rgba8).chain(occluders.bindings()).collect();
        gscene.bind(&self.frame, &rest)
    }
}

/// The closed-form route's work lists: which pieces the walk pass shades (those with a shadow test
/// left to the BVH, and the leaves the closed form cannot shade), and the span jobs:
/// the lean pass's (`lean`, one group per path length, see [`LeanGroup`]) for the pieces whose
/// lights are decided as a whole (`masks`), the listed pass's (`listed_jobs`) for the others.
struct ClosedFormPlan {
    walk_jobs: Vec<[u32; 2]>,
    masks: Vec<u32>,
    lean_jobs: Vec<[u32; 2]>,
    lean: Vec<LeanGroup>,
    listed_jobs: Vec<[u32; 2]>,
    chunk: u32,
}

/// The jobs of one dispatch of `shade_spans.comp`: `lean_jobs[first .. first + count]`, all of
/// leaves with `hits` faces on their path (`None`: pieces whose pixels other passes shade, of
/// which it writes only the leaf slots).
#[derive(Clone, Copy, Debug)]
struct LeanGroup {
    hits: Option<u32>,
    first: u32,
    count: u32,
}

/// Pixel columns per job of `shade_spans.comp`: a whole row of any image up to this width, and
/// llvmpipe's limit of 65,535 loop iterations per invocation is far off.
pub const LEAN_CHUNK: u32 = 4096;

impl ClosedFormPlan {
    /// On the per-pixel route (`forms` is `None`) nothing is skipped, there are no span jobs,
    /// and the walk pass reshades the pixels where a shadow test is left to the BVH. Without
    /// `ids` the lean pass has no group that writes only leaf slots.
    fn new(
        ctx: &FrameContext<'_>,
        tables: &GpuTables,
        occluders: &GpuOccluders,
        forms: Option<&GpuForms>,
        shadow: Option<&ShadowPieces>,
        ids: bool,
    ) -> Self {
        let chunk = cf_chunk(!occluders.lists.pairs.is_empty());
        let lists = &occluders.lists;
        let size = (ctx.width, ctx.height);
        let Some(forms) = forms else {
            let jobs = walk_jobs_of(&tables.pieces, &lists.walk_pieces, size, &ctx.tile);
            let walk_jobs = jobs_in_walk_cells(jobs, lists, size);
            return ClosedFormPlan {
                walk_jobs,
                masks: Vec::new(),
                lean_jobs: Vec::new(),
                lean: Vec::new(),
                listed_jobs: Vec::new(),
                chunk,
            };
        };
        // Pieces with a shadow test left to the BVH: the walk pass shades them whole.
        let mut walks = vec![false; tables.pieces.len()];
        for &p in &lists.walk_pieces {
            walks[p as usize] = true;
        }
        let mut fallback = vec![false; tables.leaves.len()];
        for &slot in &forms.forms.fallback {
            fallback[slot as usize] = true;
        }
        // The span passes leave these pieces out entirely: the walk pass shades all their pixels.
        let walk_pieces: Vec<u32> = (0..tables.pieces.len() as u32)
            .filter(|&p| walks[p as usize] || fallback[tables.pieces[p as usize].leaf as usize])
            .collect();
        let walk_jobs = walk_jobs_of(&tables.pieces, &walk_pieces, size, &ctx.tile);
        // Each piece to the lean pass of its path length where its lights are decided as a
        // whole, else to the listed pass; the pieces other passes shade to the lean pass's
        // group that writes only their leaf slots (the last).
        // The lean pass reads the tables with the shadow pieces appended, where there are any.
        let shadow = shadow.filter(|s| !s.is_empty());
        let lean_pieces: &[GpuPiece] = shadow.map_or(&tables.pieces, |s| &s.pieces);
        let mut masks = vec![0u32; lean_pieces.len()];
        let ids_only = closed_form::MAX_LEVELS + 1;
        let mut by_hits: Vec<Vec<u32>> = vec![Vec::new(); ids_only + 1];
        let mut listed = Vec::new();
        let hits_of = |p: &GpuPiece| forms.forms.leaves[p.leaf as usize][1] as usize;
        for (p, piece) in tables.pieces.iter().enumerate() {
            let [_, _, flags, _] = forms.forms.leaves[piece.leaf as usize];
            if flags & closed_form::SKIP != 0 || walks[p] {
                by_hits[ids_only].push(p as u32);
                continue;
            }
            match occluders.masks[p] {
                Some(mask) => {
                    masks[p] = mask;
                    by_hits[hits_of(piece)].push(p as u32);
                }
                // Its shadow pieces take its place (below).
                None if shadow.is_some_and(|s| s.cut[p]) => {}
                None => listed.push(p as u32),
            }
        }
        if let Some(s) = shadow {
            let first = tables.pieces.len();
            for (i, &mask) in s.masks.iter().enumerate() {
                masks[first + i] = mask;
                by_hits[hits_of(&s.pieces[first + i])].push((first + i) as u32);
            }
        }
        let (mut lean_jobs, mut lean) = (Vec::new(), Vec::new());
        let groups = if ids { ids_only + 1 } else { ids_only };
        for (hits, pieces) in by_hits[..groups].iter().enumerate().filter(|(_, p)| !p.is_empty()) {
            let first = lean_jobs.len() as u32;
            lean_jobs.extend(chunk_jobs_of(lean_pieces, pieces, size, &ctx.tile, LEAN_CHUNK));
            let count = lean_jobs.len() as u32 - first;
            if count > 0 {
                lean.push(LeanGroup { hits: (hits < ids_only).then_some(hits as u32), first, count });
            }
        }
        let listed_jobs = chunk_jobs_of(&tables.pieces, &listed, size, &ctx.tile, chunk);
        ClosedFormPlan { walk_jobs, masks, lean_jobs, lean, listed_jobs, chunk }
    }
}

/// The walk jobs (see [`walk_jobs_of`]) whose pixels may lie in one of the walk cells of their
/// piece (`OccluderLists::walk_cells`, in the piece's grid). `shade_exact.comp` shades every other pixel
/// right: its lists answer every shadow test there. Two pixels of slack on each side cover the
/// GPU's `f32` cell index.
fn jobs_in_walk_cells(
    jobs: Vec<[u32; 2]>,
    lists: &OccluderLists,
    (width, height): (u32, u32),
) -> Vec<[u32; 2]> {
    let cells: rustc_hash::FxHashSet<[u32; 2]> = lists.walk_cells.iter().copied().collect();
    let (w, h) = (f64::from(width), f64::from(height));
    let ndc_x = |column: f64| (2.0 * column + 1.0) / w - 1.0;
    jobs.into_iter()
        .filter(|&[p, packed]| {
            let (row, chunk) = (f64::from(packed & 0xffff), f64::from(packed >> 16));
            let first = chunk * f64::from(WALK_CHUNK);
            let (x0, x1) = (ndc_x(first) - 4.0 / w, ndc_x(first + f64::from(WALK_CHUNK) - 1.0) + 4.0 / w);
            let y = 1.0 - (2.0 * row + 1.0) / h;
            let (y0, y1) = (y - 4.0 / h, y + 4.0 / h);
            let grid = PieceCells::of(lists.pieces[p as usize]).grid;
            let cells_of = |a, b| cell_of(a, grid)..=cell_of(b, grid);
            cells_of(y0, y1).any(|cy| cells_of(x0, x1).any(|cx| cells.contains(&[p, cx | (cy << 16)])))
        })
        .collect()
}

/// Shades every pixel along its leaf's path; with `aa = Some(n)`, supersamples edge pixels n x n.
///
/// With `forms` (see [`takes_closed_form`]) it takes the closed-form route: the lean span pass
/// (`shade_spans.comp`, one dispatch per path length, over the pieces with a light mask and the
/// shadow pieces of `shadow`) and the listed one (`shade_spans_listed.comp`) write every pixel's
/// leaf slot and shade the leaves in closed form, and the walk pass shades the pieces they leave
/// out (see `closed_form`) with the reference's per-level arithmetic. The others take the per-pixel route: the span pass writes piece ids and
/// `shade_exact.comp` shades every pixel. Either way the walk pass then reshades the pieces with a
/// shadow test left to the BVH, the tracer the traced leaves, and `exact-aa` supersamples edges.
// Longer than most: every pass borrows its pipeline and buffers until the one `gpu.run`, so they
// are all made here, in the order the passes run. The shared targets, the closed-form work lists
// and the read-back are parts of their own.
pub fn render_exact(
    ctx: &FrameContext<'_>,
    regions: &GpuRegions,
    occluders: &GpuOccluders,
    forms: Option<&GpuForms>,
    shadow: Option<&GpuShadowPieces>,
    aa: Option<u32>,
) -> Result<Shaded, RenderError> {
    let FrameContext { gpu, gscene, effects, width, height, tile, .. } = *ctx;
    check_size(gpu, tile.width, tile.height, 16)?;
    let closed = forms.is_some();
    let tables = &regions.tables;
    // exact-aa's edge pass reads and averages linear colours: only plain exact packs them.
    let packed = ctx.rgba8 && aa.is_none();
    // exact-aa's edge pass finds the edges from the leaf slots: it always has them.
    let write_ids = ctx.ids || aa.is_some();
    let t = Targets::new(ctx, closed, packed, write_ids)?;
    let spec = ctx.spec_constants();
    let mut shade_spec = spec.clone();
    shade_spec.push((SPEC_WRITE_MASKS, SpecValue::Bool(aa.is_some())));
    shade_spec.push((SPEC_STORE_RGBA8, SpecValue::Bool(packed)));
    shade_spec.push((SPEC_WRITE_IDS, SpecValue::Bool(write_ids)));
    let plan = ClosedFormPlan::new(ctx, tables, occluders, forms, shadow.map(|s| &s.pieces), write_ids);
    let traced = traced_pieces(tables);

    // Every pipeline the passes below take, made at once on all cores (each is a compile on
    // lavapipe), then found in the cache.
    let lean_specs: Vec<Vec<Spec>> = plan
        .lean
        .iter()
        .map(|g| {
            let mut spec = shade_spec.clone();
            spec.push((SPEC_HITS, SpecValue::U32(g.hits.unwrap_or(0))));
            spec.push((SPEC_IDS_ONLY, SpecValue::Bool(g.hits.is_none())));
            spec.push((SPEC_CHUNK, SpecValue::U32(LEAN_CHUNK)));
            spec
        })
        .collect();
    let listed_spec = (closed && !plan.listed_jobs.is_empty()).then(|| {
        let mut spec = shade_spec.clone();
        let levels = effects.level.clamp(1, closed_form::MAX_LEVELS as u32);
        spec.push((SPEC_CF_LEVELS, SpecValue::U32(levels)));
        spec.push((SPEC_CF_CHUNK, SpecValue::U32(plan.chunk)));
        spec
    });
    let mut aa_spec = spec.clone();
    aa_spec.push((SPEC_TRACE_TAIL, SpecValue::Bool(!traced.is_empty())));
    let mut requests: Vec<(&'static str, Vec<Spec>)> =
        lean_specs.iter().map(|s| ("shade_spans", s.clone())).collect();
    requests.extend(listed_spec.clone().map(|s| ("shade_spans_listed", s)));
    if !closed {
        requests.push(("shade_exact", shade_spec.clone()));
    }
    if !plan.walk_jobs.is_empty() {
        requests.push(WalkPass::pipeline_request(ctx, false, packed));
    }
    if !traced.is_empty() {
        requests.push(WalkPass::pipeline_request(ctx, true, packed));
    }
    if aa.is_some() {
        requests.push(("aa_boundary", aa_spec.clone()));
    }
    gpu.prepare(&requests)?;

    // The per-pixel route: span pass (piece ids), then shade_exact.
    let span =
        if closed { None } else { Some(SpanPass::new(gpu, regions, (width, height), &tile, false, true)?) };
    let span_buffers = span.as_ref().map(|s| s.buffers(regions, &t.piece_ids, &t.unused));
    let exact = if closed { None } else { Some(gpu.pipeline("shade_exact", &shade_spec)?) };
    let exact_buffers = t.bind(
        gscene,
        occluders,
        &[
            ("Pieces", &regions.pieces),
            ("Leaves", &regions.leaves),
            ("Paths", &regions.paths),
            ("PieceIds", &t.piece_ids),
        ],
        true,
    );

    // The closed-form route: the lean span pass (one dispatch per path length) and the listed
    // one write ids and shade; pieces they leave out go to the walk pass with those of a shadow
    // test left to the BVH.
    let cut = shadow.filter(|s| !s.pieces.is_empty());
    let (lean_lines, lean_pieces, lean_constraints) = match cut {
        Some(s) => (&s.lines, &s.table, &s.constraints),
        None => (&regions.lines, &regions.pieces, &regions.constraints),
    };
    let empty = gpu.buffer("no forms", 0)?;
    let (leaf_forms, form_data) = forms.map_or((&empty, &empty), |f| (&f.leaves, &f.data));
    let lean_jobs = gpu.upload("lean span jobs", &plan.lean_jobs)?;
    let piece_masks = gpu.upload("piece light masks", &plan.masks)?;
    let lean_push: Vec<[u32; 3]> = plan.lean.iter().map(|g| [g.first, g.count, JOBS_PER_ROW]).collect();
    let lean_pipelines =
        lean_specs.iter().map(|spec| gpu.pipeline("shade_spans", spec)).collect::<Result<Vec<_>, _>>()?;
    let lean_buffers = gscene.bind(
        &t.frame,
        &[
            ("Lines", lean_lines),
            ("Pieces", lean_pieces),
            ("Constraints", lean_constraints),
            ("Jobs", &lean_jobs),
            ("LeafForms", leaf_forms),
            ("Forms", form_data),
            ("PieceMasks", &piece_masks),
            ("Colors", &t.colors),
            ("Rgba8", &t.rgba8),
            ("Ids", &t.ids),
            ("Masks", &t.masks),
            ("Counters", &t.counters),
        ],
    );
    let push_listed = [plan.listed_jobs.len() as u32, JOBS_PER_ROW];
    let listed_jobs = gpu.upload("listed span jobs", &plan.listed_jobs)?;
    let listed = listed_spec.map(|spec| gpu.pipeline("shade_spans_listed", &spec)).transpose()?;
    let listed_buffers = t.bind(
        gscene,
        occluders,
        &[
            ("Lines", &regions.lines),
            ("Pieces", &regions.pieces),
            ("Constraints", &regions.constraints),
            ("Jobs", &listed_jobs),
            ("LeafForms", leaf_forms),
            ("Forms", form_data),
        ],
        true,
    );

    let walk = WalkPass::with_jobs(ctx, &plan.walk_jobs, false, packed)?;
    let image = (&t.colors, &t.rgba8);
    let walk_buffers =
        walk.as_ref().map(|w| w.buffers(gscene, &t.frame, regions, image, &t.masks, &t.counters));
    let tracer = WalkPass::new(ctx, tables, &traced, true, packed)?;
    let tracer_buffers =
        tracer.as_ref().map(|w| w.buffers(gscene, &t.frame, regions, image, &t.masks, &t.traced_counters));

    // exact-aa: supersampling of edge pixels, in bands where a sample may walk the BVH.
    let aa_pipeline = match aa {
        Some(_) => Some(gpu.pipeline("aa_boundary", &aa_spec)?),
        None => None,
    };
    let n = aa.unwrap_or(1).max(1);
    // Samples along known paths walk no BVH: all in one band unless the levels are deep.
    let per_band = ctx.band_of(if traced.is_empty() && effects.level <= 8 {
        n * n
    } else {
        samples_per_band(sample_levels(effects))
    });
    let bands = sample_bands(n, per_band);
    let core = ctx.core;
    let push_aa: Vec<[u32; 8]> = bands
        .iter()
        .map(|&[first, count]| {
            [tables.root, n, first, count, core.x, core.y, core.x + core.width, core.y + core.height]
        })
        .collect();
    let partial = gpu.buffer("aa partial sums", if bands.len() > 1 { 16 * tile.pixels() } else { 0 })?;
    let aa_buffers = t.bind(
        gscene,
        occluders,
        &[
            ("Lines", &regions.lines),
            ("Nodes", &regions.nodes),
            ("Pieces", &regions.pieces),
            ("Leaves", &regions.leaves),
            ("Paths", &regions.paths),
            ("Partial", &partial),
        ],
        false,
    );

    let mut passes = Vec::new();
    if let (Some(span), Some(b), Some(exact)) = (&span, &span_buffers, &exact) {
        passes.push(span.pass(b));
        passes.push(Pass {
            name: "shade_exact",
            pipeline: exact,
            buffers: &exact_buffers,
            push: &[],
            // 2 x 2 pixels per invocation, as the reference (shade_exact.comp).
            threads: [tile.width.div_ceil(PACKET_SIDE), tile.height.div_ceil(PACKET_SIDE), 1],
        });
    }
    for ((pipeline, push), group) in lean_pipelines.iter().zip(&lean_push).zip(&plan.lean) {
        passes.push(Pass {
            name: "shade_spans",
            pipeline,
            buffers: &lean_buffers,
            push: bytemuck::cast_slice(push),
            threads: span_threads(group.count),
        });
    }
    if let Some(p) = &listed {
        passes.push(Pass {
            name: "shade_spans_listed",
            pipeline: p,
            buffers: &listed_buffers,
            push: bytemuck::cast_slice(&push_listed),
            threads: span_threads(push_listed[0]),
        });
    }
    for (w, b) in [(&walk, &walk_buffers), (&tracer, &tracer_buffers)] {
        if let (Some(w), Some(b)) = (w, b) {
            passes.push(w.pass(b));
        }
    }
    for push in aa_pipeline.iter().flat_map(|p| push_aa.iter().map(move |push| (p, push))) {
        passes.push(Pass {
            name: "aa_boundary",
            pipeline: push.0,
            buffers: &aa_buffers,
            push: bytemuck::cast_slice(push.1),
            threads: [tile.width, tile.height, 1],
        });
    }
    let timings = gpu.run(&passes)?;
    let shaded = read_back(ctx, &t, tables, !traced.is_empty(), n, timings);
    Ok(Shaded { sample_bands: if aa.is_some() { bands.len() } else { 0 }, ..shaded })
}

/// The image and ray counts of an exact render of `ctx`'s tile, once its passes have run (the
/// traced leaves' primary rays counted on the core: the halo's pixels are another tile's).
fn read_back(
    ctx: &FrameContext<'_>,
    t: &Targets,
    tables: &GpuTables,
    has_traced: bool,
    n: u32,
    passes: Vec<crate::gpu::PassTiming>,
) -> Shaded {
    let pixels = ctx.tile.pixels();
    let c = GpuCounters::read(&t.counters);
    let supersampled = u64::from(c.supersampled);
    let (colors, rgba8): (Vec<[f32; 4]>, Vec<u8>) = if t.packed {
        (Vec::new(), t.rgba8.read_first::<u8>(4 * pixels as usize))
    } else {
        (t.colors.read_first(pixels as usize), Vec::new())
    };
    let ids: Vec<u32> = if t.has_ids { t.ids.read_first(pixels as usize) } else { Vec::new() };
    let traced = if has_traced {
        // Without ids there is no halo to leave out (only exact-aa has one, and it keeps ids).
        let core_ids = (!ids.is_empty()).then(|| ctx.tile.crop(&ctx.core, &ids, 1));
        traced_rays(tables, core_ids.as_deref(), &GpuCounters::read(&t.traced_counters))
    } else {
        RayCounts::default()
    };
    Shaded {
        pixels: Pixels { colors, rgba8, ids, coverage: None },
        rays: {
            let mut rays = c.rays(pixels + supersampled * u64::from(n * n));
            rays += RayCounts { primary: 0, ..traced };
            rays
        },
        traced,
        passes,
        sample_bands: 0,
    }
}
