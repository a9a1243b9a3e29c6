//! Decoding fuzzer bytes into a small valid scene, and the invariants a segmentation must meet.
//!
//! Shared by `segment_small.rs` and by the regression tests made from minimised inputs (none yet:
//! see fuzz/README.md; they include this file with `#[path]`), so an input replays bit-identically
//! as a plain test. Uses only `beamseg` and
//! `glam`.
//!
//! Layout (bytes past the end read as 0):
//! * `b0`: `max_level = 1 + b0 % 4`; bit 2 (`0x04`): fine jitter on every coordinate; bits 3-5:
//!   the aspect ratio ([`aspect`]); bits 6-7: the floor ([`min_piece_area`]).
//! * camera: eye (3 coordinates), look_at (3), `fov = 10 + b % 160` degrees, up choice
//!   (`b % 4`: +y, +x, +z, or 3 more coordinates). Cameras the loader would reject are skipped.
//! * `1 + b % 4` objects, each `kind = b % 5`: 0 axis-aligned box, 1 rotated box (3 angle bytes,
//!   multiples of 2π/256, 0 included), 2 one-sided quad `c ± u ± v`, 3 rotated prism over a convex
//!   n-gon, 4 rotated bipyramid over a convex n-gon (a closed convex polyhedron of triangles).
//!   Prism and bipyramid: 3 angle bytes, centre, `n = 3 + b % 6`, radius `(1 + b % 32) / 8`, then
//!   per vertex an angle-jitter byte (the angles stay increasing, so the n-gon stays convex), then
//!   the height (prism) or the two apex heights (bipyramid) `(1 + b % 32) / 16`, then a mask byte
//!   whose bit 0 makes the side faces mirrors and bit 1 the caps. Box: centre (3 coordinates),
//!   half-extents `(1 + b % 64) / 16` each, then a mask byte: bit i makes face i (-x, +x, -y, +y,
//!   -z, +z) a mirror. Quad: centre, u, v (coordinates halved), then a byte whose bit 0 makes it
//!   a mirror. Quads with `|u × v| < 1e-3` are dropped; scenes with no face are skipped.
//! * A coordinate is `(b as i8) / 16` in `[-8, 8)` (a coarse grid, so faces often touch, share
//!   planes or line up with the eye), plus `(b' as i8) / 4096` from a second byte when jittering.

use beamseg::scene::{Camera, Scene};
use beamseg::segment::{testing, RegionTree};
use glam::{DMat3, DVec3, EulerRot};

/// Reads bytes, then zeros.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    jitter: bool,
}

impl Reader<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    fn coord(&mut self) -> f64 {
        let mut x = (self.u8() as i8) as f64 / 16.0;
        if self.jitter {
            x += (self.u8() as i8) as f64 / 4096.0;
        }
        x
    }

    fn vec3(&mut self) -> DVec3 {
        DVec3::new(self.coord(), self.coord(), self.coord())
    }

    fn angle(&mut self) -> f64 {
        self.u8() as f64 * (std::f64::consts::TAU / 256.0)
    }
}

/// The camera checks of the scene loader (`scene/load/tables.rs`), so that only loadable cameras are used.
fn camera_ok(c: &Camera) -> bool {
    let dir = c.look_at - c.eye;
    let scale = c.eye.abs().max_element().max(c.look_at.abs().max_element());
    if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) || !dir.length().is_finite() {
        return false;
    }
    if dir.length() <= 1e-12 * scale || dir.length() == 0.0 || c.up.length() == 0.0 {
        return false;
    }
    dir.normalize().cross(c.up.normalize()).length() > 1e-9
}

/// The aspect ratio (width / height) encoded by bits 3-5 of the first byte.
pub fn aspect(data: &[u8]) -> f64 {
    const ASPECTS: [f64; 8] = [1.0, 4.0 / 3.0, 16.0 / 9.0, 0.5, 2.39, 1.0 / 3.0, 3.0, 0.75];
    ASPECTS[usize::from((data.first().copied().unwrap_or(0) >> 3) & 7)]
}

/// The segmentation's floor (`SegmentParams::min_piece_area`) encoded by bits 6-7 of the first
/// byte: none, or a piece of 1, 16 or 256 pixels of a 256 x 256 image.
pub fn min_piece_area(data: &[u8]) -> f64 {
    const FLOORS: [f64; 4] = [0.0, 1.0 / 65536.0, 16.0 / 65536.0, 256.0 / 65536.0];
    FLOORS[usize::from(data.first().copied().unwrap_or(0) >> 6)]
}

/// The faces of a convex n-gon (radius-jittered angles) around `c` in the plane spanned by the
/// first two columns of `rot`, extruded along the third (`tops`: one height, a prism) or coned to
/// two apexes (`tops`: two heights, a bipyramid); outward and counter-clockwise from outside.
fn ngon_solid(r: &mut Reader<'_>, rot: DMat3, c: DVec3, tops: usize) -> Vec<(Vec<DVec3>, bool)> {
    let n = 3 + (r.u8() % 6) as usize;
    let radius = (1 + r.u8() % 32) as f64 / 8.0;
    let step = std::f64::consts::TAU / n as f64;
    // Angle k lies in [k step, (k + 0.75) step): increasing, less than a half turn apart.
    let ring: Vec<DVec3> = (0..n)
        .map(|k| {
            let a = (k as f64 + 0.75 * f64::from(r.u8()) / 256.0) * step;
            c + rot * DVec3::new(radius * a.cos(), radius * a.sin(), 0.0)
        })
        .collect();
    let axis = rot * DVec3::Z;
    let heights: Vec<f64> = (0..tops).map(|_| (1 + r.u8() % 32) as f64 / 16.0).collect();
    let mut faces = Vec::new();
    if tops == 1 {
        let up: Vec<DVec3> = ring.iter().map(|&p| p + axis * heights[0]).collect();
        faces.push((ring.iter().rev().copied().collect(), true));
        faces.push((up.clone(), true));
        for k in 0..n {
            let l = (k + 1) % n;
            faces.push((vec![ring[k], ring[l], up[l], up[k]], false));
        }
    } else {
        let (top, bottom) = (c + axis * heights[0], c - axis * heights[1]);
        for k in 0..n {
            let l = (k + 1) % n;
            faces.push((vec![ring[k], ring[l], top], false));
            faces.push((vec![ring[l], ring[k], bottom], true));
        }
    }
    faces
}

/// The scene and level encoded by `data`, or `None` for an input that encodes no valid scene.
pub fn decode(data: &[u8]) -> Option<(Scene, u32)> {
    let mut r = Reader { data, pos: 0, jitter: false };
    let b0 = r.u8();
    let level = 1 + (b0 % 4) as u32;
    r.jitter = b0 & 0x04 != 0;
    let eye = r.vec3();
    let look_at = r.vec3();
    let fov = 10.0 + (r.u8() % 160) as f64;
    let up = match r.u8() % 4 {
        0 => DVec3::Y,
        1 => DVec3::X,
        2 => DVec3::Z,
        _ => r.vec3(),
    };
    let camera = Camera { eye, look_at, up, fov_y_deg: fov };
    if !camera_ok(&camera) {
        return None;
    }
    let mut scene = testing::empty_scene(camera);
    scene.settings.max_level = level;
    let n_objects = 1 + r.u8() % 4;
    for _ in 0..n_objects {
        let kind = r.u8() % 5;
        if kind >= 3 {
            let (a, b, c) = (r.angle(), r.angle(), r.angle());
            let rot = DMat3::from_euler(EulerRot::YXZ, a, b, c);
            let centre = r.vec3();
            let faces = ngon_solid(&mut r, rot, centre, if kind == 3 { 1 } else { 2 });
            let mask = r.u8();
            let faces = faces
                .into_iter()
                .map(|(v, cap)| {
                    let mirror = if cap { mask & 2 != 0 } else { mask & 1 != 0 };
                    testing::face(v, if mirror { testing::MIRROR } else { testing::GREY })
                })
                .collect();
            testing::push_object(&mut scene, if kind == 3 { "prism" } else { "polyhedron" }, faces);
            continue;
        }
        if kind == 2 {
            let c = r.vec3();
            let u = r.vec3() * 0.5;
            let v = r.vec3() * 0.5;
            let m = if r.u8() & 1 != 0 { testing::MIRROR } else { testing::GREY };
            if u.cross(v).length() >= 1e-3 {
                testing::add_quad(&mut scene, c, u, v, m);
            }
            continue;
        }
        let rot = if kind == 1 {
            let (a, b, c) = (r.angle(), r.angle(), r.angle());
            DMat3::from_euler(EulerRot::YXZ, a, b, c)
        } else {
            DMat3::IDENTITY
        };
        let c = r.vec3();
        let h = DVec3::new(
            (1 + r.u8() % 64) as f64 / 16.0,
            (1 + r.u8() % 64) as f64 / 16.0,
            (1 + r.u8() % 64) as f64 / 16.0,
        );
        let mask = r.u8();
        let mut mats = [testing::GREY; 6];
        for (i, m) in mats.iter_mut().enumerate() {
            if mask & (1 << i) != 0 {
                *m = testing::MIRROR;
            } else if mask & 0x40 != 0 {
                *m = if i % 2 == 0 { testing::RED } else { testing::BLUE };
            }
        }
        testing::add_box(&mut scene, c, h, rot, mats);
    }
    if scene.faces.is_empty() {
        return None;
    }
    Some((scene, level))
}

/// Side of the pixel-centre grid the exactly-once coverage is checked on.
pub const GRID: u32 = 32;

/// The invariants of a segmentation: every line, area, bounding box, interior point and polygon
/// coordinate finite; each centre of a `GRID` x `GRID` pixel grid in exactly one piece (by brute
/// force), and the BSP of cuts finding that same piece.
pub fn check_tree(tree: &RegionTree) -> Result<(), String> {
    for (i, l) in tree.lines.iter().enumerate() {
        if !(l.a.is_finite() && l.b.is_finite() && l.c.is_finite()) {
            return Err(format!("line {i} not finite: {l:?}"));
        }
    }
    for (i, g) in tree.regions.iter().enumerate() {
        let fin =
            g.area.is_finite() && g.bbox.0.is_finite() && g.bbox.1.is_finite() && g.interior.is_finite();
        if !fin {
            return Err(format!(
                "region {i} not finite: area {} bbox {:?} interior {:?}",
                g.area, g.bbox, g.interior
            ));
        }
    }
    for (i, p) in tree.pieces.iter().enumerate() {
        let fin = p.area.is_finite()
            && p.bbox.0.is_finite()
            && p.bbox.1.is_finite()
            && p.polygon.iter().all(|v| v.is_finite());
        if !fin {
            return Err(format!(
                "piece {i} not finite: area {} bbox {:?} polygon {:?}",
                p.area, p.bbox, p.polygon
            ));
        }
    }
    for j in 0..GRID {
        for i in 0..GRID {
            let (x, y) = beamseg::geometry::pixel_centre_f32(i, j, GRID, GRID);
            let hits = tree.pieces_containing(x, y);
            if hits.len() != 1 {
                return Err(format!(
                    "pixel ({i}, {j}) = ({x}, {y}) is in {} pieces {hits:?} (of {})",
                    hits.len(),
                    tree.pieces.len()
                ));
            }
            let c = tree.classify(x, y);
            if c != hits[0] {
                return Err(format!(
                    "pixel ({i}, {j}) = ({x}, {y}): BSP of cuts gives piece {c}, brute force {}",
                    hits[0]
                ));
            }
        }
    }
    Ok(())
}
