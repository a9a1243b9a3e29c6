//! Whether two images decode to the same pixels, bit for bit (PNG, EXR or JPEG, any mix): the
//! scale-out check's comparison of a merged image with a one-process render
//! (`scripts/scale-out-check.sh`). Prints `equal` and exits 0, or what differs and exits 1.
//!
//! `cargo run --release --example same_pixels -- A.png B.png`

use std::process::ExitCode;

/// The decoded size and RGBA pixels of `path`, as the bits of 32-bit floats (8-bit channels
/// map one to one onto them).
pub fn decode(path: &str) -> Result<((u32, u32), Vec<u32>), String> {
    let image = image::open(path).map_err(|e| format!("{path}: {e}"))?.into_rgba32f();
    let size = image.dimensions();
    Ok((size, image.into_raw().into_iter().map(f32::to_bits).collect()))
}

/// `None` when `a` and `b` decode equal, else what differs.
pub fn difference(a: &str, b: &str) -> Result<Option<String>, String> {
    let ((sa, pa), (sb, pb)) = (decode(a)?, decode(b)?);
    if sa != sb {
        return Ok(Some(format!("{a} is {}x{}, {b} is {}x{}", sa.0, sa.1, sb.0, sb.1)));
    }
    let off = pa.chunks_exact(4).zip(pb.chunks_exact(4)).filter(|(p, q)| p != q).count();
    Ok((off > 0).then(|| format!("{off} of {} pixels differ", pa.len() / 4)))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = &args[..] else {
        eprintln!("usage: same_pixels A B");
        return ExitCode::from(2);
    };
    match difference(a, b) {
        Ok(None) => {
            println!("equal");
            ExitCode::SUCCESS
        }
        Ok(Some(why)) => {
            println!("differ: {why}");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
