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

/// The 8-bit sRGB value of a linear value: [`linear_to_srgb`], scaled and rounded.
pub fn srgb8_of(v: f32) -> u8 {
    (linear_to_srgb(v) * 255.0 + 0.5) as u8
}

/// For each level `k` of 1 to 255, the smallest linear value whose [`srgb8_of`] is at least `k`,
/// and for each bucket of floats in (0, 1) sharing their top 14 bits, the level of its smallest.
/// `srgb8_of` does not decrease as its argument grows (checked on every float of [0, 1] once,
/// and on a sample by the tests), so `srgb8_of(v)` is the number of thresholds at or below `v`:
/// start from the bucket's level and step past the thresholds that `v` reaches, at most a few.
/// That replaces a `powf` per channel: 17 instead of 58 ms for a 1024 x 1024 image on the
/// 2-core development machine.
struct Srgb8Table {
    thresholds: [f32; 255],
    bucket_level: Vec<u8>,
}

/// Bits of a float's pattern below its bucket index.
const BUCKET_SHIFT: u32 = 18;

fn srgb8_table() -> &'static Srgb8Table {
    static T: std::sync::OnceLock<Srgb8Table> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut thresholds = [0.0f32; 255];
        for (k, slot) in (1u8..=255).zip(thresholds.iter_mut()) {
            // Bisection over the bit patterns of [0, 1], which order as the floats do.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if srgb8_of(f32::from_bits(mid)) >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *slot = f32::from_bits(lo);
        }
        let buckets = (1.0f32.to_bits() >> BUCKET_SHIFT) as usize + 1;
        let bucket_level = (0..buckets)
            .map(|b| {
                let first = f32::from_bits((b as u32) << BUCKET_SHIFT);
                thresholds.partition_point(|&t| t <= first) as u8
            })
            .collect();
        Srgb8Table { thresholds, bucket_level }
    })
}

impl Srgb8Table {
    /// [`srgb8_of`] of `v`, by the table.
    #[inline]
    fn level(&self, v: f32) -> u8 {
        if v.is_nan() || v <= 0.0 {
            return 0; // as `srgb8_of` clamps them
        }
        if v >= 1.0 {
            return 255;
        }
        let mut k = self.bucket_level[(v.to_bits() >> BUCKET_SHIFT) as usize] as usize;
        while k < 255 && self.thresholds[k] <= v {
            k += 1;
        }
        k as u8
    }
}

/// [`srgb8_of`] by the table: the same byte for every input, NaN and the infinities included.
pub fn srgb8_fast(v: f32) -> u8 {
    srgb8_table().level(v)
}

/// The 8-bit sRGB RGBA bytes of one linear pixel (opaque).
pub fn srgb8_pixel(c: [f32; 4]) -> [u8; 4] {
    let t = srgb8_table();
    [t.level(c[0]), t.level(c[1]), t.level(c[2]), 255]
}

/// 8-bit sRGB RGBA bytes of a linear image.
pub fn to_srgb8(colors: &[[f32; 4]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(4 * colors.len());
    for &c in colors {
        out.extend_from_slice(&srgb8_pixel(c));
    }
    out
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
            out.stage(path, |tmp| save_to(tmp, |w| img.write_to(w, image::ImageFormat::OpenExr)))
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
            out.stage(path, |tmp| save_to(tmp, |w| img.write_to(w, image::ImageFormat::Png)))
                .map_err(output_error)
        }
        ImageFormat::Jpeg => {
            // JPEG has no alpha channel: the opaque RGB, at quality 95.
            let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]).collect();
            let img = image::RgbImage::from_raw(width, height, rgb).ok_or_else(|| size_error(path))?;
            out.stage(path, |tmp| {
                let file = crate::output::open_temp(tmp).map_err(image::ImageError::IoError)?;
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

/// Encodes into temporary `tmp` through a buffered writer.
fn save_to(
    tmp: &Path,
    encode: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<(), image::ImageError>,
) -> Result<(), image::ImageError> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(crate::output::open_temp(tmp).map_err(image::ImageError::IoError)?);
    encode(&mut w)?;
    w.flush().map_err(image::ImageError::IoError)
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
    atomic_write(path, |tmp| crate::output::write_temp(tmp, bytes).map_err(image::ImageError::IoError))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table gives `srgb8_of`'s byte: on every 61st float of [0, 1], on every float within
    /// 256 of each threshold, and on the special values; and `srgb8_of` never decreases along
    /// the every-61st floats (what makes the thresholds exact).
    #[test]
    fn the_threshold_search_gives_the_powf_byte() {
        let one = 1.0f32.to_bits();
        let mut near: Vec<u32> = srgb8_table()
            .thresholds
            .iter()
            .flat_map(|t| {
                let b = t.to_bits();
                b.saturating_sub(256)..(b + 256).min(one + 1)
            })
            .collect();
        near.sort_unstable();
        let mut checked = 0usize;
        let mut last = 0u8;
        for bits in (0..=one).step_by(61) {
            let v = f32::from_bits(bits);
            let (slow, fast) = (srgb8_of(v), srgb8_fast(v));
            assert_eq!(slow, fast, "linear {v:e} (bits {bits:#x}): powf gives {slow}, the search {fast}");
            assert!(slow >= last, "srgb8_of falls from {last} to {slow} at {v:e}");
            last = slow;
            checked += 1;
        }
        for bits in near {
            let v = f32::from_bits(bits);
            let (slow, fast) = (srgb8_of(v), srgb8_fast(v));
            assert_eq!(slow, fast, "linear {v:e} (bits {bits:#x}): powf gives {slow}, the search {fast}");
            checked += 1;
        }
        assert!(checked > 17_000_000, "{checked} floats checked");
        for v in [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, -1.0, 2.0, f32::MIN_POSITIVE] {
            assert_eq!(srgb8_of(v), srgb8_fast(v), "{v}");
        }
    }
}
