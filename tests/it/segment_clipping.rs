//! Clipping properties: splitting a convex piece by a cut line conserves area
//! (`area(inside) + area(outside) = area(piece)` to 1e-12 relative), never yields a negative or NaN
//! area, and leaves both parts convex and on their own side; and the leaf pieces of real
//! segmentations are convex and tile the screen.

use crate::common;

use beamseg::geometry::polygon::{area, bbox, is_convex_ccw, signed_area, split};
use beamseg::geometry::{line_through, CutLine};
use beamseg::segment::{segment, testing, SegmentParams};
use glam::DVec2;
use proptest::prelude::*;

/// A convex polygon: `n` points on an ellipse with centre `c`, radii `r`, rotation `rot`, at
/// sorted random angles (counter-clockwise).
fn ellipse_polygon(c: DVec2, r: DVec2, rot: f64, mut angles: Vec<f64>) -> Vec<DVec2> {
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    let (s, co) = rot.sin_cos();
    angles
        .into_iter()
        .map(|t| {
            let p = DVec2::new(r.x * t.cos(), r.y * t.sin());
            c + DVec2::new(co * p.x - s * p.y, s * p.x + co * p.y)
        })
        .collect()
}

/// Convex polygons with radii in `[r_min, 1]` anywhere in the screen, at least `roundness` times
/// their bounding-box diagonal squared in area.
fn polygons(r_min: f64, roundness: f64) -> impl Strategy<Value = Vec<DVec2>> {
    (
        (-1.0f64..1.0, -1.0f64..1.0),
        (r_min..1.0, r_min..1.0),
        0.0f64..std::f64::consts::PI,
        prop::collection::vec(0.0f64..std::f64::consts::TAU, 3..12),
    )
        .prop_map(|((cx, cy), (rx, ry), rot, angles)| {
            ellipse_polygon(DVec2::new(cx, cy), DVec2::new(rx, ry), rot, angles)
        })
        .prop_filter("polygon must not be too thin", move |p| {
            let (lo, hi) = bbox(p);
            p.len() >= 3 && signed_area(p) > roundness * (hi - lo).length_squared()
        })
}

/// Pieces of a screen: radii from 0.02, not slivers. For these the identity holds to 1e-12
/// relative; its error is the rounding of the crossing points to representable coordinates,
/// about `eps * |coordinate| * edge length`, which is below 1e-12 of the area for such pieces.
fn polygon_strategy() -> impl Strategy<Value = Vec<DVec2>> {
    polygons(0.02, 0.05)
}

/// A line through a point of the polygon's box, in direction `angle`, so that most lines cut.
fn line_across(poly: &[DVec2], t: f64, angle: f64) -> CutLine {
    let (lo, hi) = bbox(poly);
    let o = lo + (hi - lo) * t;
    line_through(o, o + DVec2::new(angle.cos(), angle.sin())).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_split_conserves_area_and_keeps_both_parts_convex(
        poly in polygon_strategy(),
        t in 0.0f64..1.0,
        angle in 0.0f64..std::f64::consts::TAU,
    ) {
        let line = line_across(&poly, t, angle);
        let (lo, hi) = bbox(&poly);
        let s = split(&poly, &line);
        let (a, ap, an) = (area(&poly), area(&s.pos), area(&s.neg));
        prop_assert!(ap >= 0.0 && an >= 0.0 && !ap.is_nan() && !an.is_nan(), "areas {ap} {an}");
        prop_assert!((ap + an - a).abs() <= 1e-12 * a, "area {a} split into {ap} + {an}: off by {:e} relative", (ap + an - a) / a);
        for part in [&s.pos, &s.neg] {
            prop_assert!(part.is_empty() || is_convex_ccw(part, 1e-12), "part {part:?} is not convex");
            prop_assert!(part.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
        }
        let scale = (hi - lo).length();
        prop_assert!(s.pos.iter().all(|p| line.eval_f64(*p) >= -1e-12 * scale), "true part crosses the line");
        prop_assert!(s.neg.iter().all(|p| line.eval_f64(*p) <= 1e-12 * scale), "false part crosses the line");
    }

    #[test]
    fn slivers_and_tiny_pieces_conserve_area_to_the_rounding_of_their_vertices(
        poly in polygons(1e-7, 0.0),
        t in 0.0f64..1.0,
        angle in 0.0f64..std::f64::consts::TAU,
    ) {
        let line = line_across(&poly, t, angle);
        let s = split(&poly, &line);
        let (a, ap, an) = (area(&poly), area(&s.pos), area(&s.neg));
        prop_assert!(ap >= 0.0 && an >= 0.0 && !ap.is_nan() && !an.is_nan(), "areas {ap} {an}");
        let perimeter: f64 = (0..poly.len()).map(|i| (poly[(i + 1) % poly.len()] - poly[i]).length()).sum();
        let bound = 4.0 * f64::EPSILON * perimeter;
        prop_assert!((ap + an - a).abs() <= bound, "area {a} split into {ap} + {an}: off by {:e} > {bound:e}", ap + an - a);
    }

    #[test]
    fn repeated_splits_keep_the_total_area(
        poly in polygon_strategy(),
        cuts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..std::f64::consts::TAU), 1..12),
    ) {
        let a0 = area(&poly);
        let mut parts = vec![poly.clone()];
        for (tx, ty, angle) in cuts {
            let o = DVec2::new(tx * 2.0 - 1.0, ty * 2.0 - 1.0);
            let line = line_through(o, o + DVec2::new(angle.cos(), angle.sin())).unwrap();
            parts = parts.iter().flat_map(|p| {
                let s = split(p, &line);
                [s.pos, s.neg].into_iter().filter(|q| !q.is_empty())
            }).collect();
        }
        let total: f64 = parts.iter().map(|p| area(p)).sum();
        prop_assert!((total - a0).abs() <= 1e-11 * a0, "{} parts: total {total} vs {a0}", parts.len());
        prop_assert!(parts.iter().all(|p| is_convex_ccw(p, 1e-10)));
    }
}

#[test]
fn leaf_pieces_of_real_segmentations_are_convex_and_tile_the_screen() {
    let mut scenes = common::all_scenes();
    scenes.push(("random-77".into(), testing::boxes_scene(77, 7, 3)));
    for (name, scene) in &scenes {
        let tree = segment(scene, &SegmentParams::new(1.0, 4));
        let mut total = 0.0;
        for (i, p) in tree.pieces.iter().enumerate() {
            assert!(p.area > 0.0 && p.area.is_finite(), "{name}: piece {i} has area {}", p.area);
            assert!(is_convex_ccw(&p.polygon, 1e-9), "{name}: piece {i} is not convex: {:?}", p.polygon);
            assert!((area(&p.polygon) - p.area).abs() <= 1e-12, "{name}: piece {i} area is stale");
            total += p.area;
        }
        assert!((total - 4.0).abs() <= 1e-9, "{name}: leaf pieces cover {total} of the screen's 4");
        let region_total: f64 = tree.leaves.iter().map(|&r| tree.regions[r].area).sum();
        assert!((region_total - 4.0).abs() <= 1e-9, "{name}: leaf regions cover {region_total}");
    }
}

proptest::proptest! {
    /// The side function is antisymmetric: the flipped line puts every point on the other side,
    /// except points exactly on the line (value 0, either sign of zero), which both give to `true`.
    #[test]
    fn side_is_antisymmetric_off_the_line(
        a in -1.0f32..1.0, b in -1.0f32..1.0, c in -2.0f32..2.0,
        x in -1.0f32..1.0, y in -1.0f32..1.0,
    ) {
        use beamseg::geometry::side;
        let l = CutLine { a, b, c };
        let v = a * x + b * y + c;
        let on_line = v == 0.0 || (-a) * x + (-b) * y + (-c) == 0.0;
        if on_line {
            proptest::prop_assert!(side(&l, x, y));
        } else {
            proptest::prop_assert_ne!(side(&l, x, y), side(&l.flipped(), x, y), "v = {}", v);
        }
    }

    /// A point exactly on a cut line through it (built from the point itself) goes to `true`.
    #[test]
    fn ties_go_to_the_true_side(x in -1.0f32..1.0, y in -1.0f32..1.0) {
        use beamseg::geometry::side;
        let l = CutLine { a: 0.0, b: 1.0, c: -y };
        proptest::prop_assert!(side(&l, x, y));
        proptest::prop_assert!(side(&l.flipped(), x, y));
    }
}
