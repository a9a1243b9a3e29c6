//! The library's render use: load a scene, render it in `exact`, write a PNG.
//! `cargo run --release --example render_png -- scenes/cube-mirror.toml out.png`

use beamseg::gpu::{Gpu, GpuOptions};
use beamseg::output::Outputs;
use beamseg::render::{image::stage_color_image, mode::Mode, renderer::RenderOptions, renderer::Renderer};
use beamseg::scene::{load_scene, Effects};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [scene_file, png] = args.as_slice() else { return Err("usage: render_png SCENE OUT.png".into()) };
    let scene = load_scene(scene_file)?;
    let gpu = Gpu::new(&GpuOptions::from_env())?;
    // Only the effects the scene calls for are compiled into the shaders.
    let mut renderer = Renderer::new(&gpu, &scene, Effects::of(&scene, scene.settings.max_level))?;
    let image = renderer.render(Mode::Exact, 640, 480, &RenderOptions::default())?;
    // Written whole or not at all, and never over one of the files the scene was read from.
    let mut outputs = Outputs::new(scene.sources.as_slice());
    stage_color_image(&mut outputs, png, image.width, image.height, &image.pixels.colors)?;
    outputs.commit()?;
    println!("{}: {}x{} in exact, {:.1} ms", png.display(), image.width, image.height, image.stats.total_ms);
    Ok(())
}
