//! `mrpnn bench-render`: ms per frame (1 sample per pixel) of MRPNN and of the path tracer on
//! the same scene and adapter, and network evaluations per second (point mode).

use super::{Result, after_warm_up, median};
use mrpnn_render::{GpuContext, PointQuery, RenderSettings, Renderer, Sampling};
use std::path::PathBuf;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchRenderArgs {
    /// Scene file, or a volume file in the default scene; default: the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Network weights; default: the shipped weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Timed runs (after a warm-up).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

pub fn run(a: &BenchRenderArgs) -> Result<()> {
    let runs = a.runs;
    let weights_path = mrpnn_nn::resolve_weights_path(a.weights.as_deref())?;
    let weights = mrpnn_nn::Weights::load(&weights_path)?;
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    let ctx = GpuContext::new()?;
    println!("adapter: {}", ctx.describe());
    let settings = RenderSettings::from_scene(&scene);
    let mut renderer = Renderer::with_options(&ctx, &weights, a.kernel.options())?;
    renderer.set_volume(&ctx, &grid)?;
    println!("kernel: {}", renderer.neural().describe());
    println!(
        "scene: {} at {} x {}, median of {runs} runs after a warm-up",
        scene.volume.path, settings.width, settings.height
    );
    let bar = crate::progress::bar(3 * (runs as u64 + 1), "runs");
    let n_queries = 8192usize;
    let queries: Vec<PointQuery> = (0..n_queries)
        .map(|i| {
            let t = i as f32 / n_queries as f32;
            let phi = 2.0 * std::f32::consts::PI * 37.0 * t;
            let omega = [phi.cos() * 0.8, 0.6, phi.sin() * 0.8];
            let y = [-phi.sin(), 0.0, phi.cos()];
            PointQuery::new(
                [0.3 * (t - 0.5), 0.1 * phi.sin(), 0.1 * phi.cos()],
                omega,
                y,
            )
        })
        .collect();
    let times = after_warm_up(runs, |run| {
        let t = Instant::now();
        renderer.render(&ctx, &settings, 1, run, |_, _| {})?;
        let a = t.elapsed().as_secs_f64();
        bar.inc(1);
        let b = renderer
            .reference(
                &ctx,
                &settings,
                Sampling {
                    spp: 1,
                    seed: run,
                    jitter: true,
                },
                |_, _| {},
            )?
            .stats
            .seconds;
        bar.inc(1);
        let t = Instant::now();
        renderer.evaluate_points(&ctx, &settings, &queries)?;
        let c = t.elapsed().as_secs_f64();
        bar.inc(1);
        Ok([a, b, c])
    })?;
    bar.finish_and_clear();
    let [m, p, e] = [0, 1, 2].map(|i| median(times.iter().map(|t| t[i]).collect()));
    println!(
        "MRPNN, 1 spp per frame:             {:>10.1} ms/frame",
        m * 1e3
    );
    println!(
        "path tracer, 1 spp per frame:       {:>10.1} ms/frame",
        p * 1e3
    );
    println!("path-tracer spp in one MRPNN frame: {:>10.2}", m / p);
    println!(
        "network evaluations (descriptor + network, point mode): {:.0} /s",
        n_queries as f64 / e
    );
    Ok(())
}
