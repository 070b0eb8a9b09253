//! `mrpnn bench-reference`: path-tracer throughput on the current adapter, with the majorant
//! grid against the global majorant as the baseline in the same run.

use super::{Result, after_warm_up, median};
use mrpnn_render::{GpuContext, GpuScene, Majorant, PathTracer, RenderSettings, Sampling};
use std::path::PathBuf;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchReferenceArgs {
    /// Scene file, or a volume file in the default scene; default: the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Samples per pixel per run.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Timed runs (after a warm-up).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
}

pub fn run(a: &BenchReferenceArgs) -> Result<()> {
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    let ctx = GpuContext::new()?;
    println!("adapter: {}", ctx.describe());
    let settings = RenderSettings::from_scene(&scene);
    println!(
        "scene: {} ({} x {} x {}), {} x {} pixels, {} spp per run, median of {} runs after a warm-up",
        scene.volume.path,
        grid.dims()[0],
        grid.dims()[1],
        grid.dims()[2],
        settings.width,
        settings.height,
        a.spp,
        a.runs
    );
    let tracer = PathTracer::new(&ctx)?;
    let bar = crate::progress::bar(2 * (a.runs as u64 + 1), "runs");
    let mut rows = Vec::new();
    for (name, majorant) in [
        ("majorant grid (8^3 cells)", Majorant::Grid(8)),
        ("global majorant (baseline)", Majorant::Global),
    ] {
        let mut gpu = GpuScene::with_majorant(&ctx, &grid, majorant)?;
        let runs = after_warm_up(a.runs, |run| {
            let sampling = Sampling {
                spp: a.spp,
                seed: 1000 + run,
                jitter: true,
            };
            let est = tracer.render(&ctx, &mut gpu, &settings, sampling, |_, _| {})?;
            bar.inc(1);
            Ok(est.stats)
        })?;
        let last = *runs.last().expect("runs >= 1");
        rows.push((name, median(runs.iter().map(|s| s.seconds).collect()), last));
    }
    bar.finish_and_clear();
    println!(
        "{:<28} {:>12} {:>14} {:>16} {:>12}",
        "majorant", "paths/s", "vertices/s", "density samples/s", "time (s)"
    );
    for (name, t, s) in &rows {
        println!(
            "{name:<28} {:>12.0} {:>14.0} {:>16.3e} {:>12.3}",
            s.paths as f64 / t,
            s.vertices as f64 / t,
            s.lookups as f64 / t,
            t
        );
    }
    println!(
        "majorant-grid speed-up over the global majorant: {:.2}x ({:.2}x fewer density samples)",
        rows[1].1 / rows[0].1,
        rows[1].2.lookups as f64 / rows[0].2.lookups.max(1) as f64
    );
    Ok(())
}
