//! Per-pixel reference ray tracer on the CPU, twin of `shaders/trace_reference.comp`.
//!
//! Brute force over all faces in `f64`: slow, but simple enough to be obviously right, which is
//! its job. Shading follows docs/architecture.md §1: ambient plus Lambert per point light (with a shadow test
//! only for lights with `shadows`), plus `ks * tint * I(reflected)` for mirrors, iterated up to
//! `max_level` with the throughput carried along instead of recursion.

use crate::path::BACKGROUND;
use crate::scene::{pixel_ndc, FaceId, Scene, View};
use crate::trace::{intersect_face, leave_t_min, schlick, Ray, SHADOW_EPS};
use glam::{DVec2, DVec3};

/// Colour and path of one traced pixel ray.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceResult {
    /// Linear RGB radiance.
    pub color: DVec3,
    /// Faces hit in order (mirrors, then the terminal face or [`BACKGROUND`]).
    pub path: Vec<FaceId>,
    /// Shadow rays traced.
    pub shadow_rays: u32,
}

/// Nearest front-facing hit along `ray`, ignoring face `exclude`: the mirror the ray leaves from
/// a point on its plane, past which a hit must rise by [`leave_t_min`].
pub fn nearest_hit(scene: &Scene, ray: &Ray, exclude: Option<FaceId>) -> Option<(FaceId, f64)> {
    let mut best: Option<(FaceId, f64)> = None;
    let lo = exclude.map_or(0.0, |e| leave_t_min(ray, &scene.faces[e as usize].plane));
    for (i, f) in scene.faces.iter().enumerate() {
        if Some(i as FaceId) == exclude {
            continue;
        }
        if let Some(h) = intersect_face(ray, &f.vertices, f.plane.normal, true).filter(|h| h.t > lo) {
            if best.is_none_or(|(_, t)| h.t < t) {
                best = Some((i as FaceId, h.t));
            }
        }
    }
    best
}

/// Whether any face other than `from` blocks the segment from `p` to `light`.
pub fn occluded(scene: &Scene, p: DVec3, light: DVec3, from: FaceId) -> bool {
    let ray = Ray { origin: p, dir: light - p };
    scene.faces.iter().enumerate().any(|(i, f)| {
        i as FaceId != from
            && intersect_face(&ray, &f.vertices, f.plane.normal, false)
                .is_some_and(|h| h.t > SHADOW_EPS && h.t < 1.0 - SHADOW_EPS)
    })
}

/// Traces one primary ray from the eye with direction `dir` down to `max_level`.
pub fn trace_ray(scene: &Scene, eye: DVec3, dir: DVec3, max_level: u32) -> TraceResult {
    let mut ray = Ray { origin: eye, dir: dir.normalize() };
    let mut throughput = DVec3::ONE;
    let mut out = TraceResult { color: DVec3::ZERO, path: Vec::new(), shadow_rays: 0 };
    let mut exclude = None;
    for level in 1..=max_level {
        let Some((f, t)) = nearest_hit(scene, &ray, exclude) else {
            out.color += throughput * scene.settings.background;
            out.path.push(BACKGROUND);
            break;
        };
        out.path.push(f);
        let face = &scene.faces[f as usize];
        let m = &scene.materials[face.material];
        let n = face.plane.normal;
        let p = ray.origin + ray.dir * t;
        let mut local = scene.settings.ambient * m.color;
        if m.kd > 0.0 {
            for light in &scene.lights {
                let l = light.position - p;
                let dist2 = l.length_squared();
                let cos = n.dot(l) / dist2.sqrt();
                if cos <= 0.0 {
                    continue;
                }
                if light.shadows {
                    out.shadow_rays += 1;
                    if occluded(scene, p, light.position, f) {
                        continue;
                    }
                }
                local += m.color * light.intensity * (m.kd * cos / dist2);
            }
        }
        out.color += throughput * local;
        if !m.is_mirror() || level == max_level {
            break;
        }
        let k = if m.fresnel { schlick(m.ks, -n.dot(ray.dir)) } else { m.ks };
        throughput *= m.tint * k;
        ray = Ray { origin: p, dir: face.plane.reflect_dir(ray.dir) };
        exclude = Some(f);
    }
    out
}

/// A linear-radiance image with per-pixel paths, row-major from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct CpuImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One result per pixel.
    pub pixels: Vec<TraceResult>,
}

/// Traces every pixel centre of a `width` x `height` image, on all available cores.
pub fn trace_image(scene: &Scene, width: u32, height: u32, max_level: u32) -> CpuImage {
    use rayon::prelude::*;
    let view = scene.camera.view(width as f64 / height as f64);
    let view = &view;
    let pixels = (0..height)
        .into_par_iter()
        .flat_map_iter(|j| {
            (0..width).map(move |i| trace_pixel(scene, view, pixel_ndc(i, j, width, height), max_level))
        })
        .collect();
    CpuImage { width, height, pixels }
}

/// Traces the primary ray through NDC point `ndc`.
pub fn trace_pixel(scene: &Scene, view: &View, ndc: DVec2, max_level: u32) -> TraceResult {
    trace_ray(scene, view.eye, view.ray_dir(ndc), max_level)
}
