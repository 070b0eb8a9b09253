//! `mrpnn render`: the neural renderer on a scene, to EXR (and PNG).

use crate::output::OutputArgs;
use crate::progress;
use mrpnn_render::{GpuContext, NetworkMode, RenderSettings, Renderer};
use std::path::PathBuf;

/// Options of `mrpnn render`.
#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// Scene file (TOML), or a volume file rendered in the default scene (its camera, light and
    /// medium); default: the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Network weights (safetensors); default: the shipped weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Frames (samples per pixel) to accumulate.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
    /// Leave the network out (single scattering only), for comparison.
    #[arg(long)]
    pub single_scatter_only: bool,
    /// Sky directions the network predicts for (0..=15; 0 leaves sky in-scattering out), each
    /// with its own transmittance fields.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(0..=15))]
    pub sky_directions: u32,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

pub fn run(a: &RenderArgs) -> Result<(), Box<dyn std::error::Error>> {
    a.output.check()?;
    let weights_path = mrpnn_nn::resolve_weights_path(a.weights.as_deref())?;
    let weights = mrpnn_nn::Weights::load(&weights_path)?;
    let launch = std::time::Instant::now();
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    crate::scene_input::say_loaded(&grid, launch);
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let settings = RenderSettings {
        sky_directions: a.sky_directions,
        ..RenderSettings::from_scene(&scene)
    };
    let t0 = std::time::Instant::now();
    let mut renderer = Renderer::with_volume(&ctx, &weights, a.kernel.options(), &grid, &settings)?;
    eprintln!(
        "volume uploaded, kernels compiled and features built in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let mode = if a.single_scatter_only {
        NetworkMode::SingleScatterOnly
    } else {
        NetworkMode::Enabled
    };
    let bar = progress::bar(a.spp as u64, "frames");
    let image = renderer.render_mode(&ctx, &settings, a.spp, a.seed, mode, |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    if image.has_non_finite() {
        return Err(
            "the render produced non-finite pixels (please report this with the scene)".into(),
        );
    }
    a.output.write(&image)?;
    println!(
        "wrote {} ({} x {}, {} frames, weights {}) in {:.2} s (kernels and features included); \
         mean luminance {:.6}",
        a.output.out.display(),
        settings.width,
        settings.height,
        a.spp,
        weights_path.display(),
        t0.elapsed().as_secs_f64(),
        mrpnn_imaging::luminance(image.mean().map(|v| v as f32))
    );
    Ok(())
}
