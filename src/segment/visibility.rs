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
