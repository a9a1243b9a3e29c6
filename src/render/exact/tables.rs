//! The tables `exact` uploads once per segmentation: the occluder lists, the closed forms and the
//! shadow pieces, each with the time it took to build.

use crate::closed_form;
use crate::gpu::{Binding, Buffer, Gpu};
use crate::occluders::{self, OccluderLists};
use crate::render::layout::gpu_origin;
use crate::render::{GpuScene, RenderError, Stopwatch};
use crate::scene::{Effects, Scene};
use crate::segment::tables::GpuTables;
use crate::segment::RegionTree;
use crate::shadow::{self, ShadowPieces};

/// Pixel columns per job of `shade_spans_listed.comp`: llvmpipe stops an invocation's loops after 65,535
/// iterations in all, and with shadow lists a job loops over the lists of its levels and lights,
/// their edges and its pixels (up to 6 x 4 lists of 32 faces), so 16 columns then; 64 without.
pub fn cf_chunk(shadow_lists: bool) -> u32 {
    if shadow_lists {
        16
    } else {
        64
    }
}

/// The occluder lists of one segmentation, uploaded.
pub struct GpuOccluders {
    /// The lists (kept for their statistics).
    pub lists: OccluderLists,
    /// Milliseconds spent building them.
    pub ms: f64,
    /// CPU milliseconds spent building them, on all cores.
    pub cpu_ms: f64,
    /// Per piece, its light mask where its lights are the same for all its pixels
    /// ([`OccluderLists::light_mask`]); `None` for the listed pieces, whose pixels test lists.
    pub masks: Vec<Option<u32>>,
    /// The four tables as last uploaded ([`Self::bindings`]); `None` before [`Self::upload`] and
    /// after [`Self::complete`] changed them.
    uploaded: Option<[Buffer; 4]>,
}

impl GpuOccluders {
    /// The four tables, by the block names of every shader that tests shadows from them
    /// (`shade_exact`, `shade_spans`, `aa_boundary`).
    pub(super) fn bindings(&self) -> [Binding<'_>; 4] {
        let [pieces, pairs, test_at, tests] =
            self.uploaded.as_ref().expect("uploaded before a pass binds them");
        [
            ("OccluderPieces", pieces),
            ("OccluderPairs", pairs),
            ("OccluderTestAt", test_at),
            ("OccluderTests", tests),
        ]
    }

    /// The pieces that test lists per pixel (no light mask), unless `cut` into shadow pieces.
    pub fn listed<'a>(&'a self, cut: Option<&'a [bool]>) -> impl Iterator<Item = usize> + 'a {
        let cut = move |p: usize| cut.is_some_and(|c| c[p]);
        (0..self.masks.len()).filter(move |&p| self.masks[p].is_none() && !cut(p))
    }

    /// Builds the lists of every piece of `tree` (for images of the given aspect), copying those
    /// of `previous` that did not change (see [`occluders::CarriedLists`]), with the cells `cells`
    /// says; [`Self::upload`] uploads them.
    pub fn build(
        gscene: &GpuScene,
        scene: &Scene,
        tree: &RegionTree,
        aspect: f64,
        effects: &Effects,
        previous: Option<&occluders::CarriedLists<'_>>,
        cells: occluders::Cells,
    ) -> Self {
        let start = Stopwatch::start();
        let view = scene.camera.view(aspect);
        let origin = gpu_origin(scene);
        let lists =
            occluders::build_reusing(scene, tree, &view, &gscene.bvh, origin, effects, previous, cells);
        let masks = lists.light_masks(&occluders::shadow_casters(scene, effects));
        let (ms, cpu_ms) = start.ms();
        Self { lists, ms, cpu_ms, masks, uploaded: None }
    }

    /// Gives those of `pieces` whose lists are their whole piece's their cells
    /// ([`occluders::complete`]) and their masks from them; returns the milliseconds it took
    /// (wall and CPU), also added to the build's.
    #[allow(clippy::too_many_arguments)]
    pub fn complete(
        &mut self,
        gscene: &GpuScene,
        scene: &Scene,
        tree: &RegionTree,
        aspect: f64,
        effects: &Effects,
        pieces: &[usize],
    ) -> (f64, f64) {
        if !pieces.iter().any(|&p| self.lists.whole[p]) {
            return (0.0, 0.0);
        }
        let start = Stopwatch::start();
        let view = scene.camera.view(aspect);
        let origin = gpu_origin(scene);
        let pieces =
            occluders::complete(scene, tree, &view, &gscene.bvh, origin, effects, &mut self.lists, pieces);
        let casts = occluders::shadow_casters(scene, effects);
        for p in pieces {
            self.masks[p] = self.lists.light_mask(p, &casts);
        }
        self.uploaded = None;
        let (ms, cpu_ms) = start.ms();
        self.ms += ms;
        self.cpu_ms += cpu_ms;
        (ms, cpu_ms)
    }

    /// The pieces whose lists are their whole piece's (read by no pass).
    pub fn whole_pieces(&self) -> Vec<usize> {
        (0..self.lists.whole.len()).filter(|&p| self.lists.whole[p]).collect()
    }

    /// Uploads the tables, unless they are up already.
    pub fn upload(&mut self, gpu: &Gpu) -> Result<(), RenderError> {
        if self.uploaded.is_none() {
            let l = &self.lists;
            self.uploaded = Some([
                gpu.upload("occluder pieces", &l.pieces)?,
                gpu.upload("occluder pairs", &l.pairs)?,
                gpu.upload("occluder test offsets", &l.test_at)?,
                gpu.upload("occluder tests", &l.tests)?,
            ]);
        }
        Ok(())
    }
}

/// The closed-form constants of one segmentation (`closed_form`), uploaded: built only for a
/// render that takes the closed-form route.
pub struct GpuForms {
    /// The constants (kept for the fallback list).
    pub forms: closed_form::Forms,
    /// Milliseconds spent building them.
    pub ms: f64,
    /// CPU milliseconds spent building them, on all cores.
    pub cpu_ms: f64,
    pub(super) leaves: Buffer,
    pub(super) data: Buffer,
}

impl GpuForms {
    /// Builds the constants of every leaf of `tree` (for images of the given aspect) and uploads them.
    pub fn build(
        gpu: &Gpu,
        scene: &Scene,
        tree: &RegionTree,
        aspect: f64,
        effects: &Effects,
    ) -> Result<Self, RenderError> {
        let start = Stopwatch::start();
        let forms = closed_form::build(scene, tree, &scene.camera.view(aspect), gpu_origin(scene), effects);
        let (leaves, data) = (gpu.upload("leaf forms", &forms.leaves)?, gpu.upload("forms", &forms.forms)?);
        let (ms, cpu_ms) = start.ms();
        Ok(Self { leaves, data, ms, cpu_ms, forms })
    }
}

/// The shadow pieces of one segmentation (`shadow`), uploaded: the span tables (lines, pieces,
/// constraints) with the shadow cuts and pieces appended, which the lean span pass reads instead
/// of the segmentation's own. Built only for a render that may take the closed-form route.
pub struct GpuShadowPieces {
    /// The shadow pieces (kept for their masks, statistics and the plan's jobs).
    pub pieces: ShadowPieces,
    /// Milliseconds spent building them.
    pub ms: f64,
    /// CPU milliseconds spent building them, on all cores.
    pub cpu_ms: f64,
    pub(super) lines: Buffer,
    pub(super) table: Buffer,
    pub(super) constraints: Buffer,
}

impl GpuShadowPieces {
    /// Cuts the listed pieces of `tree` (those `occluders` gives no light mask) for images of
    /// `width` x `height`, and uploads the extended tables.
    pub fn build(
        gpu: &Gpu,
        scene: &Scene,
        tree: &RegionTree,
        tables: &GpuTables,
        (lists, masks): (&OccluderLists, &[Option<u32>]),
        effects: &Effects,
        (width, height): (u32, u32),
    ) -> Result<Self, RenderError> {
        let start = Stopwatch::start();
        let view = scene.camera.view(f64::from(width) / f64::from(height));
        let casts = occluders::shadow_casters(scene, effects);
        let inputs = shadow::Inputs {
            scene,
            tree,
            tables,
            view: &view,
            lists,
            casts: &casts,
            pixels: f64::from(width) * f64::from(height),
        };
        let pieces = shadow::build(&inputs, masks);
        let (ms, cpu_ms) = start.ms();
        Ok(Self {
            lines: gpu.upload("shadow cut lines", &pieces.lines)?,
            table: gpu.upload("shadow pieces", &pieces.pieces)?,
            constraints: gpu.upload("shadow constraints", &pieces.constraints)?,
            pieces,
            ms,
            cpu_ms,
        })
    }
}
