//! `mrpnn quality`'s table: each cell's references and renders, the errors and brightness,
//! and the summaries by volume group.

use super::{ALBEDOS, AUTHORS_G, GS, LIGHTS, QualityArgs, REFERENCE_SEED, cells, unit};
use mrpnn_datagen::volumes;
use mrpnn_imaging::compare;
use mrpnn_render::{
    GpuContext, GpuScene, NetworkMode, NetworkWeights, NeuralKernel, PathTracer, Products,
    RenderSettings, Sampling,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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

/// Renders the table of `specs` and writes it.
pub(super) fn run(
    a: &QualityArgs,
    specs: &[&'static volumes::VolumeSpec],
) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(dir) = &a.images {
        let mut kinds = vec!["reference", "single", "ours"];
        if a.baseline.is_some() {
            kinds.push("baseline");
        }
        crate::output::check_dir(dir)?;
        for spec in specs {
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
    for spec in specs {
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
            scene.prepare(&ctx, &settings, Products::Mrpnn)?;
            settings.albedo = albedo;
            let mut trace = |seed| {
                tracer.render(
                    &ctx,
                    &mut scene,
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
