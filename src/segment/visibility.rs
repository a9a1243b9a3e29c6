//! The visibility step (paper §1, step 1 and 3): given a beam and its open set of convex pieces,
//! walk the world BSP front to back from the beam's eye and let each face claim what it covers of
//! the open pieces. Each face cuts every open piece it overlaps by its edge lines: the inside
//! becomes a visible piece of that face, the outside pieces stay open. What stays open at the end
//! is background.
//!
//! Area threshold (docs/architecture.md §4, "never drop, refuse to split"): a cut whose outside part would be
//! smaller than the threshold is not made (the sliver goes with the face), and a face whose
//! overlap with a piece is smaller than the threshold does not cut it (the sliver stays open).
//! Both are counted as refused splits with their area.
//!
//! Refused overlaps are not forgotten: each open piece keeps the polygons of the overlaps that
//! nearer faces were refused (split along with the piece when it is cut later). Whenever a piece
//! is to be decided (it is about to be claimed by a face behind them, or it is open and they have
//! grown), and those polygons cover at least half of it, the whole piece goes to one of those
//! nearer faces instead: the first whose overlap contains the piece's inscribed-circle centre
//! (where a representative ray would go), else the one with the largest overlap. This is "the
//! whole piece goes to the larger side" for a piece hidden by many faces that are each below the
//! threshold (a far-away fine mesh, or a face cut into small BSP fragments), which would otherwise
//! fall through to whatever lies behind them. If they cover less than half of a piece that is
//! being decided but at least the threshold, the piece is first cut along the convex hull of the
//! overlaps and the inside bisected down to parts of a few thresholds, each decided by the same
//! majority rule (`Step::settle`): a cluster of sub-threshold faces keeps its place on the screen
//! at the resolution the threshold allows. The covered area is a sum, so overlaps of refused faces
//! with each other count twice: a piece may go to them with somewhat less than half covered.

use super::beam::{Beam, FaceLines};
use super::bsp::{BspVisitor, Fragment, WorldBsp};
use super::cuts::Cuts;
use super::open_set::OpenSet;
use crate::geometry::polygon::{self, area, bbox_overlap, bbox_union, inscribed_centre};
use crate::geometry::{Aabb, CutLine};
use crate::scene::{FaceId, Scene};
use glam::DVec2;
use rustc_hash::FxHashMap as HashMap;
use std::ops::ControlFlow;

/// Pieces claimed by one face (or left to the background, `face == None`, or below the floor and
/// traced, `traced`), in claim order.
#[derive(Clone, Debug)]
pub(crate) struct Claim {
    /// The face.
    pub face: Option<FaceId>,
    /// Whether these are the beam's traced pieces (then `face` is `None`).
    pub traced: bool,
    /// Piece indices into `Cuts::pieces`.
    pub pieces: Vec<usize>,
}

/// Runs the visibility step of `beam` on the open pieces `open`; returns the claims by face in
/// front-to-back order of their first claim, then the background claim if anything stayed open,
/// then the traced claim if any open piece fell below `floor` (NDC area; see
/// `SegmentParams::min_piece_area`).
pub(crate) fn visible(
    scene: &Scene,
    bsp: &WorldBsp,
    beam: &Beam,
    cuts: &mut Cuts,
    open: Vec<usize>,
    floor: f64,
) -> Vec<Claim> {
    let bounds = union_bbox(cuts, &open);
    // About one cell per few visible faces: a mesh gets a fine grid, a box scene a coarse one.
    let g = ((bsp.fragments.len() as f64).sqrt() / 2.0).ceil() as usize;
    let open_set = OpenSet::new(bounds, g.clamp(2, 64), cuts.pieces.len());
    let mut step = Step {
        scene,
        beam,
        cuts,
        open: open_set,
        bounds,
        candidates: Vec::new(),
        claims: Vec::new(),
        claim_of_face: HashMap::default(),
        new_open: Vec::new(),
        scratch: Vec::new(),
        region: Vec::new(),
        hidden: HashMap::default(),
        floor,
        traced: Vec::new(),
    };
    for p in open {
        step.reopen(p);
    }
    if !step.open.is_empty() {
        bsp.front_to_back(beam.eye, &mut step);
    }
    // What stays open is background, except where refused overlaps of faces cover enough of it.
    let mut background = Vec::new();
    for p in step.open.drain() {
        for (face, q) in step.settle(p) {
            match face {
                Some(f) => step.give(f, q),
                None => background.push(q),
            }
        }
    }
    let mut claims = step.claims;
    if !background.is_empty() {
        claims.push(Claim { face: None, traced: false, pieces: background });
    }
    if !step.traced.is_empty() {
        claims.push(Claim { face: None, traced: true, pieces: step.traced });
    }
    claims
}

/// A refused overlap: part of an open piece that a nearer face covers, below the threshold.
#[derive(Clone, Debug)]
struct Hidden {
    /// The nearer face.
    face: FaceId,
    /// The overlap (convex, counter-clockwise).
    polygon: Vec<DVec2>,
    /// Its area.
    area: f64,
}

/// What a face did to an open piece.
enum Outcome {
    /// The piece (now the inside part) is covered by the face.
    Claimed,
    /// No overlap.
    Missed,
    /// An overlap below the threshold (left in the scratch polygon): no cut.
    Tiny(f64),
}

/// State of one visibility step.
struct Step<'a> {
    scene: &'a Scene,
    beam: &'a Beam,
    cuts: &'a mut Cuts,
    /// Open pieces.
    open: OpenSet,
    /// Bounding box of the open set at the start (every piece of the step lies inside it).
    bounds: (DVec2, DVec2),
    /// Candidate buffer of open-set queries.
    candidates: Vec<usize>,
    /// Claims so far.
    claims: Vec<Claim>,
    /// Face → index into `claims`.
    claim_of_face: HashMap<FaceId, usize>,
    /// Outside parts made by the current face, opened after it.
    new_open: Vec<usize>,
    /// Polygon buffer of the dry run.
    scratch: Vec<DVec2>,
    /// A second polygon buffer (the face's screen region, the dry run's other half).
    region: Vec<DVec2>,
    /// Refused overlaps of open pieces, nearest face first.
    hidden: HashMap<usize, Vec<Hidden>>,
    /// Open pieces below this area (NDC) are traced instead of cut further.
    floor: f64,
    /// Pieces below the floor, traced.
    traced: Vec<usize>,
}

impl BspVisitor for Step<'_> {
    fn enter(&mut self, b: &Aabb) -> bool {
        let Some(sb) = self.beam.screen_bounds(b) else { return false };
        let pieces = &self.cuts.pieces;
        bbox_overlap(&sb, &self.bounds) && self.open.any_overlap(&sb, |p| pieces[p].bbox)
    }

    fn visit(&mut self, frag: &Fragment) -> ControlFlow<()> {
        // Back faces first (half of a closed mesh; one dot product), then the fragment's own box,
        // as a subtree's: the cell around it often reaches open pieces that it does not (a strip
        // of the screen walks whole cells for a few fragments).
        if self.beam.faces_away(self.scene, frag) || !self.enter(&frag.poly.bounds()) {
            return ControlFlow::Continue(());
        }
        let FaceLines::Lines(lines) = self.beam.face_lines(self.scene, frag) else {
            return ControlFlow::Continue(());
        };
        let Some(fb) = self.screen_box(&lines) else {
            return ControlFlow::Continue(());
        };
        let mut given: Vec<(FaceId, usize)> = Vec::new();
        let mut reopened: Vec<usize> = Vec::new();
        let mut candidates = std::mem::take(&mut self.candidates);
        self.open.query(&fb, &mut candidates);
        for &p in &candidates {
            if !self.open.contains(p) || !bbox_overlap(&fb, &self.cuts.pieces[p].bbox) {
                continue;
            }
            let outcome = claim(
                self.cuts,
                &mut self.hidden,
                p,
                &lines,
                &mut self.new_open,
                &mut self.scratch,
                &mut self.region,
            );
            match outcome {
                Outcome::Missed => {}
                Outcome::Claimed => {
                    self.open.remove(p);
                    for (face, q) in self.settle(p) {
                        self.hidden.remove(&q);
                        given.push((face.unwrap_or(frag.face), q));
                    }
                }
                Outcome::Tiny(a) => {
                    let polygon = std::mem::take(&mut self.scratch);
                    self.hidden.entry(p).or_default().push(Hidden { face: frag.face, polygon, area: a });
                    if self.covered(p) >= 0.5 * self.cuts.pieces[p].area {
                        self.open.remove(p);
                        for (face, q) in self.settle(p) {
                            match face {
                                Some(f) => given.push((f, q)),
                                None => reopened.push(q),
                            }
                        }
                    }
                }
            }
        }
        self.candidates = candidates;
        // Outside parts inherit refused overlaps from their parent: they may be decided already.
        for q in std::mem::take(&mut self.new_open).into_iter().chain(reopened) {
            let c = self.covered(q);
            if c > 0.0 && c >= 0.5 * self.cuts.pieces[q].area {
                for (face, r) in self.settle(q) {
                    match face {
                        Some(f) => given.push((f, r)),
                        None => self.reopen(r),
                    }
                }
            } else {
                self.reopen(q);
            }
        }
        if !given.is_empty() {
            for (face, p) in given {
                self.give(face, p);
            }
        }
        if self.open.is_empty() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

impl Step<'_> {
    /// The box of the face's screen region within the open set's box, `None` where that region
    /// is empty: a cheap overlap filter. Faces below the threshold still count: their refused
    /// overlaps are kept (see the module docs).
    fn screen_box(&mut self, lines: &[(CutLine, bool)]) -> Option<(DVec2, DVec2)> {
        let mut region = std::mem::take(&mut self.region);
        let mut other = std::mem::take(&mut self.scratch);
        region.clear();
        region.extend_from_slice(&polygon::rect(self.bounds.0, self.bounds.1));
        for (l, s) in lines {
            polygon::clip_into(&region, l, *s, &mut other);
            std::mem::swap(&mut region, &mut other);
            if region.is_empty() {
                break;
            }
        }
        let fb = polygon::bbox(&region);
        let seen = area(&region) > 0.0;
        self.region = region;
        self.scratch = other;
        seen.then_some(fb)
    }

    /// Puts piece `q` (open, undecided) into the open set, or into the traced pieces if it is below
    /// the floor.
    fn reopen(&mut self, q: usize) {
        if self.cuts.pieces[q].area < self.floor {
            self.hidden.remove(&q);
            self.traced.push(q);
        } else {
            self.open.insert(q, &self.cuts.pieces[q].bbox);
        }
    }

    /// Refused overlap area recorded on piece `q`.
    fn covered(&self, q: usize) -> f64 {
        self.hidden.get(&q).map_or(0.0, |hs| hs.iter().map(|h| h.area).sum())
    }

    /// Decides piece `p` by the refused overlaps of nearer faces it holds: a piece too small to
    /// split (below four thresholds) goes whole to them if they cover half of it; a larger one
    /// with at least a threshold covered is first cut along the convex hull of the overlaps and
    /// then bisected until its parts are that small or hardly covered. Returns every resulting
    /// piece with the face it goes to, or `None` for "the caller's default" (the face claiming
    /// it, the background, or staying open). Decided pieces lose their overlaps; the others keep
    /// theirs.
    fn settle(&mut self, p: usize) -> Vec<(Option<FaceId>, usize)> {
        let thr = self.cuts.threshold;
        let mut out = Vec::new();
        let mut work = vec![p];
        let big = self.cuts.pieces[p].area >= 4.0 * thr;
        if big && self.covered(p) >= thr {
            // Cut out the hull of the overlaps: the parts outside it hold none of them.
            let points: Vec<DVec2> = self.hidden[&p].iter().flat_map(|h| h.polygon.iter().copied()).collect();
            let hull = polygon::convex_hull(points);
            if hull.len() >= 3 {
                for k in 0..hull.len() {
                    let Some(l) = crate::geometry::line_through(hull[k], hull[(k + 1) % hull.len()]) else {
                        continue;
                    };
                    if let Some(q) = cut_piece(self.cuts, &mut self.hidden, p, l, true) {
                        work.push(q);
                    }
                }
            }
        }
        while let Some(q) = work.pop() {
            let (a, c) = (self.cuts.pieces[q].area, self.covered(q));
            if a >= 4.0 * thr && c >= thr {
                // A line through the centroid, across the longer side of the box: both parts keep
                // at least 4/9 of a convex piece.
                let piece = &self.cuts.pieces[q];
                let centre = polygon::centroid(&piece.polygon);
                let (lo, hi) = piece.bbox;
                let l = if hi.x - lo.x >= hi.y - lo.y {
                    CutLine { a: 1.0, b: 0.0, c: -(centre.x as f32) }
                } else {
                    CutLine { a: 0.0, b: 1.0, c: -(centre.y as f32) }
                };
                if let Some(r) = cut_piece(self.cuts, &mut self.hidden, q, l, true) {
                    work.push(q);
                    work.push(r);
                    continue;
                }
            }
            if c > 0.0 && c >= 0.5 * a {
                let w = self.winner(q);
                self.hidden.remove(&q);
                out.push((w, q));
            } else {
                out.push((None, q));
            }
        }
        out
    }

    /// Adds piece `p` to the claim of `face`.
    fn give(&mut self, face: FaceId, p: usize) {
        let claims = &mut self.claims;
        let slot = *self.claim_of_face.entry(face).or_insert_with(|| {
            claims.push(Claim { face: Some(face), traced: false, pieces: Vec::new() });
            claims.len() - 1
        });
        self.claims[slot].pieces.push(p);
    }

    /// The nearer face that piece `p` goes to whole: the first of its refused overlaps that contains
    /// the piece's inscribed-circle centre, else the largest. Books the areas this misassigns.
    fn winner(&mut self, p: usize) -> Option<FaceId> {
        let hs = self.hidden.get(&p)?;
        let piece = &self.cuts.pieces[p];
        let covered: f64 = hs.iter().map(|h| h.area).sum();
        let centre =
            inscribed_centre(&piece.polygon).map_or_else(|| polygon::centroid(&piece.polygon), |c| c.0);
        let at_centre = hs.iter().find(|h| contains(&h.polygon, centre));
        let largest = hs.iter().max_by(|a, b| a.area.total_cmp(&b.area));
        let winner = at_centre.or(largest)?;
        // The representative ray goes where the winner is seen: inside its largest overlap (the
        // piece's own centre may lie in another face's overlap or in none).
        let own_largest = hs
            .iter()
            .filter(|h| h.face == winner.face)
            .max_by(|a, b| a.area.total_cmp(&b.area))
            .unwrap_or(winner);
        let hint = inscribed_centre(&own_largest.polygon)
            .map_or_else(|| polygon::centroid(&own_largest.polygon), |c| c.0);
        // Its own overlap, counted as refused when it was made, is where it belongs after all; the
        // uncovered rest of the piece now goes to it as well.
        let own: f64 = hs.iter().filter(|h| h.face == winner.face).map(|h| h.area).sum();
        self.cuts.refused.1 += (piece.area - covered).max(0.0) - own;
        let face = winner.face;
        self.cuts.pieces[p].hint = Some(hint);
        Some(face)
    }
}

/// Whether convex counter-clockwise `poly` contains `p` (boundary included).
fn contains(poly: &[DVec2], p: DVec2) -> bool {
    let n = poly.len();
    n >= 3 && (0..n).all(|i| (poly[(i + 1) % n] - poly[i]).perp_dot(p - poly[i]) >= 0.0)
}

/// Bounding box of the open pieces.
pub(crate) fn union_bbox(cuts: &Cuts, open: &[usize]) -> (DVec2, DVec2) {
    open.iter().fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |b, &p| {
        bbox_union(&b, &cuts.pieces[p].bbox)
    })
}

/// Lets a face with half-planes `lines` claim what it covers of open piece `p`: cuts `p` by the
/// lines (outside parts become new open pieces, pushed to `new_open`, and take their share of the
/// refused overlaps in `hidden`) and reports whether `p`, now the inside part, is covered by the
/// face, or the overlap was empty or below the threshold (then left in `scratch`).
fn claim(
    cuts: &mut Cuts,
    hidden: &mut HashMap<usize, Vec<Hidden>>,
    p: usize,
    lines: &[(CutLine, bool)],
    new_open: &mut Vec<usize>,
    scratch: &mut Vec<DVec2>,
    spare: &mut Vec<DVec2>,
) -> Outcome {
    // Dry run: the overlap of the piece with the face, to make no cut for a face that claims nothing.
    scratch.clear();
    scratch.extend_from_slice(&cuts.pieces[p].polygon);
    for (l, s) in lines {
        polygon::clip_into(scratch, l, *s, spare);
        std::mem::swap(scratch, spare);
        if scratch.is_empty() {
            return Outcome::Missed;
        }
    }
    let overlap = area(scratch);
    if overlap <= 0.0 {
        return Outcome::Missed;
    }
    if overlap < cuts.threshold {
        cuts.refuse(overlap);
        return Outcome::Tiny(overlap);
    }
    let mut sliver_kept = false;
    for (l, s) in lines {
        if !polygon::reaches(&cuts.pieces[p].polygon, l, !s) {
            // Nothing of the piece outside this edge (`split` would return that part empty).
            continue;
        }
        let split = polygon::split(&cuts.pieces[p].polygon, l);
        let out_area = area(split.part(!s));
        if out_area == 0.0 {
            continue;
        }
        if out_area < cuts.threshold {
            cuts.refuse(out_area);
            sliver_kept = true;
            continue;
        }
        let in_area = area(split.part(*s));
        if in_area < cuts.threshold {
            // Cannot happen (the inside contains the overlap), but never make a sub-threshold piece.
            cuts.refuse(in_area);
            return Outcome::Missed;
        }
        let (pos, neg) = (split.pos, split.neg);
        let (kept, other) = if *s { (pos, neg) } else { (neg, pos) };
        let q = cuts.cut(p, *l, *s, kept, other);
        new_open.push(q);
        follow_cut(hidden, p, q, l, *s);
    }
    if sliver_kept {
        // The piece holds slivers outside the face: its representative ray goes inside the
        // overlap, where the face is really seen.
        // (The centroid, not the inscribed centre: it is cheap, and inside the convex overlap.)
        cuts.pieces[p].hint = Some(polygon::centroid(scratch));
    }
    Outcome::Claimed
}

/// Moves the refused overlaps of `p` that lie on side `!keep` of `l` to `q`, after `p` was cut by
/// `l` (keeping side `keep`) and `q` made of the rest.
fn follow_cut(hidden: &mut HashMap<usize, Vec<Hidden>>, p: usize, q: usize, l: &CutLine, keep: bool) {
    let Some(hs) = hidden.remove(&p) else { return };
    let (mut mine, mut theirs) = (Vec::new(), Vec::new());
    for h in hs {
        let sp = polygon::split(&h.polygon, l);
        for (part, to) in [(sp.part(keep), &mut mine), (sp.part(!keep), &mut theirs)] {
            let a = area(part);
            if a > 0.0 {
                to.push(Hidden { face: h.face, polygon: part.to_vec(), area: a });
            }
        }
    }
    if !mine.is_empty() {
        hidden.insert(p, mine);
    }
    if !theirs.is_empty() {
        hidden.insert(q, theirs);
    }
}

/// Cuts piece `p` by `l`, keeping side `keep` in `p`, unless a part would be below the threshold
/// (then refused, `None`); the refused overlaps follow. Returns the new piece.
fn cut_piece(
    cuts: &mut Cuts,
    hidden: &mut HashMap<usize, Vec<Hidden>>,
    p: usize,
    l: CutLine,
    keep: bool,
) -> Option<usize> {
    let split = polygon::split(&cuts.pieces[p].polygon, &l);
    let (a_keep, a_other) = (area(split.part(keep)), area(split.part(!keep)));
    if a_keep == 0.0 || a_other == 0.0 {
        return None;
    }
    if a_keep < cuts.threshold || a_other < cuts.threshold {
        cuts.refuse(a_keep.min(a_other));
        return None;
    }
    let (pos, neg) = (split.pos, split.neg);
    let (kept, other) = if keep { (pos, neg) } else { (neg, pos) };
    let q = cuts.cut(p, l, keep, kept, other);
    follow_cut(hidden, p, q, &l, keep);
    Some(q)
}

#[cfg(test)]
mod tests {
    use crate::path::BACKGROUND;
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
