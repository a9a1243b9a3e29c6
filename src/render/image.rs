//! Writing renders to files: 8-bit sRGB PNG or JPEG, linear float EXR, false-colour path-id maps.
//! Files go through [`crate::output`]: a temporary beside the target, renamed into place when
//! complete, so a failure never leaves a partial file behind.

use super::RenderError;
use crate::output::{ImageFormat, Outputs};
use std::path::Path;

/// The sRGB transfer function applied to a linear value in [0, 1].
pub fn linear_to_srgb(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// 8-bit sRGB RGBA bytes of a linear image.
pub fn to_srgb8(colors: &[[f32; 4]]) -> Vec<u8> {
    colors
        .iter()
        .flat_map(|c| {
            let q = |v: f32| (linear_to_srgb(v) * 255.0 + 0.5) as u8;
            [q(c[0]), q(c[1]), q(c[2]), 255]
        })
        .collect()
}

/// A distinct opaque colour for a 32-bit id (path hash or region id), for false-colour maps.
pub fn id_color(id: u32) -> [u8; 4] {
    let h = id.wrapping_mul(0x9E37_79B1).rotate_left(7) ^ id;
    [(h >> 24) as u8 | 0x30, (h >> 12) as u8 | 0x30, (h >> 4) as u8 | 0x30, 255]
}

/// Writes `colors` to `path`: EXR (linear float) for `.exr`, 8-bit sRGB PNG for `.png`; any other
/// extension is an error (see [`crate::output::ImageFormat`]).
pub fn write_color_image(
    path: &Path,
    width: u32,
    height: u32,
    colors: &[[f32; 4]],
) -> Result<(), RenderError> {
    let mut out = Outputs::default();
    stage_color_image(&mut out, path, width, height, colors)?;
    out.commit().map_err(output_error)
}

/// Stages `colors` as output `path` of `out` (see [`write_color_image`]).
pub fn stage_color_image(
    out: &mut Outputs,
    path: &Path,
    width: u32,
    height: u32,
    colors: &[[f32; 4]],
) -> Result<(), RenderError> {
    match ImageFormat::of(path).map_err(output_error)? {
        ImageFormat::Exr => {
            let flat: Vec<f32> = colors.iter().flatten().copied().collect();
            let img = image::Rgba32FImage::from_raw(width, height, flat).ok_or_else(|| size_error(path))?;
            out.stage(path, |tmp| img.save_with_format(tmp, image::ImageFormat::OpenExr))
                .map_err(output_error)
        }
        ImageFormat::Png | ImageFormat::Jpeg => stage_rgba8(out, path, width, height, to_srgb8(colors)),
    }
}

/// Stages 8-bit sRGB RGBA bytes as output `path` of `out`: PNG for `.png`, the linear float
/// equivalent for `.exr`.
pub fn stage_rgba8(
    out: &mut Outputs,
    path: &Path,
    width: u32,
    height: u32,
    rgba: Vec<u8>,
) -> Result<(), RenderError> {
    match ImageFormat::of(path).map_err(output_error)? {
        ImageFormat::Png => {
            let img = image::RgbaImage::from_raw(width, height, rgba).ok_or_else(|| size_error(path))?;
            out.stage(path, |tmp| img.save_with_format(tmp, image::ImageFormat::Png)).map_err(output_error)
        }
        ImageFormat::Jpeg => {
            // JPEG has no alpha channel: the opaque RGB, at quality 95.
            let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]).collect();
            let img = image::RgbImage::from_raw(width, height, rgb).ok_or_else(|| size_error(path))?;
            out.stage(path, |tmp| {
                let file = std::fs::File::create(tmp).map_err(image::ImageError::IoError)?;
                let mut enc =
                    image::codecs::jpeg::JpegEncoder::new_with_quality(std::io::BufWriter::new(file), 95);
                enc.encode_image(&img)
            })
            .map_err(output_error)
        }
        ImageFormat::Exr => {
            let colors = rgba8_to_linear(&rgba);
            stage_color_image(out, path, width, height, &colors)
        }
    }
}

/// Linear RGBA of 8-bit sRGB RGBA bytes (alpha scaled, not converted): the inverse of
/// [`to_srgb8`] up to its rounding.
pub fn rgba8_to_linear(rgba: &[u8]) -> Vec<[f32; 4]> {
    rgba.chunks_exact(4)
        .map(|c| [srgb_to_linear(c[0]), srgb_to_linear(c[1]), srgb_to_linear(c[2]), f32::from(c[3]) / 255.0])
        .collect()
}

/// The linear value of an 8-bit sRGB value.
pub fn srgb_to_linear(v: u8) -> f32 {
    let x = f32::from(v) / 255.0;
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

fn output_error(e: crate::output::OutputError) -> RenderError {
    RenderError::Output { path: e.path, message: e.message }
}

/// Writes raw 8-bit sRGB RGBA bytes (PNG, or float EXR by the extension).
pub fn write_rgba8(path: &Path, width: u32, height: u32, rgba: Vec<u8>) -> Result<(), RenderError> {
    let mut out = Outputs::default();
    stage_rgba8(&mut out, path, width, height, rgba)?;
    out.commit().map_err(output_error)
}

/// Writes a false-colour PNG of per-pixel ids.
pub fn write_id_image(path: &Path, width: u32, height: u32, ids: &[u32]) -> Result<(), RenderError> {
    write_rgba8(path, width, height, ids.iter().flat_map(|&i| id_color(i)).collect())
}

fn size_error(path: &Path) -> RenderError {
    RenderError::Output {
        path: path.to_owned(),
        message: "pixel buffer does not match the image size".into(),
    }
}

/// Runs `write` on a temporary file beside `path`, then renames it into place (through
/// [`crate::output`]: regular files only, symlinks written through, modes kept).
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), image::ImageError>,
) -> Result<(), RenderError> {
    crate::output::write_file(path, &[], write).map_err(output_error)
}

/// Writes bytes atomically (for JSON statistics and SVG).
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    atomic_write(path, |tmp| std::fs::write(tmp, bytes).map_err(image::ImageError::IoError))
}
