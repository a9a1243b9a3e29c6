//! Per-pixel reference ray tracer on the CPU, twin of `shaders/include/reference.glsl`.
//!
//! Brute force over all faces in `f64`: slow, but simple enough to be obviously right, which is
//! its job. Shading follows docs/architecture.md §1: ambient plus Lambert per point light (with a shadow test
//! only for lights with `shadows`), plus `ks * tint * I(reflected)` for mirrors, iterated up to
//! `max_level` with the throughput carried along instead of recursion.

use crate::glsl_constants::{GLASS_CUTOFF, GLASS_STACK};
use crate::path::BACKGROUND;
use crate::scene::{pixel_ndc, FaceId, Scene, View};
use crate::trace::{glass_split, intersect_face, leave_t_min, schlick, Ray, SHADOW_EPS};
use glam::{DVec2, DVec3};

/// Colour and path of one traced pixel ray.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceResult {
    /// Linear RGB radiance.
    pub color: DVec3,
    /// Faces hit in the order they were traced (mirrors, then the terminal face or
    /// [`BACKGROUND`]; at glass, the reflected branch's faces, then the refracted branch's).
    pub path: Vec<FaceId>,
    /// Shadow rays traced.
    pub shadow_rays: u32,
    /// Refracted rays traced.
    pub refraction_rays: u32,
    /// Glass faces met (splits and total internal reflections).
    pub glass_hits: u32,
}

/// Nearest hit along `ray`, front-facing except on glass (seen from both sides), ignoring face
/// `exclude`: the mirror or glass face the ray leaves from a point on its plane, past which a hit
/// must rise by [`leave_t_min`].
pub fn nearest_hit(scene: &Scene, ray: &Ray, exclude: Option<FaceId>) -> Option<(FaceId, f64)> {
    let mut best: Option<(FaceId, f64)> = None;
    let lo = exclude.map_or(0.0, |e| leave_t_min(ray, &scene.faces[e as usize].plane));
    for (i, f) in scene.faces.iter().enumerate() {
        if Some(i as FaceId) == exclude {
            continue;
        }
        let one_sided = !scene.materials[f.material].is_glass();
        if let Some(h) = intersect_face(ray, &f.vertices, f.plane.normal, one_sided).filter(|h| h.t > lo) {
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

/// A refracted branch waiting to be traced (see [`trace_ray`]).
struct Branch {
    ray: Ray,
    throughput: DVec3,
    exclude: FaceId,
    level: u32,
}

/// Traces one primary ray from the eye with direction `dir` down to `max_level`.
///
/// At glass the ray tree branches, as in trace.glsl's `trace_on`: the reflected ray goes on and
/// the refracted one waits on a stack of [`GLASS_STACK`] entries, depth first; a branch whose
/// weight (largest component) is below [`GLASS_CUTOFF`], or that finds the stack full, is dropped.
pub fn trace_ray(scene: &Scene, eye: DVec3, dir: DVec3, max_level: u32) -> TraceResult {
    let mut ray = Ray { origin: eye, dir: dir.normalize() };
    let mut throughput = DVec3::ONE;
    let mut out = TraceResult {
        color: DVec3::ZERO,
        path: Vec::new(),
        shadow_rays: 0,
        refraction_rays: 0,
        glass_hits: 0,
    };
    let mut exclude = None;
    let mut level = 1;
    let mut pending: Vec<Branch> = Vec::new();
    loop {
        let mut go_on = false;
        if let Some((f, t)) = nearest_hit(scene, &ray, exclude) {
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
            if level < max_level && m.is_mirror() {
                let k = if m.fresnel { schlick(m.ks, -n.dot(ray.dir)) } else { m.ks };
                throughput *= m.tint * k;
                ray = Ray { origin: p, dir: face.plane.reflect_dir(ray.dir) };
                exclude = Some(f);
                go_on = true;
            } else if let (true, Some(glass)) = (level < max_level, m.glass) {
                out.glass_hits += 1;
                let (r, refracted) = glass_split(n, ray.dir, glass.ior);
                if let Some(td) = refracted {
                    let wt = throughput * (1.0 - r) * glass.tint;
                    if wt.max_element() >= GLASS_CUTOFF && pending.len() < GLASS_STACK as usize {
                        pending.push(Branch {
                            ray: Ray { origin: p, dir: td },
                            throughput: wt,
                            exclude: f,
                            level: level + 1,
                        });
                    }
                }
                throughput *= r;
                if throughput.max_element() >= GLASS_CUTOFF {
                    ray = Ray { origin: p, dir: face.plane.reflect_dir(ray.dir) };
                    exclude = Some(f);
                    go_on = true;
                }
            }
        } else {
            out.color += throughput * scene.settings.background;
            out.path.push(BACKGROUND);
        }
        if go_on {
            level += 1;
        } else if let Some(b) = pending.pop() {
            (ray, throughput, exclude, level) = (b.ray, b.throughput, Some(b.exclude), b.level);
            out.refraction_rays += 1;
        } else {
            break;
        }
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
