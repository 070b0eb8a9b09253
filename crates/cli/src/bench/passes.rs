//! `mrpnn bench-passes`: wall time of each precomputed pass at full size, median of runs.

use super::{Result, after_warm_up};
use mrpnn_render::features::{density_mips, phase_lut, transmittance_fields};
use mrpnn_render::{FeatureInputs, GpuContext, GpuScene, Products};
use mrpnn_volume::load_source;
use std::time::Duration;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchPassesArgs {
    /// The volume to precompute for (default: the embedded cloud).
    #[arg(default_value = "builtin:cloud")]
    pub volume: String,
    /// Timed runs per pass (after one warm-up run).
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
}

/// The inputs of run `run`: each run changes every input, so that every pass rebuilds.
pub fn varied_inputs(run: u32) -> FeatureInputs {
    FeatureInputs {
        light: [1.0, 0.2 + 0.01 * run as f32, 0.3],
        density_scale: 64.0 + run as f32,
        g: 0.857 - 0.001 * run as f32,
    }
}

/// The passes [`time_passes`] times, in its order, as the tables name them.
pub const TIMED_PASSES: [&str; 4] = [
    "density mips (256^3 .. 1^3)",
    "transmittance fields (128^3 .. 1^3)",
    "of which extinction (a density change alone)",
    "phase LUT (512^2)",
];

/// Times each pass `runs` times after a warm-up: wall times of [`TIMED_PASSES`].
pub fn time_passes(
    ctx: &GpuContext,
    scene: &mut GpuScene,
    runs: u32,
    mut tick: impl FnMut(),
) -> Result<[Vec<Duration>; 4]> {
    let times = after_warm_up(runs, |run| {
        scene.invalidate();
        let (_, t) = scene.prepare_timed(ctx, varied_inputs(run), Products::Mrpnn)?;
        tick();
        let time = |pass| {
            t.ms(pass)
                .map(|ms| Duration::from_secs_f64(ms * 1e-3))
                .ok_or_else(|| format!("every pass was invalidated, so {pass} ran"))
        };
        let extinction = time(transmittance_fields::EXTINCTION_PASS)?;
        Ok([
            time(density_mips::PASS)?,
            time(transmittance_fields::PASS)? + extinction,
            extinction,
            time(phase_lut::PASS)?,
        ])
    })?;
    Ok([0, 1, 2, 3].map(|p| times.iter().map(|t| t[p]).collect()))
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Runs each pass `runs` times after a warm-up and prints median, min and max.
pub fn run(a: &BenchPassesArgs) -> Result<()> {
    let grid = load_source(&a.volume)?;
    let ctx = GpuContext::new()?;
    println!("adapter: {}", ctx.describe());
    println!(
        "volume: {} ({} x {} x {})",
        a.volume,
        grid.dims()[0],
        grid.dims()[1],
        grid.dims()[2]
    );
    let mut scene = GpuScene::new(&ctx, &grid)?;
    let bar = crate::progress::bar(a.runs as u64 + 1, "runs (the first is a warm-up)");
    let times = time_passes(&ctx, &mut scene, a.runs, || bar.inc(1))?;
    bar.finish_and_clear();
    println!(
        "{:<42} {:>10} {:>10} {:>10}",
        format!("pass (median of {} runs, wall ms)", a.runs),
        "median",
        "min",
        "max"
    );
    for (name, mut t) in TIMED_PASSES.iter().zip(times) {
        t.sort();
        println!(
            "{name:<42} {:>10.2} {:>10.2} {:>10.2}",
            ms(t[t.len() / 2]),
            ms(t[0]),
            ms(t[t.len() - 1])
        );
    }
    Ok(())
}
