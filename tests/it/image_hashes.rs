//! Refactors that must not change an image: every shipped scene (TOML, glTF and mesh scenes) and
//! every stability scene, rendered in every mode into a PNG, and in `exact` into an EXR and a
//! JPEG as well, at 96x80, each file decoded and hashed (FNV-1a 64 over its size and its decoded
//! pixels: RGBA bytes, RGB bytes, or `f32` bits), against the committed manifest
//! `tests/image-hashes.txt`.
//!
//! The hashes depend on the device (for llvmpipe its name carries the LLVM version and the vector
//! width) and on whether the CPU fuses multiply-adds (which llvmpipe uses where the CPU has them):
//! the manifest's first line names the device it was written on, and there every hash must match.
//! The driver's version is recorded on the second line but is not part of the key: Mesa 22.3.6 and
//! 25.0.7 gave the same 216 hashes, and a key that held the package version skipped the comparison
//! on every driver but the one it was written on, silently. On another device the hashes are not
//! compared (the test says so), but the manifest must still list exactly the images rendered, so a
//! scene or a mode added without regenerating it fails anywhere.
//!
//! After an intended change of the images (or a driver that changes them), regenerate the manifest
//! on the device it names: `BEAMSEG_WRITE_HASHES=1 cargo test --release --test it image_hashes`.

use crate::gpu_common::with_gpu;
use beamseg::gpu::Gpu;
use beamseg::render::image::{to_srgb8, write_color_image, write_rgba8};
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::scene::{load_scene, Effects};
use std::collections::BTreeMap;
use std::hash::Hasher;
use std::path::{Path, PathBuf};

const MANIFEST: &str = "tests/image-hashes.txt";
const SIZE: (u32, u32) = (96, 80);

/// The scenes, as paths relative to the repository (sorted).
fn scene_files(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for (dir, exts) in
        [("scenes", &["toml", "gltf"][..]), ("scenes/mesh", &["toml"]), ("tests/scenes", &["toml"])]
    {
        for e in std::fs::read_dir(root.join(dir)).unwrap_or_else(|e| panic!("{dir}: {e}")) {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
                out.push(format!("{dir}/{}", p.file_name().unwrap().to_string_lossy()));
            }
        }
    }
    out.sort();
    out
}

/// The device and whether the CPU has fused multiply-add: what the hashes depend on (the driver is
/// recorded beside it, see the module docs).
fn fingerprint(gpu: &Gpu) -> String {
    let fma = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|c| {
        c.lines().find(|l| l.starts_with("flags")).map(|l| l.split_whitespace().any(|f| f == "fma"))
    });
    let fma = match fma {
        Some(true) => "fma",
        Some(false) => "no fma",
        None => "fma unknown",
    };
    format!("{} | {fma}", gpu.info().name)
}

/// The manifest's line naming the driver it was written with.
const DRIVER_PREFIX: &str = "# written with the driver ";

/// FNV-1a 64 of `width`, `height` and `bytes`, as 16 hex digits.
fn hash(width: u32, height: u32, bytes: &[u8]) -> String {
    let mut h = fnv::FnvHasher::default();
    h.write(&width.to_le_bytes());
    h.write(&height.to_le_bytes());
    h.write(bytes);
    format!("{:016x}", h.finish())
}

/// The hash of the image file at `path`, decoded: PNG as RGBA8, JPEG as RGB8, EXR as RGBA f32.
fn file_hash(path: &Path) -> String {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (w, h) = (img.width(), img.height());
    match path.extension().and_then(|e| e.to_str()) {
        Some("exr") => {
            let bits: Vec<u8> =
                img.to_rgba32f().into_raw().iter().flat_map(|v| v.to_bits().to_le_bytes()).collect();
            hash(w, h, &bits)
        }
        Some("jpg") => hash(w, h, img.to_rgb8().as_raw()),
        _ => hash(w, h, img.to_rgba8().as_raw()),
    }
}

/// Renders every scene in every mode (and `exact` in every format) into `dir`; the hash of each,
/// keyed by "scene mode format".
fn render_all(gpu: &Gpu, root: &Path, dir: &Path) -> BTreeMap<String, String> {
    let (w, h) = SIZE;
    let mut out = BTreeMap::new();
    for name in scene_files(root) {
        let scene = load_scene(&root.join(&name)).unwrap_or_else(|e| panic!("{e}"));
        let mut r = Renderer::new(gpu, &scene, Effects::of(&scene, scene.settings.max_level))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        for mode in Mode::ALL {
            let image = r
                .render(mode, w, h, &RenderOptions::default())
                .unwrap_or_else(|e| panic!("{name} {mode:?}: {e}"));
            let formats: &[&str] = if mode == Mode::Exact { &["png", "exr", "jpg"] } else { &["png"] };
            for &ext in formats {
                let file = dir.join(format!("{}-{}.{ext}", name.replace('/', "_"), mode.name()));
                // What `render --out` writes: the GPU's own 8-bit colours where it made them and
                // the file is a PNG, else the linear colours (sRGB-encoded for PNG and JPEG).
                if ext == "png" && !image.pixels.rgba8.is_empty() {
                    write_rgba8(&file, w, h, image.pixels.rgba8.clone()).unwrap();
                } else {
                    write_color_image(&file, w, h, &image.pixels.colors).unwrap();
                }
                out.insert(format!("{name} {} {ext}", mode.name()), file_hash(&file));
            }
            if mode == Mode::Exact {
                // The PNG is the 8-bit encoding of the colours: one check of the decode above.
                let bytes = to_srgb8(&image.pixels.colors);
                assert_eq!(out[&format!("{name} exact png")], hash(w, h, &bytes), "{name}: PNG round trip");
            }
        }
    }
    out
}

/// Every shipped and stability scene, every mode and output format, against the manifest (see
/// the module docs).
#[test]
fn images_are_bit_for_bit_the_manifests() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let (device, driver, images) =
        with_gpu(|gpu| (fingerprint(gpu), gpu.info().driver.clone(), render_all(gpu, &root, dir.path())));
    let path = root.join(MANIFEST);
    if std::env::var_os("BEAMSEG_WRITE_HASHES").is_some() {
        let mut text = format!(
            "device {device}\n{DRIVER_PREFIX}{driver}\n# FNV-1a 64 of each image's size and decoded pixels, {}x{}: scene, mode, format. \
             Regenerate: BEAMSEG_WRITE_HASHES=1 cargo test --release --test it image_hashes\n",
            SIZE.0, SIZE.1
        );
        for (key, h) in &images {
            text.push_str(&format!("{h}  {key}\n"));
        }
        std::fs::write(&path, text).unwrap();
        eprintln!("wrote {} hashes for {device} to {MANIFEST}", images.len());
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{MANIFEST}: {e}"));
    let recorded = text.lines().next().and_then(|l| l.strip_prefix("device ")).unwrap_or("").to_owned();
    let written_with =
        text.lines().find_map(|l| l.strip_prefix(DRIVER_PREFIX)).unwrap_or("an unnamed driver");
    let manifest: BTreeMap<String, String> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("device "))
        .filter_map(|l| l.split_once("  ").map(|(h, k)| (k.to_owned(), h.to_owned())))
        .collect();
    let missing: Vec<&String> = images.keys().filter(|k| !manifest.contains_key(*k)).collect();
    let extra: Vec<&String> = manifest.keys().filter(|k| !images.contains_key(*k)).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "{MANIFEST} does not list the images rendered: not in it {missing:?}, not rendered {extra:?}; \
         regenerate it (see tests/it/image_hashes.rs)"
    );
    if recorded != device {
        eprintln!("{MANIFEST} is for `{recorded}`, this is `{device}`: {} hashes not compared", images.len());
        return;
    }
    let changed: Vec<&String> = images.keys().filter(|k| images[*k] != manifest[*k]).collect();
    assert!(
        changed.is_empty(),
        "{} of {} images differ from {MANIFEST} (written with {written_with}, this is {driver}): {changed:?}; \
         if the change is intended, or only the driver changed them, regenerate it",
        changed.len(),
        images.len()
    );
}
