//! Peer renderers for `bench --peer`: another renderer draws the same scene in beamseg's shading
//! model (exported by `scene::json`), so that its time stands beside beamseg's modes and its image
//! is scored against beamseg's reference (the two do the same work only if they agree). The peer
//! is an optional external program; where it or its runtime is missing, `bench` says so and goes
//! on without it.
//!
//! Protocol (the script `bench/peers/mitsuba_whitted.py` for Mitsuba 3):
//! `python3 SCRIPT SCENE.json --size WxH --repeat N --out IMAGE.f32` renders one warm-up and N
//! timed images, writes the last as little-endian `f32` RGB rows (top first), and prints one JSON
//! line with `times_ms`, `version`, `variant` and `threads`. Exit code 3: its dependencies are
//! missing.

use crate::scene::{json, Effects, Scene};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A peer renderer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Peer {
    /// Its name in the report (`mitsuba`).
    pub name: &'static str,
    /// The script that drives it.
    pub script: PathBuf,
    /// The Python interpreter.
    pub python: PathBuf,
}

/// Exit code of a peer script whose dependencies are missing.
pub const EXIT_MISSING: i32 = 3;

impl Peer {
    /// Mitsuba 3 through `bench/peers/mitsuba_whitted.py`, looked for under `root` (the repository).
    pub fn mitsuba(root: &Path) -> Peer {
        Peer {
            name: "mitsuba",
            script: root.join("bench/peers/mitsuba_whitted.py"),
            python: PathBuf::from(std::env::var_os("PYTHON").unwrap_or_else(|| "python3".into())),
        }
    }
}

/// What one peer run gave.
#[derive(Clone, Debug, PartialEq)]
pub struct PeerRun {
    /// Linear colour per pixel (alpha 1).
    pub colors: Vec<[f32; 4]>,
    /// Milliseconds of each timed render (the warm-up excluded).
    pub times_ms: Vec<f64>,
    /// Version, variant and threads, as the peer reported them.
    pub about: String,
    /// The share of the machine's CPU time other guests took while the peer ran (see
    /// [`super::host`]).
    pub host_steal_share: Option<f64>,
}

/// Why a peer gave no result.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// The peer cannot run here (no interpreter, no script, or its dependencies are missing):
    /// `bench` goes on without it.
    #[error("{0}")]
    Unavailable(String),
    /// It ran and failed, or its output was malformed.
    #[error("{0}")]
    Failed(String),
}

/// Longest time a peer may report for one render (an hour), in milliseconds.
pub const MAX_PEER_MS: f64 = 3.6e6;

/// Renders `scene` with `effects` at `width` x `height`, `repeat` timed times, with `peer`; the
/// scene and image go through files in `dir`.
pub fn run(
    peer: &Peer,
    scene: &Scene,
    effects: &Effects,
    width: u32,
    height: u32,
    repeat: usize,
    dir: &Path,
) -> Result<PeerRun, PeerError> {
    if !peer.script.is_file() {
        return Err(PeerError::Unavailable(format!(
            "peer {}: no script at {}",
            peer.name,
            peer.script.display()
        )));
    }
    let scene_path = dir.join(format!("{}-scene.json", peer.name));
    let image_path = dir.join(format!("{}-image.f32", peer.name));
    std::fs::write(&scene_path, json::to_json(scene, effects))
        .map_err(|e| PeerError::Failed(format!("writing {}: {e}", scene_path.display())))?;
    let start = super::host::cpu_ticks();
    let out = Command::new(&peer.python)
        .arg(&peer.script)
        .arg(&scene_path)
        .args(["--size", &format!("{width}x{height}"), "--repeat", &repeat.max(1).to_string(), "--out"])
        .arg(&image_path)
        .output()
        .map_err(|e| {
            PeerError::Unavailable(format!("peer {}: cannot run {}: {e}", peer.name, peer.python.display()))
        })?;
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    if out.status.code() == Some(EXIT_MISSING) {
        return Err(PeerError::Unavailable(format!("peer {}: {stderr}", peer.name)));
    }
    if !out.status.success() {
        return Err(PeerError::Failed(format!("peer {} failed ({}): {stderr}", peer.name, out.status)));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().rev().find(|l| l.trim_start().starts_with('{')).unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| {
        PeerError::Failed(format!("peer {}: its report {line:?} is not JSON: {e}", peer.name))
    })?;
    let times_ms: Vec<f64> =
        v["times_ms"].as_array().map_or_else(Vec::new, |a| a.iter().filter_map(|t| t.as_f64()).collect());
    if times_ms.is_empty() {
        return Err(PeerError::Failed(format!("peer {}: no times in its report {line:?}", peer.name)));
    }
    // A time must be a real duration: the tables and plots divide by it and scale axes to it.
    if let Some(t) = times_ms.iter().find(|t| !(t.is_finite() && **t > 0.0 && **t <= MAX_PEER_MS)) {
        return Err(PeerError::Failed(format!(
            "peer {}: time {t} ms in its report is not a duration above 0 and at most {MAX_PEER_MS} ms",
            peer.name
        )));
    }
    let about = format!("{} {} ({}, {} threads)", peer.name, v["version"], v["variant"], v["threads"])
        .replace('"', "");
    // Read no more than the image can be: a link to a device or a huge file is refused, not read.
    let pixels = width as usize * height as usize;
    let bytes = crate::scene::read_input(&image_path, 12 * pixels as u64).map_err(|e| {
        PeerError::Failed(format!("peer {}: reading {}: {e}", peer.name, image_path.display()))
    })?;
    if bytes.len() != 12 * pixels {
        return Err(PeerError::Failed(format!(
            "peer {}: image of {} bytes, {} expected for {width}x{height} RGB f32",
            peer.name,
            bytes.len(),
            12 * pixels
        )));
    }
    let f: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let colors = f.chunks_exact(3).map(|c| [c[0], c[1], c[2], 1.0]).collect();
    Ok(PeerRun {
        colors,
        times_ms,
        about,
        host_steal_share: super::host::steal_share(start, super::host::cpu_ticks()),
    })
}
