//! `mrpnn quality`: the held-out quality table of the training issue. For each test volume
//! (never sampled by gen-data), 3 light directions x 3 g x 2 albedos, the tone-mapped RMSE x100
//! (the paper's Table 1 measure) against the path tracer of (a) single scattering only,
//! (b) a baseline network (e.g. the authors' weights) and (c) the weights under test, and the
//! networks' brightness (mean luminance over the reference's).

mod label_points;
mod table;

use mrpnn_datagen::volumes;
use std::path::PathBuf;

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

pub(crate) const LIGHTS: [(&str, [f32; 3]); 3] = [
    ("side", [1.0, 0.0, 0.0]),
    ("front", [0.3, 0.3, 0.9]),
    ("back", [0.3, 0.3, -0.9]),
];
/// The g the authors trained for: with albedo 1, the cells of the brightness summary.
pub(crate) const AUTHORS_G: f32 = 0.857;
pub(crate) const GS: [f32; 3] = [0.0, 0.5, AUTHORS_G];
pub(crate) const ALBEDOS: [[f32; 3]; 2] = [[1.0; 3], [0.8, 0.9, 1.0]];
/// The reference's seed: fixed, so every run of the table renders the same references.
pub(crate) const REFERENCE_SEED: u32 = 17;

/// Every (light name, light direction, g, albedo) cell of a volume, in the table's order.
pub(crate) fn cells() -> impl Iterator<Item = (&'static str, [f32; 3], f32, [f32; 3])> {
    LIGHTS.into_iter().flat_map(|(name, l)| {
        GS.into_iter()
            .flat_map(move |g| ALBEDOS.into_iter().map(move |albedo| (name, l, g, albedo)))
    })
}

/// `v` normalised.
pub(crate) fn unit(v: [f32; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / l)
}

/// Runs the table, or with `--label-points` labels its points.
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
        return label_points::run(a, &specs, dir);
    }
    table::run(a, &specs)
}
