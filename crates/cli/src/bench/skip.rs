//! `mrpnn bench-skip`: what leaving out unneeded work saves, each as a pair of timings on the
//! same adapter and scene (median of runs after a warm-up): the albedo stage once for a grey
//! albedo instead of once per channel, no network or shadow ray without sun light, empty-space
//! skipping with the majorant grid instead of the global majorant (both renderers), and the
//! feature caches (a camera change rebuilds nothing, g only the LUT, the light only the
//! transmittance fields).

use super::{Result, median_seconds};
use mrpnn_render::{
    GpuScene, Majorant, NetworkMode, NeuralKernel, PathTracer, Products, RenderSettings, Sampling,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchSkipArgs {
    /// Network weights (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Image side, pixels.
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub size: u32,
    /// Timed runs per figure (after a warm-up).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub runs: u32,
    /// Also write the markdown table here (refuses to overwrite without --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite --out.
    #[arg(long)]
    pub force: bool,
}

/// Median ms of `f` over `runs` runs after a warm-up.
fn timed(runs: u32, f: impl FnMut(u32) -> Result<()>) -> Result<f64> {
    Ok(median_seconds(runs, f)? * 1e3)
}

/// Runs the table.
pub fn run(a: &BenchSkipArgs) -> Result<()> {
    if let Some(out) = &a.out {
        crate::output::check_file(out, a.force)?;
    }
    let (weights, ctx, adapter) = super::open(a.weights.as_deref())?;
    let scene = mrpnn_scene::Scene::default_scene();
    let grid = mrpnn_volume::procedural::default_cloud();
    let s = super::square_settings(&scene, a.size);
    let neural = NeuralKernel::new(&ctx)?;
    let weights = neural.upload_weights(&ctx, &weights);
    let tracer = PathTracer::new(&ctx)?;
    let mut grid_scene = GpuScene::with_majorant(&ctx, &grid, Majorant::Grid(8))?;
    let mut global_scene = GpuScene::with_majorant(&ctx, &grid, Majorant::Global)?;
    grid_scene.prepare(&ctx, &s, Products::Mrpnn)?;
    global_scene.prepare(&ctx, &s, Products::Mrpnn)?;
    let runs = a.runs;
    let bar = crate::progress::bar(12, "measurements");
    let mrpnn = |v: &GpuScene, st: &RenderSettings| {
        timed(runs, |run| {
            neural.render(
                &ctx,
                v,
                &weights,
                st,
                1,
                run,
                NetworkMode::Enabled,
                |_, _| {},
            )?;
            Ok(())
        })
    };
    let pt = |v: &mut GpuScene, st: &RenderSettings| {
        timed(runs, |run| {
            let sampling = Sampling {
                spp: 1,
                seed: run,
                jitter: true,
            };
            tracer.render(&ctx, v, st, sampling, |_, _| {})?;
            Ok(())
        })
    };
    let mut rows: Vec<(String, String, f64, String, f64)> = Vec::new();
    let grey = mrpnn(&grid_scene, &s)?;
    bar.inc(1);
    let mut rgb_settings = s.clone();
    rgb_settings.albedo = [0.8, 0.9, 1.0];
    let rgb = mrpnn(&grid_scene, &rgb_settings)?;
    bar.inc(1);
    rows.push((
        "MRPNN frame".into(),
        "grey albedo (albedo stage once)".into(),
        grey,
        "RGB albedo (3 albedo stages)".into(),
        rgb,
    ));
    let mut dark = s.clone();
    dark.sun_intensity = [0.0; 3];
    dark.sky = mrpnn_render::Sky::constant([0.5, 0.6, 0.8]);
    let mut lit = dark.clone();
    lit.sun_intensity = [1.0; 3];
    let unlit = mrpnn(&grid_scene, &dark)?;
    bar.inc(1);
    let with_sun = mrpnn(&grid_scene, &lit)?;
    bar.inc(1);
    rows.push((
        "MRPNN frame, sky light".into(),
        "no sun (no network, no shadow ray)".into(),
        unlit,
        "sun on".into(),
        with_sun,
    ));
    let m_grid = mrpnn(&grid_scene, &s)?;
    bar.inc(1);
    let m_global = mrpnn(&global_scene, &s)?;
    bar.inc(1);
    rows.push((
        "MRPNN frame".into(),
        "majorant grid (8^3 cells)".into(),
        m_grid,
        "global majorant".into(),
        m_global,
    ));
    let p_grid = pt(&mut grid_scene, &s)?;
    bar.inc(1);
    let p_global = pt(&mut global_scene, &s)?;
    bar.inc(1);
    rows.push((
        "path tracer, 1 spp".into(),
        "majorant grid (8^3 cells)".into(),
        p_grid,
        "global majorant".into(),
        p_global,
    ));
    // Caches: time prepare() after each kind of change.
    let mut cache_row = |what: &str, change: &dyn Fn(&mut RenderSettings, u32)| -> Result<f64> {
        let mut st = s.clone();
        timed(runs, |run| {
            change(&mut st, run);
            grid_scene.prepare(&ctx, &st, Products::Mrpnn)?;
            // prepare() does not wait; the rebuild's cost is the work it queued.
            ctx.wait()?;
            Ok(())
        })
        .map_err(|e| format!("{what}: {e}").into())
    };
    let camera_only = cache_row("camera", &|st, run| st.camera.origin[0] = 0.01 * run as f32)?;
    bar.inc(1);
    let g_only = cache_row("g", &|st, run| st.g = 0.8 - 0.01 * (run % 7) as f32)?;
    bar.inc(1);
    let light = cache_row("light", &|st, run| {
        st.sun_direction = [
            (0.9f32 - 0.02 * run as f32).sqrt(),
            0.0,
            (0.1 + 0.02 * run as f32).sqrt(),
        ]
    })?;
    bar.inc(1);
    let all = cache_row("all", &|st, run| {
        st.g = 0.7 - 0.01 * (run % 7) as f32;
        st.sun_direction = [
            (0.8f32 - 0.02 * run as f32).sqrt(),
            (0.2 + 0.02 * run as f32).sqrt(),
            0.0,
        ];
    })?;
    bar.inc(1);
    bar.finish_and_clear();
    rows.push((
        "feature update".into(),
        "camera change (nothing rebuilt)".into(),
        camera_only,
        "light and g change (rebuild transmittance + LUT)".into(),
        all,
    ));
    rows.push((
        "feature update".into(),
        "g change (phase LUT only)".into(),
        g_only,
        "light change (transmittance fields only)".into(),
        light,
    ));

    let mut md = String::new();
    writeln!(
        md,
        "Made by `mrpnn bench-skip` ({}^2, default scene, median of {runs} runs after a warm-up). Adapter: {adapter}.\n",
        a.size
    )?;
    writeln!(md, "| what | with the saving | ms | without | ms | ratio |")?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for (what, with, t_with, without, t_without) in &rows {
        let ratio = if *t_with < 0.01 {
            "all of it (nothing to do)".to_string()
        } else {
            format!("{:.2}x", t_without / t_with)
        };
        writeln!(
            md,
            "| {what} | {with} | {t_with:.2} | {without} | {t_without:.2} | {ratio} |"
        )?;
    }
    crate::output::write_report(a.out.as_deref(), &md)?;
    Ok(())
}
