//! `mrpnn bench-error`: error against run time of MRPNN and the path tracer on the same scene
//! and adapter, against a high-spp path-traced reference (cached on disk), and the equal-error
//! speed-up (the paper's "convergence boost").
//!
//! Timing: each method's clock covers only its GPU work per step (the dispatch and its wait);
//! reading the image back and measuring it are outside the clock. Feature precomputation (done
//! once per scene, cached) is reported separately, not counted.
//! MRPNN's time is when its error first comes within 5% of its final (converged) value; the
//! path tracer's time is when its error first falls to MRPNN's final error (log-log
//! interpolation between steps), or, if its budget ends first, the extrapolation along the
//! log-log slope of its last 4 steps (clamped to [-1, -0.1]; marked as such).

use mrpnn_imaging::{Image, compare};
use mrpnn_render::{GpuContext, Renderer};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchErrorArgs {
    /// Scene files (TOML) or volume files (in the default scene); none: the embedded default
    /// scene.
    pub scenes: Vec<PathBuf>,
    /// Network weights (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Reference samples per pixel.
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(16..))]
    pub reference_spp: u32,
    /// MRPNN frames.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(2..))]
    pub frames: u32,
    /// Most path-tracer samples per pixel.
    #[arg(long, default_value_t = 2048, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_spp: u32,
    /// Override the scenes' image size (square, pixels).
    #[arg(long)]
    pub size: Option<u32>,
    /// Output directory for CSV, markdown and PNG plot (one set per scene).
    #[arg(long, default_value = "bench-error")]
    pub out: PathBuf,
    /// Also write a combined markdown report (with the plots) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Reference cache directory (default: $XDG_CACHE_HOME/mrpnn or ~/.cache/mrpnn).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

/// One measurement.
#[derive(Clone, Copy, Debug)]
struct Point {
    samples: u32,
    seconds: f64,
    rmse_x100: f64,
    relative_rmse: f64,
}

/// What one scene gave.
struct SceneResult {
    name: String,
    mrpnn: Vec<Point>,
    pt: Vec<Point>,
    mrpnn_time: f64,
    pt_time: f64,
    extrapolated: bool,
    precompute_s: f64,
    size: (u32, u32),
}

fn measure(img: &Image, reference: &Image, samples: u32, seconds: f64) -> Result<Point, String> {
    let m = compare(img, reference).map_err(|e| e.to_string())?;
    Ok(Point {
        samples,
        seconds,
        rmse_x100: m.tonemapped_rmse_x100,
        relative_rmse: m.relative_rmse,
    })
}

/// The first time the curve reaches `target` (log-log interpolation), if it does.
fn time_to_reach(curve: &[Point], target: f64) -> Option<f64> {
    let i = curve.iter().position(|p| p.rmse_x100 <= target)?;
    if i == 0 {
        return Some(curve[0].seconds);
    }
    let (a, b) = (curve[i - 1], curve[i]);
    let f = (target.ln() - a.rmse_x100.ln()) / (b.rmse_x100.ln() - a.rmse_x100.ln());
    Some((a.seconds.ln() + f * (b.seconds.ln() - a.seconds.ln())).exp())
}

/// Least-squares slope of ln(error) against ln(time); -0.5 (Monte Carlo) if undetermined.
fn loglog_slope(points: &[Point]) -> f64 {
    let n = points.len() as f64;
    if points.len() < 2 {
        return -0.5;
    }
    let xs: Vec<f64> = points.iter().map(|p| p.seconds.ln()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.rmse_x100.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    if sxx > 0.0 { sxy / sxx } else { -0.5 }
}

fn run_scene(
    a: &BenchErrorArgs,
    ctx: &GpuContext,
    renderer: &mut Renderer,
    scene_path: Option<&Path>,
) -> Result<SceneResult, Box<dyn std::error::Error>> {
    let (scene, grid, settings, name) = super::load_scene(scene_path, a.size)?;
    renderer.set_volume(ctx, &grid)?;

    let reference = super::reference_image::cached(
        &a.cache,
        ctx,
        renderer,
        &scene,
        &grid,
        &settings,
        a.reference_spp,
        &name,
    )?;

    // Feature precompute, then one untimed frame of each method: the first dispatch of a
    // pipeline includes its JIT compilation on some drivers (seconds on lavapipe).
    let t = Instant::now();
    let mut warm = renderer.start_mrpnn(ctx, &settings, 99)?;
    ctx.wait()?;
    let precompute_s = t.elapsed().as_secs_f64();
    renderer.advance_mrpnn(ctx, &mut warm, 1)?;
    let mut warm = renderer.start_reference(ctx, &settings, 99)?;
    renderer.advance_reference(ctx, &mut warm, 1)?;

    // MRPNN, frame by frame.
    let mut p = renderer.start_mrpnn(ctx, &settings, 1)?;
    let bar = crate::progress::bar(
        (a.frames + a.max_spp) as u64,
        &format!("{name}: frames + spp"),
    );
    let mut mrpnn = Vec::new();
    let mut clock = 0.0;
    for f in 1..=a.frames {
        let t = Instant::now();
        renderer.advance_mrpnn(ctx, &mut p, 1)?;
        clock += t.elapsed().as_secs_f64();
        mrpnn.push(measure(&p.image(ctx)?, &reference, f, clock)?);
        bar.inc(1);
    }
    let final_err = mrpnn.last().expect("frames >= 2").rmse_x100;
    let mrpnn_time = mrpnn
        .iter()
        .find(|q| q.rmse_x100 <= 1.05 * final_err)
        .expect("the last point qualifies")
        .seconds;

    // Path tracer, at doubling sample counts.
    let mut q = renderer.start_reference(ctx, &settings, 2)?;
    let mut pt = Vec::new();
    let mut clock = 0.0;
    let mut target = 1u32;
    while q.samples() < a.max_spp {
        let t = Instant::now();
        while q.samples() < target {
            let n = (target - q.samples()).min(64);
            renderer.advance_reference(ctx, &mut q, n)?;
        }
        clock += t.elapsed().as_secs_f64();
        let point = measure(&q.estimate(ctx)?.image, &reference, q.samples(), clock)?;
        pt.push(point);
        bar.set_position((a.frames + q.samples()) as u64);
        if point.rmse_x100 <= final_err {
            break;
        }
        target = (target * 2).min(a.max_spp);
    }
    bar.finish_and_clear();
    let (pt_time, extrapolated) = match time_to_reach(&pt, final_err) {
        Some(t) => (t, false),
        None => {
            let last = pt.last().expect("at least one step");
            let slope = loglog_slope(&pt[pt.len().saturating_sub(4)..]).clamp(-1.0, -0.1);
            (
                last.seconds * (final_err / last.rmse_x100).powf(1.0 / slope),
                true,
            )
        }
    };
    Ok(SceneResult {
        name,
        mrpnn,
        pt,
        mrpnn_time,
        pt_time,
        extrapolated,
        precompute_s,
        size: (settings.width, settings.height),
    })
}

/// A scene's name in the outputs: its file stem, or `default`.
/// The CSV, plot and markdown files of scene `name`.
fn output_files(a: &BenchErrorArgs, name: &str) -> [PathBuf; 3] {
    ["csv", "png", "md"].map(|ext| a.out.join(format!("{name}.{ext}")))
}

fn write_outputs(
    a: &BenchErrorArgs,
    r: &SceneResult,
) -> Result<String, Box<dyn std::error::Error>> {
    let [csv_path, png_path, md_path] = output_files(a, &r.name);
    let mut csv =
        String::from("method,samples_per_pixel,seconds,tonemapped_rmse_x100,relative_rmse\n");
    for (m, c) in [("mrpnn", &r.mrpnn), ("path_tracer", &r.pt)] {
        for p in c.iter() {
            writeln!(
                csv,
                "{m},{},{:.6},{:.5},{:.6}",
                p.samples, p.seconds, p.rmse_x100, p.relative_rmse
            )?;
        }
    }
    std::fs::write(&csv_path, csv)?;
    crate::plot::error_vs_time(
        &png_path,
        &format!("{} ({}x{})", r.name, r.size.0, r.size.1),
        &[
            (
                "MRPNN",
                r.mrpnn.iter().map(|p| (p.seconds, p.rmse_x100)).collect(),
            ),
            (
                "path tracer",
                r.pt.iter().map(|p| (p.seconds, p.rmse_x100)).collect(),
            ),
        ],
    )?;
    let mut md = String::new();
    writeln!(md, "### {}\n", r.name)?;
    writeln!(
        md,
        "{}x{} px; feature precompute {:.2} s (once per scene, not counted).\n",
        r.size.0, r.size.1, r.precompute_s
    )?;
    writeln!(
        md,
        "| method | spp / frames | GPU time (s) | RMSE x100 | relative RMSE |"
    )?;
    writeln!(md, "|---|---|---|---|---|")?;
    for (m, c) in [("MRPNN", &r.mrpnn), ("path tracer", &r.pt)] {
        let pick: Vec<&Point> = c
            .iter()
            .filter(|p| p.samples.is_power_of_two() || p.samples as usize == c.len())
            .collect();
        for p in pick {
            writeln!(
                md,
                "| {m} | {} | {:.4} | {:.3} | {:.4} |",
                p.samples, p.seconds, p.rmse_x100, p.relative_rmse
            )?;
        }
    }
    let final_err = r.mrpnn.last().map(|p| p.rmse_x100).unwrap_or(0.0);
    writeln!(
        md,
        "\nMRPNN converges to RMSE x100 {final_err:.3} in {:.4} s; the path tracer needs {:.3} s{} \
         to reach it: **equal-error speed-up {:.1}x**.\n",
        r.mrpnn_time,
        r.pt_time,
        if r.extrapolated {
            " (extrapolated past its budget along the slope of its last 4 steps)"
        } else {
            ""
        },
        r.pt_time / r.mrpnn_time
    )?;
    writeln!(md, "![{}]({}.png)\n", r.name, r.name)?;
    std::fs::write(&md_path, &md)?;
    Ok(md)
}

/// Runs the benchmark on every scene.
pub fn run(a: &BenchErrorArgs) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(r) = &a.report {
        crate::output::check_file(r, a.force)?;
    }
    crate::output::check_dir(&a.out)?;
    crate::output::check_dir(&super::reference_image::cache_dir(&a.cache))?;
    let mut names = Vec::new();
    for s in &a.scenes {
        let name = super::scene_name(Some(s));
        if names.contains(&name) {
            return Err(
                format!("two scenes are called {name:?}: their outputs would collide").into(),
            );
        }
        names.push(name);
    }
    for name in names
        .iter()
        .chain(a.scenes.is_empty().then(|| "default".to_string()).iter())
    {
        for p in output_files(a, name) {
            crate::output::check_file(&p, a.force)?;
        }
    }
    let weights = mrpnn_nn::Weights::load(&mrpnn_nn::resolve_weights_path(a.weights.as_deref())?)?;
    let ctx = GpuContext::new()?;
    let adapter = ctx.describe();
    println!("adapter: {adapter}");
    let mut renderer = Renderer::with_options(&ctx, &weights, a.kernel.options())?;
    let kernel = renderer.neural().describe();
    println!("kernel: {kernel}");
    let scenes: Vec<Option<&Path>> = if a.scenes.is_empty() {
        vec![None]
    } else {
        a.scenes.iter().map(|p| Some(p.as_path())).collect()
    };
    let mut report = format!(
        "# Error against run time\n\nAdapter: {adapter}. Reference: {} spp path tracing; MRPNN \
         ({kernel}): {} frames of 1 sample per pixel; path tracer up to {} spp. Error: the \
         paper's tone-mapped RMSE x100. Made by `mrpnn bench-error`.\n\n",
        a.reference_spp, a.frames, a.max_spp
    );
    let mut speedups = Vec::new();
    for s in scenes {
        let r = run_scene(a, &ctx, &mut renderer, s)?;
        let md = write_outputs(a, &r)?;
        let speedup = r.pt_time / r.mrpnn_time;
        println!(
            "{}: MRPNN {:.3} (RMSE x100) in {:.4} s, path tracer {:.4} s{}: {speedup:.1}x",
            r.name,
            r.mrpnn.last().map(|p| p.rmse_x100).unwrap_or(0.0),
            r.mrpnn_time,
            r.pt_time,
            if r.extrapolated {
                " (extrapolated)"
            } else {
                ""
            }
        );
        let rel = a
            .report
            .as_ref()
            .and_then(|rp| rp.parent())
            .and_then(|dir| a.out.strip_prefix(dir).ok())
            .map(|p| p.to_path_buf())
            .unwrap_or_else(|| a.out.clone());
        let png = rel.join(format!("{}.png", r.name));
        report.push_str(&md.replace(
            &format!("]({}.png)", r.name),
            &format!("]({})", png.display()),
        ));
        speedups.push(speedup);
    }
    if let Some(rp) = &a.report {
        std::fs::write(rp, &report).map_err(|e| format!("{}: {e}", rp.display()))?;
    }
    speedups.sort_by(|x, y| x.total_cmp(y));
    let median = speedups[speedups.len() / 2];
    println!("equal-error speed-up: {median:.1} x");
    Ok(())
}
