//! `mrpnn bench-passes`: wall time of each precomputed pass at full size, median of runs.

use mrpnn_render::{FeatureInputs, GpuContext, Majorant, PrecomputedFeatures, VolumeGpu};
use mrpnn_volume::load_source;
use std::time::Duration;

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Runs each pass `runs` times after a warm-up and prints median, min and max.
pub fn run(source: &str, runs: u32) -> Result<(), Box<dyn std::error::Error>> {
    let grid = load_source(source)?;
    let ctx = GpuContext::new()?;
    println!("adapter: {}", ctx.describe());
    println!(
        "volume: {source} ({} x {} x {})",
        grid.dims()[0],
        grid.dims()[1],
        grid.dims()[2]
    );
    let mut features = PrecomputedFeatures::new(&ctx)?;
    let volume = VolumeGpu::upload(&ctx, &grid, Majorant::default())?;
    let mut times: [Vec<Duration>; 3] = Default::default();
    let bar = crate::progress::bar(runs as u64 + 1, "runs (the first is a warm-up)");
    for run in 0..=runs {
        // Each run changes every input, so every pass rebuilds.
        features.invalidate();
        let t = features.set_volume(&ctx, &volume)?;
        let inputs = FeatureInputs {
            light: [1.0, 0.2 + 0.01 * run as f32, 0.3],
            density_scale: 64.0 + run as f32,
            g: 0.857 - 0.001 * run as f32,
        };
        let u = features.update(&ctx, &inputs)?;
        if run > 0 {
            times[0].push(t.density_mips.expect("mips were invalidated"));
            times[1].push(u.transmittance_fields.expect("light changed"));
            times[2].push(u.phase_lut.expect("g changed"));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "{:<42} {:>10} {:>10} {:>10}",
        format!("pass (median of {runs} runs, wall ms)"),
        "median",
        "min",
        "max"
    );
    let names = [
        "density mips (256^3 .. 1^3)",
        "transmittance fields (128^3 .. 1^3, 128 st.)",
        "phase LUT (512^2)",
    ];
    for (name, t) in names.iter().zip(times) {
        let (lo, hi) = (*t.iter().min().unwrap(), *t.iter().max().unwrap());
        println!(
            "{name:<42} {:>10.2} {:>10.2} {:>10.2}",
            ms(median(t)),
            ms(lo),
            ms(hi)
        );
    }
    Ok(())
}
