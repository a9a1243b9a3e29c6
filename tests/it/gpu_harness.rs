//! The shader test harness and the interface checks every shader must pass.

use crate::gpu_common;

use beamseg::gpu::{run_shader, shader_interface, BindingKind, ShaderInfo, INTERFACES, SHADERS};
use beamseg::trace::{intersect_face, Ray};
use glam::{DVec3, Vec3};
use gpu_common::with_gpu;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every embedded shader parses and validates with naga, and has a compute entry point.
#[test]
fn every_shader_validates_with_naga() {
    assert!(!SHADERS.is_empty(), "no shaders were embedded");
    for (name, spirv, _) in SHADERS {
        let info = ShaderInfo::reflect(name, spirv).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            info.workgroup_size.iter().all(|&n| n > 0),
            "{name}: workgroup size {:?}",
            info.workgroup_size
        );
    }
}

/// The interface a pipeline is made from, reflected at build time (build.rs), is what naga
/// reflects from the same module now, for every embedded shader.
#[test]
fn build_time_interfaces_are_the_reflection_of_the_embedded_modules() {
    assert_eq!(INTERFACES.len(), SHADERS.len(), "one interface per shader");
    for (name, plain, _) in SHADERS {
        let now = ShaderInfo::reflect(name, plain).unwrap_or_else(|e| panic!("{e}"));
        let built = shader_interface(name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(built, now.interface, "{name}: build-time interface against naga's reflection now");
    }
}

/// The module the driver gets (optimised for size) asks nothing the plain module's reflection
/// does not describe: each of its bindings is one of the plain module's, of the same kind (and
/// read-only where that one is), each specialisation constant id is one of the plain module's,
/// and the workgroup size is the same. The pipeline layout and the specialisation data are made
/// from the plain module's reflection, so this is what makes them right for the optimised one.
#[test]
fn optimised_modules_ask_only_what_the_plain_reflection_describes() {
    use naga::{AddressSpace, StorageAccess};
    for (name, plain, optimised) in SHADERS {
        let info = ShaderInfo::reflect(name, plain).unwrap_or_else(|e| panic!("{e}"));
        let module = naga::front::spv::parse_u8_slice(optimised, &naga::front::spv::Options::default())
            .unwrap_or_else(|e| panic!("{name}: naga cannot parse the optimised module: {e}"));
        assert!(
            optimised.len() < plain.len(),
            "{name}: optimised {} bytes, plain {}",
            optimised.len(),
            plain.len()
        );
        for (_, var) in module.global_variables.iter() {
            let (Some(rb), true) =
                (&var.binding, matches!(var.space, AddressSpace::Uniform | AddressSpace::Storage { .. }))
            else {
                continue;
            };
            let b = info
                .bindings
                .iter()
                .find(|b| (b.set, b.binding) == (rb.group, rb.binding))
                .unwrap_or_else(|| {
                    panic!("{name}: optimised binding {}.{} is not in the plain module", rb.group, rb.binding)
                });
            match (var.space, b.kind) {
                (AddressSpace::Uniform, BindingKind::Uniform) => {}
                (AddressSpace::Storage { access }, BindingKind::Storage { read_only }) => assert!(
                    !read_only || !access.contains(StorageAccess::STORE),
                    "{name}: binding {} ({}) is written in the optimised module, read-only in the plain one",
                    rb.binding,
                    b.name
                ),
                (space, kind) => {
                    panic!("{name}: binding {} is {space:?} optimised, {kind:?} plain", rb.binding)
                }
            }
        }
        for (_, o) in module.overrides.iter() {
            let id = o.id.map(u32::from);
            assert!(
                info.spec_constants.iter().any(|c| Some(c.id) == id),
                "{name}: optimised specialisation constant {:?} (id {id:?}) is not in the plain module",
                o.name
            );
        }
        let entry = &module.entry_points[0];
        assert_eq!(entry.workgroup_size, info.workgroup_size, "{name}: workgroup size");
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct TestRay {
    origin: [f32; 4],
    dir: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TestPush {
    plane: [f32; 4],
    vertex_count: u32,
    ray_count: u32,
    _pad: [u32; 2],
}

/// The harness structs match what naga reflects from `test_intersect.comp`.
#[test]
fn test_intersect_layouts_match_naga() {
    let info =
        ShaderInfo::reflect("test_intersect", beamseg::gpu::shader_spirv("test_intersect").unwrap()).unwrap();
    let ray = info.struct_layout("TestRay").expect("TestRay in shader");
    assert_eq!(ray.size as usize, std::mem::size_of::<TestRay>());
    assert_eq!(ray.members[1].offset as usize, std::mem::offset_of!(TestRay, dir));
    // The push block's size is rounded up to its 16-byte alignment (the vec4), hence the padding.
    assert_eq!(info.push_constant_size as usize, std::mem::size_of::<TestPush>());
}

/// Buffers are bound by the shader's block names, in any order: a block left without a buffer, a
/// name the shader does not have and a block given twice each fail before anything is recorded,
/// with the shader, the block and (where there is one) the binding named. (A buffer smaller than
/// its block is refused too, but every buffer is bound at 256 bytes or more, more than one
/// element of any block here.)
#[test]
fn buffers_bind_by_block_name_and_mistakes_are_named() {
    with_gpu(|gpu| {
        let vertices = gpu.upload("vertices", &[[0.0f32; 4]; 3]).unwrap();
        let rays = gpu.upload("rays", &[TestRay { origin: [0.0; 4], dir: [0.0, 0.0, 1.0, 0.0] }]).unwrap();
        let results = gpu.buffer("results", 4).unwrap();
        let push = TestPush { plane: [0.0, 0.0, 1.0, 0.0], vertex_count: 3, ray_count: 1, _pad: [0; 2] };
        let run = |buffers: &[beamseg::gpu::Binding<'_>]| {
            run_shader(gpu, "test_intersect", buffers, bytemuck::bytes_of(&push), [1, 1, 1])
                .map(|_| ())
                .map_err(|e| e.to_string())
        };
        // Any order works: the names decide the bindings.
        run(&[("Results", &results), ("Rays", &rays), ("Vertices", &vertices)]).expect("named buffers bind");
        let cases: [(&[beamseg::gpu::Binding<'_>], &[&str]); 3] = [
            (
                &[("Vertices", &vertices), ("Rays", &rays)],
                &["test_intersect", "binding 2", "`Results`", "no buffer"],
            ),
            (
                &[("Vertices", &vertices), ("Rays", &rays), ("Result", &results)],
                &["test_intersect", "no block named `Result`", "Results"],
            ),
            (
                &[("Vertices", &vertices), ("Rays", &rays), ("Results", &results), ("Rays", &rays)],
                &["`Rays`", "two buffers"],
            ),
        ];
        for (k, (buffers, want)) in cases.iter().enumerate() {
            let msg = run(buffers).expect_err(&format!("case {k} must fail"));
            for w in *want {
                assert!(msg.contains(w), "case {k}: the message {msg:?} does not name {w:?}");
            }
        }
    });
}

/// Specialisation constants are set by their GLSL names: an unknown name and a value of the wrong
/// type fail at pipeline creation, naming the shader and the constant.
#[test]
fn spec_constants_are_set_by_name_and_mistakes_are_named() {
    use beamseg::gpu::SpecValue;
    with_gpu(|gpu| {
        gpu.pipeline("raster_regions", &[("CHECK_COVERAGE", SpecValue::Bool(true))])
            .expect("a declared constant");
        let cases: [(&str, SpecValue, &[&str]); 2] = [
            (
                "CHECK_COVERAGES",
                SpecValue::Bool(true),
                &["raster_regions", "`CHECK_COVERAGES`", "CHECK_COVERAGE"],
            ),
            ("CHECK_COVERAGE", SpecValue::U32(1), &["raster_regions", "`CHECK_COVERAGE`", "a bool"]),
        ];
        for (name, value, want) in cases {
            let msg = match gpu.pipeline("raster_regions", &[(name, value)]) {
                Ok(_) => panic!("{name} = {value:?} must be refused"),
                Err(e) => e.to_string(),
            };
            for w in want {
                assert!(msg.contains(w), "{name}: the message {msg:?} does not name {w:?}");
            }
        }
    });
}

/// A random convex polygon: points on an ellipse at sorted random angles, placed in 3D.
fn random_face(rng: &mut ChaCha8Rng) -> (Vec<Vec3>, Vec3) {
    let n = rng.random_range(3..=8);
    let mut angles: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup_by(|a, b| (*a - *b).abs() < 0.05);
    while angles.len() < 3 {
        angles = vec![0.0, 2.0, 4.0];
    }
    let (rx, ry) = (rng.random_range(0.2..3.0), rng.random_range(0.2..3.0));
    let normal =
        DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            .normalize_or(DVec3::Z);
    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    let centre =
        DVec3::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
    let verts = angles.iter().map(|a| (centre + u * (rx * a.cos()) + v * (ry * a.sin())).as_vec3()).collect();
    (verts, normal.as_vec3())
}

/// Distance from `p` (in the face plane) to the polygon's boundary.
fn boundary_distance(p: DVec3, verts: &[DVec3]) -> f64 {
    (0..verts.len())
        .map(|i| {
            let (a, b) = (verts[i], verts[(i + 1) % verts.len()]);
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            (a + (b - a) * t - p).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// GPU `intersect_face` (f32) agrees with the CPU twin (f64 on the same f32 inputs) on 12,000 seeded
/// rays: hits inside, misses outside, rays aimed exactly at edges and vertices, rays parallel to the
/// face and rays from behind. Hit/miss must be identical except for rays whose hit point lies within
/// the band 1e-5 x face size of the boundary, or whose direction is within 1e-5 rad of the plane;
/// distances must agree to 1e-4 relative.
#[test]
fn gpu_intersection_matches_cpu_twin() {
    const FACES: usize = 200;
    const RAYS_PER_FACE: usize = 60;
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
    with_gpu(|gpu| {
        let (mut total, mut banded, mut banded_interior, mut edge_aims, mut parallel) = (0, 0, 0, 0, 0);
        for face_index in 0..FACES {
            let (verts, normal) = random_face(&mut rng);
            let plane_w = normal.dot(verts[0]);
            let verts64: Vec<DVec3> = verts.iter().map(|v| v.as_dvec3()).collect();
            let size = (0..verts64.len()).map(|i| (verts64[i] - verts64[0]).length()).fold(0.0, f64::max);
            let mut rays = Vec::with_capacity(RAYS_PER_FACE);
            for k in 0..RAYS_PER_FACE {
                let (w1, w2) = (rng.random_range(0.0f32..1.0), rng.random_range(0.0f32..1.0));
                let weights: Vec<f32> = verts.iter().map(|_| rng.random_range(0.05f32..1.0)).collect();
                let inside = verts.iter().zip(&weights).map(|(v, w)| *v * *w).sum::<Vec3>()
                    / weights.iter().sum::<f32>();
                let corner = verts[(k / 6) % verts.len()];
                let next = verts[(k / 6 + 1) % verts.len()];
                let target = match k % 6 {
                    // Strictly inside: a convex combination with positive weights.
                    0 | 1 => inside,
                    // Strictly outside: a vertex pushed away from an interior point.
                    2 => corner + (corner - inside) * (0.01 + w2),
                    // Exactly on an edge, or exactly a vertex.
                    3 => corner.lerp(next, w1),
                    _ => corner,
                };
                if k % 6 >= 3 {
                    edge_aims += 1;
                }
                let side = if k % 7 == 0 { -1.0 } else { 1.0 };
                let origin = target
                    + (normal * side + Vec3::new(w1 - 0.5, w2 - 0.5, 0.3) * 0.5)
                        * rng.random_range(0.5f32..20.0);
                let mut dir = target - origin;
                if k % 13 == 0 {
                    dir -= normal * normal.dot(dir);
                    parallel += 1;
                }
                let one_sided = k % 2 == 0;
                rays.push(TestRay {
                    origin: [origin.x, origin.y, origin.z, if one_sided { 1.0 } else { 0.0 }],
                    dir: [dir.x, dir.y, dir.z, 0.0],
                });
            }
            let vbuf: Vec<[f32; 4]> = verts.iter().map(|v| [v.x, v.y, v.z, 1.0]).collect();
            let vertices = gpu.upload("vertices", &vbuf).unwrap();
            let ray_buf = gpu.upload("rays", &rays).unwrap();
            let results = gpu.buffer("results", 4 * rays.len() as u64).unwrap();
            let push = TestPush {
                plane: [normal.x, normal.y, normal.z, plane_w],
                vertex_count: verts.len() as u32,
                ray_count: rays.len() as u32,
                _pad: [0; 2],
            };
            let push_bytes = bytemuck::bytes_of(&push);
            run_shader(
                gpu,
                "test_intersect",
                &[("Vertices", &vertices), ("Rays", &ray_buf), ("Results", &results)],
                push_bytes,
                [rays.len() as u32, 1, 1],
            )
            .unwrap();
            let gpu_t: Vec<f32> = results.read();
            for (i, r) in rays.iter().enumerate() {
                let ray = Ray {
                    origin: Vec3::from_slice(&r.origin[..3]).as_dvec3(),
                    dir: Vec3::from_slice(&r.dir[..3]).as_dvec3(),
                };
                let cpu = intersect_face(&ray, &verts64, normal.as_dvec3(), r.origin[3] != 0.0);
                let g = gpu_t[i];
                total += 1;
                let plane_t =
                    (f64::from(plane_w) - normal.as_dvec3().dot(ray.origin)) / normal.as_dvec3().dot(ray.dir);
                let grazing = normal.as_dvec3().dot(ray.dir.normalize()).abs() < 1e-5;
                let near_edge = plane_t.is_finite()
                    && boundary_distance(ray.origin + ray.dir * plane_t, &verts64) < 1e-5 * size;
                match cpu {
                    Some(h) if g > 0.0 => {
                        let rel = (f64::from(g) - h.t).abs() / h.t;
                        assert!(rel < 1e-4 || grazing, "face {face_index} ray {i}: t gpu {g} cpu {} (rel {rel:e})", h.t);
                    }
                    None if g < 0.0 => {}
                    _ if near_edge || grazing => {
                        banded += 1;
                        if i % 6 < 3 && i % 13 != 0 {
                            banded_interior += 1;
                        }
                    }
                    _ => panic!(
                        "face {face_index} ray {i} ({:?}): gpu t = {g}, cpu {cpu:?}, boundary distance {:e} of size {size}",
                        r,
                        boundary_distance(ray.origin + ray.dir * plane_t, &verts64)
                    ),
                }
            }
        }
        assert_eq!(total, FACES * RAYS_PER_FACE);
        assert!(edge_aims >= 4000 && parallel >= 800, "edge/vertex aims {edge_aims}, parallel {parallel}");
        // The band is for rays aimed exactly at the boundary; random rays must almost never need it.
        assert!(
            banded_interior * 200 < total,
            "{banded_interior} of {total} random (not edge-aimed) rays disagreed in the band"
        );
        eprintln!("{total} rays, {edge_aims} aimed at edges/vertices, {parallel} parallel, {banded} banded disagreements ({banded_interior} not edge-aimed)");
    });
}

/// A dropped buffer's allocation is kept for the next buffer of its size (a render's targets are
/// made again for every frame and tile), and a buffer made on a recycled allocation is still
/// zero-filled and reads back what is written to it; small buffers are not kept.
#[test]
fn dropped_buffers_are_reused_and_a_reused_buffer_starts_cleared() {
    with_gpu(|gpu| {
        let n = 1 << 18; // 1 MiB of u32
        let pattern: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2_654_435_761) | 1).collect();
        let before = gpu.pooled_bytes();
        drop(gpu.upload("pattern", &pattern).expect("upload"));
        let kept = gpu.pooled_bytes() - before;
        assert_eq!(kept, 4 * n as u64, "the dropped 1 MiB buffer's allocation is kept ({kept} bytes)");
        let cleared = gpu.buffer("cleared", 4 * n as u64).expect("buffer");
        assert_eq!(gpu.pooled_bytes(), before, "the next buffer of that size takes it");
        let v: Vec<u32> = cleared.read();
        let nonzero = v.iter().filter(|&&x| x != 0).count();
        assert_eq!(nonzero, 0, "{nonzero} of {n} words of a recycled buffer were not cleared");
        let half: Vec<u32> = pattern[..n / 2].to_vec();
        cleared.write(&half);
        let back: Vec<u32> = cleared.read_first(n / 2);
        assert_eq!(back, half, "a recycled buffer reads back what was written");
        drop(cleared);
        drop(gpu.buffer("small", 1024).expect("buffer"));
        assert_eq!(gpu.pooled_bytes(), before + 4 * n as u64, "a 1 KiB buffer is freed, not kept");
    });
}

/// The tracers read the scene's faces, vertices, materials, lights and BVH nodes as storage
/// images (gpu::image):
/// the reflection says which blocks are images, and a plain buffer bound where an image is read
/// (or a texel table where a buffer is) is refused with the shader, the block and the buffer
/// named. (That the tracers read the tables' own bits through them is what the image-hash
/// manifest and the GPU-against-CPU tests check.)
#[test]
fn tables_read_as_images_are_bound_as_images_only() {
    use beamseg::render::layout::GpuFrame;
    use beamseg::render::GpuScene;
    let scene = beamseg::segment::testing::cube_mirror();
    with_gpu(|gpu| {
        let info = &gpu.pipeline("test_nearest_hit", &[]).unwrap().info;
        let images: Vec<&str> = info
            .bindings
            .iter()
            .filter(|b| b.kind == BindingKind::TexelImage)
            .map(|b| b.name.as_str())
            .collect();
        assert_eq!(
            images,
            ["Faces", "Vertices", "Materials", "Lights", "BvhNodes"],
            "the image blocks of test_nearest_hit"
        );
        let gscene = GpuScene::upload(gpu, &scene).unwrap();
        let frame = gpu.upload("frame", &[GpuFrame::new(&scene, &scene.camera.view(1.0), 1, 1, 1)]).unwrap();
        let rays = gpu.upload("rays", &[[0.0f32; 8]]).unwrap();
        let hits = gpu.buffer("hits", 4).unwrap();
        let plain = gpu.upload("plain nodes", &[0u32; 64]).unwrap();
        let texels = gpu.upload_texels("texel rays", &[[0u32; 4]; 2]).unwrap();
        let push = [1u32];
        let run = |swap: &[beamseg::gpu::Binding<'_>]| {
            let mut b = gscene.bind(&frame, &[("Rays", &rays), ("Hits", &hits)]);
            for s in swap {
                b.retain(|(n, _)| *n != s.0);
                b.push(*s);
            }
            run_shader(gpu, "test_nearest_hit", &b, bytemuck::cast_slice(&push), [1, 1, 1])
                .map_err(|e| e.to_string())
        };
        run(&[]).expect("the scene's own tables bind");
        let msg = run(&[("BvhNodes", &plain)]).expect_err("a plain buffer for an image block");
        for w in ["test_nearest_hit", "`BvhNodes`", "plain nodes", "reads an image"] {
            assert!(msg.contains(w), "the message {msg:?} does not name {w:?}");
        }
        let msg = run(&[("Rays", &texels)]).expect_err("a texel table for a buffer block");
        for w in ["`Rays`", "texel rays", "reads a buffer"] {
            assert!(msg.contains(w), "the message {msg:?} does not name {w:?}");
        }
    });
}

/// The packed 8-bit store's encoding (`pack_srgb8` in color.glsl, a polynomial with no `pow`),
/// on 2^20 + 7 linear values: every 2^-20 step of [0, 1], both sides of the linear segment's end,
/// and values outside [0, 1]. Claim: each channel is the exact sRGB level of its value (in `f64`),
/// rounded, except where the exact level lies within 0.0005 of a rounding edge, where it is one of
/// the two levels beside it; and that happens on few channels, so the test sees the encoding's
/// own accuracy and not one loose bound.
#[test]
fn packed_srgb_is_the_exact_encoding_off_rounding_edges() {
    let exact = |v: f32| {
        let x = f64::from(v).clamp(0.0, 1.0);
        255.0 * if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
    };
    let mut values: Vec<f32> = (0..=1u32 << 20).map(|i| i as f32 / (1u32 << 20) as f32).collect();
    let edge = 0.003_130_8f32;
    values.extend([edge.next_down(), edge, edge.next_up(), -0.5, -0.0, 1.5, f32::MAX]);
    with_gpu(|gpu| {
        let n = values.len();
        let input = gpu.upload("values", &values).unwrap();
        let packed = gpu.buffer("packed", 4 * n as u64).unwrap();
        let push = [n as u32];
        run_shader(
            gpu,
            "test_srgb",
            &[("Values", &input), ("Packed", &packed)],
            bytemuck::cast_slice(&push),
            [n as u32, 1, 1],
        )
        .unwrap();
        let got: Vec<u32> = packed.read_first(n);
        let (mut near_edge, mut wrong) = (0, Vec::new());
        for (i, &word) in got.iter().enumerate() {
            let channels = [values[i], values[(i + n / 2) % n], values[(i + n / 4) % n]];
            assert_eq!(word >> 24, 255, "value {}: alpha of {word:#010x}", values[i]);
            for (k, &v) in channels.iter().enumerate() {
                let level = exact(v);
                let byte = f64::from((word >> (8 * k)) & 255);
                let off_edge = (level.fract() - 0.5).abs() > 0.0005;
                near_edge += usize::from(!off_edge);
                let right = if off_edge { byte == level.round() } else { (byte - level).abs() < 1.0 };
                if !right {
                    wrong.push((v, level, byte));
                }
            }
        }
        assert!(
            wrong.is_empty(),
            "{} channels off (value, exact level, byte): {:?}",
            wrong.len(),
            &wrong[..wrong.len().min(8)]
        );
        assert!(near_edge * 200 < 3 * n, "{near_edge} of {} channels lie near a rounding edge", 3 * n);
    });
}
