//! `mrpnn bench-report`: the performance report (docs/performance.md) in one command: per-pass
//! times, MRPNN and path-tracer ms/frame at two image sizes, network evaluations per second in
//! the fused render kernel, and its multiply-add rate as a fraction of the adapter's measured
//! FMA peak. Every figure is the median of `--runs` timed runs after a warm-up.

use super::{Result, after_warm_up, median};
use mrpnn_render::FrameBreakdown;
use mrpnn_render::{GpuScene, KernelOptions, NetworkMode, NeuralKernel, Precision, Renderer};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchReportArgs {
    /// Network weights (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Timed runs per figure (after a warm-up).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub runs: u32,
    /// Image sides to time, pixels.
    #[arg(long, value_delimiter = ',', default_value = "256,1024")]
    pub sizes: Vec<u32>,
    /// Write the markdown report here (refuses to overwrite without --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite --out.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

/// Multiply-adds of one network evaluation with one distinct albedo channel: every weight
/// matrix entry is one multiply-add (biases and activations are not counted).
fn macs_per_evaluation() -> (usize, usize) {
    let (mut feature, mut albedo) = (0, 0);
    for t in mrpnn_nn::layout() {
        if t.bias {
            continue;
        }
        if t.name.starts_with("albedo.") {
            albedo += t.len();
        } else {
            feature += t.len();
        }
    }
    (feature, albedo)
}

/// Runs the report.
pub fn run(a: &BenchReportArgs) -> Result<()> {
    if let Some(out) = &a.out {
        crate::output::check_file(out, a.force)?;
    }
    if a.sizes.iter().any(|s| *s == 0 || *s > 4096) {
        return Err(format!("--sizes {:?}: each must be in 1..=4096", a.sizes).into());
    }
    let (weights, ctx, adapter) = super::open(a.weights.as_deref())?;
    let scene = mrpnn_scene::Scene::default_scene();
    let grid = mrpnn_volume::procedural::default_cloud();
    let runs = a.runs;
    let f16 = ctx.has_f16();
    let precisions = if f16 { 2 } else { 1 };
    let total = 3 * (runs + 1) as u64
        + a.sizes.len() as u64 * 2 * (runs + 1) as u64
        + precisions * (runs + 1) as u64
        + runs as u64
        + 1;
    let bar = crate::progress::bar(total, "timed runs");

    // Per-pass times, every input changed each run.
    let mut gpu = GpuScene::new(&ctx, &grid)?;
    let pass = super::passes::time_passes(&ctx, &mut gpu, runs, || bar.inc(3))?.map(|t| {
        t.iter()
            .map(|d| d.as_secs_f64() * 1e3)
            .collect::<Vec<f64>>()
    });
    drop(gpu);

    // Frames at each size: wall time of a frame, then one more frame profiled pass by pass.
    let mut renderer = Renderer::with_options(&ctx, &weights, a.kernel.options())?;
    renderer.set_volume(&ctx, &grid)?;
    let kernel = renderer.neural().describe();
    let mut frames = Vec::new();
    for &size in &a.sizes {
        let s = super::square_settings(&scene, size);
        let runs = after_warm_up(runs, |run| {
            let mut prog = renderer.start_mrpnn(&ctx, &s, run)?;
            ctx.wait()?;
            let t = Instant::now();
            renderer.advance_mrpnn(&ctx, &mut prog, 1)?;
            let secs = t.elapsed().as_secs_f64();
            let parts = renderer.profile_mrpnn(&ctx, &mut prog)?;
            bar.inc(1);
            let mut q = renderer.start_reference(&ctx, &s, run)?;
            let t = Instant::now();
            renderer.advance_reference(&ctx, &mut q, 1)?;
            let pt = t.elapsed().as_secs_f64();
            bar.inc(1);
            Ok((secs, pt, parts))
        })?;
        let med =
            |f: &dyn Fn(&(f64, f64, FrameBreakdown)) -> f64| median(runs.iter().map(f).collect());
        let parts = FrameBreakdown {
            track_ms: med(&|r| r.2.track_ms),
            chunks_ms: med(&|r| r.2.chunks_ms),
            gather_ms: med(&|r| r.2.gather_ms),
            network_ms: med(&|r| r.2.network_ms),
            resolve_ms: med(&|r| r.2.resolve_ms),
            queries: runs[0].2.queries,
            gpu_timestamps: runs[0].2.gpu_timestamps,
        };
        frames.push((size, med(&|r| r.0), med(&|r| r.1), parts));
    }

    // The network stage per precision, on a frame of the first size.
    let mut per_precision = Vec::new();
    let s = super::square_settings(&scene, a.sizes[0]);
    for precision in [Precision::F32, Precision::F16]
        .into_iter()
        .take(precisions as usize)
    {
        let options = KernelOptions {
            precision,
            ..a.kernel.options()
        };
        // The renderer's scene, its features already built for these settings.
        let kernel = NeuralKernel::with_options(&ctx, options)?;
        let kernel_weights = kernel.upload_weights(&ctx, &weights);
        let gpu = renderer.scene()?;
        let parts = after_warm_up(runs, |run| {
            let mut prog =
                kernel.start(&ctx, gpu, &kernel_weights, &s, run, NetworkMode::Enabled)?;
            kernel.advance(&ctx, &mut prog, 1)?;
            let parts = kernel.profile_frame(&ctx, &mut prog)?;
            bar.inc(1);
            Ok(parts)
        })?;
        let network_ms = median(parts.iter().map(|p| p.network_ms).collect());
        let queries = median(parts.iter().map(|p| p.queries as f64).collect());
        per_precision.push((precision, kernel.describe(), network_ms, queries));
    }

    // The adapter's FMA peak.
    let peak = mrpnn_render::bench::fma_peak::FmaPeak::new(&ctx, 1 << 16, 4096)?;
    let fma = peak.fmas() / median(after_warm_up(runs, |_| Ok(peak.run(&ctx)?))?);
    bar.inc(runs as u64 + 1);
    bar.finish_and_clear();

    let (feature_macs, albedo_macs) = macs_per_evaluation();
    let macs = (feature_macs + albedo_macs) as f64;
    let mut md = String::new();
    writeln!(md, "# Performance\n")?;
    writeln!(
        md,
        "Made by `mrpnn bench-report` (median of {runs} runs after a warm-up; wall time around \
         each dispatch and its wait). Adapter: **{adapter}**; kernel: {kernel}. Scene: the embedded \
         default cloud (128^3, density 128, g 0.857, grey albedo 1, side sun).\n"
    )?;
    writeln!(md, "## Precomputed passes\n")?;
    writeln!(md, "| pass | ms |\n|---|---|")?;
    for (name, t) in super::passes::TIMED_PASSES.iter().zip(pass) {
        writeln!(md, "| {name} | {:.1} |", median(t))?;
    }
    writeln!(md, "\n## Frames (1 sample per pixel)\n")?;
    writeln!(
        md,
        "| size | MRPNN ms/frame | path tracer ms/frame | collisions (network evaluations) | network evaluations/s (network stage) | network multiply-adds/s | fraction of FMA peak |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    let precision = if renderer.neural().network_shape().half {
        "f16"
    } else {
        "f32"
    };
    let mut last_fraction = 0.0;
    for (size, m, p, parts) in &frames {
        let evals = parts.queries as f64 / (parts.network_ms * 1e-3);
        last_fraction = 100.0 * evals * macs / fma;
        writeln!(
            md,
            "| {size}^2 | {:.1} | {:.1} | {} | {:.3e} | {:.3e} | {last_fraction:.1}% |",
            m * 1e3,
            p * 1e3,
            parts.queries,
            evals,
            evals * macs,
        )?;
    }
    writeln!(
        md,
        "\nWhere an MRPNN frame's time goes ({}; ms per pass kind, summed over the chunks):\n",
        if frames.first().is_some_and(|f| f.3.gpu_timestamps) {
            "GPU timestamps around each pass"
        } else {
            "wall clock around each pass in a submit of its own, with its wait"
        }
    )?;
    writeln!(
        md,
        "| size | tracking + direct light | chunk arguments | descriptor gather | network ({precision}) | resolve | sum |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    for (size, _, _, parts) in &frames {
        writeln!(
            md,
            "| {size}^2 | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {:.1} |",
            parts.track_ms,
            parts.chunks_ms,
            parts.gather_ms,
            parts.network_ms,
            parts.resolve_ms,
            parts.total_ms()
        )?;
    }
    writeln!(
        md,
        "\nThe network stage per precision ({}^2 frame; the fraction is of the f32 FMA peak):\n",
        a.sizes[0]
    )?;
    writeln!(
        md,
        "| precision | kernel | network ms | network evaluations/s | fraction of FMA peak |"
    )?;
    writeln!(md, "|---|---|---|---|---|")?;
    for (p, described, network_ms, queries) in &per_precision {
        let evals = queries / (network_ms * 1e-3);
        writeln!(
            md,
            "| {p} | {described} | {network_ms:.1} | {evals:.3e} | {:.1}% |",
            100.0 * evals * macs / fma
        )?;
    }
    if !f16 {
        writeln!(md, "\n(f16: this adapter has no SHADER_F16.)")?;
    }
    writeln!(
        md,
        "\nOne evaluation with one distinct albedo channel = {feature_macs} (feature stage) + \
         {albedo_macs} (albedo stage) = {} multiply-adds (weight-matrix entries; the descriptor \
         gather, activations and tracking are not counted, so the fraction is a lower bound of \
         the kernel's arithmetic rate). FMA peak of this adapter, measured in the same run \
         (`shaders/bench/fma_peak.wgsl`, 2^16 invocations x 4096 x 16 independent FMAs): {:.3e} FMA/s.",
        feature_macs + albedo_macs,
        fma
    )?;
    writeln!(
        md,
        "\nnetwork stage: {last_fraction:.1}% of the FMA peak ({precision}, {})",
        ctx.adapter_info.name
    )?;
    crate::output::write_report(a.out.as_deref(), &md)?;
    Ok(())
}
