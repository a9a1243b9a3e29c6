//! Programmatic scenes for tests and benchmarks: boxes as six counter-clockwise quads with outward
//! normals, mirror quads, the cube-on-a-mirror scene, seeded random scenes and large face counts.
//! Not used by the renderer, and compiled only for the unit tests and with the `testing` feature,
//! which the integration tests, benches and fuzz targets turn on (the crate is its own
//! dev-dependency with that feature): the library a user builds does not carry it. Shared
//! vertices are computed once, so neighbouring faces hold bit-identical corners, as the loader's
//! boxes do.

use crate::scene::{Camera, Face, Light, Material, ObjectInfo, Plane, Scene, Settings};
use glam::{DMat3, DVec3};

/// Material index of the grey diffuse material of every test scene.
pub const GREY: usize = 0;
/// Material index of the mirror material of every test scene.
pub const MIRROR: usize = 1;
/// Material index of a red diffuse material.
pub const RED: usize = 2;
/// Material index of a blue diffuse material.
pub const BLUE: usize = 3;

/// A small deterministic generator (SplitMix64), so that this module needs no dev-dependency.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in `[lo, hi]`.
    pub fn int(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next_u64() % (hi - lo + 1)
    }

    /// A random unit vector.
    pub fn dir(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// A scene with no faces yet: grey, mirror, red and blue materials, one light, `max_level` 4.
pub fn empty_scene(camera: Camera) -> Scene {
    let diffuse = |name: &str, color: DVec3| Material::diffuse(name.into(), color);
    Scene {
        camera,
        settings: Settings { max_level: 4, ambient: DVec3::splat(0.1), background: DVec3::ZERO },
        lights: vec![Light {
            position: DVec3::new(5.0, 10.0, 7.0),
            intensity: DVec3::splat(100.0),
            shadows: false,
        }],
        materials: vec![
            diffuse("grey", DVec3::splat(0.7)),
            Material {
                name: "mirror".into(),
                color: DVec3::ZERO,
                kd: 0.0,
                ks: 0.9,
                tint: DVec3::ONE,
                fresnel: false,
                glass: None,
            },
            diffuse("red", DVec3::new(0.8, 0.1, 0.1)),
            diffuse("blue", DVec3::new(0.1, 0.2, 0.8)),
        ],
        faces: Vec::new(),
        objects: Vec::new(),
        warnings: Vec::new(),
        sources: Vec::new(),
    }
}

/// A face from counter-clockwise vertices, with its plane from Newell's normal.
pub fn face(vertices: Vec<DVec3>, material: usize) -> Face {
    let n = vertices.len();
    let mut normal = DVec3::ZERO;
    for i in 0..n {
        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
        normal += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    let normal = normal.normalize();
    let c = vertices.iter().copied().sum::<DVec3>() / n as f64;
    Face { plane: Plane { normal, d: normal.dot(c) }, vertices, material, object: 0 }
}

/// Appends faces as one object.
pub fn push_object(scene: &mut Scene, kind: &str, faces: Vec<Face>) {
    let oi = scene.objects.len();
    let first_face = scene.faces.len();
    let count = faces.len();
    scene.faces.extend(faces.into_iter().map(|mut f| {
        f.object = oi;
        f
    }));
    scene.objects.push(ObjectInfo {
        name: format!("{kind}#{oi}"),
        kind: kind.into(),
        first_face,
        face_count: count,
        convex_solid: false,
    });
}

/// Appends a box with centre `c`, half-extents `h`, rotated by `rot` (orthogonal, det +1), with
/// materials per face in the order -x, +x, -y, +y, -z, +z.
pub fn add_box(scene: &mut Scene, c: DVec3, h: DVec3, rot: DMat3, materials: [usize; 6]) {
    let corner = |i: usize, j: usize, k: usize| {
        let s = DVec3::new(
            if i == 1 { 1.0 } else { -1.0 },
            if j == 1 { 1.0 } else { -1.0 },
            if k == 1 { 1.0 } else { -1.0 },
        );
        c + rot * (h * s)
    };
    let mut p = [[[DVec3::ZERO; 2]; 2]; 2];
    for (i, pi) in p.iter_mut().enumerate() {
        for (j, pij) in pi.iter_mut().enumerate() {
            for (k, v) in pij.iter_mut().enumerate() {
                *v = corner(i, j, k);
            }
        }
    }
    let q = |a: [usize; 3], b: [usize; 3], cc: [usize; 3], d: [usize; 3]| {
        [a, b, cc, d].iter().map(|&[i, j, k]| p[i][j][k]).collect::<Vec<_>>()
    };
    let faces = vec![
        face(q([0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]), materials[0]),
        face(q([1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]), materials[1]),
        face(q([0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]), materials[2]),
        face(q([0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]), materials[3]),
        face(q([0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]), materials[4]),
        face(q([0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]), materials[5]),
    ];
    push_object(scene, "box", faces);
}

/// Appends a one-sided quad `c ± u ± v`, facing `u × v`.
pub fn add_quad(scene: &mut Scene, c: DVec3, u: DVec3, v: DVec3, material: usize) {
    push_object(scene, "quad", vec![face(vec![c - u - v, c + u - v, c + u + v, c - u + v], material)]);
}

/// Rotation by `angle` radians about the y axis.
pub fn rot_y(angle: f64) -> DMat3 {
    DMat3::from_rotation_y(angle)
}

/// The paper's cube on a mirror plate: a unit cube standing on a 4 x 0.2 x 4 plate whose top is a
/// mirror, seen from above at an angle so that three cube faces and three plate faces show.
pub fn cube_mirror() -> Scene {
    let mut s = empty_scene(Camera {
        eye: DVec3::new(3.2, 2.6, 4.1),
        look_at: DVec3::new(0.0, 0.2, 0.0),
        up: DVec3::Y,
        fov_y_deg: 50.0,
    });
    add_box(
        &mut s,
        DVec3::new(0.0, -0.1, 0.0),
        DVec3::new(2.0, 0.1, 2.0),
        DMat3::IDENTITY,
        [GREY, GREY, GREY, MIRROR, GREY, GREY],
    );
    add_box(
        &mut s,
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::splat(0.5),
        rot_y(0.3),
        [RED, RED, BLUE, BLUE, GREY, GREY],
    );
    s
}

/// Two parallel mirror walls facing each other with a box between them (a hall of mirrors).
pub fn two_mirrors() -> Scene {
    let mut s = empty_scene(Camera {
        eye: DVec3::new(0.6, 1.2, 2.8),
        look_at: DVec3::new(-0.4, 0.8, -1.0),
        up: DVec3::Y,
        fov_y_deg: 55.0,
    });
    add_quad(
        &mut s,
        DVec3::new(0.0, 1.0, -3.0),
        DVec3::new(2.5, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        MIRROR,
    );
    add_quad(
        &mut s,
        DVec3::new(0.0, 1.0, 3.5),
        DVec3::new(-2.5, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        MIRROR,
    );
    add_box(&mut s, DVec3::new(0.0, -0.1, 0.25), DVec3::new(2.5, 0.1, 3.25), DMat3::IDENTITY, [GREY; 6]);
    add_box(
        &mut s,
        DVec3::new(-0.3, 0.4, 0.0),
        DVec3::new(0.3, 0.4, 0.3),
        rot_y(0.5),
        [RED, RED, RED, BLUE, RED, RED],
    );
    s
}

/// A closed room whose walls and ceiling are inward-facing mirrors, with a diffuse floor and a
/// box, the eye inside: every ray reflects until it reaches the floor or the box (a hall of
/// mirrors with a region count that keeps growing with the level).
pub fn mirror_room() -> Scene {
    let mut s = empty_scene(Camera {
        eye: DVec3::new(0.3, 0.2, 1.5),
        look_at: DVec3::new(-1.0, -0.3, -2.0),
        up: DVec3::Y,
        fov_y_deg: 60.0,
    });
    add_box(
        &mut s,
        DVec3::ZERO,
        DVec3::new(2.0, 1.5, 2.5),
        DMat3::IDENTITY,
        [MIRROR, MIRROR, GREY, MIRROR, MIRROR, MIRROR],
    );
    for f in &mut s.faces {
        f.vertices.reverse();
        f.plane = Plane { normal: -f.plane.normal, d: -f.plane.d };
    }
    add_box(&mut s, DVec3::new(-0.5, -1.0, -0.5), DVec3::splat(0.4), rot_y(0.5), [RED; 6]);
    s
}

/// A seeded random scene: `n_boxes` boxes (some faces mirrors) and `n_mirrors` mirror quads in a
/// 10-unit cube, a floor, and a camera outside looking at the middle.
pub fn boxes_scene(seed: u64, n_boxes: usize, n_mirrors: usize) -> Scene {
    let mut rng = Rng::new(seed);
    // Above the floor (from below, its underside would fill the screen).
    let d = rng.dir();
    let eye = DVec3::new(d.x, d.y.abs() * 0.9 + 0.1, d.z).normalize() * rng.range(9.0, 16.0)
        + DVec3::new(0.0, 1.0, 0.0);
    let look_at = DVec3::new(rng.range(-1.5, 1.5), rng.range(-1.0, 1.5), rng.range(-1.5, 1.5));
    let dir = (look_at - eye).normalize();
    let up = if dir.y.abs() > 0.95 { DVec3::Z } else { DVec3::Y };
    let mut s = empty_scene(Camera { eye, look_at, up, fov_y_deg: rng.range(35.0, 75.0) });
    add_box(
        &mut s,
        DVec3::new(0.0, -5.2, 0.0),
        DVec3::new(6.0, 0.2, 6.0),
        DMat3::IDENTITY,
        [GREY, GREY, GREY, GREY, GREY, GREY],
    );
    for _ in 0..n_boxes {
        let c = DVec3::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let h = DVec3::new(rng.range(0.2, 1.5), rng.range(0.2, 1.5), rng.range(0.2, 1.5));
        let rot = DMat3::from_axis_angle(rng.dir(), rng.range(0.0, std::f64::consts::PI));
        let mut m = [GREY; 6];
        for mi in &mut m {
            *mi = match rng.int(0, 9) {
                0..=1 => MIRROR,
                2..=4 => RED,
                5..=6 => BLUE,
                _ => GREY,
            };
        }
        add_box(&mut s, c, h, rot, m);
    }
    for _ in 0..n_mirrors {
        let c = DVec3::new(rng.range(-4.0, 4.0), rng.range(-3.0, 4.0), rng.range(-4.0, 4.0));
        // Face the mirror roughly towards the scene centre so that it shows something.
        let n = ((-c).normalize_or(DVec3::Y) + rng.dir() * 0.7).normalize_or(DVec3::Y);
        let a = n.any_orthonormal_vector();
        let b = n.cross(a);
        add_quad(&mut s, c, a * rng.range(0.8, 2.5), b * rng.range(0.8, 2.5), MIRROR);
    }
    s
}

/// Boxes on a square grid with about `n_faces` faces, seen from a low camera along the rows, so
/// that the front rows hide most of the others (the scaling benchmark: time should follow the
/// visible regions, not the face count).
pub fn grid_scene(n_faces: usize) -> Scene {
    let n_boxes = (n_faces / 6).max(1);
    let side = (n_boxes as f64).sqrt().ceil() as usize;
    let mut s = empty_scene(Camera {
        eye: DVec3::new(-3.0, 1.6, -3.0),
        look_at: DVec3::new(side as f64, 0.0, side as f64),
        up: DVec3::Y,
        fov_y_deg: 50.0,
    });
    let mut rng = Rng::new(n_faces as u64);
    let mut made = 0;
    'outer: for i in 0..side {
        for j in 0..side {
            if made == n_boxes {
                break 'outer;
            }
            let hgt = rng.range(0.3, 1.2);
            let c = DVec3::new(i as f64 * 2.0, hgt, j as f64 * 2.0);
            let m = if rng.int(0, 4) == 0 { MIRROR } else { GREY };
            add_box(
                &mut s,
                c,
                DVec3::new(0.6, hgt, 0.6),
                rot_y(rng.range(0.0, 1.5)),
                [m, GREY, GREY, RED, GREY, BLUE],
            );
            made += 1;
        }
    }
    s
}

/// `scene` with every vertex coordinate and the eye moved by up to `rel * extent`, the same offset
/// for bit-identical vertices (so shared corners stay shared); face planes are recomputed.
pub fn perturbed(scene: &Scene, rel: f64, seed: u64) -> Scene {
    let ext = scene.extent();
    let jitter = |p: DVec3| {
        let mut h = seed;
        for c in p.to_array() {
            h = h.wrapping_mul(0x100_0000_01B3).wrapping_add(c.to_bits());
        }
        let mut r = Rng::new(h);
        p + DVec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0)) * (rel * ext)
    };
    let mut s = scene.clone();
    s.camera.eye = jitter(s.camera.eye);
    for f in &mut s.faces {
        let g = face(f.vertices.iter().map(|v| jitter(*v)).collect(), f.material);
        f.vertices = g.vertices;
        f.plane = g.plane;
    }
    s
}
