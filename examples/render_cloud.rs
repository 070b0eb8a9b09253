//! The library API in a few lines: load a volume, build a renderer, set scene parameters,
//! render frames, read back and save the image.
//!
//! cargo run --release -p mrpnn-render --example render_cloud -- WEIGHTS.safetensors [VOLUME] [OUT.exr]

use mrpnn_render::{GpuContext, RenderSettings, Renderer};
use mrpnn_scene::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let weights_path = args
        .next()
        .ok_or("usage: render_cloud WEIGHTS.safetensors [VOLUME] [OUT.exr]")?;
    let volume = args.next().unwrap_or_else(|| "builtin:cloud".into());
    let out = args.next().unwrap_or_else(|| "render_cloud.exr".into());

    let ctx = GpuContext::new()?;
    let weights = mrpnn_nn::Weights::load(weights_path.as_ref())?;
    let mut renderer = Renderer::new(&ctx, &weights)?;
    renderer.set_volume(&ctx, &mrpnn_volume::load_source(&volume)?)?;

    let mut scene = Scene::default_scene();
    scene.medium.g = 0.8;
    scene.medium.albedo = [0.99, 0.97, 0.95];
    scene.camera.width = 128;
    scene.camera.height = 128;
    let settings = RenderSettings::from_scene(&Scene::from_toml(&scene.to_toml(), None)?);

    let image = renderer.render(&ctx, &settings, 16, 1, |_, _| {})?;
    image.write_exr(out.as_ref())?;
    println!(
        "{out}: mean radiance {:?} ({})",
        image.mean(),
        renderer.last_rebuild().describe()
    );
    Ok(())
}
