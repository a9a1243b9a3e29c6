//! Pictures of a segmentation: an SVG of the pieces in NDC (resolution independent) and an RGBA
//! region map rasterised at pixel centres with [`RegionTree::classify`] (the paper's Fig. 6).
//! Colours are false colours per leaf region, derived from its path hash so that the same region
//! keeps its colour across runs and resolutions.

use super::tree::RegionTree;
use crate::geometry::pixel_centre_f32;
use crate::path::path_hash;
use std::fmt::{self, Write};

/// False colour of region `r` (RGB): hue, saturation and value from its path hash; background
/// leaves are drawn in greys.
pub fn region_colour(tree: &RegionTree, r: usize) -> [u8; 3] {
    let reg = &tree.regions[r];
    let h = path_hash(&reg.path);
    if reg.face.is_none() {
        let v = 40 + (h % 40) as u8;
        return [v, v, v + 10];
    }
    let hue = (h & 0xffff) as f64 / 65536.0 * 6.0;
    let s = 0.45 + ((h >> 16) & 0xff) as f64 / 255.0 * 0.45;
    let v = 0.65 + ((h >> 24) & 0xff) as f64 / 255.0 * 0.33;
    let c = v * s;
    let x = c * (1.0 - ((hue % 2.0) - 1.0).abs());
    let (r1, g1, b1) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let q = |t: f64| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [q(r1), q(g1), q(b1)]
}

/// The leaf pieces as an SVG document of polygons in NDC scaled by the aspect ratio: the view box
/// is `[-aspect, aspect] x [-1, 1]` with y pointing up in NDC (flipped for SVG), one polygon per
/// piece filled with its region's colour and stroked thinly so the cuts show. The caller writes
/// it where it goes (the segmentation writes no files).
pub fn svg(tree: &RegionTree) -> String {
    let mut out = String::new();
    // Writing into a String cannot fail.
    let _ = write_svg(tree, &mut out);
    out
}

/// [`svg`] into `w`.
fn write_svg(tree: &RegionTree, w: &mut impl Write) -> fmt::Result {
    let a = tree.params.aspect;
    writeln!(
        w,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} -1 {} 2" width="{}" height="512">"#,
        -a,
        2.0 * a,
        (512.0 * a).round()
    )?;
    writeln!(
        w,
        "<!-- beamseg segmentation: {} leaf regions, {} pieces, {} lines -->",
        tree.leaves.len(),
        tree.pieces.len(),
        tree.lines.len()
    )?;
    for piece in &tree.pieces {
        let [r, g, b] = region_colour(tree, piece.region);
        write!(
            w,
            r##"<polygon fill="#{r:02x}{g:02x}{b:02x}" stroke="#202020" stroke-width="0.5" vector-effect="non-scaling-stroke" points=""##
        )?;
        for p in &piece.polygon {
            write!(w, "{:.6},{:.6} ", p.x * a, -p.y)?;
        }
        writeln!(
            w,
            r#""><title>region {} path {:?}</title></polygon>"#,
            piece.region, tree.regions[piece.region].path
        )?;
    }
    writeln!(w, "</svg>")
}

/// Leaf region of every pixel centre of a `w` x `h` image, row-major from the top.
pub fn region_ids(tree: &RegionTree, w: u32, h: u32) -> Vec<usize> {
    let mut ids = Vec::with_capacity(w as usize * h as usize);
    for j in 0..h {
        for i in 0..w {
            let (x, y) = pixel_centre_f32(i, j, w, h);
            ids.push(tree.leaf_at(x, y));
        }
    }
    ids
}

/// A region colour channel darkened for a boundary pixel (its right or lower neighbour is in
/// another region), the one rule of every region map.
pub fn boundary_shade(c: u8) -> u8 {
    (u32::from(c) * 2 / 5) as u8
}

/// RGBA region map: each pixel the false colour of its leaf region, darker where the right or
/// lower neighbour lies in another leaf region (the region boundaries).
pub fn region_map_rgba(tree: &RegionTree, w: u32, h: u32) -> Vec<u8> {
    let ids = region_ids(tree, w, h);
    false_colour_map(&ids, w, h, |id| region_colour(tree, id))
}

/// RGBA8 of a `w` x `h` id image (row-major from the top): `colour(id)` per pixel, darkened by
/// [`boundary_shade`] where the right or lower neighbour has another id. The one region-map
/// drawing of `segment --png` and `render --mode regions`.
pub fn false_colour_map<T: Copy + PartialEq>(
    ids: &[T],
    w: u32,
    h: u32,
    colour: impl Fn(T) -> [u8; 3],
) -> Vec<u8> {
    let (wu, hu) = (w as usize, h as usize);
    let mut out = Vec::with_capacity(wu * hu * 4);
    for j in 0..hu {
        for i in 0..wu {
            let id = ids[j * wu + i];
            let edge =
                (i + 1 < wu && ids[j * wu + i + 1] != id) || (j + 1 < hu && ids[(j + 1) * wu + i] != id);
            let [r, g, b] = colour(id);
            let k = |c: u8| if edge { boundary_shade(c) } else { c };
            out.extend_from_slice(&[k(r), k(g), k(b), 255]);
        }
    }
    out
}
