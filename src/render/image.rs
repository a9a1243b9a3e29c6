//! Writing renders to files: 8-bit sRGB PNG, linear float EXR, false-colour path-id maps.
//! Files are written to a temporary name beside the target and renamed, so a failure never
//! leaves a partial file behind.

use super::RenderError;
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

/// Writes `colors` to `path`: EXR (linear float) when the extension is `exr`, else 8-bit sRGB PNG.
pub fn write_color_image(
    path: &Path,
    width: u32,
    height: u32,
    colors: &[[f32; 4]],
) -> Result<(), RenderError> {
    let is_exr = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if is_exr {
        let flat: Vec<f32> = colors.iter().flatten().copied().collect();
        let img = image::Rgba32FImage::from_raw(width, height, flat).ok_or_else(|| size_error(path))?;
        atomic_write(path, |tmp| img.save_with_format(tmp, image::ImageFormat::OpenExr))
    } else {
        write_rgba8(path, width, height, to_srgb8(colors))
    }
}

/// Writes raw RGBA8 bytes as PNG.
pub fn write_rgba8(path: &Path, width: u32, height: u32, rgba: Vec<u8>) -> Result<(), RenderError> {
    let img = image::RgbaImage::from_raw(width, height, rgba).ok_or_else(|| size_error(path))?;
    atomic_write(path, |tmp| img.save_with_format(tmp, image::ImageFormat::Png))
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

/// Runs `write` on a temporary file next to `path`, then renames it into place.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), image::ImageError>,
) -> Result<(), RenderError> {
    let err = |message: String| RenderError::Output { path: path.to_owned(), message };
    let name = path.file_name().ok_or_else(|| err("not a file name".into()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let ext = path.extension().map(|e| e.to_owned());
    // `image` picks the encoder from the format argument, but keep the extension for clarity.
    let tmp = match ext {
        Some(e) => tmp.with_extension(e),
        None => tmp,
    };
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e.to_string()));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e.to_string())
    })
}

/// Writes bytes atomically (for JSON statistics and SVG).
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    atomic_write(path, |tmp| std::fs::write(tmp, bytes).map_err(image::ImageError::IoError))
}
