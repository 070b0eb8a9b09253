//! `mrpnn bench-sky`: MRPNN under sky light against the path tracer. For a scene (the embedded
//! cloud by default) at a small size it renders the reference (many samples) and, at the same
//! frame count, single scattering, MRPNN with the sky left out of the network (the renderer
//! before sky light: only rays that miss the cloud see the sky), the paper's Algorithm 1 (one sky
//! direction per frame for the whole image, its fields rebuilt every frame) and our K-direction
//! design for several K; for three lightings: the sun alone (the error to match), the sky alone
//! and the sun with a dim sky. Then the flicker of a static view: the relative standard deviation
//! of each single frame's mean luminance over a run of frames, Algorithm 1 against ours.

use super::{Result, open, square_settings};
use crate::progress;
use mrpnn_imaging::{Image, compare, luminance};
use mrpnn_render::{
    GpuScene, NetworkMode, NeuralKernel, PathTracer, Products, RenderSettings, Sampling, Sky,
};
use std::path::PathBuf;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchSkyArgs {
    /// The scene (default: the embedded default scene); its sun and sky are replaced by the
    /// three lightings.
    pub scene: Option<PathBuf>,
    /// Image side, pixels.
    #[arg(long, default_value_t = 64)]
    pub size: u32,
    /// MRPNN frames per image.
    #[arg(long, default_value_t = 256)]
    pub frames: u32,
    /// Path-tracer samples per pixel of each reference.
    #[arg(long, default_value_t = 4096)]
    pub spp: u32,
    /// Sky directions K to measure (comma-separated, each 1..=15).
    #[arg(long, value_delimiter = ',', default_value = "4,8,15")]
    pub directions: Vec<u32>,
    /// Frames of the flicker measurement.
    #[arg(long, default_value_t = 64)]
    pub flicker_frames: u32,
    /// The weights (default: the shipped ones).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

/// One lighting of the table.
struct Lighting {
    name: &'static str,
    sun: [f32; 3],
    sky: [f32; 3],
}

const LIGHTINGS: [Lighting; 3] = [
    Lighting {
        name: "sun only",
        sun: [1.0; 3],
        sky: [0.0; 3],
    },
    Lighting {
        name: "sky only (0.5, 0.7, 1.0)",
        sun: [0.0; 3],
        sky: [0.5, 0.7, 1.0],
    },
    Lighting {
        name: "sun + sky (0.15, 0.2, 0.3)",
        sun: [1.0; 3],
        sky: [0.15, 0.2, 0.3],
    },
];

fn tm_rmse(image: &Image, reference: &Image) -> Result<f64> {
    Ok(compare(image, reference)?.tonemapped_rmse_x100)
}

fn mean_luminance(image: &Image) -> f64 {
    image
        .pixels
        .iter()
        .map(|p| luminance(*p) as f64)
        .sum::<f64>()
        / image.pixels.len() as f64
}

/// Relative standard deviation of the values.
fn relative_std(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    var.sqrt() / mean
}

/// Runs the benchmark and prints its tables (markdown).
pub fn run(a: &BenchSkyArgs) -> Result<()> {
    if let Some(&bad) = a.directions.iter().find(|k| !(1..=15).contains(*k)) {
        return Err(format!("--directions {bad}: each K must be 1..=15").into());
    }
    let (weights, ctx, adapter) = open(a.weights.as_deref())?;
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    let mut gpu = GpuScene::new(&ctx, &grid)?;
    let kernel = NeuralKernel::with_options(&ctx, a.kernel.options())?;
    let net = kernel.upload_weights(&ctx, &weights);
    let tracer = PathTracer::new(&ctx)?;
    let base = square_settings(&scene, a.size);
    let settings_for = |l: &Lighting, k: u32| RenderSettings {
        sun_intensity: l.sun,
        sky: Sky::constant(l.sky),
        sky_directions: k,
        ..base.clone()
    };
    let columns = 3 + a.directions.len();
    let bar = progress::bar((LIGHTINGS.len() * (1 + columns)) as u64 + 2, "bench-sky");
    let mut rows = Vec::new();
    let render = |gpu: &mut GpuScene, s: &RenderSettings, mode| -> Result<(Image, f64)> {
        gpu.prepare(&ctx, s, Products::Mrpnn)?;
        ctx.wait()?;
        let t = Instant::now();
        let image = kernel.render(&ctx, gpu, &net, s, a.frames, 1, mode, |_, _| {})?;
        Ok((image, t.elapsed().as_secs_f64() * 1e3 / a.frames as f64))
    };
    for l in &LIGHTINGS {
        let s = settings_for(l, 8);
        let reference = tracer
            .render(
                &ctx,
                &mut gpu,
                &s,
                Sampling {
                    spp: a.spp,
                    seed: 7,
                    jitter: true,
                },
                |_, _| {},
            )?
            .image;
        bar.inc(1);
        let mut cells = Vec::new();
        let (single, _) = render(&mut gpu, &s, NetworkMode::SingleScatterOnly)?;
        cells.push(format!("{:.2}", tm_rmse(&single, &reference)?));
        bar.inc(1);
        let (ignored, _) = render(&mut gpu, &settings_for(l, 0), NetworkMode::Enabled)?;
        cells.push(format!("{:.2}", tm_rmse(&ignored, &reference)?));
        bar.inc(1);
        // Algorithm 1: one direction, redrawn (fields rebuilt) every frame.
        let one = settings_for(l, 1);
        gpu.prepare(&ctx, &one, Products::Mrpnn)?;
        let mut p = kernel.start(&ctx, &gpu, &net, &one, 1, NetworkMode::Enabled)?;
        let t = Instant::now();
        for f in 0..a.frames {
            gpu.prepare(
                &ctx,
                &RenderSettings {
                    sky_seed: f,
                    ..one.clone()
                },
                Products::Mrpnn,
            )?;
            kernel.advance(&ctx, &mut p, 1)?;
        }
        let alg1_ms = t.elapsed().as_secs_f64() * 1e3 / a.frames as f64;
        let alg1 = p.image(&ctx)?;
        cells.push(format!(
            "{:.2} ({alg1_ms:.0} ms/frame)",
            tm_rmse(&alg1, &reference)?
        ));
        bar.inc(1);
        for &k in &a.directions {
            let (image, ms) = render(&mut gpu, &settings_for(l, k), NetworkMode::Enabled)?;
            let e = compare(&image, &reference)?;
            cells.push(format!(
                "{:.2} (x{:.3} brightness, {ms:.0} ms/frame)",
                e.tonemapped_rmse_x100, e.mean_ratio
            ));
            bar.inc(1);
        }
        rows.push((l.name, cells));
    }
    // Flicker: single frames of the sky-only view.
    let sky = &LIGHTINGS[1];
    let mut frame_means = |redraw: bool, k: u32| -> Result<f64> {
        let s = settings_for(sky, k);
        let mut means = Vec::new();
        for f in 0..a.flicker_frames {
            let sf = RenderSettings {
                sky_seed: if redraw { f } else { 0 },
                ..s.clone()
            };
            gpu.prepare(&ctx, &sf, Products::Mrpnn)?;
            let image = kernel.render(
                &ctx,
                &gpu,
                &net,
                &sf,
                1,
                100 + f,
                NetworkMode::Enabled,
                |_, _| {},
            )?;
            means.push(mean_luminance(&image));
        }
        Ok(relative_std(&means))
    };
    let flicker_alg1 = frame_means(true, 1)?;
    bar.inc(1);
    let flicker_ours = frame_means(false, 8)?;
    bar.inc(1);
    bar.finish_and_clear();
    println!("# MRPNN under sky light\n");
    println!(
        "Adapter: {adapter}. Scene: {}, {} x {} pixels, {} MRPNN frames against the path tracer at {} spp; tone-mapped luminance RMSE x100 (paper Table 1).\n",
        a.scene
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "the embedded default cloud".into()),
        a.size,
        a.size,
        a.frames,
        a.spp
    );
    let mut header = vec![
        "lighting".to_string(),
        "single scattering".into(),
        "sky left out of the network".into(),
        "Algorithm 1 (1 direction per frame)".into(),
    ];
    header.extend(a.directions.iter().map(|k| format!("ours, K = {k}")));
    println!("| {} |", header.join(" | "));
    println!("|{}", "---|".repeat(header.len()));
    for (name, cells) in rows {
        println!("| {name} | {} |", cells.join(" | "));
    }
    println!(
        "\nFlicker (sky only, {} single frames of a static view, relative standard deviation of each frame's mean luminance): Algorithm 1 {:.2}%, ours (K = 8) {:.2}%.",
        a.flicker_frames,
        100.0 * flicker_alg1,
        100.0 * flicker_ours
    );
    Ok(())
}
