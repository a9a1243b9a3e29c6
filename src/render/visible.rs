//! Level 1 by projection, for the ground truths and the trace fallback: the faces the eye sees
//! from their front are projected to the screen, and each face's pixel box, grown by a margin far
//! wider than `f32` rounding, is binned to the tracer's pixel blocks that it may cover. A block's
//! rays then find their first hits by testing only their bin's faces with the walk's own face
//! test (`shaders/trace_visible.comp`), and the nearest hit by the walk's tie rule does not depend
//! on which faces are tested as long as every face a ray hits is among them: so the image is the
//! BVH walk's bit for bit, without the first level's walks. Deeper levels are walked.

use super::layout::gpu_origin;
use super::tile::Tile;
use crate::glsl_constants::REFERENCE_PACKET;
use crate::scene::{Scene, View};
use glam::DVec3;
use rayon::prelude::*;
use std::ops::Range;

/// Most loop iterations one bin may cost its rays (a face, and each of its edges), past which its
/// block walks the BVH for its first level instead ([`WALKED`]): lavapipe stops an invocation's
/// loops after 65,535 iterations in all, and the deeper levels' walks need the rest
/// (`render::reference::SAMPLE_LEVELS_PER_BAND`).
pub const BIN_LOOP_BUDGET: u32 = 256;

/// The count of a bin whose block walks the BVH for its first level.
pub const WALKED: u32 = crate::glsl_constants::NO_LIST;

/// Pixels by which a face's projected box grows on each side, at the least: a ray through a
/// pixel centre is rounded to `f32` thousands of times less than a pixel's angle. A face with a
/// vertex near the eye grows by more (see `Projector::pixel_box`).
const MARGIN_PX: f64 = 0.25;

/// A bound on the angle (radians, relative to the coordinates' size over the vertex's distance)
/// by which the GPU's `f32` rounding of a vertex and of a ray moves a hit: sixteen units in the
/// last place.
const ROUNDING: f64 = 16.0 * f32::EPSILON as f64;

/// Distance of the eye from a face's plane, relative to the size of the coordinates the GPU
/// rounds, below which the face is taken as seen edge-on and put into every bin.
const EDGE_ON: f64 = 1e-5;

/// The faces that a tile's pixel blocks may see first, bin by bin: bin `by * per_row + bx` holds
/// the tile's pixels [4 bx, 4 bx + 4) x [2 by, 2 by + 2) (the tracer's packet block,
/// [`REFERENCE_PACKET`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceBins {
    /// Bins per row of the tile.
    pub per_row: u32,
    /// Rows of bins.
    pub rows: u32,
    /// Each bin's faces as (first, count) in [`FaceBins::faces`], row-major; count [`WALKED`]
    /// where the bin's block walks the BVH instead.
    pub ranges: Vec<[u32; 2]>,
    /// The bins' face ids, each bin's in ascending order.
    pub faces: Vec<u32>,
    /// Bins whose blocks walk the BVH for their first level (past [`BIN_LOOP_BUDGET`]).
    pub walked: usize,
}

impl FaceBins {
    /// The bin of the tile's pixel (x, y) (tile coordinates).
    pub fn bin_of(&self, x: u32, y: u32) -> usize {
        let [bw, bh] = REFERENCE_PACKET;
        (y / bh * self.per_row + x / bw) as usize
    }

    /// The faces of bin `bin`, or `None` where its block walks the BVH.
    pub fn faces_of(&self, bin: usize) -> Option<&[u32]> {
        let [first, count] = self.ranges[bin];
        (count != WALKED).then(|| &self.faces[first as usize..(first + count) as usize])
    }
}

/// Pixels by which a face's projected box grows on each side for renders of several samples a
/// pixel: their rays start anywhere within the pixel, up to half a pixel from its centre.
const SAMPLES_SPREAD_PX: f64 = 0.5;

/// The bins of `tile` of a `width` x `height` image of `scene` seen through `view`, for `samples` x
/// `samples` rays a pixel (1: through its centre; more: spread over the pixel).
pub fn bin_faces(
    scene: &Scene,
    view: &View,
    (width, height): (u32, u32),
    tile: &Tile,
    samples: u32,
) -> FaceBins {
    let [bw, bh] = REFERENCE_PACKET;
    let (per_row, rows) = (tile.width.div_ceil(bw), tile.height.div_ceil(bh));
    let spread = if samples > 1 { SAMPLES_SPREAD_PX } else { 0.0 };
    let projector = Projector { spread, ..Projector::new(scene, view, width, height) };
    // Each face's rectangle of bins, inclusive, or none.
    let rects: Vec<Option<[u32; 4]>> = scene
        .faces
        .par_iter()
        .map(|f| {
            let [c0, c1, r0, r1] = projector.pixel_box(&f.vertices, f.plane.normal, f.plane.d)?;
            let (x0, x1) = (c0.max(f64::from(tile.x)), c1.min(f64::from(tile.x + tile.width - 1)));
            let (y0, y1) = (r0.max(f64::from(tile.y)), r1.min(f64::from(tile.y + tile.height - 1)));
            (x0 <= x1 && y0 <= y1).then(|| {
                let (x0, x1) = (x0 as u32 - tile.x, x1 as u32 - tile.x);
                let (y0, y1) = (y0 as u32 - tile.y, y1 as u32 - tile.y);
                [x0 / bw, x1 / bw, y0 / bh, y1 / bh]
            })
        })
        .collect();
    // Bands of bin rows, counted and filled in parallel; each band scans every face's rectangle.
    let band_rows = rows.div_ceil(4 * rayon::current_num_threads() as u32).max(1);
    let bands: Vec<Range<u32>> =
        (0..rows).step_by(band_rows as usize).map(|r| r..(r + band_rows).min(rows)).collect();
    // Each bin's face count and loop cost.
    let tallies: Vec<Vec<[u32; 2]>> = bands
        .par_iter()
        .map(|band| {
            let mut t = vec![[0u32; 2]; ((band.end - band.start) * per_row) as usize];
            for_each_bin(&rects, band, per_row, |b, f| {
                let cost = 1 + scene.faces[f as usize].vertices.len() as u32;
                t[b] = [t[b][0] + 1, t[b][1].saturating_add(cost)];
            });
            t
        })
        .collect();
    let mut ranges = Vec::with_capacity((per_row * rows) as usize);
    let mut band_starts = Vec::with_capacity(bands.len());
    let mut total = 0u32;
    let mut walked = 0;
    for t in &tallies {
        band_starts.push(total);
        for &[count, cost] in t {
            if cost > BIN_LOOP_BUDGET {
                ranges.push([0, WALKED]);
                walked += 1;
            } else {
                ranges.push([total, 0]);
                total += count;
            }
        }
    }
    let mut faces = vec![0u32; total as usize];
    // Each band's faces are one run of `faces`, and its ranges one run of `ranges`.
    let mut face_runs = Vec::with_capacity(bands.len());
    let mut rest = faces.as_mut_slice();
    for (i, &start) in band_starts.iter().enumerate() {
        let end = band_starts.get(i + 1).copied().unwrap_or(total);
        let (run, tail) = rest.split_at_mut((end - start) as usize);
        face_runs.push((start, run));
        rest = tail;
    }
    ranges.par_chunks_mut((band_rows * per_row) as usize).zip(face_runs).zip(&bands).for_each(
        |((band_ranges, (start, run)), band)| {
            for_each_bin(&rects, band, per_row, |b, f| {
                let r = &mut band_ranges[b];
                if r[1] != WALKED {
                    run[(r[0] + r[1] - start) as usize] = f;
                    r[1] += 1;
                }
            });
        },
    );
    FaceBins { per_row, rows, ranges, faces, walked }
}

/// Calls `visit(bin, face)` for each bin of the band of bin rows `band` (its bins numbered from the
/// band's first row) that each face's rectangle of bins in `rects` covers, faces in id order.
fn for_each_bin(
    rects: &[Option<[u32; 4]>],
    band: &Range<u32>,
    per_row: u32,
    mut visit: impl FnMut(usize, u32),
) {
    for (f, rect) in rects.iter().enumerate() {
        let Some([bx0, bx1, by0, by1]) = *rect else { continue };
        for by in by0.max(band.start)..=by1.min(band.end - 1) {
            for bx in bx0..=bx1 {
                visit(((by - band.start) * per_row + bx) as usize, f as u32);
            }
        }
    }
}

/// The camera's projection of eye-relative points to pixel coordinates, and the bounds it
/// needs to stay conservative.
struct Projector {
    view: View,
    width: f64,
    height: f64,
    /// The GPU's coordinate origin, and the size of the eye's coordinates from it: the GPU
    /// rounds coordinates relative to it to `f32`.
    origin: DVec3,
    eye_size: f64,
    /// The view cone's slope: a primary ray's direction is within `cone` of the unit forward
    /// direction's length.
    cone: f64,
    /// Pixels per radian, at most, anywhere in the image.
    pixels_per_radian: f64,
    /// Pixels by which every box grows besides the margin (see [`SAMPLES_SPREAD_PX`]).
    spread: f64,
}

impl Projector {
    fn new(scene: &Scene, view: &View, width: u32, height: u32) -> Self {
        let cone = (1.0 + view.half_w * view.half_w + view.half_h * view.half_h).sqrt();
        let origin = gpu_origin(scene);
        Projector {
            view: *view,
            width: f64::from(width),
            height: f64::from(height),
            origin,
            eye_size: (view.eye - origin).abs().max_element(),
            cone,
            // An ndc unit is width / 2 pixels; an angle moves ndc by at most cone² / half-size.
            pixels_per_radian: cone
                * cone
                * (f64::from(width) / view.half_w).max(f64::from(height) / view.half_h)
                / 2.0,
            spread: 0.0,
        }
    }

    /// The pixel box [first column, last column, first row, last row] (whole numbers, maybe far
    /// outside the image) of the pixel centres whose primary rays may hit the face of `vertices`
    /// in the plane `normal · x = d`; `None` where none can (the eye behind its plane, or the face
    /// behind the eye).
    fn pixel_box(&self, vertices: &[DVec3], normal: DVec3, d: f64) -> Option<[f64; 4]> {
        let size = vertices
            .iter()
            .map(|v| (*v - self.origin).abs().max_element())
            .fold(self.eye_size, f64::max)
            .max(f64::MIN_POSITIVE);
        let edge_on = EDGE_ON * size;
        // A point of the face nearer the eye than `near` that a primary ray hits lies within the
        // view's cone, within near * cone of the eye: inside the edge-on band of its plane.
        let near = edge_on / (4.0 * self.cone);
        let rise = normal.dot(self.view.eye) - d;
        if rise < -edge_on {
            // One-sided for first hits: a ray from behind the plane never counts it.
            return None;
        }
        if rise <= edge_on {
            return Some([f64::MIN, f64::MAX, f64::MIN, f64::MAX]);
        }
        let camera = |v: DVec3| {
            let r = v - self.view.eye;
            DVec3::new(r.dot(self.view.right), r.dot(self.view.up), r.dot(self.view.forward))
        };
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        let mut nearest = f64::INFINITY;
        let mut take = |p: DVec3| {
            nearest = nearest.min(p.length());
            let x = p.x / (self.view.half_w * p.z);
            let y = p.y / (self.view.half_h * p.z);
            let col = ((x + 1.0) * self.width - 1.0) / 2.0;
            let row = ((1.0 - y) * self.height - 1.0) / 2.0;
            b = [b[0].min(col), b[1].max(col), b[2].min(row), b[3].max(row)];
        };
        // The polygon clipped to depth >= near (convex, so its projection is the hull of the
        // clipped vertices').
        let n = vertices.len();
        for i in 0..n {
            let (a, c) = (camera(vertices[i]), camera(vertices[(i + 1) % n]));
            if a.z >= near {
                take(a);
            }
            if (a.z >= near) != (c.z >= near) {
                let t = (near - a.z) / (c.z - a.z);
                take(a + (c - a) * t);
            }
        }
        if b[0] > b[1] {
            return None;
        }
        let m = MARGIN_PX + self.spread + ROUNDING * size / nearest * self.pixels_per_radian;
        Some([(b[0] - m).ceil(), (b[1] + m).floor(), (b[2] - m).ceil(), (b[3] + m).floor()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Plane;

    fn projector() -> Projector {
        Projector {
            view: View {
                eye: DVec3::ZERO,
                right: DVec3::X,
                up: DVec3::Y,
                forward: DVec3::NEG_Z,
                half_w: 1.0,
                half_h: 1.0,
            },
            width: 8.0,
            height: 8.0,
            origin: DVec3::ZERO,
            eye_size: 0.0,
            cone: 3f64.sqrt(),
            pixels_per_radian: 12.0,
            spread: 0.0,
        }
    }

    /// A square facing the eye at depth 2 spanning x, y in [0, 1]: ndc [0, 0.5], so columns
    /// 3.5..5.5 of 8, the centres 4 and 5 within a quarter pixel of it; rows 1.5..3.5, upside down.
    #[test]
    fn a_face_in_front_projects_to_its_box_and_the_margin() {
        let p = projector();
        let v = [
            DVec3::new(0.0, 0.0, -2.0),
            DVec3::new(1.0, 0.0, -2.0),
            DVec3::new(1.0, 1.0, -2.0),
            DVec3::new(0.0, 1.0, -2.0),
        ];
        let front = Plane { normal: DVec3::Z, d: -2.0 };
        assert_eq!(p.pixel_box(&v, front.normal, front.d), Some([4.0, 5.0, 2.0, 3.0]));
        let back = Plane { normal: DVec3::NEG_Z, d: 2.0 };
        assert_eq!(p.pixel_box(&v, back.normal, back.d), None, "seen from behind");
        let behind: Vec<DVec3> = v.iter().map(|q| DVec3::new(q.x, q.y, 2.0)).collect();
        assert_eq!(p.pixel_box(&behind, DVec3::NEG_Z, -2.0), None, "behind the eye");
    }

    /// A floor under the eye that reaches behind it: clipped at the near depth, its box reaches
    /// down past the image; a plane through the eye goes to every bin.
    #[test]
    fn faces_reaching_behind_the_eye_are_clipped_and_edge_on_ones_go_everywhere() {
        let p = projector();
        let floor = [
            DVec3::new(-5.0, -1.0, 5.0),
            DVec3::new(5.0, -1.0, 5.0),
            DVec3::new(5.0, -1.0, -5.0),
            DVec3::new(-5.0, -1.0, -5.0),
        ];
        let b = p.pixel_box(&floor, DVec3::Y, -1.0).expect("the floor is seen");
        assert!(b[0] < 0.0 && b[1] > 7.0 && b[3] > 7.0, "{b:?}");
        // Its far edge at depth 5 is 0.2 below the centre in ndc: row 4.3.
        assert_eq!(b[2], 5.0, "the far edge: {b:?}");
        let wall = [DVec3::new(0.0, -1.0, -1.0), DVec3::new(0.0, 1.0, -1.0), DVec3::new(0.0, 1.0, -3.0)];
        assert_eq!(p.pixel_box(&wall, DVec3::X, 0.0), Some([f64::MIN, f64::MAX, f64::MIN, f64::MAX]));
    }

    /// Bins of a 9 x 5 tile at (2, 1) of a 16 x 8 image: 3 x 3 bins of 4 x 2 pixels (the last
    /// ones partial). Claim: a face lands in exactly the bins its box covers, in id order.
    #[test]
    fn faces_land_in_the_bins_their_boxes_cover() {
        let tile = Tile { x: 2, y: 1, width: 9, height: 5 };
        let text = r#"
            [camera]
            eye = [0.0, 0.0, 0.0]
            look_at = [0.0, 0.0, -1.0]
            fov = 90.0
            [material.m]
            type = "diffuse"
            [[object]]
            type = "quad"
            material = "m"
            vertices = [[-0.5, -0.5, -4.0], [0.5, -0.5, -4.0], [0.5, 0.5, -4.0], [-0.5, 0.5, -4.0]]
            [[object]]
            type = "quad"
            material = "m"
            vertices = [[-9.0, -9.0, -4.0], [9.0, -9.0, -4.0], [9.0, 9.0, -4.0], [-9.0, 9.0, -4.0]]
        "#;
        let scene = crate::scene::parse_scene(text, std::path::Path::new("bins.toml")).expect("scene");
        let bins = bin_faces(&scene, &scene.camera.view(2.0), (16, 8), &tile, 1);
        assert_eq!((bins.per_row, bins.rows), (3, 3));
        for b in 0..9 {
            let f = bins.faces_of(b).expect("listed");
            assert!(f.windows(2).all(|w| w[0] < w[1]) && f.contains(&1), "bin {b}: {f:?}");
        }
        // The small quad: ndc x in [-0.0625, 0.0625], y in [-0.125, 0.125]: the centres of
        // columns 7..8 and rows 3..4 of the image, 5..6 and 2..3 of the tile, all in the middle bin.
        let with_small: Vec<usize> =
            (0..9).filter(|&b| bins.faces_of(b).is_some_and(|f| f.contains(&0))).collect();
        assert_eq!(with_small, vec![4], "{bins:?}");
        assert_eq!(bins.bin_of(4, 2), 4);
        assert_eq!(bins.walked, 0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// Random triangles around the eye (some reaching behind it, some grazing it) seen by a
        /// camera turned at random, at 24 x 18 in tiles of 10 x 7, with 1 to 3 x 3 samples a
        /// pixel. Claim: every face a sample's primary ray hits from the front (the f64 twin's
        /// test) is in its pixel's bin, unless the bin walks the BVH.
        #[test]
        fn every_face_a_primary_ray_hits_is_in_its_pixels_bin(
            tris in proptest::collection::vec(proptest::array::uniform9(-3.0f64..3.0), 1..14),
            look in proptest::array::uniform3(-1.0f64..1.0),
            fov in 20.0f64..120.0,
            samples in 1u32..4,
        ) {
            use crate::trace::{intersect_face, Ray};
            proptest::prop_assume!(look.iter().map(|x| x.abs()).sum::<f64>() > 0.1 && look[1].abs() < 0.9);
            let mut text = format!(
                "[camera]\neye = [0.0, 0.0, 0.0]\nlook_at = [{}, {}, {}]\nfov = {fov}\n[material.m]\ntype = \"diffuse\"\n",
                look[0], look[1], look[2]
            );
            for t in &tris {
                text += &format!(
                    "[[object]]\ntype = \"quad\"\nmaterial = \"m\"\nvertices = [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]\n",
                    t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]
                );
            }
            let Ok(scene) = crate::scene::parse_scene(&text, std::path::Path::new("random.toml")) else {
                return Ok(()); // a degenerate triangle
            };
            let (w, h) = (24u32, 18u32);
            let view = scene.camera.view(f64::from(w) / f64::from(h));
            for tile in super::super::tile::grid(w, h, (10, 7)) {
                let bins = bin_faces(&scene, &view, (w, h), &tile, samples);
                for (y, x) in tile.rows().flat_map(|y| tile.columns().map(move |x| (y, x))) {
                    let Some(listed) = bins.faces_of(bins.bin_of(x - tile.x, y - tile.y)) else { continue };
                    for k in 0..samples * samples {
                        // Sample k of pixel (x, y), where the shaders' sample_ndc puts it.
                        let (n, sx, sy) = (f64::from(samples), f64::from(k % samples), f64::from(k / samples));
                        let ndc = glam::DVec2::new(
                            (f64::from(2 * x + 1) - f64::from(w) + (2.0 * sx + 1.0 - n) / n) / f64::from(w),
                            (f64::from(h) - f64::from(2 * y + 1) - (2.0 * sy + 1.0 - n) / n) / f64::from(h),
                        );
                        let ray = Ray { origin: view.eye, dir: view.ray_dir(ndc) };
                        for (i, f) in scene.faces.iter().enumerate() {
                            if intersect_face(&ray, &f.vertices, f.plane.normal, true).is_some_and(|hit| hit.t > 0.0) {
                                proptest::prop_assert!(
                                    listed.contains(&(i as u32)),
                                    "sample ({sx}, {sy}) of {samples}² of pixel ({x}, {y}) of tile {tile:?} hits face {i} {:?}, not in its bin {listed:?}",
                                    f.vertices
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
