//! `mrpnn reference`: the ground-truth path tracer on a scene, to EXR (and PNG).

use crate::output::OutputArgs;
use crate::progress;
use mrpnn_render::{GpuContext, GpuScene, PathTracer, RenderSettings, Sampling};
use std::path::{Path, PathBuf};

/// Options of `mrpnn reference`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReferenceArgs {
    /// Scene file (TOML), or a volume file rendered in the default scene (its camera, light and
    /// medium); default: the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Samples per pixel.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Most scattering events per path.
    #[arg(long, default_value_t = mrpnn_render::settings::DEFAULT_MAX_BOUNCES)]
    pub bounces: u32,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
}

pub fn run(a: &ReferenceArgs) -> Result<(), Box<dyn std::error::Error>> {
    a.output.check()?;
    let launch = std::time::Instant::now();
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    crate::scene_input::say_loaded(&grid, launch);
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let mut settings = RenderSettings::from_scene(&scene);
    settings.max_bounces = a.bounces;
    let mut scene_gpu = GpuScene::new(&ctx, &grid)?;
    let tracer = PathTracer::new(&ctx)?;
    let bar = progress::bar(a.spp as u64, "samples per pixel");
    let est = tracer.render(
        &ctx,
        &mut scene_gpu,
        &settings,
        Sampling {
            spp: a.spp,
            seed: a.seed,
            jitter: true,
        },
        |done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    a.output.write(&est.image)?;
    let s = est.stats;
    let se: f64 = est
        .variance_of_mean
        .pixels
        .iter()
        .map(|v| mrpnn_imaging::luminance(*v) as f64)
        .sum::<f64>();
    let mean = mrpnn_imaging::luminance(est.image.mean().map(|v| v as f32)) as f64;
    println!(
        "wrote {} ({} x {}, {} spp, bounce cap {}) in {:.2} s",
        a.output.out.display(),
        settings.width,
        settings.height,
        a.spp,
        a.bounces,
        s.seconds
    );
    println!(
        "mean luminance {mean:.6} +- {:.2e}; {:.2} scattering vertices per path; {} paths reached the bounce cap, {} rays the step cap",
        (se.max(0.0)).sqrt() / est.image.pixels.len() as f64,
        s.vertices as f64 / s.paths as f64,
        s.bounce_capped,
        s.step_capped
    );
    Ok(())
}

/// `mrpnn compare`: metrics of `a` against reference `b`.
pub fn compare(a: &Path, b: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let ia = mrpnn_imaging::Image::read_exr(a)?;
    let ib = mrpnn_imaging::Image::read_exr(b)?;
    let m = mrpnn_imaging::compare(&ia, &ib)?;
    println!("image:     {}", a.display());
    println!("reference: {}", b.display());
    println!("RMSE (linear):                 {:.6e}", m.rmse);
    println!("relative RMSE (linear):        {:.6}", m.relative_rmse);
    println!(
        "tone-mapped luminance RMSE x100: {:.4}   (paper Table 1: (x/(1+x))^(1/2.2))",
        m.tonemapped_rmse_x100
    );
    println!("PSNR (tone-mapped RGB):        {:.2} dB", m.psnr_db);
    println!("mean luminance ratio:          {:.4}", m.mean_ratio);
    println!(
        "bit-identical pixels:          {} of {}",
        m.identical_pixels,
        ia.pixels.len()
    );
    Ok(())
}
