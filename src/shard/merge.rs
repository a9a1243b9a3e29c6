//! `merge`: a render's shard files checked against each other, then streamed band by band into
//! the image the same render without `--shard` writes (the same decoded pixels). Every
//! manifest is read and checked before anything is written; memory holds one band, not the
//! image.

use super::manifest::Manifest;
use super::ShardError;
use crate::render::stream::ImageStream;
use crate::render::tile::Tile;
use std::path::{Path, PathBuf};

/// Rows handed to the output at a time when a PNG shard is copied.
const PNG_ROWS: u32 = 64;

/// Shards checked to make one image: its manifest (the first shard's) and the shard files in
/// band order.
#[derive(Debug)]
pub struct Plan {
    /// The first shard's manifest: what the merged image is.
    pub image: Manifest,
    /// The shard files, shard 0 first.
    pub shards: Vec<(PathBuf, Manifest)>,
}

fn file_error(path: &Path, message: String) -> ShardError {
    ShardError::File { path: path.to_owned(), message }
}

/// Reads every shard's manifest and checks that together they make one image: the same
/// version, scene, size, mode, options and format, shards 0 to N-1 each once, bands that tile
/// the rows, files the size their manifests say. Errors name the shard and the field.
pub fn plan(paths: &[PathBuf]) -> Result<Plan, ShardError> {
    let Some(first_path) = paths.first() else {
        return Err(ShardError::Set("no shards to merge".into()));
    };
    let mut shards: Vec<(PathBuf, Manifest)> = Vec::with_capacity(paths.len());
    for p in paths {
        let (m, (w, h)) = Manifest::read(p)?;
        let [start, end] = m.rows;
        if (w, h) != (m.width, end.saturating_sub(start)) || start >= end || end > m.height {
            return Err(file_error(
                p,
                format!(
                    "rows: the file is {w}x{h}, its manifest says rows {start}..{end} of {}x{}",
                    m.width, m.height
                ),
            ));
        }
        if let Some((q, first)) = shards.first() {
            check_same(p, &m, q, first)?;
        }
        if let Some((q, _)) = shards.iter().find(|(_, o)| o.shard == m.shard) {
            return Err(file_error(p, format!("shard: {} again (also {})", m.shard, q.display())));
        }
        shards.push((p.clone(), m));
    }
    let count = shards[0].1.shard.count;
    let missing: Vec<String> = (0..count)
        .filter(|&i| !shards.iter().any(|(_, m)| m.shard.index == i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(ShardError::Set(format!(
            "shard {} missing: {} of {count} shards given (the first is {})",
            missing.join(", "),
            shards.len(),
            first_path.display()
        )));
    }
    shards.sort_by_key(|(_, m)| m.shard.index);
    let mut next = 0;
    for (p, m) in &shards {
        let [start, end] = m.rows;
        if start != next {
            let what =
                if start < next { "overlap the band before" } else { "leave a gap after the band before" };
            return Err(file_error(
                p,
                format!("rows: {start}..{end} of shard {} {what} (which ends at {next})", m.shard),
            ));
        }
        next = end;
    }
    let image = shards[0].1.clone();
    if next != image.height {
        let (p, m) = shards.last().expect("one shard at least");
        return Err(file_error(
            p,
            format!("rows: the last band, shard {}, ends at {next}, not at {}", m.shard, image.height),
        ));
    }
    Ok(Plan { image, shards })
}

/// Refuses shard `p` (manifest `m`) unless it is of the image that `q`'s `first` is of.
fn check_same(p: &Path, m: &Manifest, q: &Path, first: &Manifest) -> Result<(), ShardError> {
    let fields: [(&str, String, String); 10] = [
        ("version", m.version.clone(), first.version.clone()),
        ("scene_hash", m.scene_hash.clone(), first.scene_hash.clone()),
        ("size", format!("{}x{}", m.width, m.height), format!("{}x{}", first.width, first.height)),
        ("mode", m.mode.clone(), first.mode.clone()),
        ("level", m.level.to_string(), first.level.to_string()),
        ("effects", m.effects.clone(), first.effects.clone()),
        ("aa", m.aa.to_string(), first.aa.to_string()),
        ("options", m.options.clone(), first.options.clone()),
        ("format", m.format.clone(), first.format.clone()),
        ("shard count", m.shard.count.to_string(), first.shard.count.to_string()),
    ];
    for (field, mine, theirs) in fields {
        if mine != theirs {
            let what = if field == "scene_hash" { " (another scene)" } else { "" };
            return Err(file_error(p, format!("{field}{what}: {mine}, but {} has {theirs}", q.display())));
        }
    }
    Ok(())
}

/// Writes the image of `plan` to `tmp` (the temporary of output `named`, whose format must be
/// the shards'), band by band.
pub fn write(plan: &Plan, named: &Path, tmp: &Path) -> Result<(), ShardError> {
    let out_error = |m: String| ShardError::Output { path: named.to_owned(), message: m };
    let (width, height) = (plan.image.width, plan.image.height);
    let mut image = ImageStream::create(named, tmp, width, height).map_err(|e| out_error(e.to_string()))?;
    for (path, m) in &plan.shards {
        let fail = |m: String| file_error(path, m);
        let first_row = m.rows[0];
        if plan.image.format == "exr" {
            let band = read_exr(path).map_err(fail)?;
            let tile = Tile { x: 0, y: first_row, width, height: m.rows[1] - first_row };
            image.add_linear(&tile, &band).map_err(|e| out_error(e.to_string()))?;
            continue;
        }
        let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
        let mut reader =
            png::Decoder::new(std::io::BufReader::new(file)).read_info().map_err(|e| fail(e.to_string()))?;
        let info = reader.info();
        if (info.color_type, info.bit_depth) != (png::ColorType::Rgba, png::BitDepth::Eight) {
            return Err(fail("format: not an 8-bit RGBA PNG, as beamseg writes its shards".into()));
        }
        let row_bytes = width as usize * 4;
        let mut y = first_row;
        while y < m.rows[1] {
            let rows = PNG_ROWS.min(m.rows[1] - y);
            let mut chunk = Vec::with_capacity(rows as usize * row_bytes);
            for _ in 0..rows {
                let row = reader.next_row().map_err(|e| fail(e.to_string()))?;
                let row = row
                    .ok_or_else(|| fail(format!("ends before row {}", y + chunk.len() as u32 / width / 4)))?;
                chunk.extend_from_slice(row.data());
            }
            let tile = Tile { x: 0, y, width, height: rows };
            image.add_rgba8(&tile, &chunk).map_err(|e| out_error(e.to_string()))?;
            y += rows;
        }
    }
    image.finish().map_err(|e| out_error(e.to_string()))
}

/// An EXR shard's linear RGBA pixels, row-major.
fn read_exr(path: &Path) -> Result<Vec<[f32; 4]>, String> {
    use exr::prelude::{read_first_rgba_layer_from_file, Vec2};
    let image = read_first_rgba_layer_from_file(
        path,
        |size, _| (size.0, vec![[0f32; 4]; size.0 * size.1]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), Vec2(x, y), (r, g, b, a): (f32, f32, f32, f32)| {
            px[y * *w + x] = [r, g, b, a];
        },
    )
    .map_err(|e| format!("not a readable EXR: {e}"))?;
    Ok(image.layer_data.channel_data.pixels.1)
}
