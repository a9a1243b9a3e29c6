//! The closed-solid check of objects that must bound a solid: every edge traversed once in
//! each direction, and a positive volume.

use super::context::FileContext;
use super::mesh::{Closure, Mesh};
use crate::scene::{SceneError, SceneErrorKind};
use glam::DVec3;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::ops::Range;

/// Whether a mesh bounds a solid, as [`check_winding`] found it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Closed {
    /// Closed and outward.
    Yes,
    /// Not closed, or never checked (single faces): an edge (its end points) not shared by exactly
    /// two faces, the least in vertex order, or for single faces their first edge; `None`
    /// without faces.
    No(Option<(DVec3, DVec3)>),
}

impl Closed {
    /// Whether the mesh is a closed, outward solid.
    pub(super) fn is_closed(self) -> bool {
        self == Closed::Yes
    }
}

/// For closed solids: every edge traversed once in each direction and positive volume. Returns
/// whether the mesh is a closed, outward solid, and if not an edge that leaves it open.
// One function on purpose: the edge list and the volume come from the same welded loops in one
// pass over the faces (a second pass cost more on a million faces than the length costs here).
pub(super) fn check_winding(
    ctx: &FileContext<'_>,
    mesh: &Mesh,
    element: &str,
    span: Option<Range<usize>>,
) -> Result<Closed, SceneError> {
    if mesh.closure == Closure::Open {
        let first_edge = mesh.faces.first().map(|f| (mesh.vertices[f.idx[0]], mesh.vertices[f.idx[1]]));
        return Ok(Closed::No(first_edge));
    }
    // Weld by exact position, so that meshes listing one corner twice still count as closed.
    let mut canon: HashMap<[u64; 3], usize> = HashMap::default();
    canon.reserve(mesh.vertices.len());
    let weld: Vec<usize> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| {
            // + 0.0 folds -0.0 into 0.0 so both weld together.
            let key = [(v.x + 0.0).to_bits(), (v.y + 0.0).to_bits(), (v.z + 0.0).to_bits()];
            *canon.entry(key).or_insert(i)
        })
        .collect();
    // Edges as (low vertex, high vertex, whether it runs low to high, face), packed into one
    // u128 (32 bits each) and sorted on all cores: the uses of one edge are a run, each direction
    // in face order. (One sort of a flat list: a map of vectors made three million small vectors
    // for a million faces, and sorting tuples of four usizes moved twice the bytes.)
    let pack = |lo: usize, hi: usize, up: bool, face: usize| -> u128 {
        (lo as u128) << 96 | (hi as u128) << 64 | (up as u128) << 32 | face as u128
    };
    let unpack = |e: u128| -> (usize, usize, bool, usize) {
        let w = |k: u32| ((e >> k) & 0xffff_ffff) as usize;
        (w(96), w(64), w(32) == 1, w(0))
    };
    let mut edges: Vec<u128> = Vec::with_capacity(mesh.faces.iter().map(|f| f.idx.len()).sum());
    let mut l: Vec<usize> = Vec::new();
    // The signed volume, from the same welded loops (read only once the mesh proves closed).
    let c = mesh.vertices.iter().copied().sum::<DVec3>() / mesh.vertices.len().max(1) as f64;
    let mut volume = 0.0;
    for (fi, f) in mesh.faces.iter().enumerate() {
        l.clear();
        for &i in &f.idx {
            let w = weld[i];
            if l.last() != Some(&w) {
                l.push(w);
            }
        }
        while l.len() > 1 && l.first() == l.last() {
            l.pop();
        }
        for k in 1..l.len().saturating_sub(1) {
            let (p, q, r) = (mesh.vertices[l[0]] - c, mesh.vertices[l[k]] - c, mesh.vertices[l[k + 1]] - c);
            volume += p.dot(q.cross(r)) / 6.0;
        }
        if l.len() < 2 {
            continue;
        }
        for k in 0..l.len() {
            let (a, b) = (l[k], l[(k + 1) % l.len()]);
            edges.push(pack(a.min(b), a.max(b), a < b, fi));
        }
    }
    if mesh.faces.len() >= super::limits::PARALLEL_FACES {
        edges.par_sort_unstable();
    } else {
        edges.sort_unstable();
    }
    // Closed: every edge used exactly twice. Then consistent: never twice in one direction; the
    // reported pair is the one with the least directed edge (from, to), its faces in face order.
    let mut open: Option<(DVec3, DVec3)> = None;
    let mut twice: Option<((usize, usize), [usize; 2])> = None;
    for run in edges.chunk_by(|x, y| x >> 64 == y >> 64) {
        if run.len() != 2 {
            let (lo, hi, up, _) = unpack(run[0]);
            let (from, to) = if up { (lo, hi) } else { (hi, lo) };
            open = Some((mesh.vertices[from], mesh.vertices[to]));
            break;
        }
        let (e0, e1) = (unpack(run[0]), unpack(run[1]));
        if e0.2 == e1.2 {
            let from_to = if e0.2 { (e0.0, e0.1) } else { (e0.1, e0.0) };
            if twice.is_none_or(|(e, _)| from_to < e) {
                twice = Some((from_to, [e0.3, e1.3]));
            }
        }
    }
    if open.is_some() {
        if mesh.closure == Closure::Solid {
            return Err(ctx.err(
                SceneErrorKind::WindingInconsistent,
                element,
                span.clone(),
                "generated solid is not closed",
            ));
        }
        return Ok(Closed::No(open));
    }
    if let Some(((a, b), fs)) = twice {
        let label = |fi: usize| mesh.faces[fi].label.to_string();
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            mesh.faces[fs[1]].span.clone().or(span),
            format!(
                "faces {} and {} both run from vertex {a} to vertex {b}: the faces of a closed solid must all be \
                 counter-clockwise seen from outside",
                label(fs[0]),
                label(fs[1])
            ),
        ));
    }
    if mesh.faces.is_empty() {
        return Err(ctx.err(SceneErrorKind::EmptyScene, element, span.clone(), "the object has no faces"));
    }
    if volume == 0.0 || !volume.is_finite() {
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            span.clone(),
            format!(
                "the closed solid has no volume to compute ({volume:e}): it is flat, or scaled beyond what \
                 f64 can hold"
            ),
        ));
    }
    if volume < 0.0 {
        return Err(ctx.err(
            SceneErrorKind::WindingInconsistent,
            element,
            span.clone(),
            format!(
                "the closed solid's faces point inward (signed volume {volume:.6}): they must be \
                 counter-clockwise seen from outside"
            ),
        ));
    }
    Ok(Closed::Yes)
}
