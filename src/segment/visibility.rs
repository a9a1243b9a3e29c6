//! The visibility step (paper §1, step 1 and 3): given a beam and its open set of convex pieces,
//! walk the world BSP front to back from the beam's eye and let each face claim what it covers of
//! the open pieces. Each face cuts every open piece it overlaps by its edge lines: the inside
//! becomes a visible piece of that face, the outside pieces stay open. What stays open at the end
//! is background.
//!
//! Area threshold (DESIGN §4, "never drop, refuse to split"): a cut whose outside part would be
//! smaller than the threshold is not made (the sliver goes with the face), and a face whose
//! overlap with a piece is smaller than the threshold does not claim it (the sliver stays open).
//! Both are counted as refused splits with their area.

use super::beam::{Beam, FaceLines};
use super::cuts::Cuts;
use crate::geometry::polygon::{self, area, bbox_overlap, bbox_union};
use crate::geometry::{BspVisitor, CutLine, Fragment, WorldBsp};
use crate::scene::{FaceId, Scene};
use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::ops::ControlFlow;

/// Pieces claimed by one face (or left to the background, `face == None`), in claim order.
#[derive(Clone, Debug)]
pub(crate) struct Claim {
    /// The face.
    pub face: Option<FaceId>,
    /// Piece indices into `Cuts::pieces`.
    pub pieces: Vec<usize>,
}

/// Runs the visibility step of `beam` on the open pieces `open`; returns the claims by face in
/// front-to-back order of their first claim, then the background claim if anything stayed open.
pub(crate) fn visible(
    scene: &Scene,
    bsp: &WorldBsp,
    beam: &Beam,
    cuts: &mut Cuts,
    open: Vec<usize>,
) -> Vec<Claim> {
    let open_bbox = union_bbox(cuts, &open);
    let mut step = Step {
        scene,
        beam,
        cuts,
        open,
        open_bbox,
        claims: Vec::new(),
        claim_of_face: Default::default(),
        new_open: Vec::new(),
        scratch: Vec::new(),
    };
    bsp.front_to_back(beam.eye, &mut step);
    let mut claims = step.claims;
    if !step.open.is_empty() {
        claims.push(Claim { face: None, pieces: step.open });
    }
    claims
}

/// State of one visibility step.
struct Step<'a> {
    scene: &'a Scene,
    beam: &'a Beam,
    cuts: &'a mut Cuts,
    /// Open pieces.
    open: Vec<usize>,
    /// Their bounding box.
    open_bbox: (DVec2, DVec2),
    /// Claims so far.
    claims: Vec<Claim>,
    /// Face → index into `claims`.
    claim_of_face: HashMap<FaceId, usize>,
    /// Outside parts made by the current face, opened after it.
    new_open: Vec<usize>,
    /// Polygon buffer of the dry run.
    scratch: Vec<DVec2>,
}

impl BspVisitor for Step<'_> {
    fn enter(&mut self, b: &(DVec3, DVec3)) -> bool {
        let Some(sb) = self.beam.screen_bounds(b) else { return false };
        bbox_overlap(&sb, &self.open_bbox)
            && self.open.iter().any(|&p| bbox_overlap(&sb, &self.cuts.pieces[p].bbox))
    }

    fn visit(&mut self, frag: &Fragment) -> ControlFlow<()> {
        let FaceLines::Lines(lines) = self.beam.face_lines(self.scene, frag) else {
            return ControlFlow::Continue(());
        };
        // The face's screen region within the open set's box: a cheap overlap filter.
        let mut region = polygon::rect(self.open_bbox.0, self.open_bbox.1);
        for (l, s) in &lines {
            region = polygon::clip(&region, l, *s);
            if region.is_empty() {
                return ControlFlow::Continue(());
            }
        }
        if area(&region) < self.cuts.threshold {
            return ControlFlow::Continue(());
        }
        let fb = polygon::bbox(&region);
        let mut claimed = Vec::new();
        let mut i = 0;
        while i < self.open.len() {
            let p = self.open[i];
            if bbox_overlap(&fb, &self.cuts.pieces[p].bbox)
                && claim(self.cuts, p, &lines, &mut self.new_open, &mut self.scratch)
            {
                claimed.push(p);
                self.open.swap_remove(i);
            } else {
                i += 1;
            }
        }
        self.open.append(&mut self.new_open);
        if !claimed.is_empty() {
            let claims = &mut self.claims;
            let slot = *self.claim_of_face.entry(frag.face).or_insert_with(|| {
                claims.push(Claim { face: Some(frag.face), pieces: Vec::new() });
                claims.len() - 1
            });
            self.claims[slot].pieces.extend(claimed);
            self.open_bbox = union_bbox(self.cuts, &self.open);
        }
        if self.open.is_empty() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// Bounding box of the open pieces.
fn union_bbox(cuts: &Cuts, open: &[usize]) -> (DVec2, DVec2) {
    open.iter().fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |b, &p| {
        bbox_union(&b, &cuts.pieces[p].bbox)
    })
}

/// Lets a face with half-planes `lines` claim what it covers of open piece `p`: cuts `p` by the
/// lines (outside parts become new open pieces, pushed to `new_open`) and returns whether `p`, now
/// the inside part, belongs to the face.
fn claim(
    cuts: &mut Cuts,
    p: usize,
    lines: &[(CutLine, bool)],
    new_open: &mut Vec<usize>,
    scratch: &mut Vec<DVec2>,
) -> bool {
    // Dry run: the overlap of the piece with the face, to make no cut for a face that claims nothing.
    scratch.clear();
    scratch.extend_from_slice(&cuts.pieces[p].polygon);
    for (l, s) in lines {
        let part = polygon::clip(scratch, l, *s);
        *scratch = part;
        if scratch.is_empty() {
            return false;
        }
    }
    let overlap = area(scratch);
    if overlap < cuts.threshold {
        cuts.refuse(overlap);
        return false;
    }
    for (l, s) in lines {
        let split = polygon::split(&cuts.pieces[p].polygon, l);
        let out_area = area(split.part(!s));
        if out_area == 0.0 {
            continue;
        }
        if out_area < cuts.threshold {
            cuts.refuse(out_area);
            continue;
        }
        let in_area = area(split.part(*s));
        if in_area < cuts.threshold {
            // Cannot happen (the inside contains the overlap), but never make a sub-threshold piece.
            cuts.refuse(in_area);
            return false;
        }
        let (pos, neg) = (split.pos, split.neg);
        let (kept, other) = if *s { (pos, neg) } else { (neg, pos) };
        let q = cuts.cut(p, *l, *s, kept, other);
        new_open.push(q);
    }
    true
}

#[cfg(test)]
mod tests {
    use crate::cpu::BACKGROUND;
    use crate::scene::Camera;
    use crate::segment::testing::{add_quad, empty_scene, MIRROR, RED};
    use crate::segment::{segment, SegmentParams};
    use glam::DVec3;

    /// Camera at z = 5 looking down -z with a 90° field of view: NDC = (x, y) / distance.
    fn camera() -> Camera {
        Camera { eye: DVec3::new(0.0, 0.0, 5.0), look_at: DVec3::ZERO, up: DVec3::Y, fov_y_deg: 90.0 }
    }

    #[test]
    fn a_quad_in_the_middle_is_one_piece_and_the_background_four() {
        let mut s = empty_scene(camera());
        add_quad(&mut s, DVec3::ZERO, DVec3::X, DVec3::Y, RED);
        let t = segment(&s, &SegmentParams::new(1.0, 1));
        assert_eq!(t.regions.len(), 2);
        assert_eq!((t.regions[0].face, t.regions[1].face), (Some(0), None));
        assert_eq!((t.regions[0].pieces.len(), t.regions[1].pieces.len(), t.lines.len()), (1, 4, 4));
        // Half-size 1 at distance 5: the square [-0.2, 0.2]².
        let want = 0.4 * 0.4;
        assert!((t.regions[0].area - want).abs() < 1e-6, "quad area {} vs {want}", t.regions[0].area);
        assert!((t.regions[1].area - (4.0 - want)).abs() < 1e-6);
    }

    #[test]
    fn a_nearer_quad_hides_part_of_a_farther_one() {
        let mut s = empty_scene(camera());
        add_quad(&mut s, DVec3::new(0.0, 0.0, -5.0), DVec3::X * 2.0, DVec3::Y * 2.0, RED); // [-0.2, 0.2]² on screen
        add_quad(&mut s, DVec3::new(0.5, 0.0, 0.0), DVec3::X * 0.5, DVec3::Y * 0.5, RED); // [0, 0.2] x [-0.1, 0.1]
        let t = segment(&s, &SegmentParams::new(1.0, 1));
        let area = |f: u32| t.regions.iter().find(|r| r.face == Some(f)).map(|r| r.area).unwrap();
        assert!((area(1) - 0.2 * 0.2).abs() < 1e-6, "near quad {}", area(1));
        assert!((area(0) - (0.16 - 0.04)).abs() < 1e-6, "far quad keeps what is not hidden: {}", area(0));
        assert_eq!(t.regions[0].face, Some(1), "the near face claims first");
    }

    #[test]
    fn a_mirror_shows_a_quad_that_faces_away_from_the_eye() {
        // Mirror at z = -5 facing the eye; a red quad at z = 0 facing -z: a back face for the eye,
        // but seen in the mirror from the virtual eye at z = -15, 15 away after unfolding.
        let mut s = empty_scene(camera());
        add_quad(&mut s, DVec3::new(0.0, 0.0, -5.0), DVec3::X * 4.0, DVec3::Y * 4.0, MIRROR);
        add_quad(&mut s, DVec3::ZERO, DVec3::Y, DVec3::X, RED);
        let t = segment(&s, &SegmentParams::new(1.0, 2));
        assert_eq!(t.stats.regions_per_level, vec![2, 2]);
        let red = t.regions.iter().find(|r| r.path == [0, 1]).expect("level-2 region of the red quad");
        let want = (2.0f64 / 15.0).powi(2);
        assert!((red.area - want).abs() < 1e-6, "reflected quad area {} vs {want}", red.area);
        assert!((red.virtual_eye - DVec3::new(0.0, 0.0, -15.0)).length() < 1e-12);
        assert!(t.regions.iter().any(|r| r.path == [0, BACKGROUND]));
        // At level 1 the mirror region is a leaf whose path ends in the mirror.
        let t1 = segment(&s, &SegmentParams::new(1.0, 1));
        assert!(t1.regions.iter().any(|r| r.path == [0] && r.is_leaf()));
    }
}
