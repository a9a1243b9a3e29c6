//! A shard file's manifest: what it is a band of, as JSON in the file itself (a PNG `tEXt`
//! chunk, an EXR header attribute, both named [`KEY`]), so that a shard is one file that is
//! written and renamed into place whole, and cannot lose its manifest.

use super::{Shard, ShardError};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

pub use crate::render::stream::KEY;

/// What a shard is a band of; merge puts together only shards whose manifests agree on all
/// but `rows` and `shard`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The beamseg version that rendered it.
    pub version: String,
    /// SHA-256 of the scene's files (see [`scene_hash`]).
    pub scene_hash: String,
    /// The whole image's width.
    pub width: u32,
    /// The whole image's height.
    pub height: u32,
    /// The render mode's name.
    pub mode: String,
    /// The level asked for.
    pub level: u32,
    /// The effects simulated (`Effects::enabled`, with the level simulated).
    pub effects: String,
    /// Samples per pixel side of the -aa modes.
    pub aa: u32,
    /// The other options that decide the pixels (frame, exact route, floor, piece limit,
    /// fallback), as one line.
    pub options: String,
    /// The file format: `png` or `exr`.
    pub format: String,
    /// The band: rows `rows[0]..rows[1]` of the image.
    pub rows: [u32; 2],
    /// Which shard of how many.
    pub shard: Shard,
}

/// SHA-256 of a scene's files (the scene file, then its meshes and buffers, as the loader read
/// them), each preceded by its length: equal only for the same scene content.
pub fn scene_hash(sources: &[PathBuf]) -> std::io::Result<String> {
    let mut hash = Sha256::new();
    for p in sources {
        let bytes =
            std::fs::read(p).map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", p.display())))?;
        hash.update((bytes.len() as u64).to_le_bytes());
        hash.update(&bytes);
    }
    Ok(hash.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

impl Manifest {
    /// The manifest as the JSON written into the file (ASCII only, as both formats want).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a manifest always serialises")
    }

    /// The manifest of shard file `path`, and the size of the image it holds, read from its
    /// header alone.
    pub fn read(path: &Path) -> Result<(Manifest, (u32, u32)), ShardError> {
        let fail = |m: String| ShardError::File { path: path.to_owned(), message: m };
        let (text, size) = match crate::output::ImageFormat::of(path).map_err(|e| fail(e.message))? {
            crate::output::ImageFormat::Png => {
                let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
                let reader = png::Decoder::new(std::io::BufReader::new(file))
                    .read_info()
                    .map_err(|e| fail(format!("not a readable PNG: {e}")))?;
                let info = reader.info();
                let text =
                    info.uncompressed_latin1_text.iter().find(|t| t.keyword == KEY).map(|t| t.text.clone());
                (text, (info.width, info.height))
            }
            crate::output::ImageFormat::Exr => {
                let meta = exr::meta::MetaData::read_from_file(path, false)
                    .map_err(|e| fail(format!("not a readable EXR: {e}")))?;
                let header = meta.headers.first().ok_or_else(|| fail("an EXR without a header".into()))?;
                let text = match header.own_attributes.other.get(&exr::meta::attribute::Text::from(KEY)) {
                    Some(exr::meta::attribute::AttributeValue::Text(t)) => Some(t.to_string()),
                    _ => None,
                };
                let size = header.layer_size;
                (text, (size.0 as u32, size.1 as u32))
            }
            crate::output::ImageFormat::Jpeg => return Err(fail("a shard is a PNG or an EXR".into())),
        };
        let text = text.ok_or_else(|| fail(format!("not a beamseg shard (no {KEY} manifest in it)")))?;
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| fail(format!("its {KEY} manifest is not readable: {e}")))?;
        Ok((manifest, size))
    }
}
