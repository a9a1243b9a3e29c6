//! Image files written while a tiled render runs: the tiles of one band of rows are gathered,
//! and each finished band goes to the file, so that memory holds one band, not the image.
//! PNG is encoded row by row as the bands come; EXR (scanline blocks of 16 rows, ZIP) too, on a
//! thread of its own whose queue holds at most two bands; JPEG, whose encoder wants the whole
//! image, keeps every band until the end. The file is a temporary of [`crate::output::Outputs`]:
//! a render that fails leaves nothing behind.

use super::image::{rgba8_to_linear, to_srgb8};
use super::tile::Tile;
use super::RenderError;
use crate::output::ImageFormat;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

/// The keyword of the PNG text chunk, and the name of the EXR attribute, that hold a shard's
/// manifest (`crate::shard::manifest`).
pub const KEY: &str = "beamseg-shard";

/// Rows of one EXR scanline block with ZIP compression.
const EXR_BLOCK_ROWS: u32 = 16;

/// How hard a PNG is compressed (the pixels are the same either way).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PngEncoding {
    /// zlib-style deflate: the smaller file (a 1024 x 1024 `exact` frame of boxes-40: 170 KB,
    /// written in 46-54 ms on the 2-core development machine).
    #[default]
    Balanced,
    /// The fast deflate: 1.5-2.1x the bytes in a fifth to an eighth of the time (boxes-40: 259
    /// KB in 5-7 ms), for animations, where encoding every frame would otherwise cost half as
    /// much as rendering it, and `render --png fast`.
    Fast,
}

impl PngEncoding {
    /// Every encoding, in the order the command line lists them.
    pub const ALL: [PngEncoding; 2] = [PngEncoding::Balanced, PngEncoding::Fast];

    /// The name the command line uses (`--png NAME`).
    pub fn name(self) -> &'static str {
        match self {
            PngEncoding::Balanced => "balanced",
            PngEncoding::Fast => "fast",
        }
    }

    /// One line of help for the command line.
    pub fn summary(self) -> &'static str {
        match self {
            PngEncoding::Balanced => "zlib-style deflate: the smaller file",
            PngEncoding::Fast => "the fast deflate: 1.5-2x the bytes, written 5-8x faster",
        }
    }
}

/// An image file being written from tiles (see the module docs).
pub struct ImageStream {
    named: PathBuf,
    width: u32,
    height: u32,
    /// First row of the band being gathered, and its rows.
    band: (u32, u32),
    /// Pixels of the band received so far.
    filled: u64,
    /// The band: 8-bit sRGB RGBA (PNG, JPEG) or linear RGBA (EXR).
    band8: Vec<u8>,
    bandf: Vec<f32>,
    /// Rows written (or kept) so far.
    done: u32,
    sink: Sink,
}

enum Sink {
    Png(Box<png::StreamWriter<'static, BufWriter<File>>>),
    Exr { queue: Option<SyncSender<Vec<f32>>>, writer: Option<JoinHandle<Result<(), String>>> },
    Jpeg { file: PathBuf, rgb: Vec<u8> },
}

impl ImageStream {
    /// Starts writing a `width` x `height` image to `tmp`, in the format of `named` (the output
    /// as the user named it, for messages).
    pub fn create(named: &Path, tmp: &Path, width: u32, height: u32) -> Result<ImageStream, RenderError> {
        Self::create_with(named, tmp, width, height, PngEncoding::Balanced)
    }

    /// [`Self::create`], a PNG compressed as `png` says.
    pub fn create_with(
        named: &Path,
        tmp: &Path,
        width: u32,
        height: u32,
        png: PngEncoding,
    ) -> Result<ImageStream, RenderError> {
        Self::open(named, tmp, width, height, png, None)
    }

    /// [`Self::create`], with `manifest` in the file's header (a shard's, see
    /// `crate::shard::manifest`): a PNG text chunk or an EXR attribute, named `KEY`; a PNG
    /// compressed as `png` says.
    pub fn create_shard(
        named: &Path,
        tmp: &Path,
        (width, height): (u32, u32),
        manifest: &str,
        png: PngEncoding,
    ) -> Result<ImageStream, RenderError> {
        Self::open(named, tmp, width, height, png, Some(manifest.to_owned()))
    }

    fn open(
        named: &Path,
        tmp: &Path,
        width: u32,
        height: u32,
        png: PngEncoding,
        manifest: Option<String>,
    ) -> Result<ImageStream, RenderError> {
        let fail = |m: String| RenderError::Output { path: named.to_owned(), message: m };
        let format = ImageFormat::of(named).map_err(|e| fail(e.message))?;
        let sink = match format {
            ImageFormat::Png => {
                let file = crate::output::open_temp(tmp).map_err(|e| fail(e.to_string()))?;
                let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
                enc.set_color(png::ColorType::Rgba);
                enc.set_depth(png::BitDepth::Eight);
                enc.set_compression(match png {
                    PngEncoding::Balanced => png::Compression::Balanced,
                    PngEncoding::Fast => png::Compression::Fast,
                });
                enc.set_filter(png::Filter::Adaptive);
                if let Some(text) = &manifest {
                    enc.add_text_chunk(KEY.into(), text.clone()).map_err(|e| fail(e.to_string()))?;
                }
                let writer = enc.write_header().map_err(|e| fail(e.to_string()))?;
                Sink::Png(Box::new(writer.into_stream_writer().map_err(|e| fail(e.to_string()))?))
            }
            ImageFormat::Exr => {
                let file = crate::output::open_temp(tmp).map_err(|e| fail(e.to_string()))?;
                let (queue, bands) = sync_channel::<Vec<f32>>(1);
                let writer = std::thread::spawn(move || {
                    write_exr(BufWriter::new(file), (width, height), manifest, bands)
                });
                Sink::Exr { queue: Some(queue), writer: Some(writer) }
            }
            ImageFormat::Jpeg => {
                if manifest.is_some() {
                    return Err(fail("a shard is a PNG or an EXR, not a JPEG".into()));
                }
                if width > 65535 || height > 65535 {
                    return Err(fail(format!(
                        "JPEG images are at most 65535x65535 pixels, not {width}x{height}"
                    )));
                }
                Sink::Jpeg { file: tmp.to_owned(), rgb: Vec::new() }
            }
        };
        Ok(ImageStream {
            named: named.to_owned(),
            width,
            height,
            band: (0, 0),
            filled: 0,
            band8: Vec::new(),
            bandf: Vec::new(),
            done: 0,
            sink,
        })
    }

    fn fail(&self, message: impl Into<String>) -> RenderError {
        RenderError::Output { path: self.named.clone(), message: message.into() }
    }

    /// Adds a tile of linear RGBA colours.
    pub fn add_linear(&mut self, tile: &Tile, colors: &[[f32; 4]]) -> Result<(), RenderError> {
        if matches!(self.sink, Sink::Exr { .. }) {
            let flat: Vec<f32> = colors.iter().flatten().copied().collect();
            self.add(tile, &[], &flat)
        } else {
            self.add(tile, &to_srgb8(colors), &[])
        }
    }

    /// Adds a tile of 8-bit sRGB RGBA bytes.
    pub fn add_rgba8(&mut self, tile: &Tile, rgba: &[u8]) -> Result<(), RenderError> {
        if matches!(self.sink, Sink::Exr { .. }) {
            self.add_linear(tile, &rgba8_to_linear(rgba))
        } else {
            self.add(tile, rgba, &[])
        }
    }

    /// Places a tile's pixels (4 values each, in `bytes` or in `floats`) in the band, and writes
    /// the band once it is whole.
    fn add(&mut self, tile: &Tile, bytes: &[u8], floats: &[f32]) -> Result<(), RenderError> {
        let n = tile.pixels() as usize * 4;
        if bytes.len().max(floats.len()) != n || tile.x + tile.width > self.width {
            return Err(self.fail(format!("a {}x{} tile came with {} values", tile.width, tile.height, n)));
        }
        if self.filled == 0 {
            if tile.y != self.done || tile.x != 0 {
                return Err(self.fail(format!(
                    "tile at ({}, {}) out of order: row {} is next",
                    tile.x, tile.y, self.done
                )));
            }
            self.band = (tile.y, tile.height);
            let len = self.width as usize * tile.height as usize * 4;
            if floats.is_empty() {
                self.band8.resize(len, 0);
            } else {
                self.bandf.resize(len, 0.0);
            }
        } else if tile.y != self.band.0 || tile.height != self.band.1 {
            return Err(self.fail("a tile of another band came before this band was whole"));
        }
        if floats.is_empty() {
            tile.paste(bytes, &mut self.band8, self.width, self.band.0, 4);
        } else {
            tile.paste(floats, &mut self.bandf, self.width, self.band.0, 4);
        }
        self.filled += tile.pixels();
        if self.filled == u64::from(self.width) * u64::from(self.band.1) {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the whole band.
    fn flush(&mut self) -> Result<(), RenderError> {
        let result = match &mut self.sink {
            Sink::Png(w) => w.write_all(&self.band8).map_err(|e| e.to_string()),
            Sink::Exr { queue, .. } => match queue {
                Some(q) => {
                    q.send(std::mem::take(&mut self.bandf)).map_err(|_| "the EXR writer stopped".to_string())
                }
                None => Err("the EXR writer is closed".into()),
            },
            Sink::Jpeg { rgb, .. } => {
                rgb.extend(self.band8.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]));
                Ok(())
            }
        };
        if let Err(e) = result {
            // The EXR writer's own error says more than a closed queue.
            let message = self.writer_error().unwrap_or(e);
            return Err(self.fail(message));
        }
        self.done += self.band.1;
        self.filled = 0;
        Ok(())
    }

    /// The EXR writer thread's error, if it stopped with one.
    fn writer_error(&mut self) -> Option<String> {
        if let Sink::Exr { queue, writer } = &mut self.sink {
            queue.take();
            if let Some(h) = writer.take() {
                return match h.join() {
                    Ok(Ok(())) => None,
                    Ok(Err(e)) => Some(e),
                    Err(_) => Some("the EXR writer panicked".into()),
                };
            }
        }
        None
    }

    /// Finishes the file once every row was added.
    pub fn finish(mut self) -> Result<(), RenderError> {
        if self.done != self.height {
            return Err(self.fail(format!("only {} of {} rows were rendered", self.done, self.height)));
        }
        match std::mem::replace(&mut self.sink, Sink::Jpeg { file: PathBuf::new(), rgb: Vec::new() }) {
            Sink::Png(w) => {
                let result = w.finish().map_err(|e| e.to_string());
                result.map_err(|e| self.fail(e))
            }
            Sink::Exr { queue, writer } => {
                self.sink = Sink::Exr { queue, writer };
                match self.writer_error() {
                    Some(e) => Err(self.fail(e)),
                    None => Ok(()),
                }
            }
            Sink::Jpeg { file, rgb } => {
                let img = image::RgbImage::from_raw(self.width, self.height, rgb)
                    .ok_or_else(|| self.fail("pixel buffer does not match the image size"))?;
                let write = || -> Result<(), image::ImageError> {
                    let f = crate::output::open_temp(&file).map_err(image::ImageError::IoError)?;
                    let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(BufWriter::new(f), 95);
                    enc.encode_image(&img)
                };
                write().map_err(|e| self.fail(e.to_string()))
            }
        }
    }
}

/// The EXR writer thread: a linear RGBA float image in scanline blocks, from bands of whole rows
/// received in order.
fn write_exr(
    file: BufWriter<File>,
    (width, height): (u32, u32),
    manifest: Option<String>,
    bands: std::sync::mpsc::Receiver<Vec<f32>>,
) -> Result<(), String> {
    use exr::error::UnitResult;
    use exr::meta::attribute::{ChannelDescription, LineOrder, SampleType, Text};
    use exr::meta::header::Header;
    use exr::meta::BlockDescription;
    use exr::prelude::{Compression, Vec2};
    let channels = ["A", "B", "G", "R"]
        .into_iter()
        .map(|name| ChannelDescription::new(name, SampleType::F32, true))
        .collect::<smallvec::SmallVec<[ChannelDescription; 5]>>();
    let mut header = Header::new(Text::from("beamseg"), Vec2(width as usize, height as usize), channels)
        .with_encoding(Compression::ZIP16, BlockDescription::ScanLines, LineOrder::Increasing);
    if let Some(text) = manifest {
        let value = Text::new_or_none(text).ok_or("the manifest is not Latin-1 text")?;
        header
            .own_attributes
            .other
            .insert(Text::from(KEY), exr::meta::attribute::AttributeValue::Text(value));
    }
    let (w, block_rows) = (width as usize, EXR_BLOCK_ROWS as usize);
    exr::block::write(file, smallvec::smallvec![header], true, |meta, chunks| {
        use exr::block::writer::ChunksWriter;
        let mut pending: Vec<f32> = Vec::new();
        let mut y = 0usize;
        let mut write_block = |rows: &[f32], y: usize| -> UnitResult {
            let lines = rows.len() / (4 * w);
            let mut data = Vec::with_capacity(rows.len() * 4);
            for line in rows.chunks_exact(4 * w) {
                // Per line, each channel's samples in turn, alphabetically: A, B, G, R.
                for c in [3usize, 2, 1, 0] {
                    for px in line.chunks_exact(4) {
                        data.extend_from_slice(&px[c].to_ne_bytes());
                    }
                }
            }
            let block = exr::block::UncompressedBlock {
                index: exr::block::BlockIndex {
                    layer: 0,
                    pixel_position: Vec2(0, y),
                    pixel_size: Vec2(w, lines),
                    level: Vec2(0, 0),
                },
                data,
            };
            chunks.write_chunk(y / block_rows, block.compress_to_chunk(&meta.headers)?)
        };
        for band in bands.iter() {
            pending.extend_from_slice(&band);
            let whole = pending.len() / (4 * w * block_rows) * (4 * w * block_rows);
            for rows in pending[..whole].chunks_exact(4 * w * block_rows) {
                write_block(rows, y)?;
                y += block_rows;
            }
            pending.drain(..whole);
        }
        if !pending.is_empty() {
            write_block(&pending, y)?;
            y += pending.len() / (4 * w);
        }
        if y != height as usize {
            return Err(exr::error::Error::Invalid(
                format!("the render stopped after {y} of {height} rows").into(),
            ));
        }
        Ok(())
    })
    .map_err(|e| e.to_string())
}
