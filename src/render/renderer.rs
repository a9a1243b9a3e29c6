//! One entry point for every mode: keeps the uploaded scene and, per aspect ratio, the
//! segmentation with its uploaded tables and shaded leaves, so that rendering several sizes (or
//! several modes) segments and shades only once.

use super::carry::CarriedBsp;
pub use super::carry::Carry;
pub use super::exact::ExactRoute;
use super::exact::{
    may_take_closed_form, render_exact, takes_closed_form, GpuForms, GpuOccluders, GpuShadowPieces,
};
pub use super::fallback::{too_large_to_segment, trace_fallback, FALLBACK_MIN_PIECES, PIECES_PER_FACE};
use super::image::srgb8_pixel;
use super::interp::{render_interp, ShadedSamples};
pub use super::mode::Mode;
pub use super::options::RenderOptions;
use super::reference::{render_reference, render_traced};
use super::segmented::{raster_regions, shade_leaves, GpuRegions, LeafShading, RasterOptions, SPAN_PASS};
use super::stats::finish;
pub use super::stats::RenderStats;
use super::tile;
pub use super::tiled::{Output, TileImage};
use super::walk::{is_traced_slot, trace_leaves, TRACED_PASS};
use super::{FrameContext, GpuScene, RayCounts, RenderError, Shaded};
use crate::gpu::{Gpu, PassTiming};
use crate::occluders::{CarriedLists, Cells};
use crate::scene::{Effects, Scene};
use crate::segment::bsp::WorldBsp;
use crate::segment::{segment, segment_with_bsp, RegionTree, SegmentParams};
use serde::Serialize;
use std::collections::HashMap;
use std::time::Instant;

/// A segmentation for one aspect ratio, uploaded.
struct Segmented {
    tree: RegionTree,
    regions: GpuRegions,
    /// Its leaves shaded by their representative rays: on the first `flat` or `regions` render
    /// (the other modes shade every pixel themselves).
    shading: Option<LeafShading>,
    segment_ms: f64,
    segment_cpu_ms: f64,
    min_piece_px: f64,
    used: bool,
    /// Built on the first `exact` render.
    occluders: Option<GpuOccluders>,
    /// Built on the first `exact` render that takes the closed-form route.
    forms: Option<GpuForms>,
    /// Built on the first `exact` render that may take the closed-form route and has listed pieces.
    shadow: Option<GpuShadowPieces>,
    /// Built on the first `interp` render.
    samples: Option<ShadedSamples>,
}

/// Renders one scene in any mode and size, reusing work across calls.
pub struct Renderer<'a> {
    gpu: &'a Gpu,
    scene: &'a Scene,
    gscene: GpuScene,
    effects: Effects,
    segmented: HashMap<u64, Segmented>,
    max_pieces: usize,
    min_piece_px: f64,
    largest: Option<(u32, u32)>,
    /// The previous frame's, when this renderer makes the next frame of an animation.
    carry: Option<Carry>,
    /// The world BSP of the objects that did not move (with a previous frame only).
    static_bsp: Option<CarriedBsp>,
    /// Where the world BSP of its segmentations came from.
    bsp_source: BspSource,
}

/// Most moving faces put into a kept static world BSP (see [`CarriedBsp`]): more are placed by
/// one thread in a tree of their own, where a whole build would use every core.
const MAX_PUT_IN: usize = 4096;

/// Where a renderer's world BSP came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BspSource {
    /// Built from every face (a still, or the first frame).
    Built,
    /// The tree of the objects that did not move since the previous frame was built, and the
    /// faces of the others were put in (`WorldBsp::with_faces`).
    StaticBuilt,
    /// The tree of the objects that did not move was the previous frame's, and the faces of
    /// the others were put in.
    StaticKept,
}

impl<'a> Renderer<'a> {
    /// Uploads `scene`; `effects` says what to simulate and to which level.
    pub fn new(gpu: &'a Gpu, scene: &'a Scene, effects: Effects) -> Result<Self, RenderError> {
        Ok(Self::with_scene(gpu, scene, effects, GpuScene::upload(gpu, scene)?, None))
    }

    fn with_scene(
        gpu: &'a Gpu,
        scene: &'a Scene,
        effects: Effects,
        gscene: GpuScene,
        carry: Option<Carry>,
    ) -> Self {
        Self {
            gpu,
            scene,
            gscene,
            effects,
            segmented: HashMap::new(),
            max_pieces: crate::segment::DEFAULT_MAX_PIECES,
            min_piece_px: crate::segment::DEFAULT_MIN_PIECE_PX,
            largest: None,
            carry,
            static_bsp: None,
            bsp_source: BspSource::Built,
        }
    }

    /// Uploads `scene`, the frame after `carry`'s: its BVH is refitted from that frame's where
    /// that stays cheap, and occluder lists that did not change are copied from it.
    pub fn after(
        gpu: &'a Gpu,
        scene: &'a Scene,
        effects: Effects,
        carry: Carry,
    ) -> Result<Self, RenderError> {
        let gscene = GpuScene::upload_after(gpu, scene, &carry.gscene)?;
        Ok(Self::with_scene(gpu, scene, effects, gscene, Some(carry)))
    }

    /// Ends the renderer, keeping what the next frame's may reuse (see [`Carry`]).
    pub fn keep(self) -> Carry<()> {
        let segmentations =
            self.segmented.into_iter().map(|(k, s)| (k, s.tree, s.occluders.map(|o| o.lists))).collect();
        Carry { scene: (), effects: self.effects, segmentations, gscene: self.gscene, bsp: self.static_bsp }
    }

    /// Where the world BSP of this renderer's segmentations came from (see [`BspSource`]).
    pub fn bsp_source(&self) -> BspSource {
        self.bsp_source
    }

    /// The world BSP of a frame after the previous one: the tree of the objects that did not
    /// move (the previous frame's if all of its objects stayed, else built anew from those
    /// that did not move since that frame) with the other objects' faces put in. `None`
    /// without a previous frame, when the objects or face counts differ, or when the moving
    /// faces are the larger part or many (a whole build is then as cheap, and a large one runs
    /// on all cores).
    fn frame_bsp(&mut self) -> Option<WorldBsp> {
        let carry = self.carry.as_mut()?;
        let (old, new) = (&carry.scene, self.scene);
        let same_layout = old.faces.len() == new.faces.len()
            && old.objects.len() == new.objects.len()
            && old
                .objects
                .iter()
                .zip(&new.objects)
                .all(|(a, b)| (a.first_face, a.face_count) == (b.first_face, b.face_count));
        if !same_layout {
            return None;
        }
        let range = |o: &crate::scene::ObjectInfo| o.first_face..o.first_face + o.face_count;
        if self.static_bsp.is_none() {
            let stayed: Vec<bool> =
                new.objects.iter().map(|o| old.faces[range(o)] == new.faces[range(o)]).collect();
            let moving: usize =
                new.objects.iter().zip(&stayed).filter(|(_, &t)| !t).map(|(o, _)| o.face_count).sum();
            if 2 * moving > new.faces.len() || moving >= MAX_PUT_IN {
                return None;
            }
            let kept = carry.bsp.take().filter(|s| s.still.iter().zip(&stayed).all(|(&s, &t)| !s || t));
            self.bsp_source = if kept.is_some() { BspSource::StaticKept } else { BspSource::StaticBuilt };
            self.static_bsp = Some(kept.unwrap_or_else(|| {
                let faces = new.objects.iter().zip(&stayed).filter(|(_, &t)| t).flat_map(|(o, _)| range(o));
                let faces: Vec<u32> = faces.map(|f| f as u32).collect();
                CarriedBsp { bsp: WorldBsp::build_of(new, faces.into_iter()), still: stayed }
            }));
        }
        let s = self.static_bsp.as_ref()?;
        let moving = new.objects.iter().zip(&s.still).filter(|(_, &t)| !t).flat_map(|(o, _)| range(o));
        Some(s.bsp.with_faces(new, moving.map(|f| f as u32)))
    }

    /// Whether this renderer's BVH was refitted from the previous frame's (see [`Renderer::after`]).
    pub fn bvh_refitted(&self) -> bool {
        self.gscene.refitted
    }

    /// Sets the floor of the segmentations made from now on: open pieces below `min_piece_px`
    /// pixels of `largest` (the largest size that will be rendered; `None`: the size of the render
    /// that segments) are traced per pixel instead of cut further (see `SegmentParams::min_piece_area`;
    /// 0 turns the floor off).
    pub fn set_floor(&mut self, min_piece_px: f64, largest: Option<(u32, u32)>) {
        self.min_piece_px = if min_piece_px.is_finite() { min_piece_px.max(0.0) } else { 0.0 };
        self.largest = largest;
    }

    /// Bounds the pieces (and so the memory) of the segmentations made from now on (see
    /// `SegmentParams::max_pieces`).
    pub fn set_max_pieces(&mut self, max_pieces: usize) {
        self.max_pieces = max_pieces;
    }

    /// The effects being simulated.
    pub fn effects(&self) -> &Effects {
        &self.effects
    }

    /// The segmentation for `aspect`, if one was made.
    pub fn tree(&self, aspect: f64) -> Option<&RegionTree> {
        self.segmented.get(&aspect.to_bits()).map(|s| &s.tree)
    }

    /// Segments (with the floor for a `width` x `height` image unless a largest size was set),
    /// uploads and shades for `aspect` unless done already; returns the cache key.
    fn ensure_segmented(&mut self, aspect: f64, width: u32, height: u32) -> Result<u64, RenderError> {
        let key = aspect.to_bits();
        if !self.segmented.contains_key(&key) {
            if let Some(why) = too_large_to_segment(self.scene.faces.len(), self.max_pieces) {
                return Err(RenderError::TooLarge(why));
            }
            let start = super::Stopwatch::start();
            let (w, h) = self.largest.unwrap_or((width, height));
            let params = SegmentParams {
                max_pieces: self.max_pieces,
                ..SegmentParams::new(aspect, self.effects.level)
            }
            .with_floor(self.min_piece_px, w, h);
            let tree = match self.frame_bsp() {
                Some(bsp) => {
                    let (bsp_ms, _) = start.ms();
                    let mut tree = segment_with_bsp(self.scene, &bsp, &params);
                    crate::segment::free_aside(bsp);
                    tree.stats.bsp_ms = bsp_ms;
                    tree.stats.total_ms += bsp_ms;
                    tree
                }
                None => segment(self.scene, &params),
            };
            let (segment_ms, segment_cpu_ms) = start.ms();
            let regions = GpuRegions::upload(self.gpu, &tree)?;
            self.segmented.insert(
                key,
                Segmented {
                    tree,
                    regions,
                    shading: None,
                    segment_ms,
                    segment_cpu_ms,
                    min_piece_px: self.min_piece_px,
                    used: false,
                    occluders: None,
                    forms: None,
                    shadow: None,
                    samples: None,
                },
            );
        }
        Ok(key)
    }

    /// Renders a `width` x `height` image in `mode`, whole in memory (in tiles on the device when
    /// it is larger than one: see [`Renderer::render_tiles`]).
    pub fn render(
        &mut self,
        mode: Mode,
        width: u32,
        height: u32,
        options: &RenderOptions,
    ) -> Result<Output, RenderError> {
        let mut whole = Output::blank(width, height);
        let stats = self.render_tiles(mode, width, height, options, &mut |t| {
            whole.place(t);
            Ok(())
        })?;
        whole.stats = stats;
        Ok(whole)
    }

    /// Renders a `width` x `height` image in `mode` tile by tile (`options.tile`, or a size
    /// chosen from the device's limits), handing each finished tile to `sink` in row-major order,
    /// so that no more than a tile is held at a time. The segmentation, occluder lists and closed
    /// forms are made once for all tiles. An error from `sink` stops the render and is returned.
    pub fn render_tiles(
        &mut self,
        mode: Mode,
        width: u32,
        height: u32,
        options: &RenderOptions,
        sink: &mut dyn FnMut(TileImage) -> Result<(), RenderError>,
    ) -> Result<RenderStats, RenderError> {
        let start = Instant::now();
        super::check_image(width, height)?;
        let mut stats = RenderStats::new(mode, width, height, &self.effects, self.gpu.info().name.clone());
        let aspect = f64::from(width) / f64::from(height);
        // The coverage check counts the span pass's writes: it needs the segmented pass itself.
        if options.allow_fallback && !options.check_coverage && mode.is_segmented() {
            stats.fallback = self.fallback_reason(mode, width, height)?;
            if stats.fallback.is_some() {
                // A segmentation made for nothing is charged to the render that made it.
                if let Some(seg) = self.segmented.get_mut(&aspect.to_bits()) {
                    if !seg.used {
                        seg.used = true;
                        stats.segment_ms = seg.segment_ms;
                        stats.segment_cpu_ms = seg.segment_cpu_ms;
                    }
                }
            }
        }
        let key = if mode.is_segmented() && stats.fallback.is_none() {
            Some(self.ensure_segmented(aspect, width, height)?)
        } else {
            None
        };
        // Passes that compare a pixel with its neighbours render a pixel of halo around a tile.
        let halo = u32::from(key.is_some() && matches!(mode, Mode::ExactAa | Mode::Regions));
        let size = self.tile_size(width, height, options.tile);
        let rows = options.rows.map_or(0..height, |(a, b)| a..b);
        if rows.is_empty() || rows.end > height {
            let reason = format!("rows {}..{} are not rows of the image", rows.start, rows.end);
            return Err(RenderError::BadSize { width, height, reason });
        }
        let tiles = tile::grid_rows(width, rows, size);
        // Every tile fits if the largest does (the first's size, with a halo on every side):
        // checked before any work.
        let (tw, th) = (tiles[0].width + 2 * halo, tiles[0].height + 2 * halo);
        super::check_size(self.gpu, tw.min(width), th.min(height), mode.bytes_per_pixel())?;
        stats.tile = [tiles[0].width, tiles[0].height];
        stats.tiles = tiles.len();
        let mut total = Shaded::default();
        let previous = key.and_then(|k| self.carry.as_ref()?.previous(k, aspect));
        for (index, &core) in tiles.iter().enumerate() {
            let ctx = FrameContext {
                tile: core.grown(halo, width, height),
                core,
                rgba8: options.rgba8,
                ids: options.ids,
                sample_band: options.sample_band,
                ..FrameContext::new(self.gpu, &self.gscene, self.scene, &self.effects, (width, height))
            };
            let seg = key.and_then(|k| self.segmented.get_mut(&k));
            let shaded = match (mode, seg) {
                (Mode::Interp, Some(seg)) => {
                    seg.charge(&mut stats);
                    seg.render_interp(&ctx)?
                }
                (Mode::Exact | Mode::ExactAa, Some(seg)) => {
                    seg.charge(&mut stats);
                    let aa = (mode == Mode::ExactAa).then_some(options.aa.max(1));
                    seg.render_exact(&ctx, aa, options.exact_route, &mut stats, previous.as_ref())?
                }
                (Mode::Flat | Mode::Regions, Some(seg)) => {
                    seg.charge(&mut stats);
                    let shaded = seg.render_raster(&ctx, mode == Mode::Flat, options.check_coverage)?;
                    stats.representative_mismatches = seg.shading.as_ref().map(|s| s.mismatches);
                    shaded
                }
                // The ground truths, and every mode that traces instead of segmenting.
                _ => {
                    let samples =
                        if mode.ground_truth() == Mode::ReferenceAa { options.aa.max(1) } else { 1 };
                    if options.bins {
                        render_traced(&ctx, samples, &mut stats.bin_ms)?
                    } else {
                        render_reference(&ctx, samples)?
                    }
                }
            };
            let mut shaded = shaded;
            let image = TileImage::cut(&ctx, index, tiles.len(), &mut shaded);
            let handed = Instant::now();
            sink(image)?;
            stats.output_ms += handed.elapsed().as_secs_f64() * 1e3;
            total.add(shaded);
        }
        Ok(finish(total, stats, start))
    }

    /// The tiles a `width` x `height` render takes: `forced`, or a size chosen from the
    /// device's limits (see [`tile::default_size`]).
    pub fn tile_size(&self, width: u32, height: u32, forced: Option<(u32, u32)>) -> (u32, u32) {
        forced.unwrap_or_else(|| {
            let rows = self.gpu.info().max_compute_work_group_count[1];
            let pixels = tile::TILE_PIXELS.min(super::max_tile_pixels(self.gpu, 16));
            tile::default_size(width, height, pixels, rows)
        })
    }

    /// Why `mode` should trace every pixel instead of segmenting at this size, if it should:
    /// predicted from the face count before segmenting, else from the pieces made.
    fn fallback_reason(
        &mut self,
        mode: Mode,
        width: u32,
        height: u32,
    ) -> Result<Option<String>, RenderError> {
        let aspect = f64::from(width) / f64::from(height);
        let pixels = u64::from(width) * u64::from(height);
        let traced_as = || mode.ground_truth().name();
        if self.tree(aspect).is_none() {
            let faces = self.scene.faces.len();
            let why = trace_fallback(mode, PIECES_PER_FACE * faces, pixels, true).or_else(|| {
                (mode != Mode::Regions)
                    .then(|| too_large_to_segment(faces, self.max_pieces))
                    .flatten()
                    .map(|why| format!("{why}, so every pixel is traced as in {} mode", traced_as()))
            });
            if why.is_some() {
                return Ok(why);
            }
        }
        self.ensure_segmented(aspect, width, height)?;
        let tree = self.tree(aspect).expect("segmented just above");
        if let Some(why) = trace_fallback(mode, tree.pieces.len(), pixels, false) {
            return Ok(Some(why));
        }
        // A segmentation cut short by its piece limit is not the scene's at this level: trace.
        Ok(tree.stats.truncated.as_ref().filter(|_| mode != Mode::Regions).map(|why| {
            format!("the segmentation {why}, so every pixel is traced as in {} mode", traced_as())
        }))
    }
}

impl Segmented {
    /// Copies the segmentation's figures into `stats`, and charges its time to the first render
    /// that uses it.
    fn charge(&mut self, stats: &mut RenderStats) {
        stats.regions = self.tree.regions.len();
        stats.leaves = self.tree.leaves.len();
        stats.pieces = self.tree.pieces.len();
        stats.traced_leaves = self.tree.stats.traced_leaves;
        stats.min_piece_px = self.min_piece_px;
        let first_use = !self.used;
        self.used = true;
        if first_use {
            stats.segment_ms = self.segment_ms;
            stats.segment_cpu_ms = self.segment_cpu_ms;
        }
    }

    /// `exact` (`aa: None`) or `exact-aa`: builds the occluder lists (copying what did not change
    /// from `previous`), and the closed forms where that route is taken, on first need (charged,
    /// like the segmentation, to that render).
    fn render_exact(
        &mut self,
        ctx: &FrameContext<'_>,
        aa: Option<u32>,
        route: ExactRoute,
        stats: &mut RenderStats,
        previous: Option<&CarriedLists<'_>>,
    ) -> Result<Shaded, RenderError> {
        let FrameContext { gpu, gscene, scene, effects, .. } = *ctx;
        let aspect = ctx.aspect();
        // The listed pieces cut into shadow pieces where the closed form may be taken.
        let pieces = self.regions.tables.pieces.len();
        let may_close = may_take_closed_form(route, scene, pieces, ctx.pixels());
        if self.occluders.is_none() {
            // The closed form reads no cell of a piece it cuts (its shadow pieces have masks), so
            // those of the pieces whose lights the cuts decide are made only where a pass reads them.
            let cells = if may_close && aa.is_none() { Cells::Decided } else { Cells::Every };
            let o = GpuOccluders::build(gscene, scene, &self.tree, aspect, effects, previous, cells);
            (stats.occluders_ms, stats.occluders_cpu_ms) = (o.ms, o.cpu_ms);
            self.occluders = Some(o);
        }
        let occluders = self.occluders.as_mut().expect("built just above");
        if may_close && occluders.listed(None).next().is_some() && self.shadow.is_none() {
            let s = GpuShadowPieces::build(
                gpu,
                scene,
                &self.tree,
                &self.regions.tables,
                (&occluders.lists, &occluders.masks),
                effects,
                (ctx.width, ctx.height),
            )?;
            stats.occluders_ms += s.ms;
            stats.occluders_cpu_ms += s.cpu_ms;
            self.shadow = Some(s);
        }
        let shadow = self.shadow.as_ref().filter(|_| may_close);
        stats.shadow_pieces = shadow.map_or(0, |s| s.pieces.len());
        let cut = shadow.map(|s| s.pieces.cut.as_slice());
        // The pieces left listed test their cells' lists.
        let left: Vec<usize> = occluders.listed(cut).collect();
        let mut add = |(ms, cpu_ms): (f64, f64)| {
            stats.occluders_ms += ms;
            stats.occluders_cpu_ms += cpu_ms;
        };
        add(occluders.complete(gscene, scene, &self.tree, aspect, effects, &left));
        let (mut listed, mut listed_area) = (0, 0.0);
        for p in occluders.listed(cut) {
            listed += 1;
            listed_area += self.tree.pieces[p].area;
        }
        // NDC areas: the screen's is 4.
        let share = listed_area / 4.0;
        let closed = takes_closed_form(route, scene, pieces, share, ctx.pixels());
        if !closed || aa.is_some() {
            // The per-pixel pass and exact-aa's edge pass read every piece's cells.
            let rest = occluders.whole_pieces();
            add(occluders.complete(gscene, scene, &self.tree, aspect, effects, &rest));
        }
        occluders.upload(gpu)?;
        stats.listed_pieces = listed;
        if closed && self.forms.is_none() {
            let f = GpuForms::build(gpu, scene, &self.tree, ctx.aspect(), effects)?;
            stats.occluders_ms += f.ms;
            stats.occluders_cpu_ms += f.cpu_ms;
            self.forms = Some(f);
        }
        let forms = if closed { self.forms.as_ref() } else { None };
        let occluders = self.occluders.as_ref().expect("built just above");
        stats.occluders = Some(occluders.lists.stats);
        let shadow = if closed { self.shadow.as_ref() } else { None };
        render_exact(ctx, &self.regions, occluders, forms, shadow, aa)
    }

    /// `interp`: shades the sample points on first need (their rays and time go to that render,
    /// like the segmentation's), then interpolates them over the frame's tile.
    fn render_interp(&mut self, ctx: &FrameContext<'_>) -> Result<Shaded, RenderError> {
        let mut first = None;
        if self.samples.is_none() {
            let s = ShadedSamples::shade(ctx, &self.tree, &self.regions)?;
            first = Some((s.rays, PassTiming { name: "shade_samples".into(), ms: s.ms }));
            self.samples = Some(s);
        }
        let mut out = render_interp(ctx, &self.regions, self.samples.as_ref().expect("shaded just above"))?;
        if let Some((rays, pass)) = first {
            out.rays += rays;
            out.passes.insert(0, pass);
        }
        Ok(out)
    }

    /// `flat` (one colour per leaf; the traced leaves' pixels traced) or `regions` (false colours):
    /// the span pass of leaf ids, after the representative rays traced once per segmentation
    /// (their time and rays go to the render that traced them).
    fn render_raster(
        &mut self,
        ctx: &FrameContext<'_>,
        flat: bool,
        check_coverage: bool,
    ) -> Result<Shaded, RenderError> {
        let FrameContext { gpu, gscene, scene, effects, width, height, tile, .. } = *ctx;
        let mut out = Shaded::default();
        if self.shading.is_none() {
            let s = shade_leaves(gpu, gscene, scene, &self.regions, ctx.aspect(), effects)?;
            out.rays = s.rays;
            out.passes.push(PassTiming { name: "shade_leaves".into(), ms: s.ms });
            self.shading = Some(s);
        }
        let leaf_shading = self.shading.as_ref().expect("shaded just above");
        let shading = flat.then_some(leaf_shading);
        let options = RasterOptions { check_coverage, tile: Some(tile) };
        let r = raster_regions(gpu, &self.regions, shading, width, height, options)?;
        out.passes.push(PassTiming { name: SPAN_PASS.into(), ms: r.ms });
        if !flat {
            out.pixels.rgba8 = region_map(&self.tree, &self.regions, &r.ids, tile.width, tile.height);
            (out.pixels.ids, out.pixels.coverage) = (r.ids, r.coverage);
            return Ok(out);
        }
        // The linear colours only where they are wanted: 16 bytes a pixel resolved on the CPU.
        if !ctx.rgba8 {
            out.pixels.colors = r.ids.iter().map(|&l| leaf_shading.colors[l as usize]).collect();
        }
        out.pixels.rgba8 = r.rgba8;
        // The traced leaves' pixels get the per-pixel trace instead of a flat colour.
        if let Some(t) = trace_leaves(ctx, &self.regions)? {
            let mut n = 0u64;
            for (i, &slot) in r.ids.iter().enumerate() {
                if is_traced_slot(&self.regions.tables, slot) {
                    if let Some(c) = out.pixels.colors.get_mut(i) {
                        *c = t.colors[i];
                    }
                    out.pixels.rgba8[4 * i..4 * i + 4].copy_from_slice(&srgb8_pixel(t.colors[i]));
                    n += 1;
                }
            }
            out.traced = RayCounts { primary: n, ..t.rays };
            out.rays += out.traced;
            out.passes.push(PassTiming { name: TRACED_PASS.into(), ms: t.ms });
        }
        (out.pixels.ids, out.pixels.coverage) = (r.ids, r.coverage);
        Ok(out)
    }
}

/// False colours per leaf region, darkened where the right or lower neighbour is another leaf.
fn region_map(tree: &RegionTree, regions: &GpuRegions, ids: &[u32], w: u32, h: u32) -> Vec<u8> {
    use crate::segment::export::{false_colour_map, region_colour};
    false_colour_map(ids, w, h, |slot: u32| {
        region_colour(tree, regions.tables.leaves[slot as usize].region as usize)
    })
}
