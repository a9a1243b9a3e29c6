//! The render passes of every mode, on top of the `gpu` module's safe API, and what they output.

mod carry;
pub mod exact;
mod fallback;
pub mod image;
pub mod interp;
pub mod layout;
pub mod mode;
mod options;
pub mod pixels;
pub mod reference;
pub mod renderer;
pub mod segmented;
pub mod spans;
mod stats;
pub mod stream;
pub mod tile;
pub mod tiled;
pub mod visible;
pub mod walk;

use crate::bvh::Bvh;
use crate::gpu::{Binding, Buffer, Gpu, GpuError, PassTiming, Spec, SpecValue};
use crate::scene::{Effects, Scene};
use layout::SceneTables;
pub use pixels::Pixels;
use std::path::PathBuf;
use tile::Tile;

/// Wall-clock and process CPU time since a start: CPU work on all cores (the segmentation runs on
/// one, the occluder lists on all), which the wall clock alone does not show.
#[derive(Clone, Copy, Debug)]
pub struct Stopwatch {
    wall: std::time::Instant,
    cpu: Option<cpu_time::ProcessTime>,
}

impl Stopwatch {
    /// Starts both clocks.
    pub fn start() -> Stopwatch {
        Stopwatch { wall: std::time::Instant::now(), cpu: cpu_time::ProcessTime::try_now().ok() }
    }

    /// Milliseconds since the start: `(wall, cpu)`; the CPU time is that of every thread of the
    /// process (0 where the system cannot tell).
    pub fn ms(&self) -> (f64, f64) {
        let cpu = self.cpu.and_then(|c| c.try_elapsed().ok()).map_or(0.0, |d| d.as_secs_f64() * 1e3);
        (self.wall.elapsed().as_secs_f64() * 1e3, cpu)
    }
}

/// The scene tables uploaded once and bound at bindings 1..=6 of every tracing shader.
pub struct GpuScene {
    /// Faces.
    pub faces: Buffer,
    /// Vertices.
    pub vertices: Buffer,
    /// Materials.
    pub materials: Buffer,
    /// Lights.
    pub lights: Buffer,
    /// BVH nodes.
    pub nodes: Buffer,
    /// Face ids in BVH leaf order.
    pub face_order: Buffer,
    /// Depth of the BVH (the GPU traversal stack must hold it).
    pub bvh_depth: u32,
    /// The BVH itself, for CPU queries on the same boxes (occluder lists).
    pub bvh: Bvh,
    /// [`Bvh::cost`] of the BVH when it was last built rather than refitted.
    pub built_cost: f64,
    /// Whether the BVH was refitted from the previous frame's ([`GpuScene::upload_after`]).
    pub refitted: bool,
}

/// How much dearer than when it was built (see [`Bvh::cost`]) a refitted BVH may grow before
/// an animation's frame builds a new one.
pub const REFIT_LIMIT: f64 = 1.25;

/// Deepest BVH the GPU traversal stack (`STACK_SIZE` in trace.glsl) can walk without loss.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::MAX_BVH_DEPTH;

impl GpuScene {
    /// Builds the BVH and uploads every table.
    pub fn upload(gpu: &Gpu, scene: &Scene) -> Result<Self, RenderError> {
        let bvh = Bvh::build(scene, layout::gpu_origin(scene));
        let cost = bvh.cost();
        Self::upload_with(gpu, scene, bvh, cost)
    }

    /// Uploads every table of `scene`, a later frame of `previous`'s animation, refitting
    /// `previous`'s BVH to the faces that moved instead of building one, unless that made it
    /// [`REFIT_LIMIT`] times dearer than the BVH built last (or the faces changed).
    pub fn upload_after(gpu: &Gpu, scene: &Scene, previous: &GpuScene) -> Result<Self, RenderError> {
        match previous.bvh.refit(scene, layout::gpu_origin(scene)) {
            Some(bvh) if bvh.cost() <= REFIT_LIMIT * previous.built_cost => {
                let mut g = Self::upload_with(gpu, scene, bvh, previous.built_cost)?;
                g.refitted = true;
                Ok(g)
            }
            _ => Self::upload(gpu, scene),
        }
    }

    fn upload_with(gpu: &Gpu, scene: &Scene, bvh: Bvh, built_cost: f64) -> Result<Self, RenderError> {
        if bvh.depth > MAX_BVH_DEPTH {
            return Err(RenderError::BvhTooDeep(bvh.depth));
        }
        let t = SceneTables::new(scene, &bvh);
        Ok(Self {
            faces: gpu.upload_texels("faces", bytemuck::cast_slice(&t.faces))?,
            vertices: gpu.upload_texels("vertices", bytemuck::cast_slice(&t.vertices))?,
            materials: gpu.upload_texels("materials", bytemuck::cast_slice(&t.materials))?,
            lights: gpu.upload_texels("lights", bytemuck::cast_slice(&t.lights))?,
            nodes: gpu.upload_texels("bvh nodes", bytemuck::cast_slice(&t.nodes))?,
            face_order: gpu.upload("face order", &t.face_order)?,
            bvh_depth: bvh.depth,
            bvh,
            built_cost,
            refitted: false,
        })
    }

    /// The buffers of a tracing pass by block name: `frame` and the six scene tables of
    /// scene.glsl, then the pass's own buffers.
    pub fn bind<'a>(&'a self, frame: &'a Buffer, rest: &[Binding<'a>]) -> Vec<Binding<'a>> {
        let scene = [
            ("FrameBlock", frame),
            ("Faces", &self.faces),
            ("Vertices", &self.vertices),
            ("Materials", &self.materials),
            ("Lights", &self.lights),
            ("BvhNodes", &self.nodes),
            ("FaceOrder", &self.face_order),
        ];
        scene.into_iter().chain(rest.iter().copied()).collect()
    }
}

/// One frame to render, as every mode's passes take it: the device, the scene and its tables on
/// it, the effects simulated, the image size and the tile of it that the passes render.
#[derive(Clone, Copy)]
pub struct FrameContext<'a> {
    /// The device.
    pub gpu: &'a Gpu,
    /// The scene's tables on the device.
    pub gscene: &'a GpuScene,
    /// The scene.
    pub scene: &'a Scene,
    /// The effects simulated, down to `effects.level`.
    pub effects: &'a Effects,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels the passes render (and their per-pixel buffers hold).
    pub tile: Tile,
    /// The pixels of `tile` that the render outputs: all of them, or all but a pixel of halo
    /// that passes comparing neighbours need (`exact-aa` supersamples only these).
    pub core: Tile,
    /// Only 8-bit sRGB colours are wanted (see [`RenderOptions::rgba8`]): the passes that store
    /// final colours pack them, and [`Shaded::rgba8`] holds them instead of `colors`.
    ///
    /// [`RenderOptions::rgba8`]: renderer::RenderOptions::rgba8
    pub rgba8: bool,
    /// Each pixel's id is wanted (see [`RenderOptions::ids`]); off, `exact` writes none.
    ///
    /// [`RenderOptions::ids`]: renderer::RenderOptions::ids
    pub ids: bool,
    /// At most this many samples per pixel in one dispatch of the `-aa` passes (see
    /// [`RenderOptions::sample_band`]); `None`: the renderer's choice.
    ///
    /// [`RenderOptions::sample_band`]: renderer::RenderOptions::sample_band
    pub sample_band: Option<u32>,
}

impl<'a> FrameContext<'a> {
    /// The whole of a `width` x `height` image.
    pub fn new(
        gpu: &'a Gpu,
        gscene: &'a GpuScene,
        scene: &'a Scene,
        effects: &'a Effects,
        (width, height): (u32, u32),
    ) -> Self {
        let tile = Tile::whole(width, height);
        Self {
            gpu,
            gscene,
            scene,
            effects,
            width,
            height,
            tile,
            core: tile,
            rgba8: false,
            ids: true,
            sample_band: None,
        }
    }

    /// The samples per pixel a dispatch takes where a pass allows `per_band`: fewer where
    /// [`Self::sample_band`] asks for fewer.
    pub fn band_of(&self, per_band: u32) -> u32 {
        self.sample_band.map_or(per_band, |b| b.clamp(1, per_band))
    }

    /// Pixels of the whole image (not the tile's: see `tile.pixels()`).
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// Width over height.
    pub fn aspect(&self) -> f64 {
        f64::from(self.width) / f64::from(self.height)
    }

    /// The frame block of the tracing shaders (camera, size, level), uploaded.
    pub fn upload_frame(&self) -> Result<Buffer, RenderError> {
        let view = self.view();
        let frame = layout::GpuFrame::new(self.scene, &view, self.width, self.height, self.effects.level)
            .with_tile(&self.tile);
        Ok(self.gpu.upload("frame", &[frame])?)
    }

    /// The frame's view of its scene.
    pub fn view(&self) -> crate::scene::View {
        self.scene.camera.view(self.aspect())
    }

    /// The tracing shaders' specialisation constants for this scene and these effects.
    pub fn spec_constants(&self) -> Vec<Spec> {
        spec_constants(self.scene, self.effects)
    }
}

/// What a mode's passes make of one frame: one type for every mode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shaded {
    /// The frame's (or tile's) pixels.
    pub pixels: Pixels,
    /// Rays traced, the traced leaves' included.
    pub rays: RayCounts,
    /// Rays of the traced leaves' pixels (primary: their pixels), part of `rays`.
    pub traced: RayCounts,
    /// GPU time per pass.
    pub passes: Vec<PassTiming>,
    /// The dispatches a pixel's samples were traced in (the ground truths, `exact-aa`'s edge
    /// pass); 0 where a mode takes no samples.
    pub sample_bands: usize,
}

/// Ray counts of a render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    /// Primary rays (one per pixel or per representative sample).
    pub primary: u64,
    /// Reflected rays.
    pub reflection: u64,
    /// Shadow rays.
    pub shadow: u64,
    /// Refracted rays (glass).
    pub refraction: u64,
    /// Pixels whose ray tree met glass (counted where per-pixel tracers trace: the reference and
    /// traced leaves).
    pub glass_pixels: u64,
}

impl RayCounts {
    /// Rays of every kind together (`glass_pixels` counts pixels, not rays).
    pub fn total(&self) -> u64 {
        self.primary + self.reflection + self.shadow + self.refraction
    }
}

impl std::ops::AddAssign for RayCounts {
    fn add_assign(&mut self, other: RayCounts) {
        self.primary += other.primary;
        self.reflection += other.reflection;
        self.shadow += other.shadow;
        self.refraction += other.refraction;
        self.glass_pixels += other.glass_pixels;
    }
}

impl std::iter::Sum for RayCounts {
    fn sum<I: Iterator<Item = RayCounts>>(iter: I) -> RayCounts {
        iter.fold(RayCounts::default(), |mut a, b| {
            a += b;
            a
        })
    }
}

/// Why a render could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The GPU layer failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The scene's BVH is deeper than the GPU traversal stack.
    #[error("the scene's BVH is {0} levels deep; the GPU traversal supports at most {MAX_BVH_DEPTH}")]
    BvhTooDeep(u32),
    /// The image size is zero or needs more memory than the device allows.
    #[error("image size {width}x{height}: {reason}")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// What is wrong with it.
        reason: String,
    },
    /// The scene would need a segmentation larger than its limit.
    #[error("{0}")]
    TooLarge(String),
    /// An output file could not be written.
    #[error("cannot write {path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Checks that a `width` x `height` image is one that beamseg renders (in tiles if need be):
/// at least 1 and at most [`tile::MAX_SIDE`] pixels a side.
pub fn check_image(width: u32, height: u32) -> Result<(), RenderError> {
    let bad = |reason: String| RenderError::BadSize { width, height, reason };
    if width == 0 || height == 0 {
        return Err(bad("width and height must be at least 1".into()));
    }
    if width > tile::MAX_SIDE || height > tile::MAX_SIDE {
        return Err(bad(format!("beamseg renders at most {0}x{0} pixels", tile::MAX_SIDE)));
    }
    Ok(())
}

/// Checks that a `width` x `height` tile (or untiled image) with `bytes_per_pixel` bytes in its
/// largest per-pixel buffer fits the device, before anything is allocated.
pub fn check_size(gpu: &Gpu, width: u32, height: u32, bytes_per_pixel: u64) -> Result<(), RenderError> {
    let bad = |reason: String| RenderError::BadSize { width, height, reason };
    if width == 0 || height == 0 {
        return Err(bad("width and height must be at least 1".into()));
    }
    let limit = u64::from(gpu.info().max_storage_buffer_range).min(gpu.info().max_memory_allocation_size);
    let need = u64::from(width) * u64::from(height) * bytes_per_pixel;
    if need > limit {
        return Err(bad(format!(
            "needs a {} MiB buffer, more than the device's {} MiB limit per buffer (use smaller --tile)",
            need >> 20,
            limit >> 20
        )));
    }
    let groups = gpu.info().max_compute_work_group_count;
    // Per-pixel passes dispatch rows of 64 x 1 (exact) or tiles of 8 x 8: one workgroup row per
    // pixel row is the most any pass needs.
    if width.div_ceil(8) > groups[0] || height > groups[1] {
        return Err(bad(format!(
            "exceeds the device's dispatch limit of {groups:?} workgroups (at most {} columns of 8 and {} rows)",
            groups[0], groups[1]
        )));
    }
    Ok(())
}

/// Most pixels of one tile on `gpu` for a mode whose largest per-pixel buffer has
/// `bytes_per_pixel` bytes: the device's limit per buffer, and the dispatch limits' rows.
pub fn max_tile_pixels(gpu: &Gpu, bytes_per_pixel: u64) -> u64 {
    let limit = u64::from(gpu.info().max_storage_buffer_range).min(gpu.info().max_memory_allocation_size);
    limit / bytes_per_pixel.max(1)
}

/// Specialisation constant of the light count in the tracing shaders (scene.glsl).
pub const SPEC_LIGHT_COUNT: &str = "LIGHT_COUNT";

/// The specialisation constant of the colour passes that stores packed 8-bit sRGB instead of
/// linear colours (`shaders/include/store.glsl`).
pub const SPEC_STORE_RGBA8: &str = "STORE_RGBA8";

/// The specialisation constant of `exact`'s span passes that has them store each pixel's leaf
/// slot (`shaders/include/store.glsl`): off where no one reads the ids.
pub const SPEC_WRITE_IDS: &str = "WRITE_IDS";

/// The effects, and the scene's light count, as specialisation constants of the tracing shaders.
/// A constant light count lets the compiler unroll the light loop, and on llvmpipe the loads of
/// light data then use constant offsets (one load, not one per lane).
pub fn spec_constants(scene: &Scene, effects: &Effects) -> Vec<Spec> {
    let mut spec: Vec<Spec> =
        effects.spec_constants().iter().map(|&(name, on)| (name, SpecValue::Bool(on))).collect();
    spec.push((SPEC_LIGHT_COUNT, SpecValue::U32(scene.lights.len() as u32)));
    spec
}
