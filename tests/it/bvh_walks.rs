//! The BVH walks of the shaders against a loop over every face with the same tests: the tree and
//! the order of the walk may only decide how much is tested, never what is found.

use crate::gpu_common::with_gpu;

use beamseg::cpu::trace_reference::nearest_hit;
use beamseg::glsl_constants::REFERENCE_PACKET_RAYS;
use beamseg::gpu::run_shader;
use beamseg::render::layout::GpuFrame;
use beamseg::render::GpuScene;
use beamseg::scene::{load_scene, pixel_ndc, Scene};
use beamseg::trace::Ray;
use std::path::Path;

/// Rays per invocation of the harness: one packet of the reference tracer (test_walks.comp).
const PACKET: usize = REFERENCE_PACKET_RAYS as usize;

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct TestRay {
    /// Start (relative to the eye, as the GPU works); w: the face it leaves, as bits.
    origin: [f32; 4],
    /// Direction; a shadow segment ends at origin + dir.
    dir: [f32; 4],
}

const NO_FACE: u32 = u32::MAX;

fn test_ray(o: glam::DVec3, d: glam::DVec3, leaves: u32) -> TestRay {
    TestRay {
        origin: [o.x as f32, o.y as f32, o.z as f32, f32::from_bits(leaves)],
        dir: [d.x as f32, d.y as f32, d.z as f32, 0.0],
    }
}

/// Per scene, the primary rays of a `w` x `h` image and, from each point they hit, its mirror
/// ray and a segment to every light: what the tracers ask of a walk.
fn rays_of(scene: &Scene, w: u32, h: u32) -> Vec<TestRay> {
    let view = scene.camera.view(f64::from(w) / f64::from(h));
    let eye = scene.camera.eye;
    let mut rays = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let dir = view.ray_dir(pixel_ndc(i, j, w, h));
            rays.push(test_ray(view.eye - eye, dir, NO_FACE));
            let Some((f, t)) = nearest_hit(scene, &Ray { origin: view.eye, dir }, None) else {
                continue;
            };
            let p = view.eye + dir * t;
            let n = scene.faces[f as usize].plane.normal;
            rays.push(test_ray(p - eye, dir - 2.0 * dir.dot(n) * n, f));
            for light in &scene.lights {
                rays.push(test_ray(p - eye, light.position - p, f));
            }
        }
    }
    rays
}

/// On every shipped, mesh and stability scene: `bvh_walk` (one ray), `packet_walk` (the eight
/// rays of a reference packet; its faces one-sided, so only in scenes without glass, the only ones
/// that use it) and a loop over every face find the same nearest face, with the same `t` bits, and
/// agree on which shadow segments are blocked, for every ray.
#[test]
fn bvh_walks_find_what_a_loop_over_every_face_finds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = ["scenes", "scenes/mesh", "tests/scenes"]
        .iter()
        .flat_map(|dir| std::fs::read_dir(root.join(dir)).expect("a scene folder").filter_map(|e| e.ok()))
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml" || e == "gltf"))
        .collect();
    files.sort();
    assert!(files.len() >= 20, "only {} scenes found", files.len());
    with_gpu(|gpu| {
        let (mut hits, mut blocked, mut total) = (0, 0, 0);
        for path in &files {
            let scene = load_scene(path).unwrap_or_else(|e| panic!("{e}"));
            // The loop over every face costs rays times faces: fewer rays on the meshes.
            let (w, h) = if scene.faces.len() > 2000 { (12, 10) } else { (32, 24) };
            let rays = rays_of(&scene, w, h);
            let gscene = GpuScene::upload(gpu, &scene).expect("upload");
            let frame =
                gpu.upload("frame", &[GpuFrame::new(&scene, &scene.camera.view(1.0), 1, 1, 1)]).unwrap();
            let ray_buf = gpu.upload("rays", &rays).unwrap();
            // A sentinel in every word, so that a result the shader never writes shows.
            let out = gpu.upload("results", &vec![0xDEAD_BEEFu32; 9 * rays.len()]).unwrap();
            // The loop over the faces in parts: llvmpipe ends an invocation's loops after 65,535
            // iterations, counted over all its loops (the face loops of a packet's eight rays,
            // each face's edges a loop of their own, stay within that at 512 faces).
            let part = 512;
            for first in (0..scene.faces.len().max(1)).step_by(part) {
                let push = [rays.len() as u32, first as u32, (first + part).min(scene.faces.len()) as u32];
                run_shader(
                    gpu,
                    "test_walks",
                    &gscene.bind(&frame, &[("Rays", &ray_buf), ("Out", &out)]),
                    bytemuck::cast_slice(&push),
                    [rays.len().div_ceil(PACKET) as u32, 1, 1],
                )
                .unwrap();
            }
            let out: Vec<u32> = out.read();
            let glass = scene.glass_count() > 0;
            let name = path.strip_prefix(root).unwrap_or(path).display();
            let mut wrong = Vec::new();
            for (k, r) in out.chunks_exact(9).enumerate() {
                let (walk, packet, all) = ((r[0], r[1]), (r[2], r[3]), (r[4], r[5]));
                // The packet walk's faces are one-sided: the tracers use it only without glass.
                let packet_ok = glass || (packet == all && r[7] == r[8]);
                if walk != all || !packet_ok || r[6] != r[8] || r[8] > 1 {
                    wrong.push((k, r.to_vec()));
                }
                hits += usize::from(all.0 != NO_FACE);
                blocked += usize::from(r[8] == 1);
            }
            total += rays.len();
            assert!(
                wrong.is_empty(),
                "{name}: {} of {} rays differ, e.g. ray {} (walk face, t bits, packet face, t bits, \
                 every face, t bits, then blocked by walk, packet, every face): {:?}, the ray {:?}",
                wrong.len(),
                rays.len(),
                wrong[0].0,
                wrong[0].1,
                rays[wrong[0].0]
            );
        }
        eprintln!("{total} rays: {hits} hits, {blocked} blocked segments");
        // The comparison must not pass empty: a third of the rays hit, and some segments are blocked.
        assert!(
            hits * 3 > total && blocked * 20 > total,
            "{total} rays: only {hits} hits, {blocked} blocked"
        );
    });
}
