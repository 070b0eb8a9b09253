//! `mrpnn`: the command-line front end of the renderer.

mod bench_error;
mod bench_passes;
mod bench_reference;
mod bench_render;
mod bench_report;
mod bench_skip;
mod bench_util;
mod gen_data;
mod info;
mod plot;
mod progress;
mod quality;
mod reference;
mod render;
mod scene_input;

use clap::{Parser, Subcommand};
use mrpnn_imaging::ToneMap;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "mrpnn",
    version,
    about = "Real-time neural volumetric rendering (MRPNN)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where and how `render` and `reference` write their image.
#[derive(clap::Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output EXR (linear f32 RGB).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a tone-mapped PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// PNG tone map: aces or clamp.
    #[arg(long, default_value = "aces")]
    pub tonemap: ToneMap,
    /// PNG exposure, stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

impl OutputArgs {
    /// Refuses, before any work, to replace existing files unless --force.
    pub fn check(&self) -> Result<(), Box<dyn std::error::Error>> {
        scene_input::check_overwrite(&self.out, self.force)?;
        if let Some(p) = &self.png {
            scene_input::check_overwrite(p, self.force)?;
        }
        Ok(())
    }

    /// Writes the EXR and, if asked, the PNG.
    pub fn write(&self, image: &mrpnn_imaging::Image) -> Result<(), Box<dyn std::error::Error>> {
        image.write_exr(&self.out)?;
        if let Some(p) = &self.png {
            image.write_png(p, self.tonemap, self.exposure)?;
        }
        Ok(())
    }
}

#[derive(Subcommand)]
enum Command {
    /// Print a volume's dimensions, active voxels, value range, placement and GPU memory.
    Info {
        /// A .vdb, .vol, .bin or .raw/.json file, or builtin:cloud (the default).
        #[arg(default_value = "builtin:cloud")]
        volume: String,
    },
    /// Write a volume as .vol, .bin or .raw/.json, exactly as placed in the unit cube (the .vol
    /// bounding box is the placement), so other renderers can be given the same medium.
    Convert {
        /// The input volume (a file or builtin:cloud).
        input: String,
        /// The output file; its extension picks the format.
        output: std::path::PathBuf,
        /// Overwrite the output if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Render with MRPNN (the neural renderer): linear EXR, optional PNG.
    Render {
        /// Scene file (TOML); default: the embedded default scene.
        scene: Option<PathBuf>,
        /// Network weights (safetensors); default: the shipped weights.
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Frames (samples per pixel) to accumulate.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        #[command(flatten)]
        output: OutputArgs,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u32,
        /// Leave the network out (single scattering only), for comparison.
        #[arg(long)]
        single_scatter_only: bool,
    },
    /// Render the ground truth with the reference path tracer (linear EXR, optional PNG).
    Reference {
        /// Scene file (TOML); default: the embedded default scene.
        scene: Option<PathBuf>,
        /// Samples per pixel.
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        #[command(flatten)]
        output: OutputArgs,
        /// Most scattering events per path.
        #[arg(long, default_value_t = mrpnn_render::settings::DEFAULT_MAX_BOUNCES)]
        bounces: u32,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u32,
    },
    /// Open the desktop viewer (the `mrpnn-viewer` binary beside this one) on a scene or volume.
    View {
        /// Arguments passed to mrpnn-viewer: [SCENE or VOLUME] [--weights FILE] ...
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Print error metrics of image A against reference B (both EXR).
    Compare {
        /// The image to judge.
        a: PathBuf,
        /// The reference.
        b: PathBuf,
    },
    /// Path-tracer throughput (paths/s, density samples/s), majorant grid vs global majorant.
    BenchReference {
        /// Scene file; default: the embedded default scene.
        scene: Option<PathBuf>,
        /// Samples per pixel per run.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Timed runs (after a warm-up).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
    },
    /// MRPNN and path-tracer ms per frame (1 spp) and network evaluations per second.
    BenchRender {
        /// Scene file; default: the embedded default scene.
        scene: Option<PathBuf>,
        /// Network weights; default: the shipped weights.
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Timed runs (after a warm-up).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
    },
    /// Make (or resume) a training data set: shards of descriptors and per-order labels.
    GenData(gen_data::GenDataArgs),
    /// The held-out quality table: single scatter vs baseline vs our weights, per light, g, albedo.
    Quality(quality::QualityArgs),
    /// Error against run time of MRPNN and the path tracer; prints the equal-error speed-up.
    BenchError(bench_error::BenchErrorArgs),
    /// The performance report: pass times, ms/frame, evaluations/s, FMA rate vs the adapter's peak.
    BenchReport(bench_report::BenchReportArgs),
    /// What leaving out unneeded work saves (grey albedo, no sun, majorant grid, caches).
    BenchSkip(bench_skip::BenchSkipArgs),
    /// Time each precomputed pass at full size on the current adapter (median of several runs).
    BenchPasses {
        /// The volume to precompute for (default: the embedded cloud).
        #[arg(default_value = "builtin:cloud")]
        volume: String,
        /// Timed runs per pass (after one warm-up run).
        #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { volume } => info::run(&volume),
        Command::Render {
            scene,
            weights,
            spp,
            output,
            seed,
            single_scatter_only,
        } => render::run(&render::RenderArgs {
            scene,
            weights,
            spp,
            output,
            seed,
            single_scatter_only,
        }),
        Command::Reference {
            scene,
            spp,
            output,
            bounces,
            seed,
        } => reference::run(&reference::ReferenceArgs {
            scene,
            spp,
            output,
            bounces,
            seed,
        }),
        Command::BenchRender {
            scene,
            weights,
            runs,
        } => bench_render::run(scene.as_deref(), weights.as_deref(), runs),
        Command::View { args } => view(&args),
        Command::Compare { a, b } => reference::compare(&a, &b),
        Command::BenchReference { scene, spp, runs } => {
            bench_reference::run(scene.as_deref(), spp, runs)
        }
        Command::Convert {
            input,
            output,
            force,
        } => convert(&input, &output, force),
        Command::BenchPasses { volume, runs } => bench_passes::run(&volume, runs),
        Command::GenData(args) => gen_data::run(&args),
        Command::Quality(args) => quality::run(&args),
        Command::BenchError(args) => bench_error::run(&args),
        Command::BenchReport(args) => bench_report::run(&args),
        Command::BenchSkip(args) => bench_skip::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn convert(
    input: &str,
    output: &std::path::Path,
    force: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    if output.exists() && !force {
        return Err(format!("{} exists; pass --force to overwrite it", output.display()).into());
    }
    let grid = mrpnn_volume::load_source(input)?;
    mrpnn_volume::save(&grid, output)?;
    let [x, y, z] = grid.dims();
    println!("wrote {} ({x} x {y} x {z})", output.display());
    Ok(())
}

fn view(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    let exe = std::env::current_exe()?;
    let viewer = exe.with_file_name(format!("mrpnn-viewer{}", std::env::consts::EXE_SUFFIX));
    if !viewer.exists() {
        return Err(format!(
            "{} not found: build it with `cargo build --release -p mrpnn-viewer` (it installs beside mrpnn)",
            viewer.display()
        )
        .into());
    }
    let status = std::process::Command::new(viewer).args(args).status()?;
    if !status.success() {
        return Err(format!("mrpnn-viewer exited with {status}").into());
    }
    Ok(())
}
