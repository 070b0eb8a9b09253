//! `mrpnn quality`: the held-out quality table of the training issue. For each test volume
//! (never sampled by gen-data), 3 light directions x 3 g x 2 albedos, the tone-mapped RMSE x100
//! (the paper's Table 1 measure) against the path tracer of (a) single scattering only,
//! (b) a baseline network (e.g. the authors' weights) and (c) the weights under test, and the
//! networks' brightness (mean luminance over the reference's).

use mrpnn_datagen::volumes;
use mrpnn_imaging::compare;
use mrpnn_render::{
    GpuContext, GpuScene, NetworkMode, NetworkWeights, NeuralKernel, PathTracer, RenderSettings,
    Sampling,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct QualityArgs {
    /// The weights under test (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Baseline weights to compare with (e.g. the authors').
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Test volumes (comma-separated names).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "cumulus-1,stratus-9,model,cellular-1,plume-1"
    )]
    pub volumes: Vec<String>,
    /// Image side, pixels.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u32).range(8..=1024))]
    pub size: u32,
    /// MRPNN frames per image (1 sample per pixel each). The default, 256, measures the
    /// network's bias more than the render's delta-tracking noise, which accumulating frames
    /// removes: in the dimmest cell (cumulus-1 back-lit, g 0, RGB albedo) 32 frames measured
    /// 1.5x the error of 256 frames for a network and 1.17x for single scattering.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    /// Path-tracer samples per pixel of the reference.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Density scale.
    #[arg(long, default_value_t = 128.0)]
    pub density: f32,
    /// Volume resolution.
    #[arg(long, default_value_t = 128)]
    pub resolution: usize,
    /// Also render each reference a second time with another seed and print its noise: the
    /// tone-mapped RMSE between the two over sqrt(2), the floor under every other column (a
    /// noisy reference adds its noise, in quadrature, to each error measured against it).
    #[arg(long)]
    pub reference_noise: bool,
    /// Write the markdown table here (refuses to overwrite without --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write every cell's images into this folder (created if needed) as linear EXR,
    /// `VOLUME-LIGHT-gG-aR_G_B-KIND.exr` with KIND reference, single, ours or baseline: where in
    /// the picture a cell's error is. Existing files are refused without --force.
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// Instead of rendering the table, label the points its cells render and write them here
    /// as a gen-data directory: per volume, light and g, the first collisions of the camera's
    /// rays (3 x 3 per pixel of the --size image) with per-order labels, so every albedo is
    /// scored from one file. `diagnose --data DIR --split test --by-shard` then gives each
    /// network's mean prediction over the label on exactly those points, in a minute: what
    /// the table's brightness column says of multiple scattering, without rendering.
    #[arg(long)]
    pub label_points: Option<PathBuf>,
    /// Random walks per label for --label-points.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub walks: u32,
    /// Overwrite --out, --images and --label-points files.
    #[arg(long)]
    pub force: bool,
}

const LIGHTS: [(&str, [f32; 3]); 3] = [
    ("side", [1.0, 0.0, 0.0]),
    ("front", [0.3, 0.3, 0.9]),
    ("back", [0.3, 0.3, -0.9]),
];
/// The g the authors trained for: with albedo 1, the cells of the brightness summary.
const AUTHORS_G: f32 = 0.857;
const GS: [f32; 3] = [0.0, 0.5, AUTHORS_G];
const ALBEDOS: [[f32; 3]; 2] = [[1.0; 3], [0.8, 0.9, 1.0]];
/// The reference's seed: fixed, so every run of the table renders the same references.
const REFERENCE_SEED: u32 = 17;

/// The summary lines: clouds of the families trained on, clouds of the held-out families (no
/// training volume comes from their generators), analytic shapes.
const GROUPS: [&str; 3] = [
    "clouds of the trained families",
    "clouds of the held-out families",
    "other shapes",
];

/// One configuration's errors (tone-mapped RMSE x100) and brightness ratios.
struct Row {
    /// Which summary line it counts toward (see `GROUPS`).
    group: usize,
    /// The light's name (see `LIGHTS`).
    light: &'static str,
    /// The paper's setting (`AUTHORS_G`, albedo 1): the brightness summary is over these cells.
    authors_setting: bool,
    single: f64,
    base: Option<f64>,
    ours: f64,
    /// Mean luminance over the reference's.
    base_brightness: Option<f64>,
    ours_brightness: f64,
}

/// How far ours may trail the baseline in a cell before the summary counts it: not at all in
/// the paper's setting (`AUTHORS_G`, albedo 1), by up to this factor elsewhere (the held-out
/// families' bound in the model card).
const BASELINE_BOUND: f64 = 1.1;

/// Of `rows`, how many have ours above the baseline's bound (see `BASELINE_BOUND`), and how many
/// of those are in the paper's setting; `None` without a baseline.
fn over_baseline_bound(rows: &[&Row]) -> Option<(usize, usize)> {
    let mut over = (0, 0);
    for r in rows {
        let bound = if r.authors_setting {
            1.0
        } else {
            BASELINE_BOUND
        };
        if r.ours > r.base? * bound {
            over.0 += 1;
            over.1 += usize::from(r.authors_setting);
        }
    }
    Some(over)
}

/// Every (light name, light direction, g, albedo) cell of a volume, in the table's order.
fn cells() -> impl Iterator<Item = (&'static str, [f32; 3], f32, [f32; 3])> {
    LIGHTS.into_iter().flat_map(|(name, l)| {
        GS.into_iter()
            .flat_map(move |g| ALBEDOS.into_iter().map(move |albedo| (name, l, g, albedo)))
    })
}

/// The file `--images` writes for one cell and kind.
fn image_path(
    dir: &Path,
    volume: &str,
    light: &str,
    g: f32,
    albedo: [f32; 3],
    kind: &str,
) -> PathBuf {
    let [r, gr, b] = albedo;
    dir.join(format!("{volume}-{light}-g{g}-a{r}_{gr}_{b}-{kind}.exr"))
}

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

/// `--label-points`: labels each view's camera points and writes a gen-data directory.
fn label_points(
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

fn unit(v: [f32; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / l)
}

/// Runs the table.
pub fn run(a: &QualityArgs) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(out) = &a.out {
        crate::output::check_file(out, a.force)?;
    }
    let specs: Vec<_> = a
        .volumes
        .iter()
        .map(|n| volumes::by_name(n).ok_or_else(|| format!("unknown volume {n:?}")))
        .collect::<Result<_, _>>()?;
    for s in &specs {
        if s.split != volumes::Split::Test {
            eprintln!(
                "warning: {} is not a test volume (it is sampled by gen-data)",
                s.name
            );
        }
    }
    if let Some(dir) = &a.label_points {
        return label_points(a, &specs, dir);
    }
    if let Some(dir) = &a.images {
        let mut kinds = vec!["reference", "single", "ours"];
        if a.baseline.is_some() {
            kinds.push("baseline");
        }
        crate::output::check_dir(dir)?;
        for spec in &specs {
            for (light, _, g, albedo) in cells() {
                for kind in &kinds {
                    let path = image_path(dir, spec.name, light, g, albedo, kind);
                    crate::output::check_file(&path, a.force)?;
                }
            }
        }
    }
    let ours_path = mrpnn_nn::resolve_weights_path(a.weights.as_deref())?;
    let ours = mrpnn_nn::Weights::load(&ours_path)?;
    let baseline = a
        .baseline
        .as_ref()
        .map(|p| mrpnn_nn::Weights::load(p).map(|w| (p.clone(), w)))
        .transpose()?;
    let ctx = GpuContext::new()?;
    let adapter = ctx.describe();
    eprintln!("adapter: {adapter}");
    let kernel = NeuralKernel::new(&ctx)?;
    let net_ours = kernel.upload_weights(&ctx, &ours);
    let net_base = baseline
        .as_ref()
        .map(|(_, w)| kernel.upload_weights(&ctx, w));
    let tracer = PathTracer::new(&ctx)?;
    let total = (specs.len() * LIGHTS.len() * GS.len() * ALBEDOS.len()) as u64;
    let bar = crate::progress::bar(total, "configurations");
    let mut md = String::new();
    writeln!(
        md,
        "Tone-mapped RMSE x100 against the path tracer ({} spp), {}x{} px, {} MRPNN frames, \
         density scale {}, volumes at {}^3; adapter: {adapter}.\n",
        a.spp, a.size, a.size, a.frames, a.density, a.resolution
    )?;
    writeln!(
        md,
        "(a) single scatter only, (b) baseline `{}`, (c) `{}`.\n",
        baseline
            .as_ref()
            .map(|(p, _)| p.display().to_string())
            .unwrap_or_else(|| "none".into()),
        ours_path.display()
    )?;
    let (noise_head, noise_rule) = if a.reference_noise {
        (" reference noise |", "---|")
    } else {
        ("", "")
    };
    writeln!(
        md,
        "| volume | light | g | albedo | (a) single | (b) baseline | (c) ours | (c)/(b) | \
         brightness (b) | brightness (c) |{noise_head}"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|{noise_rule}")?;
    let mut rows = Vec::new();
    for spec in &specs {
        let grid = spec.build(a.resolution);
        let mut scene = GpuScene::new(&ctx, &grid)?;
        let mut settings = RenderSettings::from_scene(&mrpnn_scene::Scene::default_scene());
        settings.width = a.size;
        settings.height = a.size;
        settings.density_scale = a.density;
        settings.sky = mrpnn_render::Sky::constant([0.0; 3]);
        for (lname, l, g, albedo) in cells() {
            settings.sun_direction = unit(l);
            settings.g = g;
            // A cache: the features are rebuilt only when the light or g changed.
            scene.prepare(&ctx, &settings)?;
            settings.albedo = albedo;
            let trace = |seed| {
                tracer.render(
                    &ctx,
                    &scene,
                    &settings,
                    Sampling {
                        spp: a.spp,
                        seed,
                        jitter: true,
                    },
                    |_, _| {},
                )
            };
            let reference = trace(REFERENCE_SEED)?;
            let noise = if a.reference_noise {
                let other = trace(REFERENCE_SEED + 1)?;
                let m = compare(&other.image, &reference.image)?;
                Some(m.tonemapped_rmse_x100 / std::f64::consts::SQRT_2)
            } else {
                None
            };
            let render = |net: &NetworkWeights, mode| {
                kernel.render(&ctx, &scene, net, &settings, a.frames, 5, mode, |_, _| {})
            };
            // Each image is written if --images asks for it, then compared.
            let keep = |img: mrpnn_imaging::Image, kind: &str| {
                if let Some(dir) = &a.images {
                    img.write_exr(&image_path(dir, spec.name, lname, g, albedo, kind))?;
                }
                compare(&img, &reference.image).map_err(Box::<dyn std::error::Error>::from)
            };
            let single = keep(render(&net_ours, NetworkMode::SingleScatterOnly)?, "single")?
                .tonemapped_rmse_x100;
            let ours_m = keep(render(&net_ours, NetworkMode::Enabled)?, "ours")?;
            let ours = ours_m.tonemapped_rmse_x100;
            let base_m = match &net_base {
                Some(n) => Some(keep(render(n, NetworkMode::Enabled)?, "baseline")?),
                None => None,
            };
            if let Some(dir) = &a.images {
                let path = image_path(dir, spec.name, lname, g, albedo, "reference");
                reference.image.write_exr(&path)?;
            }
            let base = base_m.map(|m| m.tonemapped_rmse_x100);
            let base_brightness = base_m.map(|m| m.mean_ratio);
            let fmt = |v: Option<f64>, digits: usize| {
                v.map(|v| format!("{v:.digits$}")).unwrap_or("-".into())
            };
            let noise_cell = noise.map(|v| format!(" {v:.2} |")).unwrap_or_default();
            writeln!(
                md,
                "| {} | {lname} | {g} | {:?} | {single:.2} | {} | {ours:.2} | {} | {} | \
                         {:.3} |{noise_cell}",
                spec.name,
                albedo,
                fmt(base, 2),
                fmt(base.map(|b| ours / b), 2),
                fmt(base_brightness, 3),
                ours_m.mean_ratio,
            )?;
            rows.push(Row {
                group: if spec.is_held_out_family() {
                    1
                } else if spec.is_cloud() {
                    0
                } else {
                    2
                },
                light: lname,
                authors_setting: g == AUTHORS_G && albedo == [1.0; 3],
                single,
                base,
                ours,
                base_brightness,
                ours_brightness: ours_m.mean_ratio,
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let summary = |group: usize| {
        let r: Vec<&Row> = rows.iter().filter(|r| r.group == group).collect();
        if r.is_empty() {
            return None;
        }
        let n = r.len() as f64;
        let single = r.iter().map(|x| x.single).sum::<f64>() / n;
        let ours = r.iter().map(|x| x.ours).sum::<f64>() / n;
        let base = r.iter().map(|x| x.base).sum::<Option<f64>>().map(|b| b / n);
        let wide = r.iter().filter(|x| x.ours < x.single * 0.5).count();
        Some((single, base, ours, wide, over_baseline_bound(&r), r.len()))
    };
    writeln!(md)?;
    for (group, what) in GROUPS.iter().enumerate() {
        if let Some((s, b, o, wide, over, n)) = summary(group) {
            writeln!(
                md,
                "Mean over {what}: single {s:.2}, baseline {}, ours {o:.2}{}; ours below half of \
                 single scattering in {wide} of {n}{}.",
                b.map(|b| format!("{b:.2}")).unwrap_or("-".into()),
                b.map(|b| format!(" ({:+.0}% vs baseline)", 100.0 * (o / b - 1.0)))
                    .unwrap_or_default(),
                over.map(|(all, authors)| format!(
                    "; above the baseline (at g {AUTHORS_G}, albedo 1) or {BASELINE_BOUND}x it \
                     (elsewhere) in {all} of {n}, {authors} of them at g {AUTHORS_G}, albedo 1"
                ))
                .unwrap_or_default()
            )?;
        }
    }
    writeln!(
        md,
        "\nBrightness (mean luminance over the reference's) at g {AUTHORS_G}, albedo 1, the mean \
         over the volumes, baseline / ours:\n"
    )?;
    for (group, what) in GROUPS.iter().enumerate() {
        let per_light: Vec<String> = LIGHTS
            .iter()
            .filter_map(|(light, _)| {
                let r: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.group == group && r.authors_setting && r.light == *light)
                    .collect();
                if r.is_empty() {
                    return None;
                }
                let n = r.len() as f64;
                let ours = r.iter().map(|x| x.ours_brightness).sum::<f64>() / n;
                let base = r
                    .iter()
                    .map(|x| x.base_brightness)
                    .sum::<Option<f64>>()
                    .map(|b| format!("{:.3}", b / n))
                    .unwrap_or("-".into());
                Some(format!("{light} {base} / {ours:.3}"))
            })
            .collect();
        if !per_light.is_empty() {
            writeln!(md, "- {what}: {}", per_light.join(", "))?;
        }
    }
    crate::output::write_report(a.out.as_deref(), &md)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(authors_setting: bool, base: Option<f64>, ours: f64) -> Row {
        Row {
            group: 1,
            light: "side",
            authors_setting,
            single: 10.0,
            base,
            ours,
            base_brightness: None,
            ours_brightness: 1.0,
        }
    }

    #[test]
    fn the_baseline_bound_is_strict_at_the_papers_setting_and_10_percent_elsewhere() {
        let rows = [
            row(true, Some(1.0), 1.01), // over: the paper's setting allows no excess
            row(true, Some(1.0), 1.0),  // equal: not over
            row(false, Some(1.0), 1.09),
            row(false, Some(1.0), 1.11), // over
            row(false, Some(2.0), 1.0),
        ];
        let refs: Vec<&Row> = rows.iter().collect();
        assert_eq!(over_baseline_bound(&refs), Some((2, 1)));
        // Without a baseline there is nothing to count against.
        let none = [row(false, None, 1.0)];
        assert_eq!(over_baseline_bound(&none.iter().collect::<Vec<_>>()), None);
    }
}
