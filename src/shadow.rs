//! Shadow pieces: the segmentation decides which face every pixel sees; these cuts decide which
//! lights it sees too, so that `exact`'s lean span pass shades the pixel with a light mask and no
//! shadow test at all.
//!
//! A *listed* leaf piece (one whose pixels do not all see the same lights: its occluder lists hold
//! faces to test, `occluders::OccluderLists::light_mask` is `None`) is cut along the screen images
//! of its occluders' shadow edges. For each level `k` of its path (world face `F`, plane `π`),
//! each shadow-casting light `L` and each face `O` of the piece's lists for that pair:
//! 1. `O` is clipped to the shadow pyramid of the piece's preimage on `π`: the planes through `L`
//!    and the preimage's edges, and the slab between `π` and the plane through `L` parallel to it,
//!    narrowed at both ends by the shadow rays' margin (`SHADOW_EPS` of the light's height: a ray
//!    counts a hit only that far from its ends). What is left is the part of `O` that can block a
//!    shadow ray from a point of the piece.
//! 2. That part is projected centrally from `L` onto `π` (its shadow there, inside the preimage),
//!    and mapped to the screen through the path's unfolding and the camera: plane-to-plane central
//!    projections keep convex polygons convex.
//! 3. The polygons of one convex solid's faces become their outline where they tile it
//!    (`silhouette`), and the piece is cut by each polygon's edges, each an `f32` cut line
//!    decided by the one side function, as every other cut: inside the shadow polygon, fragment
//!    by fragment, so a line only cuts where it bounds the shadow, and not in a fragment that
//!    already lies whole in a shadow of the same pair. Exactly-once coverage holds by
//!    construction (the shadow pieces of a piece are the leaves of a BSP rooted at it).
//!
//! Every shadow piece then gets its light mask from one `f64` shadow ray per (level, light), from
//! its inscribed centre, against the list of the cell that point lies in: the cuts follow every
//! shadow edge that crosses the piece (each face that shadows part of a cell is in that cell's
//! list), so one interior point decides the whole shadow piece. Pixels next to a shadow edge are
//! decided by the side function on `f32` cut lines, where an `f32` shadow ray may decide otherwise:
//! the same kind of disagreement as at region edges.
//!
//! A piece is left listed (its pixels test lists as before) where cutting does not pay or cannot
//! be trusted: more than [`MAX_PIECES_PER_PIECE`] shadow pieces, or fewer than
//! [`MIN_PIXELS_PER_SHADOW_PIECE`] pixels each at the largest size (fine meshes, where shadow
//! edges are below a pixel), a grazing preimage, or a pair left to the BVH walk. A cut that would
//! leave a sliver (below the segmentation's area threshold) is refused, as the segmentation's own
//! are: the sliver stays with the rest of its part and takes its mask.

use crate::closed_form;
use crate::geometry::clip3d::clip_front_points;
use crate::geometry::polygon::{area, bbox, inscribed_centre, signed_area, split};
use crate::geometry::{line_through, CutLine, LineTable, Plane};
use crate::occluders::{OccluderLists, PieceCells, MASK_LIGHTS, SHADOWED, WALK_BVH};
use crate::path::BACKGROUND;
use crate::scene::{Scene, View};
use crate::segment::tables::{piece_box, GpuPiece, GpuTables};
use crate::segment::window::KeepTest;
use crate::segment::{RegionTree, Unfold};
use crate::trace::{intersect_face, Ray, SHADOW_EPS};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

mod silhouette;

/// Most shadow pieces one piece is cut into; past it the piece stays listed.
pub const MAX_PIECES_PER_PIECE: usize = 256;

/// Fewest pixels per shadow piece, on average over a cut piece, at the image size: below it the
/// per-job cost of the pieces (a span search and the constants' loads per row) outweighs the shadow
/// tests they spare, and the piece stays listed.
pub const MIN_PIXELS_PER_SHADOW_PIECE: f64 = 16.0;

/// Least `|cos|` between a preimage vertex ray and a face of the path (as `closed_form::MIN_COS`).
const MIN_COS: f64 = 1e-3;

/// Smallest area (NDC units) of either side of a shadow cut: a smaller side is not cut off but
/// goes with the rest (never dropped), as the segmentation refuses its slivers. Far below the
/// segmentation's own threshold (`4e-8`, 1e-8 of the screen), because a refused side takes the
/// mask of the rest: every point of a convex side this small lies within `sqrt(2 * MIN_AREA)`
/// (about 5e-7 NDC, a four-thousandth of a pixel at 1024²) of the shadow edge or of its own
/// edges, where the side function and an `f32` shadow ray may disagree anyway.
const MIN_AREA: f64 = 1e-13;

/// The shadow pieces of one segmentation, packed as the span pass reads them: the tree's tables
/// with the shadow cuts and pieces appended.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowPieces {
    /// The tree's cut lines, then the shadow cuts'.
    pub lines: Vec<CutLine>,
    /// The tree's pieces, then the shadow pieces (index `tables.pieces.len() + i`).
    pub pieces: Vec<GpuPiece>,
    /// The tree's constraints, then the shadow pieces' (their piece's, then their own cuts, less those
    /// that hold on the whole span window of the shadow piece's box).
    pub constraints: Vec<u32>,
    /// Per shadow piece: its light mask (bit `k * MASK_LIGHTS + j`: in light `j`'s shadow at depth `k`).
    pub masks: Vec<u32>,
    /// Per shadow piece: the leaf piece it is part of.
    pub parents: Vec<u32>,
    /// Per shadow piece: its polygon in NDC.
    pub polygons: Vec<Vec<DVec2>>,
    /// Per shadow piece: its own cuts `(line, side)` below its piece (indices into `lines`).
    pub cuts: Vec<Vec<(u32, bool)>>,
    /// Per leaf piece: whether it was cut (its shadow pieces replace it in the span pass).
    pub cut: Vec<bool>,
    /// Listed pieces left listed, by reason.
    pub left: LeftListed,
}

/// Why listed pieces were not cut.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LeftListed {
    /// Past [`MAX_PIECES_PER_PIECE`] or [`MIN_PIXELS_PER_SHADOW_PIECE`].
    pub over_budget: usize,
    /// A grazing preimage or a degenerate shadow.
    pub untrusted: usize,
    /// A pair left to the BVH walk, or a traced or unshaded piece.
    pub walks: usize,
}

impl ShadowPieces {
    /// How many shadow pieces there are.
    pub fn len(&self) -> usize {
        self.masks.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.masks.is_empty()
    }
}

/// What the cuts need of one render: the scene, its segmentation and tables, the view, the
/// occluder lists with the lights that cast, and the image's pixel count (for the budget).
pub struct Inputs<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its segmentation.
    pub tree: &'a RegionTree,
    /// The segmentation's tables.
    pub tables: &'a GpuTables,
    /// The camera frame.
    pub view: &'a View,
    /// The occluder lists of the tree's pieces.
    pub lists: &'a OccluderLists,
    /// Per light: whether it casts shadows in this render.
    pub casts: &'a [bool],
    /// Pixels of the image (the budget's unit).
    pub pixels: f64,
}

/// Cuts every listed piece of `inputs` (those with no light mask in `masks`) into shadow pieces
/// where that is within the budget (see the module docs).
pub fn build(inputs: &Inputs<'_>, masks: &[Option<u32>]) -> ShadowPieces {
    let t = inputs.tables;
    let mut out = ShadowPieces { cut: vec![false; t.pieces.len()], ..ShadowPieces::default() };
    // The pieces are cut on all cores, each with lines of its own, whose table then joins the
    // whole's in piece order: every line gets the number it would get from cutting the pieces
    // one after another (a piece's new lines in the order it made them).
    let listed: Vec<usize> = (0..t.pieces.len()).filter(|&p| masks[p].is_none()).collect();
    let cut: Vec<CutPiece> = listed
        .into_par_iter()
        .with_max_len(1)
        .map(|p| {
            let mut own = NewLines { base: 0, table: LineTable::new() };
            let subs = cut_piece(inputs, p, &mut own);
            (p, subs, own.table.lines)
        })
        .collect();
    // The shadow cuts' lines, each once, numbered after the tree's.
    let mut lines = NewLines { base: t.lines.len() as u32, table: LineTable::new() };
    for (p, subs, own) in cut {
        let number: Vec<u32> = own.into_iter().map(|l| lines.insert(l)).collect();
        match subs.map(|mut subs| {
            for s in &mut subs {
                for (l, _) in &mut s.cuts {
                    *l = number[*l as usize];
                }
            }
            subs
        }) {
            Ok(subs) => {
                out.cut[p] = true;
                for s in subs {
                    out.parents.push(p as u32);
                    out.masks.push(s.mask);
                    out.polygons.push(s.polygon);
                    out.cuts.push(s.cuts);
                }
            }
            Err(Left::OverBudget) => out.left.over_budget += 1,
            Err(Left::Untrusted) => out.left.untrusted += 1,
            Err(Left::Walks) => out.left.walks += 1,
        }
    }
    if out.parents.is_empty() {
        return out;
    }
    out.lines = [t.lines.as_slice(), &lines.table.lines].concat();
    out.pieces = t.pieces.clone();
    out.constraints = t.constraints.clone();
    for i in 0..out.parents.len() {
        let parent = t.pieces[out.parents[i] as usize];
        let own = &t.constraints
            [parent.first_constraint as usize..(parent.first_constraint + parent.constraint_count) as usize];
        // The shadow piece's box, within its piece's (every pixel it holds is one of the piece's).
        let b = piece_box(&bbox(&out.polygons[i]));
        let bbox = [
            b[0].max(parent.bbox[0]),
            b[1].max(parent.bbox[1]),
            b[2].min(parent.bbox[2]),
            b[3].min(parent.bbox[3]),
        ];
        // Its piece's cuts and its own, less those that hold on the whole window of its smaller
        // box (as the tree's pieces list theirs): they change no pixel a span pass looks at, and
        // each costs every job of the piece a search.
        let keep = KeepTest::new(&(
            DVec2::new(f64::from(bbox[0]), f64::from(bbox[1])),
            DVec2::new(f64::from(bbox[2]), f64::from(bbox[3])),
        ));
        let first = out.constraints.len() as u32;
        let lines = &out.lines;
        out.constraints.extend(
            own.iter()
                .copied()
                .chain(out.cuts[i].iter().map(|&(l, s)| (l << 1) | s as u32))
                .filter(|&c| keep.keeps(&lines[(c >> 1) as usize], c & 1 != 0)),
        );
        out.pieces.push(GpuPiece {
            leaf: parent.leaf,
            first_constraint: first,
            constraint_count: out.constraints.len() as u32 - first,
            _pad: 0,
            bbox,
        });
    }
    out
}

/// A listed piece as one core cut it: its index, its shadow pieces (their cuts numbered in
/// its own lines) or why it stays listed, and those lines.
type CutPiece = (usize, Result<Vec<Sub>, Left>, Vec<CutLine>);

/// The lines of the shadow cuts, numbered from `base` (after the tree's lines).
struct NewLines {
    base: u32,
    table: LineTable,
}

impl NewLines {
    /// Index of `l` in the tree's lines followed by these.
    fn insert(&mut self, l: CutLine) -> u32 {
        self.base + self.table.insert(l)
    }
}

/// Why a listed piece stays listed.
enum Left {
    OverBudget,
    Untrusted,
    Walks,
}

/// One shadow piece under construction: its polygon, its cuts below the piece, and its mask.
struct Sub {
    polygon: Vec<DVec2>,
    cuts: Vec<(u32, bool)>,
    mask: u32,
    /// The pairs (bit `slot`) in one of whose shadows it lies whole: another shadow of such a
    /// pair cannot change its mask, so it does not cut it.
    inside: u64,
}

/// Level `k` of a piece's path as the cuts see it: the face, its plane, the unfolding that maps
/// the face's world points to where the eye sees them, and the piece's preimage on the face.
struct Level {
    face: u32,
    plane: Plane,
    unfold: Unfold,
    preimage: Vec<DVec3>,
}

/// The levels of piece `p`'s path (up to its last face), with the preimage of its polygon traced
/// along it in `f64`; `None` where a vertex ray grazes a face.
fn levels_of(scene: &Scene, view: &View, path: &[u32], polygon: &[DVec2]) -> Option<Vec<Level>> {
    let mut origins = vec![view.eye; polygon.len()];
    let mut dirs: Vec<DVec3> = polygon.iter().map(|&q| view.ray_dir(q).normalize()).collect();
    let mut unfold = Unfold::IDENTITY;
    let mut out = Vec::new();
    for &f in path.iter().take_while(|&&f| f != BACKGROUND) {
        let face = &scene.faces[f as usize];
        let plane = face.plane;
        let mut preimage = Vec::with_capacity(polygon.len());
        for (o, d) in origins.iter_mut().zip(dirs.iter_mut()) {
            let cos = plane.normal.dot(*d);
            if cos.is_nan() || cos.abs() < MIN_COS {
                return None;
            }
            let t = (plane.d - plane.normal.dot(*o)) / cos;
            *o += *d * t;
            *d = plane.reflect_dir(*d);
            preimage.push(*o);
        }
        out.push(Level { face: f, plane, unfold, preimage });
        unfold = unfold.compose(&Unfold::reflection(&plane));
    }
    Some(out)
}

/// NDC of world point `x` of a level's face (seen through the level's unfolding).
fn to_ndc(view: &View, unfold: &Unfold, x: DVec3) -> DVec2 {
    view.camera_to_ndc(view.to_camera(unfold.apply(x)))
}

/// The part of space that can shadow a piece's preimage on a level's face from one light: the
/// pyramid from the light through the preimage's edges, between the face's plane and the light's,
/// narrowed by the shadow rays' margins (its planes face inwards). The same for every occluder.
struct CastPyramid {
    planes: Vec<Plane>,
    /// The light's height over the face's plane.
    height: f64,
    /// The vertices' tolerance against the planes.
    tol: f64,
}

impl CastPyramid {
    /// The pyramid of `level`'s preimage from `light`; `Ok(None)` where the light is behind or on
    /// the face's plane (no pixel asks: its cosine is not positive), `Err` where an edge of the
    /// preimage points at the light.
    fn new(level: &Level, light: DVec3) -> Result<Option<Self>, Left> {
        let (n, w) = (level.plane.normal, level.plane.d);
        let height = n.dot(light) - w;
        if height.is_nan() || height <= 0.0 {
            return Ok(None);
        }
        let scale = height + (level.preimage[0] - light).length();
        let tol = 1e-12 * scale;
        let centre = level.preimage.iter().copied().sum::<DVec3>() / level.preimage.len() as f64;
        let m = level.preimage.len();
        let mut planes = Vec::with_capacity(m + 2);
        for i in 0..m {
            let (a, b) = (level.preimage[i] - light, level.preimage[(i + 1) % m] - light);
            let normal = a.cross(b);
            let len = normal.length();
            if !(len > 0.0 && len.is_finite()) {
                return Err(Left::Untrusted);
            }
            let mut normal = normal / len;
            if normal.dot(centre - light) < 0.0 {
                normal = -normal;
            }
            planes.push(Plane { normal, d: normal.dot(light) });
        }
        // A shadow ray from X on the plane meets a point V at the fraction t = d(V) / height of the
        // way to the light (d: height over the plane), and counts only for t strictly between the
        // shadow margins: so only the slab of O between those heights casts.
        planes.push(Plane { normal: n, d: w + SHADOW_EPS * height });
        planes.push(Plane { normal: -n, d: -(w + (1.0 - SHADOW_EPS) * height) });
        Ok(Some(CastPyramid { planes, height, tol }))
    }
}

/// The shadow that face `o` casts from `light` on `level`'s face, clipped to the piece's preimage
/// (`pyramid`, made from this level and light) and mapped to the screen: a counter-clockwise
/// convex polygon, or `None` if `o` casts none on the piece. `Err` where the projection cannot
/// be trusted.
fn shadow_polygon(
    scene: &Scene,
    view: &View,
    level: &Level,
    (light, pyramid): (DVec3, &CastPyramid),
    o: u32,
) -> Result<Option<Vec<DVec2>>, Left> {
    let (n, w, height) = (level.plane.normal, level.plane.d, pyramid.height);
    let mut verts = scene.faces[o as usize].vertices.clone();
    for plane in &pyramid.planes {
        if !clip_front_points(&mut verts, plane, pyramid.tol) {
            return Ok(None);
        }
    }
    let mut out = Vec::with_capacity(verts.len());
    for &v in &verts {
        let below = height - (n.dot(v) - w);
        if below.is_nan() || below <= 1e-9 * height {
            // At the light's own height: its shadow runs off to infinity.
            return Err(Left::Untrusted);
        }
        let x = light + (v - light) * (height / below);
        let q = to_ndc(view, &level.unfold, x);
        if !q.is_finite() {
            return Err(Left::Untrusted);
        }
        out.push(q);
    }
    if signed_area(&out) < 0.0 {
        out.reverse();
    }
    Ok((area(&out) > MIN_AREA).then_some(out))
}

/// The faces that the lists of piece `p` name for pair `slot` (depth x lights + light) over all its
/// cells, each once; `Err(Walks)` where a cell leaves the pair to the BVH walk.
fn union_list(lists: &OccluderLists, cells: &PieceCells, slot: u32) -> Result<Vec<u32>, Left> {
    let mut faces = Vec::new();
    for c in 0..cells.cells() {
        let [first, count] = lists.pairs[(cells.first + c * cells.stride + slot) as usize];
        match count {
            WALK_BVH => return Err(Left::Walks),
            0 | SHADOWED => {}
            n => faces.extend_from_slice(&lists.faces[first as usize..(first + n) as usize]),
        }
    }
    faces.sort_unstable();
    faces.dedup();
    Ok(faces)
}

/// Whether the segment from world point `x` (on face `from`) to `light` is blocked by one of
/// `faces`, strictly between the shadow margins of its ends (as the reference's shadow ray).
fn blocked_by(scene: &Scene, faces: &[u32], x: DVec3, light: DVec3, from: u32) -> bool {
    let ray = Ray { origin: x, dir: light - x };
    faces.iter().any(|&f| {
        let face = &scene.faces[f as usize];
        f != from
            && intersect_face(&ray, &face.vertices, face.plane.normal, false)
                .is_some_and(|h| h.t > SHADOW_EPS && h.t < 1.0 - SHADOW_EPS)
    })
}

/// The world point of NDC point `q` on each level's face, traced along the path in `f64`.
fn world_points(view: &View, levels: &[Level], q: DVec2) -> Vec<DVec3> {
    let (mut o, mut d) = (view.eye, view.ray_dir(q).normalize());
    levels
        .iter()
        .map(|l| {
            let t = (l.plane.d - l.plane.normal.dot(o)) / l.plane.normal.dot(d);
            o += d * t;
            d = l.plane.reflect_dir(d);
            o
        })
        .collect()
}

/// Cuts piece `p` along the shadows of its listed occluders and gives each part its mask.
fn cut_piece(inputs: &Inputs<'_>, p: usize, lines: &mut NewLines) -> Result<Vec<Sub>, Left> {
    let Inputs { scene, tree, view, lists, casts, pixels, .. } = *inputs;
    let piece = &tree.pieces[p];
    let region = &tree.regions[piece.region];
    if region.is_per_pixel() {
        return Err(Left::Walks);
    }
    let lights = casts.len() as u32;
    let cells = PieceCells::of(*lists.pieces.get(p).ok_or(Left::Walks)?);
    let depths = cells.stride.checked_div(lights).unwrap_or(0);
    if depths as usize > closed_form::MAX_LEVELS || lights > MASK_LIGHTS || cells.cells() == 0 {
        return Err(Left::Walks);
    }
    let levels = levels_of(scene, view, &region.path, &piece.polygon).ok_or(Left::Untrusted)?;
    // The pieces' area is in NDC units, 4 for the whole screen.
    let budget = (piece.area * pixels / 4.0 / MIN_PIXELS_PER_SHADOW_PIECE).min(MAX_PIECES_PER_PIECE as f64);
    let solid = |object: usize| scene.objects.get(object).is_some_and(|o| o.convex_solid);
    let mut subs = vec![Sub { polygon: piece.polygon.clone(), cuts: Vec::new(), mask: 0, inside: 0 }];
    // Per pair: its union list, where it needs one (None: the same answer in every cell).
    let mut listed: Vec<Option<Vec<u32>>> = vec![None; cells.stride as usize];
    for (k, level) in levels.iter().enumerate().take(depths as usize) {
        for j in (0..lights).filter(|&j| casts[j as usize]) {
            let slot = k as u32 * lights + j;
            let faces = union_list(lists, &cells, slot)?;
            if faces.is_empty() {
                continue;
            }
            let light = scene.lights[j as usize].position;
            let Some(pyramid) = CastPyramid::new(level, light)? else {
                listed[slot as usize] = Some(faces);
                continue;
            };
            let mut shadows = Vec::with_capacity(faces.len());
            for &o in &faces {
                if let Some(shadow) = shadow_polygon(scene, view, level, (light, &pyramid), o)? {
                    shadows.push((scene.faces[o as usize].object, shadow));
                }
            }
            for shadow in silhouette::merged(shadows, solid) {
                cut_by(&mut subs, &shadow, 1u64 << slot, lines)?;
                if subs.len() as f64 > budget {
                    return Err(Left::OverBudget);
                }
            }
            listed[slot as usize] = Some(faces);
        }
    }
    // Each shadow piece's mask from one point inside it.
    for sub in &mut subs {
        let (q, _) = inscribed_centre(&sub.polygon).ok_or(Left::Untrusted)?;
        let first = lists.pairs_at(p, q).ok_or(Left::Untrusted)?;
        let points = world_points(view, &levels, q);
        for (k, level) in levels.iter().enumerate().take(depths as usize) {
            for j in (0..lights).filter(|&j| casts[j as usize]) {
                let slot = (k as u32 * lights + j) as usize;
                let shadowed = match lists.pairs[first + slot][1] {
                    0 => false,
                    SHADOWED => true,
                    WALK_BVH => return Err(Left::Walks),
                    _ => {
                        let faces = listed[slot].as_deref().unwrap_or(&[]);
                        blocked_by(scene, faces, points[k], scene.lights[j as usize].position, level.face)
                    }
                };
                if shadowed {
                    sub.mask |= 1 << (k as u32 * MASK_LIGHTS + j);
                }
            }
        }
    }
    Ok(subs)
}

/// Cuts the shadow pieces `subs` along the counter-clockwise convex polygon `shadow`: each one
/// that it overlaps is cut by its edges in turn, the part outside an edge kept as it is and the
/// inside cut on, so that a line cuts only where it bounds the shadow. `shadow` is one of pair
/// `pair`'s (its bit): a piece that already lies whole in another of that pair's shadows is left
/// as it is, and the inside part is marked so.
fn cut_by(subs: &mut Vec<Sub>, shadow: &[DVec2], pair: u64, lines: &mut NewLines) -> Result<(), Left> {
    let (lo, hi) = bbox(shadow);
    let n = subs.len();
    for i in 0..n {
        if subs[i].inside & pair != 0 {
            continue;
        }
        let (a, b) = bbox(&subs[i].polygon);
        if a.x > hi.x || a.y > hi.y || b.x < lo.x || b.y < lo.y {
            continue;
        }
        // The cuts along the edges, made only if the shadow overlaps the piece by more than a
        // sliver once all are made (else the first edges would cut for nothing).
        let mut inside = subs[i].polygon.clone();
        let mut outside = Vec::new();
        for e in 0..shadow.len() {
            let Some(line) = line_through(shadow[e], shadow[(e + 1) % shadow.len()]) else {
                continue;
            };
            let parts = split(&inside, &line);
            // A side below the threshold is not cut off: it goes with the rest (never dropped),
            // as the segmentation refuses its slivers. Such a side lies along the edge (a shadow
            // edge on the piece's own edge, as where a box stands on the floor).
            let (area_in, area_out) = (area(&parts.pos), area(&parts.neg));
            if area_out < MIN_AREA && area_out <= area_in {
                continue;
            }
            if area_in < MIN_AREA {
                inside.clear();
                break;
            }
            outside.push((line, parts.neg));
            inside = parts.pos;
        }
        if inside.is_empty() {
            continue;
        }
        let mut cuts = subs[i].cuts.clone();
        for (line, polygon) in outside {
            let l = lines.insert(line);
            let outer = [cuts.as_slice(), &[(l, false)]].concat();
            subs.push(Sub { polygon, cuts: outer, mask: 0, inside: subs[i].inside });
            cuts.push((l, true));
        }
        subs[i].polygon = inside;
        subs[i].cuts = cuts;
        subs[i].inside |= pair;
    }
    Ok(())
}
