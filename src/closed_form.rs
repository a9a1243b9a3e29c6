//! Per-leaf constants of `exact`'s closed-form shading (`shaders/shade_spans.comp`).
//!
//! Inside a leaf the path is known, so everything a pixel's shading needs except its direction is
//! a constant of the leaf. In the path's *unfolded* space (every level's faces mapped by the
//! product of the mirror reflections before it, `segment::Unfold`) the ray of every level is the
//! primary ray's straight continuation, and reflections keep lengths and angles. With the GPU's
//! origin at the eye, the hit on the `k`-th face of the path is `P'_k = d * t_k`, `t_k = w'_k /
//! (n'_k · d)`, for the pixel's unit primary direction `d` and the face's unfolded plane `(n'_k,
//! w'_k)`. Lambert needs `L'_kj - P'_k` for each light's unfolded position `L'_kj`; Schlick's
//! cosine is `-n'_k · d`; the shadow test needs the world point, `A_k P'_k` with `A_k` the inverse
//! unfolding. So a pixel costs a dot product and a division per level, and a few multiply-adds
//! per light, all from constants that a span job loads once ([`Forms::forms`]).
//!
//! **Where it is not used** ([`Forms::fallback`], shaded per pixel with the per-level arithmetic
//! of the reference by the walk pass instead):
//! - paths of more than [`MAX_LEVELS`] faces (the shader keeps a leaf's constants in registers);
//! - grazing levels: `|n'_k · d| < MIN_COS` at a vertex or the centroid of one of its pieces, where
//!   `t_k` loses the digits that the occluder lists' margins assume;
//! - unfolded distances over `MAX_UNFOLDED` scene extents (a long corridor of mirrors), where
//!   the `f32` rounding of `P'_k` grows with the distance, not with the last bounce.
//!
//! Scenes with more than [`MAX_LIGHTS`] lights, or with small pieces ([`suits`], [`suits_lean`]),
//! do not use this pass at all (`render::exact`).
//! Traced leaves are left to the tracer, whose pass shades their pixels.

use crate::path::BACKGROUND;
use crate::scene::{Effects, Scene, View};
use crate::segment::{RegionTree, Unfold};
use glam::{DVec2, DVec3, Vec3};

/// Most faces on a path shaded in closed form (`CF_MAX_LEVELS` in the shaders).
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::MAX_LEVELS;

/// Most lights the closed-form pass takes (`CF_MAX_LIGHTS` in the shaders).
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::MAX_LIGHTS;

/// Least `|cos|` of the incidence on any face of the path for the closed form.
pub const MIN_COS: f64 = 1e-3;

/// Largest unfolded distance, in scene extents, for the closed form.
pub const MAX_UNFOLDED: f64 = 100.0;

/// Fewest pixels per leaf piece, on average, for the closed-form route whatever the share of
/// listed pieces (see [`suits`]).
pub const MIN_PIXELS_PER_PIECE: f64 = 2048.0;

/// Fewest pixels per leaf piece, on average, for the closed-form route where few pixels are in
/// listed pieces, and for cutting shadow pieces at all (see [`suits_lean`]).
pub const MIN_PIXELS_PER_LEAN_PIECE: f64 = 256.0;

/// Whether `exact` in `auto` takes the closed-form pass for a segmentation of `pieces` leaf pieces
/// at `pixels` pixels however many of them are listed: pieces of at least
/// [`MIN_PIXELS_PER_PIECE`] pixels on average (the light count, at most [`MAX_LIGHTS`], is checked
/// by `render::exact::takes_closed_form` for every route). A listed piece's job costs its span
/// search and the loads of its leaf's constants and lists whatever its length, and every pixel
/// pays for all the levels the listed pass unrolls, so small listed pieces favour the per-pixel
/// pass. Measured in one run at 1024² (ms, per-pixel route → closed form, before the lean pass):
/// concave-mirror 160 → 73, corner-reflector 187 → 91, diffuse-only 154 → 84 (44 pieces and
/// fewer than 1,000), but boxes-40 (955 pieces, two shadow lights) 321 → 381, and the
/// 10k-triangle sphere (26,743 pieces) 1,000 → 1,842.
pub fn suits(pieces: usize, pixels: u64) -> bool {
    pixels as f64 >= MIN_PIXELS_PER_PIECE * pieces.max(1) as f64
}

/// Whether pieces are large enough on average for the lean span pass to pay (one job per piece
/// and row): at least [`MIN_PIXELS_PER_LEAN_PIECE`] pixels. Measured at 1024² (`beamseg bench
/// --exact-route`): boxes-40 (1,100 pixels a piece) 25 ms per pixel → 10 ms in closed form with
/// shadow pieces; the 10k-triangle sphere (44 pixels a piece) 55 → 67 ms.
pub fn suits_lean(pieces: usize, pixels: u64) -> bool {
    pixels as f64 >= MIN_PIXELS_PER_LEAN_PIECE * pieces.max(1) as f64
}

/// `vec4`s per level in [`Forms::forms`] for `lights` lights.
pub fn stride(lights: usize) -> usize {
    6 + 2 * lights
}

/// `LeafForm` flag: the path ends in the background after its last hit.
/// The value is in [`crate::glsl_constants`], which also writes the shaders' copy.
pub use crate::glsl_constants::ENDS_IN_BACKGROUND;
/// `LeafForm` flag: not shaded by the closed-form pass (fallback or traced leaf).
pub const SKIP: u32 = 2;

/// Per-level flag bits in `w` of the level's colour entry (`vec4` 4).
const LAMBERT: f32 = 1.0;
const FRESNEL: f32 = 2.0;

/// The closed-form constants of every leaf of a segmentation, packed for upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Forms {
    /// Per leaf slot: `[first vec4 in forms, faces on the path, flags, 0]`.
    pub leaves: Vec<[u32; 4]>,
    /// Per level of every closed-form leaf, [`stride`] `vec4`s: the unfolded plane `(n', w')`; the
    /// three rows of the world point from `P'`; ambient x base and flags (`LAMBERT`, `FRESNEL`);
    /// the reflection tint and `ks`; per light its unfolded position (w: casts shadows) and base x
    /// kd x intensity.
    pub forms: Vec<[f32; 4]>,
    /// Leaf slots left to the per-level arithmetic (see the module docs).
    pub fallback: Vec<u32>,
}

/// Whether leaf region `region` is unsuited to the closed form: a grazing level or an unfolded
/// distance beyond the limit at a vertex or the centroid of one of its pieces.
/// `limit`: [`MAX_UNFOLDED`] scene extents.
fn unsuitable(view: &View, tree: &RegionTree, region: usize, planes: &[(DVec3, f64)], limit: f64) -> bool {
    tree.regions[region].pieces.iter().any(|&p| {
        let poly = &tree.pieces[p].polygon;
        let centre = poly.iter().copied().sum::<DVec2>() / poly.len().max(1) as f64;
        poly.iter().copied().chain(std::iter::once(centre)).any(|q| {
            let d = view.ray_dir(q.clamp(DVec2::splat(-1.0), DVec2::splat(1.0))).normalize();
            planes.iter().any(|&(n, w)| {
                let c = n.dot(d);
                // Written so that a NaN counts as unsuitable.
                let suitable = c <= -MIN_COS && (w / c).abs() <= limit;
                !suitable
            })
        })
    })
}

/// Builds the constants of every leaf of `tree` for images of the given view, with the GPU's
/// coordinates relative to `origin` (the eye, `render::layout::gpu_origin`).
pub fn build(scene: &Scene, tree: &RegionTree, view: &View, origin: DVec3, effects: &Effects) -> Forms {
    let lights = scene.lights.len();
    // Scene::extent walks every face: once, not once per leaf.
    let limit = MAX_UNFOLDED * scene.extent().max(f64::MIN_POSITIVE);
    let mut out = Forms::default();
    // Unfoldings relative to the GPU origin: x'_g = L x_g + (L o + t - o).
    let relative = |u: &Unfold| Unfold { linear: u.linear, translation: u.apply(origin) - origin };
    for &leaf in &tree.leaves {
        let region = &tree.regions[leaf];
        let path = &region.path;
        let slot = out.leaves.len() as u32;
        let background = path.last() == Some(&BACKGROUND);
        let hits = path.len() - usize::from(background);
        if region.is_per_pixel() {
            out.leaves.push([0, 0, SKIP, 0]);
            continue;
        }
        if hits > MAX_LEVELS || lights > MAX_LIGHTS {
            out.leaves.push([0, 0, SKIP, 0]);
            out.fallback.push(slot);
            continue;
        }
        // T_{k-1} for the k-th face, in GPU coordinates.
        let mut unfold = Unfold::IDENTITY;
        let mut levels = Vec::with_capacity(hits);
        for &f in &path[..hits] {
            let face = &scene.faces[f as usize];
            let t = relative(&unfold);
            let n = t.apply_dir(face.plane.normal);
            let w = (face.plane.d - face.plane.normal.dot(origin)) + n.dot(t.translation);
            levels.push((f, t, n, w));
            unfold = unfold.compose(&Unfold::reflection(&face.plane));
        }
        let planes: Vec<(DVec3, f64)> = levels.iter().map(|&(_, _, n, w)| (n, w)).collect();
        if unsuitable(view, tree, leaf, &planes, limit) {
            out.leaves.push([0, 0, SKIP, 0]);
            out.fallback.push(slot);
            continue;
        }
        let first = out.forms.len() as u32;
        for &(f, t, n, w) in &levels {
            let m = scene.material_of(f);
            let base = m.color;
            let inv = t.inverse();
            let lambert = effects.lambert && m.kd > 0.0;
            let fresnel = effects.fresnel && m.fresnel;
            let v4 = |v: DVec3, w: f64| [v.x as f32, v.y as f32, v.z as f32, w as f32];
            out.forms.push(v4(n, w));
            // World point (GPU coordinates) = inv.linear P' + inv.translation, by rows.
            let rows = inv.linear.transpose();
            for (i, row) in [rows.x_axis, rows.y_axis, rows.z_axis].into_iter().enumerate() {
                out.forms.push(v4(row, inv.translation[i]));
            }
            let flags = if lambert { LAMBERT } else { 0.0 } + if fresnel { FRESNEL } else { 0.0 };
            out.forms.push([
                (scene.settings.ambient.x * base.x) as f32,
                (scene.settings.ambient.y * base.y) as f32,
                (scene.settings.ambient.z * base.z) as f32,
                flags,
            ]);
            let (tint, ks) = if m.is_mirror() { (m.tint, m.ks) } else { (DVec3::ZERO, 0.0) };
            out.forms.push(v4(tint, ks));
            for l in &scene.lights {
                let shadows = effects.shadows && l.shadows;
                out.forms.push(v4(t.apply(l.position - origin), if shadows { 1.0 } else { 0.0 }));
                out.forms.push(v4(base * l.intensity * m.kd, 0.0));
            }
        }
        debug_assert_eq!(out.forms.len() - first as usize, hits * stride(lights));
        out.leaves.push([first, hits as u32, if background { ENDS_IN_BACKGROUND } else { 0 }, 0]);
    }
    out
}

impl Forms {
    /// The hit points (world coordinates) of leaf `slot`'s closed form for the unit primary
    /// direction `d` (GPU coordinates are relative to `origin`), evaluated in `f32` as the shader
    /// does: the CPU twin of `shade_spans.comp`'s geometry. `None` for leaves not in closed form.
    pub fn hit_points(&self, slot: usize, d: Vec3, origin: DVec3, lights: usize) -> Option<Vec<DVec3>> {
        let [first, hits, flags, _] = self.leaves[slot];
        if flags & SKIP != 0 {
            return None;
        }
        let s = stride(lights);
        Some(
            (0..hits as usize)
                .map(|k| {
                    let at = first as usize + k * s;
                    let f = |i: usize| self.forms[at + i];
                    let p = f(0);
                    let den = Vec3::new(p[0], p[1], p[2]).dot(d);
                    let h = d * (p[3] / den);
                    let row = |i: usize| {
                        let r = f(1 + i);
                        Vec3::new(r[0], r[1], r[2]).dot(h) + r[3]
                    };
                    DVec3::new(row(0) as f64, row(1) as f64, row(2) as f64) + origin
                })
                .collect(),
        )
    }
}
