//! The library's shader-harness use: compile a GLSL compute kernel that is not one of beamseg's
//! (`examples/saxpy.comp`) to SPIR-V with glslang, run it on the Vulkan device (lavapipe where
//! there is no GPU) with validation on, binding its buffers and specialisation constants by
//! name, and compare its output with a Rust twin.
//! `cargo run --release --example shader_check`

use beamseg::gpu::{Gpu, GpuOptions, Pass, SpecValue};
use std::error::Error;
use std::path::Path;
use std::process::Command;

/// The kernel, beside this file.
const KERNEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/saxpy.comp");

/// Elements the kernel computes (its `N`); the buffers hold a few more, which it must not touch.
const N: u32 = 1000;

/// Elements in each buffer.
const LEN: usize = 1024;

/// Largest difference from the Rust twin accepted: a fused multiply-add on the device (llvmpipe
/// fuses where the CPU can) differs from Rust's two roundings by at most an `f32` ulp of the
/// result, below 2.4e-7 for results under 2 in magnitude.
const TOLERANCE: f32 = 1e-6;

/// What one run found.
pub struct Report {
    /// The device it ran on.
    pub device: String,
    /// The largest difference between the kernel's and the Rust twin's results.
    pub worst: f32,
    /// The element where it is.
    pub at: usize,
    /// GPU time of the dispatch in milliseconds.
    pub ms: f64,
}

/// The SPIR-V of the GLSL compute shader at `source`, compiled by glslang (`GLSLANG_VALIDATOR`,
/// else `glslangValidator` on the path) for Vulkan 1.1, as beamseg's own shaders are.
pub fn compile(source: &Path) -> Result<Vec<u8>, Box<dyn Error>> {
    let glslang = std::env::var("GLSLANG_VALIDATOR").unwrap_or_else(|_| "glslangValidator".into());
    let spv = std::env::temp_dir().join(format!("beamseg-shader-check-{}.spv", std::process::id()));
    let run = Command::new(&glslang)
        .args(["--target-env", "vulkan1.1", "-o"])
        .arg(&spv)
        .arg(source)
        .output()
        .map_err(|e| format!("cannot run `{glslang}` (the Debian package glslang-tools): {e}"))?;
    if !run.status.success() {
        let _ = std::fs::remove_file(&spv);
        let log = String::from_utf8_lossy(&run.stdout);
        return Err(format!("`{glslang}` failed on {}:\n{log}", source.display()).into());
    }
    let spirv = std::fs::read(&spv)?;
    std::fs::remove_file(&spv)?;
    Ok(spirv)
}

/// The Rust twin of the kernel: `y = a * x + y` over the first `n` elements.
pub fn saxpy(a: f32, x: &[f32], y: &mut [f32], n: usize) {
    for (y, x) in y.iter_mut().zip(x).take(n) {
        *y += a * x;
    }
}

/// Compiles and runs the kernel on `gpu` and compares it with [`saxpy`]; an error where they
/// differ by more than [`TOLERANCE`] or the kernel wrote past its `N` elements.
pub fn check(gpu: &Gpu) -> Result<Report, Box<dyn Error>> {
    let spirv = compile(Path::new(KERNEL))?;
    // The constants by their GLSL names: a name the kernel does not declare, or a value of the
    // wrong type, is refused here, naming the constant.
    let spec = [("N", SpecValue::U32(N)), ("ACCUMULATE", SpecValue::Bool(true))];
    let pipeline = gpu.pipeline_from_spirv("saxpy", &spirv, &spec)?;
    // Inputs from a fixed sequence: every run compares the same numbers.
    let x: Vec<f32> = (0..LEN).map(|i| ((i * 7919) % 2000) as f32 / 1000.0 - 1.0).collect();
    let y: Vec<f32> = (0..LEN).map(|i| ((i * 104_729) % 2000) as f32 / 2000.0 - 0.5).collect();
    let a = 0.75f32;
    let (xs, ys) = (gpu.upload("Xs", &x)?, gpu.upload("Ys", &y)?);
    let timings = gpu.run(&[Pass {
        name: "saxpy",
        pipeline: &pipeline,
        // Bound by the kernel's block names, in any order.
        buffers: &[("Ys", &ys), ("Xs", &xs)],
        push: &a.to_ne_bytes(),
        threads: [N, 1, 1],
    }])?;
    let got: Vec<f32> = ys.read();
    let mut want = y.clone();
    saxpy(a, &x, &mut want, N as usize);
    if got[N as usize..] != want[N as usize..] {
        return Err(format!("the kernel wrote past its {N} elements").into());
    }
    // A NaN from the device counts as the largest difference.
    let diff = |(g, w): (&f32, &f32)| Some((g - w).abs()).filter(|d| !d.is_nan()).unwrap_or(f32::INFINITY);
    let (at, worst) =
        got.iter()
            .zip(&want)
            .map(diff)
            .enumerate()
            .fold((0, 0.0f32), |best, (i, d)| if d > best.1 { (i, d) } else { best });
    if worst > TOLERANCE {
        return Err(format!("element {at}: {} on the device, {} in Rust", got[at], want[at]).into());
    }
    Ok(Report { device: gpu.info().name.clone(), worst, at, ms: timings[0].ms })
}

fn main() -> Result<(), Box<dyn Error>> {
    // Validation on: a mistake in the kernel or in how it is run is a message, and fails the run.
    let gpu = Gpu::new(&GpuOptions { validation: true, ..GpuOptions::from_env() })?;
    let report = check(&gpu)?;
    let messages = gpu.take_messages();
    if !messages.is_empty() {
        return Err(format!("the validation layer said:\n{}", messages.join("\n")).into());
    }
    println!(
        "saxpy on {}: {N} elements in {:.3} ms; worst difference from Rust {:e} (element {}), no validation message",
        report.device, report.ms, report.worst, report.at
    );
    Ok(())
}
