//! Tests of 2D convex polygon clipping.

use super::*;

fn sq() -> Vec<DVec2> {
    rect(DVec2::new(-1.0, -1.0), DVec2::new(1.0, 1.0)).to_vec()
}

#[test]
fn clip_into_and_reaches_agree_with_split_vertex_for_vertex() {
    // Lines through vertices, along edges, missing the polygon, and cutting it, both sides.
    let polys = [sq(), vec![DVec2::new(0.0, 0.0), DVec2::new(3.0, 0.0), DVec2::new(0.0, 1e-9)]];
    let lines = [
        CutLine { a: 1.0, b: 0.0, c: 0.0 },
        CutLine { a: 1.0, b: 1.0, c: 0.0 },
        CutLine { a: 0.0, b: 1.0, c: -1.0 },
        CutLine { a: 0.3, b: -0.7, c: 0.1 },
        CutLine { a: 1.0, b: 0.0, c: 5.0 },
        CutLine { a: 0.0, b: -1.0, c: 5e-10 },
    ];
    let mut out = vec![DVec2::splat(9.0)];
    for poly in &polys {
        for l in &lines {
            let sp = split(poly, l);
            for keep in [true, false] {
                clip_into(poly, l, keep, &mut out);
                assert_eq!(out, sp.part(keep), "clip_into({poly:?}, {l:?}, {keep})");
                if !reaches(poly, l, keep) {
                    assert!(sp.part(keep).is_empty(), "reaches says no part on side {keep} of {l:?}: {sp:?}");
                }
            }
        }
    }
}

#[test]
fn growing_moves_every_edge_out_by_r() {
    let g = grow(&sq(), 0.5);
    assert_eq!(bbox(&g), (DVec2::splat(-1.5), DVec2::splat(1.5)), "square grown by 0.5: {g:?}");
    // A thin triangle: every point within r of it is inside its grown copy.
    let t = vec![DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(0.0, 0.1)];
    let g = grow(&t, 1e-3);
    assert!(is_convex_ccw(&g, 1e-12), "{g:?}");
    for p in [DVec2::new(5.0, -0.999e-3), DVec2::new(-0.999e-3, 0.05), DVec2::new(10.0 + 0.9e-3, 0.0)] {
        let inside = (0..3).all(|i| (g[(i + 1) % 3] - g[i]).perp_dot(p - g[i]) >= 0.0);
        assert!(inside, "{p} is within 1e-3 of the triangle but outside its grown copy {g:?}");
    }
}

#[test]
fn clipping_to_a_rectangle_keeps_the_overlap() {
    let c = clip_rect(&sq(), DVec2::new(0.0, -3.0), DVec2::new(3.0, 0.5));
    // The shortcuts (inside, beyond a side) give the four clips' result, point for point.
    let four = |poly: &[DVec2], lo: DVec2, hi: DVec2| {
        let (mut a, mut b) = (poly.to_vec(), Vec::new());
        let sides: [&dyn Fn(DVec2) -> f64; 4] =
            [&|p: DVec2| p.x - lo.x, &|p: DVec2| hi.x - p.x, &|p: DVec2| p.y - lo.y, &|p: DVec2| hi.y - p.y];
        for f in sides {
            clip_keep_into(&a, f, &mut b);
            std::mem::swap(&mut a, &mut b);
            if a.len() < 3 {
                return Vec::new();
            }
        }
        a
    };
    for (x, y, w) in [
        (-2.0, -2.0, 4.0),
        (-1.0, -1.0, 2.0),
        (-0.5, -0.5, 3.0),
        (-1.0, -1.0, 1.0),
        (0.25, 0.25, 0.5),
        (2.0, 2.0, 1.0),
        (-3.0, 0.0, 1.0),
    ] {
        let (lo, hi) = (DVec2::new(x, y), DVec2::new(x + w, y + w));
        assert_eq!(clip_rect(&sq(), lo, hi), four(&sq(), lo, hi), "rectangle {lo} {hi}");
    }
    assert_eq!(area(&c), 1.5, "{c:?}");
    assert!(clip_rect(&sq(), DVec2::new(2.0, 2.0), DVec2::new(3.0, 3.0)).is_empty());
}

#[test]
fn square_split_through_the_middle_gives_two_halves() {
    let l = CutLine { a: 1.0, b: 0.0, c: 0.0 };
    let s = split(&sq(), &l);
    assert_eq!(area(&s.pos), 2.0);
    assert_eq!(area(&s.neg), 2.0);
    assert!(s.pos.iter().all(|p| p.x >= 0.0));
    assert!(is_convex_ccw(&s.pos, 1e-12) && is_convex_ccw(&s.neg, 1e-12));
}

#[test]
fn a_line_through_a_vertex_only_does_not_split() {
    // x + y + 2 = 0 touches the square at (-1, -1) only.
    let l = line_of(1.0, 1.0, 2.0);
    let s = split(&sq(), &l);
    assert_eq!(area(&s.pos), 4.0);
    assert!(s.neg.is_empty(), "touching side must be empty: {:?}", s.neg);
}

#[test]
fn diagonal_split_shares_vertices_and_areas_add_up() {
    let l = line_of(1.0, 1.0, 0.0);
    let s = split(&sq(), &l);
    assert_eq!(s.pos.len(), 3);
    assert_eq!(s.neg.len(), 3);
    assert_eq!(area(&s.pos) + area(&s.neg), 4.0);
}

#[test]
fn centroid_and_bbox_of_a_triangle() {
    let t = vec![DVec2::new(0.0, 0.0), DVec2::new(3.0, 0.0), DVec2::new(0.0, 3.0)];
    assert!((centroid(&t) - DVec2::new(1.0, 1.0)).length() < 1e-15);
    assert_eq!(bbox(&t), (DVec2::ZERO, DVec2::new(3.0, 3.0)));
    assert_eq!(signed_area(&[t[0], t[2], t[1]]), -4.5);
    assert_eq!(area(&[t[0], t[2], t[1]]), 0.0, "clockwise polygons have no area");
}

#[test]
fn a_triangles_inscribed_centre_is_its_incircle() {
    // The 3-4-5 right triangle: incircle of radius 1 about (1, 1).
    let t = [DVec2::new(0.0, 0.0), DVec2::new(3.0, 0.0), DVec2::new(0.0, 4.0)];
    let (c, r) = inscribed_centre(&t).unwrap();
    assert!((c - DVec2::ONE).length() < 1e-12 && (r - 1.0).abs() < 1e-12, "{c} {r}");
}

/// Convex polygons of 4-8 edges (the hulls of points on a jittered ellipse, some with nearly
/// parallel sides): the enumerated circle has the radius bisection finds, within the
/// bisection's resolution, and its centre clears every edge by that radius.
#[test]
fn the_enumerated_inscribed_circle_agrees_with_bisection() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for case in 0..2000 {
        let n = 4 + case % 5;
        let (ax, ay) = (0.1 + 3.0 * next(), 0.01 + next());
        let mut angles: Vec<f64> = (0..n).map(|_| std::f64::consts::TAU * next()).collect();
        angles.sort_by(f64::total_cmp);
        let poly: Vec<DVec2> = angles.iter().map(|t| DVec2::new(ax * t.cos(), ay * t.sin())).collect();
        if signed_area(&poly) <= 1e-9 {
            continue;
        }
        let edges: Vec<(DVec2, f64)> = (0..n)
            .map(|i| {
                let d = poly[(i + 1) % n] - poly[i];
                let nrm = DVec2::new(-d.y, d.x) / d.length();
                (nrm, nrm.dot(poly[i]))
            })
            .collect();
        let (lo, hi) = bbox(&poly);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let (_, r_bis) = bisected_centre(&poly, &edges, 0.5 * (hi - lo).min_element(), &mut a, &mut b);
        let (c, r) = inscribed_centre(&poly).unwrap();
        let res = 1e-6 * (hi - lo).min_element();
        assert!((r - r_bis).abs() <= res + 2e-6 * r, "case {case}: enumerated r {r} vs bisected {r_bis}");
        let clearance = edges.iter().map(|(nrm, off)| nrm.dot(c) - off).fold(f64::INFINITY, f64::min);
        assert!(
            clearance >= r * (1.0 - 1e-9),
            "case {case}: centre {c} clears the edges by {clearance} < r {r}"
        );
    }
}

#[test]
fn the_inscribed_centre_of_a_long_rectangle_is_its_middle() {
    let r = rect(DVec2::new(0.0, 0.0), DVec2::new(10.0, 1.0));
    let (c, rad) = inscribed_centre(&r).unwrap();
    assert!((rad - 0.5).abs() < 1e-6, "radius {rad}");
    assert!((c.y - 0.5).abs() < 1e-6 && c.x > 0.5 && c.x < 9.5, "centre {c}");
    // A right triangle with legs 3 and 4 has inradius (3 + 4 - 5) / 2 = 1 at (1, 1).
    let t = vec![DVec2::new(0.0, 0.0), DVec2::new(4.0, 0.0), DVec2::new(0.0, 3.0)];
    let (c, rad) = inscribed_centre(&t).unwrap();
    assert!((rad - 1.0).abs() < 1e-6 && (c - DVec2::ONE).length() < 1e-4, "centre {c} radius {rad}");
}

fn line_of(a: f32, b: f32, c: f32) -> CutLine {
    CutLine { a, b, c }
}
