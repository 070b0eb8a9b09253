//! `mrpnn`: the command-line front end of the renderer.

mod bench;
mod gen_data;
mod info;
mod kernel_args;
mod output;
mod plot;
mod progress;
mod quality;
mod reference;
mod render;
mod scene_input;

use clap::{Parser, Subcommand};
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

#[derive(Subcommand)]
enum Command {
    /// Print a volume's dimensions, active voxels, value range, placement and GPU memory.
    Info {
        /// A .vdb, .vol, .bin or .raw/.json file, or builtin:cloud (the default).
        #[arg(default_value = "builtin:cloud")]
        volume: String,
    },
    /// Write a volume as .vdb (sparse OpenVDB: Blender, Houdini), .vol, .bin or .raw/.json,
    /// exactly as placed in the unit cube (the .vol bounding box is the placement), so other
    /// renderers and tools can be given the same medium.
    Convert {
        /// The input volume: a file, builtin:cloud, builtin:model, dataset:NAME (one of the
        /// training pipeline's volumes, by its name in crates/datagen/src/volumes.rs, at 128^3;
        /// dataset:NAME@RES at RES^3), or cloudscape:XxYxZ[:SEED] (a field of cumulus clouds
        /// over X x Y x Z voxels, built sparse, for a .vdb output: large test volumes).
        input: String,
        /// The output file; its extension picks the format.
        output: std::path::PathBuf,
        /// Overwrite the output if it exists.
        #[arg(long)]
        force: bool,
        /// .vdb only: store values as 16-bit floats.
        #[arg(long)]
        half: bool,
        /// .vdb only: how value blocks are compressed.
        #[arg(long, default_value = "blosc", value_parser = ["blosc", "zip", "none"])]
        compression: String,
    },
    /// Read the authors' published network from their CUDA header (`core/NNWeight.cuh`,
    /// GPL-3.0) into a safetensors file for `--weights` (checked against the network's layout).
    ImportWeights {
        /// The authors' NNWeight.cuh.
        header: std::path::PathBuf,
        /// The safetensors file to write.
        output: std::path::PathBuf,
        /// Overwrite the output if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Render with MRPNN (the neural renderer): linear EXR, optional PNG.
    Render(render::RenderArgs),
    /// Render the ground truth with the reference path tracer (linear EXR, optional PNG).
    Reference(reference::ReferenceArgs),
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
    BenchReference(bench::reference::BenchReferenceArgs),
    /// MRPNN and path-tracer ms per frame (1 spp) and network evaluations per second.
    BenchRender(bench::render::BenchRenderArgs),
    /// Make (or resume) a training data set: shards of descriptors and per-order labels.
    GenData(gen_data::GenDataArgs),
    /// The held-out quality table: single scatter vs baseline vs our weights, per light, g, albedo.
    Quality(quality::QualityArgs),
    /// Error against run time of MRPNN and the path tracer; prints the equal-error speed-up.
    BenchError(bench::error::BenchErrorArgs),
    /// The performance report: pass times, ms/frame, evaluations/s, FMA rate vs the adapter's peak.
    BenchReport(bench::report::BenchReportArgs),
    /// Slider latency: from each slider's change to the first frame that shows it, beside a
    /// steady frame's time.
    BenchInteractive(bench::interactive::BenchInteractiveArgs),
    /// Setup included: a fresh `mrpnn render` to MRPNN's error floor against a fresh `mrpnn
    /// reference` to the same error, wall clock
    BenchSetup(bench::setup::BenchSetupArgs),
    /// What leaving out unneeded work saves (grey albedo, no sun, majorant grid, caches).
    BenchSkip(bench::skip::BenchSkipArgs),
    /// Time each precomputed pass at full size on the current adapter (median of several runs).
    BenchPasses(bench::passes::BenchPassesArgs),
    /// MRPNN under sky light against the path tracer: error per design and K, and flicker.
    BenchSky(bench::sky::BenchSkyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { volume } => info::run(&volume),
        Command::ImportWeights {
            header,
            output,
            force,
        } => import_weights(&header, &output, force),
        Command::Render(args) => render::run(&args),
        Command::Reference(args) => reference::run(&args),
        Command::BenchRender(args) => bench::render::run(&args),
        Command::View { args } => view(&args),
        Command::Compare { a, b } => reference::compare(&a, &b),
        Command::BenchReference(args) => bench::reference::run(&args),
        Command::Convert {
            input,
            output,
            force,
            half,
            compression,
        } => convert(&input, &output, force, half, &compression),
        Command::BenchPasses(args) => bench::passes::run(&args),
        Command::BenchSky(args) => bench::sky::run(&args),
        Command::GenData(args) => gen_data::run(&args),
        Command::Quality(args) => quality::run(&args),
        Command::BenchError(args) => bench::error::run(&args),
        Command::BenchReport(args) => bench::report::run(&args),
        Command::BenchSkip(args) => bench::skip::run(&args),
        Command::BenchInteractive(args) => bench::interactive::run(&args),
        Command::BenchSetup(args) => bench::setup::run(&args),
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
    half: bool,
    compression: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    use mrpnn_volume::openvdb::{VdbCompression, VdbOptions};
    output::check_file(output, force)?;
    let vdb =
        mrpnn_volume::VolumeFormat::from_path(output) == Some(mrpnn_volume::VolumeFormat::OpenVdb);
    if !vdb && (half || compression != "blosc") {
        return Err("--half and --compression are for a .vdb output".into());
    }
    let options = VdbOptions {
        half,
        compression: match compression {
            "zip" => VdbCompression::Zip,
            "none" => VdbCompression::None,
            _ => VdbCompression::Blosc,
        },
    };
    let sparse = if let Some(spec) = input.strip_prefix("cloudscape:") {
        if !vdb {
            return Err(format!(
                "{input} is built sparse and written as OpenVDB: give a .vdb output, not {}",
                output.display()
            )
            .into());
        }
        let (extent, seed) = cloudscape_spec(spec)?;
        let bar = progress::bar(0, "bricks of 64^3 generated");
        let grid = mrpnn_volume::cloudscape::cloudscape(extent, seed, &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })?;
        bar.finish_and_clear();
        grid
    } else {
        let grid = match input.strip_prefix("dataset:") {
            Some(name) => dataset_volume(name)?,
            None => mrpnn_volume::load_source(input)?,
        };
        if !vdb {
            mrpnn_volume::save(&grid, output)?;
            let [x, y, z] = grid.dims();
            println!("wrote {} ({x} x {y} x {z})", output.display());
            return Ok(());
        }
        mrpnn_volume::SparseGrid::from_dense(&grid)
    };
    let bar = progress::bar(sparse.leaf_count() as u64, "leaves written");
    mrpnn_volume::openvdb::write_file(&sparse, options, output, &mut |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let bytes = std::fs::metadata(output)?.len();
    let (lo, hi) = sparse.active_bounds().unwrap_or(([0; 3], [-1; 3]));
    let active = sparse.active_voxels();
    println!(
        "wrote {}: {} active voxels in {} leaves, active box {} x {} x {} from {lo:?}, {:.1} MB ({:.2} bytes per active voxel)",
        output.display(),
        active,
        sparse.leaf_count(),
        hi[0] - lo[0] + 1,
        hi[1] - lo[1] + 1,
        hi[2] - lo[2] + 1,
        bytes as f64 / 1e6,
        bytes as f64 / active.max(1) as f64
    );
    Ok(())
}

/// `XxYxZ[:SEED]` of a cloudscape input.
fn cloudscape_spec(spec: &str) -> Result<([usize; 3], u64), Box<dyn std::error::Error>> {
    let bad = || format!("cloudscape:{spec}: expected cloudscape:XxYxZ or cloudscape:XxYxZ:SEED");
    let (dims, seed) = match spec.split_once(':') {
        Some((d, s)) => (d, s.parse::<u64>().map_err(|_| bad())?),
        None => (spec, 1),
    };
    let axes: Vec<usize> = dims
        .split('x')
        .map(|v| v.parse::<usize>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    let extent: [usize; 3] = axes.try_into().map_err(|_| bad())?;
    Ok((extent, seed))
}

/// The training pipeline's volume `NAME` or `NAME@RES` (default 128^3, gen-data's).
fn dataset_volume(name: &str) -> Result<mrpnn_volume::DenseGrid, Box<dyn std::error::Error>> {
    let (name, res) = match name.split_once('@') {
        Some((n, r)) => (
            n,
            r.parse::<usize>()
                .map_err(|_| format!("dataset:{name}: RES must be a number"))?,
        ),
        None => (name, 128),
    };
    if !(8..=512).contains(&res) {
        return Err(format!("dataset:{name}@{res}: RES must be in 8..=512").into());
    }
    let spec = mrpnn_datagen::volumes::by_name(name).ok_or_else(|| {
        format!("dataset:{name}: no such volume (names: crates/datagen/src/volumes.rs)")
    })?;
    Ok(spec.build(res))
}

fn import_weights(
    header: &std::path::Path,
    output: &std::path::Path,
    force: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    output::check_file(output, force)?;
    let weights = mrpnn_nn::load_cuda_header(header)?;
    // Written beside the output and renamed, so a failed write leaves no half file.
    let partial = output.with_extension("safetensors.partial");
    std::fs::write(&partial, weights.to_bytes())?;
    std::fs::rename(&partial, output)?;
    println!(
        "wrote {}: {} tensors, {} parameters, checked against the network's layout.\n{}",
        output.display(),
        mrpnn_nn::layout().len(),
        mrpnn_nn::PARAMETER_COUNT,
        mrpnn_nn::AUTHORS_LICENCE
    );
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
