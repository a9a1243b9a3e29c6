//! The world BSP's own checks: front-to-back order from any eye, and the parallel build.

use super::*;
use crate::segment::testing;

#[test]
fn every_face_is_in_the_tree_with_its_whole_area() {
    let scene = testing::boxes_scene(7, 6, 2);
    assert_whole_areas("boxes", &scene, &WorldBsp::build(&scene));
}

/// Asserts that the fragments of every face of `scene` in `bsp` add up to its area.
fn assert_whole_areas(what: &str, scene: &crate::scene::Scene, bsp: &WorldBsp) {
    let mut area = vec![0.0; scene.faces.len()];
    for fr in &bsp.fragments {
        let f = crate::scene::Face {
            vertices: fr.poly.verts.clone(),
            plane: scene.faces[fr.face as usize].plane,
            material: 0,
            object: 0,
        };
        area[fr.face as usize] += f.area();
    }
    for (i, f) in scene.faces.iter().enumerate() {
        let want = f.area();
        assert!(
            (area[i] - want).abs() <= 1e-9 * want,
            "{what}: face {i}: fragments {} vs face {want}",
            area[i]
        );
    }
}

#[test]
fn front_to_back_order_never_visits_an_occluder_after_what_it_hides() {
    let scene = testing::boxes_scene(3, 8, 0);
    let checked = check_order(&scene, &WorldBsp::build(&scene));
    assert!(checked > 100, "the test scene must have overlapping faces ({checked})");
}

/// A generated sphere inside a ring of tessellated boxes (6,000 triangles: the axis-aligned
/// top of the tree splits and clips them), seen from outside and from between the boxes.
#[test]
fn mesh_order_is_exact_across_axis_splits_from_any_eye() {
    // Boxes of side 1 at pitch 1.5 about the origin; x = 0.75 or y = -0.75 lies in a gap.
    for eye in [DVec3::new(4.0, 2.5, 3.5), DVec3::new(0.75, 0.1, 3.0), DVec3::new(-0.75, -0.75, -0.4)] {
        let scene = sphere_and_boxes(eye);
        let bsp = WorldBsp::build(&scene);
        let axis_nodes = bsp
            .nodes
            .iter()
            .filter(|n| n.plane.normal.abs().max_element() == 1.0 && n.frags.0 == n.frags.1)
            .count();
        assert!(axis_nodes > 20, "eye {eye}: only {axis_nodes} axis-aligned splits");
        let checked = check_order(&scene, &bsp);
        assert!(checked > 500, "eye {eye}: only {checked} overlapping pairs checked");
    }
}

/// A tree of some faces with the others put in (every third face, all of them, or none), for
/// box scenes seen from their eyes. Claim: every face is in it with its whole area, the order is
/// exact, and putting in nothing gives the tree itself.
#[test]
fn faces_put_into_a_built_tree_keep_it_exact() {
    let mut checked = 0;
    for seed in [3, 7, 11] {
        let scene = testing::boxes_scene(seed, 8, 2);
        let n = scene.faces.len() as FaceId;
        for every in [3, 1] {
            let (kept, moved): (Vec<FaceId>, Vec<FaceId>) = (0..n).partition(|f| f % every != 0);
            let bsp = WorldBsp::build_of(&scene, kept.into_iter()).with_faces(&scene, moved);
            assert_whole_areas(&format!("seed {seed}, every {every}"), &scene, &bsp);
            checked += check_order(&scene, &bsp);
        }
        let whole = WorldBsp::build(&scene);
        assert!(whole.with_faces(&scene, []) == whole, "seed {seed}: putting in no face changed the tree");
    }
    assert!(checked > 300, "only {checked} overlapping pairs checked");
}

/// A sphere of 2,000 triangles (radius 0.2 at (0.75, 0.75, 0.75), in a gap) among 4,000
/// triangles of tessellated boxes (side 1 at pitch 1.5 about the origin), seen from `eye`; the
/// sphere's faces come first.
fn sphere_and_boxes(eye: DVec3) -> crate::scene::Scene {
    use crate::meshgen::{Mesh, Shape};
    let cam = crate::scene::Camera { eye, look_at: DVec3::ZERO, up: DVec3::Y, fov_y_deg: 70.0 };
    let mut scene = testing::empty_scene(cam);
    let gap = DVec3::splat(0.75);
    for (shape, n, scale, at) in [(Shape::Sphere, 2_000, 0.2, gap), (Shape::Boxes, 4_000, 2.0, DVec3::ZERO)] {
        let m = Mesh::generate(shape, n);
        for t in &m.triangles {
            let v = t.iter().map(|&i| m.vertices[i as usize] * scale + at).collect();
            scene.faces.push(testing::face(v, 0));
        }
    }
    scene
}

/// The sphere-and-boxes mesh scene above (an axis-aligned top with clipped fragments), its
/// sphere put into the tree of the boxes and, the other way round, the boxes into the sphere's.
/// Claim: whole areas and exact order from outside and from between the boxes.
#[test]
fn mesh_faces_put_in_across_axis_splits_keep_the_order_exact() {
    use crate::meshgen::{Mesh, Shape};
    for eye in [DVec3::new(4.0, 2.5, 3.5), DVec3::new(0.75, 0.1, 3.0)] {
        let scene = sphere_and_boxes(eye);
        let sphere = Mesh::generate(Shape::Sphere, 2_000).triangles.len() as FaceId;
        let n = scene.faces.len() as FaceId;
        for (built, put) in [(sphere..n, 0..sphere), (0..sphere, sphere..n)] {
            let bsp = WorldBsp::build_of(&scene, built.clone()).with_faces(&scene, put.clone());
            let what = format!("eye {eye}, faces {put:?} put into the tree of {built:?}");
            assert_whole_areas(&what, &scene, &bsp);
            let checked = check_order(&scene, &bsp);
            assert!(checked > 500, "{what}: only {checked} overlapping pairs checked");
        }
    }
}

/// The two-thread build gives exactly the tree of the one-thread build (a 10k-triangle torus).
#[test]
fn the_parallel_build_equals_the_sequential_one() {
    use crate::meshgen::{Mesh, Shape};
    let mut scene = testing::boxes_scene(3, 8, 0);
    let m = Mesh::generate(Shape::Torus, 10_000);
    for t in &m.triangles {
        scene.faces.push(testing::face(t.iter().map(|&i| m.vertices[i as usize]).collect(), 0));
    }
    assert!(scene.faces.len() > PARALLEL_MIN);
    let tol = REL_TOL_3D * scene.extent();
    let items = || {
        scene
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| Item::new(i as FaceId, f.plane, Poly3::new(f.vertices.clone())))
            .collect::<Vec<_>>()
    };
    let max_depth = kd_depth_limit(scene.faces.len());
    let (pn, pf) = build_tree(items(), tol, max_depth);
    let all = (0..scene.faces.len() as u32).collect();
    let (sn, sf) = build_sequential(Arena { items: items() }, all, tol, max_depth, 0, true);
    assert_eq!(pn.len(), sn.len());
    assert!(pn == sn && pf == sf, "the parallel tree differs from the sequential one");
}

/// Along rays through a 40 x 40 grid from the scene's eye, the first fragment hit must be
/// visited before any other hit; returns the number of ordered pairs checked.
fn check_order(scene: &crate::scene::Scene, bsp: &WorldBsp) -> usize {
    let eye = scene.camera.eye;
    let mut order = vec![usize::MAX; bsp.fragments.len()];
    struct Order<'a> {
        base: &'a [Fragment],
        order: &'a mut Vec<usize>,
        k: usize,
    }
    impl BspVisitor for Order<'_> {
        fn enter(&mut self, _: &Aabb) -> bool {
            true
        }
        fn visit(&mut self, f: &Fragment) -> ControlFlow<()> {
            let idx = (f as *const Fragment as usize - self.base.as_ptr() as usize)
                / std::mem::size_of::<Fragment>();
            self.order[idx] = self.k;
            self.k += 1;
            ControlFlow::Continue(())
        }
    }
    let mut o = Order { base: &bsp.fragments, order: &mut order, k: 0 };
    bsp.front_to_back(eye, &mut o);
    let k = o.k;
    assert_eq!(k, bsp.fragments.len(), "every fragment is visited once");
    let view = scene.camera.view(1.0);
    let mut checked = 0;
    for j in 0..40 {
        for i in 0..40 {
            let ndc = crate::scene::pixel_ndc(i, j, 40, 40);
            let ray = crate::trace::Ray { origin: eye, dir: view.ray_dir(ndc) };
            let mut hits: Vec<(f64, usize)> = bsp
                .fragments
                .iter()
                .enumerate()
                .filter_map(|(fi, f)| {
                    let n = scene.faces[f.face as usize].plane.normal;
                    crate::trace::intersect_face(&ray, &f.poly.verts, n, false).map(|h| (h.t, fi))
                })
                .collect();
            hits.sort_by(|a, b| a.0.total_cmp(&b.0));
            for w in hits.windows(2) {
                if w[1].0 - w[0].0 > 1e-9 {
                    checked += 1;
                    assert!(
                        order[w[0].1] < order[w[1].1],
                        "pixel ({i},{j}): fragment {} at t={} visited after {} at t={}",
                        w[0].1,
                        w[0].0,
                        w[1].1,
                        w[1].0
                    );
                }
            }
        }
    }
    checked
}
