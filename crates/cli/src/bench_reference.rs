//! `mrpnn bench-reference`: path-tracer throughput on the current adapter, with the majorant
//! grid against the global majorant as the baseline in the same run.

use mrpnn_render::{
    GpuContext, Majorant, PathTraceStats, PathTracer, RenderSettings, Sampling, VolumeGpu,
};
use std::path::Path;

use crate::bench_util::median;

pub fn run(scene: Option<&Path>, spp: u32, runs: u32) -> Result<(), Box<dyn std::error::Error>> {
    let (scene, grid) = crate::scene_input::load(scene)?;
    let ctx = GpuContext::new()?;
    println!("adapter: {}", ctx.describe());
    let settings = RenderSettings::from_scene(&scene);
    println!(
        "scene: {} ({} x {} x {}), {} x {} pixels, {spp} spp per run, median of {runs} runs after a warm-up",
        scene.volume.path,
        grid.dims()[0],
        grid.dims()[1],
        grid.dims()[2],
        settings.width,
        settings.height
    );
    let tracer = PathTracer::new(&ctx)?;
    let bar = crate::progress::bar(2 * (runs as u64 + 1), "runs");
    let mut rows = Vec::new();
    for (name, majorant) in [
        ("majorant grid (8^3 cells)", Majorant::Grid(8)),
        ("global majorant (baseline)", Majorant::Global),
    ] {
        let volume = VolumeGpu::upload(&ctx, &grid, majorant)?;
        let mut secs = Vec::new();
        let mut last = PathTraceStats::default();
        for run in 0..=runs {
            let est = tracer.render(
                &ctx,
                &volume,
                &settings,
                Sampling {
                    spp,
                    seed: 1000 + run,
                    jitter: true,
                },
                |_, _| {},
            )?;
            if run > 0 {
                secs.push(est.stats.seconds);
            }
            last = est.stats;
            bar.inc(1);
        }
        rows.push((name, median(secs), last));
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
