//! `mrpnn gen-data`: makes (or resumes) a training data set, one shard per unit, with a
//! progress bar and ETA, then writes the directory's manifest.

use crate::progress;
use mrpnn_datagen::{DatasetConfig, Generator, unit_done, units, write_manifest, write_shard};
use mrpnn_render::GpuContext;
use std::path::PathBuf;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct GenDataArgs {
    /// Output directory (created; finished shards in it are kept and skipped).
    #[arg(long)]
    pub out: PathBuf,
    /// (light, density scale) groups per volume.
    #[arg(long, default_value_t = DatasetConfig::default().groups_per_volume)]
    pub groups: u32,
    /// g values per group.
    #[arg(long, default_value_t = DatasetConfig::default().g_per_group)]
    pub g_per_group: u32,
    /// Points per g value.
    #[arg(long, default_value_t = DatasetConfig::default().points_per_g)]
    pub points_per_g: u32,
    /// Random walks per label.
    #[arg(long, default_value_t = DatasetConfig::default().walks)]
    pub walks: u32,
    /// Collision orders per walk (bounce cap).
    #[arg(long, default_value_t = DatasetConfig::default().max_orders)]
    pub max_orders: u32,
    /// Voxels per axis of the procedural volumes.
    #[arg(long, default_value_t = DatasetConfig::default().resolution)]
    pub resolution: usize,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Comma-separated volume names (default: the 31 training and validation volumes of data
    /// sets v7 and v8); `first-data-sets`: the 17 volumes the first data sets (v1,
    /// v2 of training/EXPERIMENTS.md) sampled; `more-seeds`: 26 more training volumes of the same families (v9);
    /// `remapped`: 13 clouds of those families with their density raised to a power (v10);
    /// `new-families`: 20 volumes of four more generators (v11). Names and set names mix, in
    /// order: `more-seeds,new-families` samples both sets.
    #[arg(long, value_delimiter = ',')]
    pub volumes: Option<Vec<String>>,
    /// This run's part, K/N: units i with i % N == K (independent, mergeable pieces).
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    pub shard: (u32, u32),
    /// Only (re)write the manifest from the finished shards in --out (e.g. after copying the
    /// pieces of a sharded run into one directory); make nothing.
    #[arg(long)]
    pub index_only: bool,
    /// Density scale range MIN,MAX, drawn log-uniformly per group (default: the viewer's
    /// slider range; MIN = MAX fixes it, e.g. to label the density a quality table renders at).
    #[arg(long, value_parser = parse_range)]
    pub density_range: Option<(f32, f32)>,
    /// g range MIN,MAX (MIN <= 0 <= MAX), drawn uniformly over it (default: [-0.95, 0.95],
    /// non-negative with probability 0.8, as the viewer's slider), e.g. 0,0.9 to label only the
    /// forward-scattering media of clouds.
    #[arg(long, value_parser = parse_range, allow_hyphen_values = true)]
    pub g_range: Option<(f32, f32)>,
    /// Round each drawn g to a multiple of this step (0: continuous g), so that each g's phase
    /// LUT is built once and reused for every later group and volume: makes many groups and g
    /// values per volume cheap where the LUT pass is slow (seconds on lavapipe).
    #[arg(long, default_value_t = 0.0)]
    pub g_step: f32,
    /// Half-width of the central box the point-sampling rays aim at, in unit-cube units:
    /// 0.35 (data sets v1-v21) or up to 0.5, the whole cube, which samples the clouds' rims
    /// as a camera sees them (v22).
    #[arg(long, default_value_t = mrpnn_datagen::CENTRAL_TARGET)]
    pub target_half_width: f32,
    /// Draw each sampling ray's eye at an angle to the sun uniform in [0, 180] degrees instead
    /// of uniformly on the sphere, so front- and back-lit views come about twice as often (v23).
    #[arg(long)]
    pub uniform_eye_sun_angle: bool,
    /// Points kept per sampling ray, at most: its first collision, then later vertices of a
    /// walk scattering on from it (HG g 0.857), as the authors' generator samples its points;
    /// 1 (v1-v26): first collisions only.
    #[arg(long, default_value_t = 1)]
    pub path_vertices: u32,
    /// Label queries per GPU dispatch.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub batch: u32,
}

/// Two numbers `A<sep>B`, e.g. "0/4" or "0.5,512"; `names` ("K/N") names them in errors.
fn parse_pair<T: std::str::FromStr>(s: &str, sep: char, names: &str) -> Result<(T, T), String> {
    let (a, b) = s
        .split_once(sep)
        .ok_or_else(|| format!("{s:?}: expected {names}"))?;
    let (name_a, name_b) = names.split_once(sep).unwrap_or((names, names));
    let number = |v: &str, name: &str| {
        v.trim()
            .parse::<T>()
            .map_err(|_| format!("{s:?}: {name} is not a number"))
    };
    Ok((number(a, name_a)?, number(b, name_b)?))
}

fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let (k, n) = parse_pair(s, '/', "K/N")?;
    if n == 0 || k >= n {
        return Err(format!("{s:?}: need N >= 1 and 0 <= K < N"));
    }
    Ok((k, n))
}

fn parse_range(s: &str) -> Result<(f32, f32), String> {
    parse_pair(s, ',', "MIN,MAX")
}

/// Runs gen-data.
pub fn run(a: &GenDataArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut config = DatasetConfig {
        resolution: a.resolution,
        groups_per_volume: a.groups,
        g_per_group: a.g_per_group,
        points_per_g: a.points_per_g,
        walks: a.walks,
        max_orders: a.max_orders,
        seed: a.seed,
        ..DatasetConfig::default()
    };
    config.ranges.g_step = a.g_step;
    config.ranges.target_half_width = a.target_half_width;
    config.ranges.uniform_eye_sun_angle = a.uniform_eye_sun_angle;
    config.ranges.path_vertices = a.path_vertices;
    if let Some((lo, hi)) = a.g_range {
        config.ranges.set_uniform_g(lo, hi);
    }
    if let Some((lo, hi)) = a.density_range {
        config.ranges.density_scale = [lo, hi];
    }
    if let Some(v) = &a.volumes {
        config.volumes = expand_volume_sets(v);
    }
    config.validate()?;
    crate::output::check_dir(&a.out)?;
    if a.index_only {
        let m = write_manifest(&a.out, &config)?;
        println!(
            "{}: {} shards, {} points (of {} units)",
            a.out.join("manifest.json").display(),
            m.shards.len(),
            m.points,
            config.unit_count()
        );
        return Ok(());
    }
    let todo: Vec<_> = units(&config, a.shard)
        .into_iter()
        .map(|u| unit_done(&a.out, &config, u).map(|done| (u, done)))
        .collect::<Result<_, _>>()?;
    let remaining: Vec<_> = todo.iter().filter(|(_, d)| !d).map(|(u, _)| *u).collect();
    let per_unit = (config.g_per_group * config.points_per_g) as u64;
    eprintln!(
        "shard {}/{}: {} units ({} already done), {} points each, {} walks x {} orders per label",
        a.shard.0,
        a.shard.1,
        todo.len(),
        todo.len() - remaining.len(),
        per_unit,
        config.walks,
        config.max_orders
    );
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let mut generator = Generator::new(&ctx)?;
    generator.batch = a.batch as usize;
    let bar = progress::bar(remaining.len() as u64 * per_unit, "labels");
    let started = Instant::now();
    let (mut points, mut walks, mut collisions, mut capped, mut step_capped) = (0u64, 0, 0, 0, 0);
    let mut later = 0;
    for unit in remaining {
        let before = bar.position();
        let (bytes, report) = generator.run_unit(&ctx, &config, unit, |done| {
            bar.set_position(before + done as u64)
        })?;
        write_shard(&a.out, &unit.file_name(&config), &bytes)?;
        bar.set_position(before + per_unit);
        points += report.points as u64;
        later += report.later_vertices;
        walks += report.stats.walks;
        collisions += report.stats.collisions;
        capped += report.stats.bounce_capped;
        step_capped += report.stats.step_capped;
    }
    bar.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    if points > 0 {
        println!(
            "labelled {points} points in {secs:.1} s: {:.1} labels/s, {:.0} walks/s, {:.1} \
             collisions/walk, {capped} walks at the bounce cap, {step_capped} step-capped rays{}",
            points as f64 / secs,
            walks as f64 / secs,
            collisions as f64 / walks.max(1) as f64,
            if later > 0 {
                format!("; {later} points at later path vertices")
            } else {
                String::new()
            }
        );
    }
    let manifest = write_manifest(&a.out, &config)?;
    println!(
        "{}: {} shards, {} points",
        a.out.join("manifest.json").display(),
        manifest.shards.len(),
        manifest.points
    );
    Ok(())
}

/// The volume names of `--volumes`, with each set name (`more-seeds`, ...) replaced in place by
/// its volumes; a volume listed twice is kept once, at its first place.
fn expand_volume_sets(names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for name in names {
        let expanded = match mrpnn_datagen::volumes::named_set(name) {
            Some(set) => set.iter().map(|s| s.to_string()).collect(),
            None => vec![name.clone()],
        };
        for v in expanded {
            if !out.contains(&v) {
                out.push(v);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::expand_volume_sets;
    use mrpnn_datagen::volumes::named_set;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn set_names_expand_in_place_and_mix_with_volume_names() {
        let more = strings(&named_set("more-seeds").expect("named"));
        let new = strings(&named_set("new-families").expect("named"));
        // One set alone: exactly that set, as v9-v11 were made.
        assert_eq!(expand_volume_sets(&strings(&["more-seeds"])), more);
        // Two sets and a plain name, in the order given.
        let got = expand_volume_sets(&strings(&["sphere", "more-seeds", "new-families"]));
        let mut want = strings(&["sphere"]);
        want.extend(more.iter().cloned());
        want.extend(new.iter().cloned());
        assert_eq!(got, want);
        // A repeat is kept once; an unknown name is passed on for the config to refuse.
        let got = expand_volume_sets(&strings(&["more-seeds", "more-seeds", "no-such"]));
        assert_eq!(got.len(), more.len() + 1);
        assert_eq!(got.last().map(String::as_str), Some("no-such"));
    }
}
