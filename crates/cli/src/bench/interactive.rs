//! `mrpnn bench-interactive`: what a person at the viewer waits for. For each slider (camera,
//! g, albedo, density, sun, sky), the time from the change to the first whole MRPNN frame that
//! shows it, as the viewer gets there (its restart: the scene brought up to date, the render
//! started; then one frame), beside a steady frame's time; medians of runs, each run moving the
//! slider a little further.

use super::{Result, median};
use mrpnn_render::{RenderSettings, Renderer, SkySource};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchInteractiveArgs {
    /// Scene file (default: `assets/scenes/cloud-daylight.toml`'s look, the embedded default
    /// scene under the daylight sky).
    pub scene: Option<PathBuf>,
    /// Network weights (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Image width, pixels (the viewer's render size).
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 96, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub height: u32,
    /// Slider moves per slider (after a warm-up move).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub runs: u32,
    /// Write the markdown table here (refuses to overwrite without --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite --out.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

/// A slider: its name and how run `run` moves it.
type Slider = (&'static str, fn(&mut RenderSettings, u32));

/// The sliders, each moved by a small step per run, as a drag does.
const SLIDERS: [Slider; 6] = [
    ("camera (orbit)", |s, run| {
        let a = 0.02 * run as f32;
        let o = s.camera.origin;
        s.camera.origin = [
            o[0] * a.cos() + o[2] * a.sin(),
            o[1],
            o[2] * a.cos() - o[0] * a.sin(),
        ];
    }),
    ("g", |s, run| {
        s.g = (s.g - 0.01 * run as f32).clamp(-0.95, 0.95)
    }),
    ("albedo", |s, run| s.albedo = [1.0 - 0.01 * run as f32; 3]),
    ("density scale", |s, run| {
        s.density_scale *= 1.0 + 0.02 * run as f32
    }),
    ("sun direction", |s, run| {
        let a = 0.03 * run as f32;
        let l = s.sun_direction;
        s.sun_direction = [
            l[0] * a.cos() + l[2] * a.sin(),
            l[1],
            l[2] * a.cos() - l[0] * a.sin(),
        ];
    }),
    ("sky intensity", |s, run| {
        s.sky.intensity *= 1.0 + 0.05 * run as f32
    }),
];

/// Runs the table.
pub fn run(a: &BenchInteractiveArgs) -> Result<()> {
    if let Some(out) = &a.out {
        crate::output::check_file(out, a.force)?;
    }
    let (weights, ctx, adapter) = super::open(a.weights.as_deref())?;
    let (scene, grid) = match &a.scene {
        Some(path) => crate::scene_input::load(Some(path))?,
        None => {
            let mut scene = mrpnn_scene::Scene::default_scene();
            scene.sky.map = Some(mrpnn_scene::DAYLIGHT_MAP.into());
            scene.sky.intensity = 0.25;
            scene.sun.direction = [0.866, 0.5, 0.0];
            let grid = mrpnn_volume::load_volume(&scene.volume.path)?;
            (scene, grid)
        }
    };
    let mut cam = scene.camera.clone();
    (cam.width, cam.height) = (a.width, a.height);
    let mut base = RenderSettings::from_scene(&scene);
    base.camera = mrpnn_render::settings::Camera::from_scene(&cam);
    (base.width, base.height) = (a.width, a.height);
    let mut renderer = Renderer::with_options(&ctx, &weights, a.kernel.options())?;
    renderer.set_volume(&ctx, &grid)?;
    let bar = crate::progress::bar((SLIDERS.len() as u64 + 1) * (a.runs as u64 + 1), "moves");
    // The change as the viewer sees it: restart, then the first whole frame.
    let show = |renderer: &mut Renderer, s: &RenderSettings| -> Result<(f64, String)> {
        ctx.wait()?;
        let t = Instant::now();
        let mut p = renderer.start_mrpnn(&ctx, s, 1)?;
        renderer.advance_mrpnn(&ctx, &mut p, 1)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        Ok((ms, renderer.last_rebuild().describe()))
    };
    // A steady frame: the second of a render, nothing changed since the first.
    let mut frame_ms = Vec::new();
    for run in 0..=a.runs {
        show(&mut renderer, &base)?;
        let mut p = renderer.start_mrpnn(&ctx, &base, 2 + run)?;
        renderer.advance_mrpnn(&ctx, &mut p, 1)?;
        let t = Instant::now();
        renderer.advance_mrpnn(&ctx, &mut p, 1)?;
        if run > 0 {
            frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        bar.inc(1);
    }
    let frame = median(frame_ms);
    let mut rows = Vec::new();
    for (name, step) in SLIDERS {
        let mut times = Vec::new();
        let mut rebuilt = String::new();
        for run in 0..=a.runs {
            let mut s = base.clone();
            step(&mut s, run + 1);
            let (ms, what) = show(&mut renderer, &s)?;
            if run > 0 {
                times.push(ms);
                rebuilt = what;
            }
            // Back to the base look, so that every move starts from the same state.
            show(&mut renderer, &base)?;
            bar.inc(1);
        }
        rows.push((name, median(times), rebuilt));
    }
    bar.finish_and_clear();
    let sky = match &base.sky.source {
        _ if base.sky.is_dark() => "none".to_string(),
        SkySource::Constant(c) => format!("constant {c:?}"),
        SkySource::Daylight { turbidity } => format!("daylight, turbidity {turbidity}"),
        SkySource::File(p) => p.display().to_string(),
        SkySource::Map(_) => "a map".into(),
    };
    let mut md = String::new();
    writeln!(
        md,
        "Slider latency: from a change to the first whole MRPNN frame that shows it (restart + one \
         frame, as the viewer renders), {}x{} px, median of {} moves per slider; adapter: \
         {adapter}; kernel: {}; sky: {sky}, {} directions.\n",
        a.width,
        a.height,
        a.runs,
        renderer.neural().describe(),
        base.sky_directions
    )?;
    writeln!(md, "A steady frame: {frame:.1} ms.\n")?;
    writeln!(md, "| slider | latency, ms | frames | what it rebuilt |")?;
    writeln!(md, "|---|---|---|---|")?;
    for (name, ms, rebuilt) in &rows {
        writeln!(md, "| {name} | {ms:.0} | {:.1} | {rebuilt} |", ms / frame)?;
    }
    let worst = rows
        .iter()
        .map(|(_, ms, _)| ms / frame)
        .fold(0.0f64, f64::max);
    writeln!(md, "\nslowest slider: {worst:.1} frames")?;
    crate::output::write_report(a.out.as_deref(), &md)?;
    Ok(())
}
