//! Memory is bounded by the tile, not the image: large renders in bands of 32 rows streamed to
//! their files, `flat` into a PNG and `exact` into a linear EXR, and a merge of shards streamed
//! the same way (docs/scale-out.md), with this process's peak resident memory read from /proc
//! and reset between them (they take turns). Untiled, a 4096 x
//! 4096 `flat` image's buffers alone (ids, 8-bit and linear colours: 24 bytes a pixel) would take
//! 384 MiB, a 2048 x 2048 `exact` one's (linear colours on the device and read back, ids, masks:
//! 40 bytes a pixel) 160 MiB. Alone in its test binary, so that no other test's memory is
//! counted; where /proc cannot be read or reset, the tests fail.

use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::output::Outputs;
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::render::stream::ImageStream;
use beamseg::scene::{load_scene, Effects};
use std::sync::Mutex;

/// One test at a time: they share the process's peak.
static TURN: Mutex<()> = Mutex::new(());

#[path = "support/peak_memory.rs"]
mod peak_memory;
use peak_memory::{peak_rss_kib, reset_peak};

/// Renders cube-mirror in `mode` at `size` in `tile`s to `name` (PNG or EXR by its extension),
/// after a small render of the same mode (pipelines, segmentation, a tile's buffers); returns the
/// growth of the peak in KiB over that, and the tile count.
fn streamed_growth(mode: Mode, (w, h): (u32, u32), tile: (u32, u32), name: &str) -> (u64, usize) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new(&GpuOptions { validation: true, ..GpuOptions::from_env() }).expect("a device");
    let mut r = Renderer::new(&gpu, &scene, Effects::of(&scene, scene.settings.max_level)).expect("upload");
    let dir = tempfile::tempdir().unwrap();
    let mut render = |(w, h): (u32, u32), name: &str| {
        let out = dir.path().join(name);
        let mut outputs = Outputs::new(&[&path]);
        let tmp = outputs.begin(&out).unwrap();
        let mut image = ImageStream::create(&out, &tmp, w, h).unwrap();
        let opts = RenderOptions { tile: Some(tile), ..RenderOptions::default() };
        let stats = r
            .render_tiles(mode, w, h, &opts, &mut |t| {
                if t.pixels.rgba8.is_empty() {
                    image.add_linear(&t.tile, &t.pixels.colors)
                } else {
                    image.add_rgba8(&t.tile, &t.pixels.rgba8)
                }
            })
            .unwrap_or_else(|e| panic!("{e}"));
        image.finish().unwrap();
        outputs.finish(&out).unwrap();
        outputs.commit().unwrap();
        stats
    };
    render((256, 256), &format!("small-{name}"));
    let before = reset_peak();
    let stats = render((w, h), name);
    let growth = peak_rss_kib().saturating_sub(before);
    // Decoded after the peak is read: the decoded image is the whole image.
    let decoded = image::open(dir.path().join(name)).expect("the streamed image decodes");
    assert_eq!((decoded.width(), decoded.height()), (w, h), "{name}");
    eprintln!(
        "{mode:?} {w}x{h} in {} tiles of {:?}: peak grew by {} MiB",
        stats.tiles,
        stats.tile,
        growth >> 10
    );
    (growth, stats.tiles)
}

/// `flat` at 4096 x 4096 in 4096 x 32 tiles into a PNG. Claim: 128 bands, and the peak grows by
/// under 16 MiB (measured 3) (the image's buffers would be 384 MiB).
#[test]
fn a_large_flat_png_in_small_tiles_stays_within_a_bound_of_the_tile() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (growth, tiles) = streamed_growth(Mode::Flat, (4096, 4096), (4096, 32), "flat.png");
    assert_eq!(tiles, 128, "bands of 32 rows");
    assert!(
        growth < 16 << 10,
        "peak resident memory grew by {} MiB for 4096x4096 in 32-row tiles",
        growth >> 10
    );
}

/// `exact` at 2048 x 2048 in 2048 x 32 tiles into a linear EXR (f32 colours all the way). Claim:
/// 64 bands, and the peak grows by under 16 MiB (measured 8) (the image's buffers would be 160 MiB).
#[test]
fn a_large_exact_exr_in_small_tiles_stays_within_a_bound_of_the_tile() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (growth, tiles) = streamed_growth(Mode::Exact, (2048, 2048), (2048, 32), "exact.exr");
    assert_eq!(tiles, 64, "bands of 32 rows");
    assert!(
        growth < 16 << 10,
        "peak resident memory grew by {} MiB for 2048x2048 in 32-row tiles",
        growth >> 10
    );
}

/// `beamseg merge`'s streaming: 8 `flat` shards of a 4096 x 4096 PNG (rendered by the binary, in
/// processes of their own) merged here. Claim: the merge decodes to the unsharded image, and the
/// peak grows by under 16 MiB while it runs (measured 3; the image is 64 MiB of RGBA).
#[test]
fn a_merge_of_large_shards_holds_rows_not_the_image() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let render = |out: &std::path::Path, shard: Option<String>| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_beamseg"));
        cmd.args(["render", "scenes/cube-mirror.toml", "--mode", "flat", "--size", "4096x4096", "--out"]);
        cmd.arg(out).current_dir(env!("CARGO_MANIFEST_DIR"));
        if let Some(s) = shard {
            cmd.args(["--shard", &s]);
        }
        let status = cmd.status().expect("the binary runs");
        assert!(status.success(), "render {}: {status}", out.display());
    };
    let shards: Vec<_> = (0..8).map(|i| dir.path().join(format!("shard-{i}.png"))).collect();
    for (i, p) in shards.iter().enumerate() {
        render(p, Some(format!("{i}/8")));
    }
    let (whole, merged) = (dir.path().join("whole.png"), dir.path().join("merged.png"));
    render(&whole, None);
    let before = reset_peak();
    let plan = beamseg::shard::merge::plan(&shards).unwrap_or_else(|e| panic!("{e}"));
    let mut outputs = Outputs::new(&shards);
    let tmp = outputs.begin(&merged).unwrap();
    beamseg::shard::merge::write(&plan, &merged, &tmp).unwrap_or_else(|e| panic!("{e}"));
    outputs.finish(&merged).unwrap();
    outputs.commit().unwrap();
    let growth = peak_rss_kib().saturating_sub(before);
    eprintln!("merge of 8 shards of 4096x4096: peak grew by {} MiB", growth >> 10);
    // Decoded after the peak is read: the decoded images are whole.
    let decode = |p: &std::path::Path| image::open(p).expect("decodes").to_rgba8().into_raw();
    assert!(decode(&merged) == decode(&whole), "the merge differs from the unsharded render");
    assert!(growth < 16 << 10, "peak resident memory grew by {} MiB in the merge", growth >> 10);
}
