//! Memory is bounded by the tile, not the image: a 4096 x 4096 `flat` render in bands of 32 rows
//! streamed to a PNG, with this process's peak resident memory read from /proc. Untiled, the
//! image's buffers alone (ids, 8-bit and linear colours: 24 bytes a pixel) would take 384 MiB.
//! Alone in its test binary, so that no other test's memory is counted.

use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::output::Outputs;
use beamseg::render::renderer::{Mode, RenderOptions, Renderer};
use beamseg::render::stream::ImageStream;
use beamseg::scene::{load_scene, Effects};

/// Peak resident memory of this process (`VmHWM`) in KiB.
fn peak_rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = s.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM");
    line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("a number")
}

#[test]
fn a_large_image_in_small_tiles_stays_within_a_bound_of_the_tile() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cube-mirror.toml");
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new(&GpuOptions { validation: true, ..GpuOptions::from_env() }).expect("a device");
    let effects = Effects::of(&scene, scene.settings.max_level);
    let mut r = Renderer::new(&gpu, &scene, effects).expect("upload");
    let dir = tempfile::tempdir().unwrap();
    let (w, h, tile) = (4096u32, 4096u32, (4096u32, 32u32));
    let mut render = |size: (u32, u32)| {
        let out = dir.path().join(format!("{}x{}.png", size.0, size.1));
        let mut outputs = Outputs::new(&[&path]);
        let tmp = outputs.begin(&out).unwrap();
        let mut image = ImageStream::create(&out, &tmp, size.0, size.1).unwrap();
        let opts = RenderOptions { tile: Some(tile), ..RenderOptions::default() };
        let stats = r
            .render_tiles(Mode::Flat, size.0, size.1, &opts, &mut |t| image.add_rgba8(&t.tile, &t.rgba8))
            .unwrap_or_else(|e| panic!("{e}"));
        image.finish().unwrap();
        outputs.finish(&out).unwrap();
        outputs.commit().unwrap();
        stats
    };
    // The pipelines, the segmentation and a tile's buffers, once.
    render((256, 256));
    let before = peak_rss_kib();
    let stats = render((w, h));
    let growth = peak_rss_kib().saturating_sub(before);
    let tile_bytes = u64::from(tile.0 * tile.1) * 24;
    eprintln!(
        "{} tiles of {:?}: peak grew by {} MiB over {} MiB (a tile's buffers: {} KiB)",
        stats.tiles,
        stats.tile,
        growth >> 10,
        before >> 10,
        tile_bytes >> 10
    );
    assert!(
        growth < 32 << 10,
        "peak resident memory grew by {} MiB for a {w}x{h} image in {tile:?} tiles",
        growth >> 10
    );
    assert_eq!(stats.tiles, 128, "bands of 32 rows");
    let decoded = image::open(dir.path().join(format!("{w}x{h}.png"))).expect("the streamed PNG decodes");
    assert_eq!((decoded.width(), decoded.height()), (w, h));
}
