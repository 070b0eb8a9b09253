//! The benchmark commands (`mrpnn bench-*`) and what they share: runs after a warm-up, medians,
//! square images of a scene.

pub mod error;
pub mod interactive;
pub mod passes;
pub mod reference;
pub mod reference_image;
pub mod render;
pub mod report;
pub mod setup;
pub mod skip;
pub mod sky;

use mrpnn_render::{GpuContext, RenderSettings};
use mrpnn_scene::Scene;
use std::path::Path;
use std::time::Instant;

/// A benchmark's result.
pub type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Runs `f(run)` for run 0, a warm-up whose value is dropped (a pipeline's first dispatch
/// includes its JIT compilation on some drivers), then for runs 1..=`runs`, and returns their
/// values.
pub fn after_warm_up<T>(runs: u32, mut f: impl FnMut(u32) -> Result<T>) -> Result<Vec<T>> {
    let mut out = Vec::with_capacity(runs as usize);
    for run in 0..=runs {
        let v = f(run)?;
        if run > 0 {
            out.push(v);
        }
    }
    Ok(out)
}

/// The median wall time of `f`, seconds, over `runs` runs after a warm-up.
pub fn median_seconds(runs: u32, mut f: impl FnMut(u32) -> Result<()>) -> Result<f64> {
    let times = after_warm_up(runs, |run| {
        let start = Instant::now();
        f(run)?;
        Ok(start.elapsed().as_secs_f64())
    })?;
    Ok(median(times))
}

/// The weights (`--weights` or the shipped ones) and the GPU a benchmark runs on; says which
/// adapter on stderr and returns its description for the report.
pub fn open(weights: Option<&Path>) -> Result<(mrpnn_nn::Weights, GpuContext, String)> {
    let weights = mrpnn_nn::Weights::load(&mrpnn_nn::resolve_weights_path(weights)?)?;
    let ctx = GpuContext::new()?;
    let adapter = ctx.describe();
    eprintln!("adapter: {adapter}");
    Ok((weights, ctx, adapter))
}

/// The median of a non-empty list.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// A benchmark's scene: the scene file or volume at `path` (none: the embedded default scene),
/// its volume, its settings at a square `size` (or its own size), and its name (the file stem,
/// or "default"). bench-error and bench-setup size and name scenes alike, so they share
/// references.
pub fn load_scene(
    path: Option<&Path>,
    size: Option<u32>,
) -> Result<(Scene, mrpnn_volume::DenseGrid, RenderSettings, String)> {
    let (scene, grid) = crate::scene_input::load(path)?;
    let grid = grid.into_dense()?;
    let settings = match size {
        Some(size) => square_settings(&scene, size),
        None => RenderSettings::from_scene(&scene),
    };
    Ok((scene, grid, settings, scene_name(path)))
}

/// The name of the scene at `path` in file names and tables: its file stem, or "default".
pub fn scene_name(path: Option<&Path>) -> String {
    path.and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "default".into())
}

/// The scene's settings for a square `size` x `size` image (camera rebuilt for that aspect).
pub fn square_settings(scene: &Scene, size: u32) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    let mut cam = scene.camera.clone();
    cam.width = size;
    cam.height = size;
    s.camera = mrpnn_render::settings::Camera::from_scene(&cam);
    s.width = size;
    s.height = size;
    s
}
