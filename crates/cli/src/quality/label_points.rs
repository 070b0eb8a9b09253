//! `mrpnn quality --label-points`: the table's views as a gen-data directory (each view's
//! camera points with per-order labels), for scoring networks without rendering.

use super::{GS, LIGHTS, QualityArgs, REFERENCE_SEED, unit};
use mrpnn_datagen::volumes;
use mrpnn_render::{GpuContext, RenderSettings};
use std::path::Path;

/// The (light name, light direction, g) views of a volume, in the table's order: what
/// `--label-points` labels (the albedo needs no view of its own).
fn views() -> impl Iterator<Item = (&'static str, [f32; 3], f32)> {
    LIGHTS
        .into_iter()
        .flat_map(|(name, l)| GS.into_iter().map(move |g| (name, l, g)))
}

/// The shard `--label-points` writes for one view.
fn view_file(volume: &str, light: &str, g: f32) -> String {
    format!("{volume}-{light}-g{g}.safetensors")
}

/// Labels each view's camera points and writes a gen-data directory.
pub(super) fn run(
    a: &QualityArgs,
    specs: &[&'static volumes::VolumeSpec],
    dir: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let side = a.size * mrpnn_datagen::VIEW_STRATA;
    let config = mrpnn_datagen::DatasetConfig {
        resolution: a.resolution,
        groups_per_volume: views().count() as u32,
        g_per_group: 1,
        points_per_g: side * side,
        walks: a.walks,
        max_orders: mrpnn_datagen::DatasetConfig::default().max_orders,
        seed: REFERENCE_SEED as u64,
        ranges: mrpnn_datagen::Ranges {
            density_scale: [a.density; 2],
            ..Default::default()
        },
        volumes: specs.iter().map(|s| s.name.to_string()).collect(),
    };
    config.validate()?;
    crate::output::check_dir(dir)?;
    for spec in specs {
        for (light, _, g) in views() {
            crate::output::check_file(&dir.join(view_file(spec.name, light, g)), a.force)?;
        }
    }
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let mut settings = RenderSettings::from_scene(&mrpnn_scene::Scene::default_scene());
    settings.width = a.size;
    settings.height = a.size;
    let mut generator = mrpnn_datagen::Generator::new(&ctx)?;
    let bar = crate::progress::bar((specs.len() * views().count()) as u64, "views");
    let (mut points, started) = (0, std::time::Instant::now());
    for (vi, spec) in specs.iter().enumerate() {
        for (index, (light, l, g)) in views().enumerate() {
            let cell = mrpnn_datagen::ViewCell {
                index: index as u32,
                light: unit(l),
                g,
                camera: settings.camera,
                size: a.size,
            };
            let (bytes, report) = generator.run_view(&ctx, &config, vi, &cell, |_| {})?;
            mrpnn_datagen::write_shard(dir, &view_file(spec.name, light, g), &bytes)?;
            points += report.points;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let m = mrpnn_datagen::write_manifest(dir, &config)?;
    let data = std::fs::canonicalize(dir)?;
    // diagnose reads one split at a time: the volumes' own (validation volumes are not test).
    let mut splits: Vec<String> = specs
        .iter()
        .map(|s| format!("{:?}", s.split).to_lowercase())
        .collect();
    splits.sort();
    splits.dedup();
    println!(
        "labelled {points} points in {:.1} s ({} walks each); {}: {} shards, {} points.\n\
         Score networks on them: (cd training && .venv/bin/python -m mrpnn_train.views \
         --data {} --weights W ...), or per view with mrpnn_train.diagnose --data {} --split \
         {} --by-shard --weights W ...",
        started.elapsed().as_secs_f64(),
        a.walks,
        dir.join("manifest.json").display(),
        m.shards.len(),
        m.points,
        data.display(),
        data.display(),
        splits.join("|"),
    );
    Ok(())
}
