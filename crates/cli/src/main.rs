//! `mrpnn`: the command-line front end of the renderer.

mod bench_passes;
mod info;
mod progress;

use clap::{Parser, Subcommand};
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
        Command::Convert {
            input,
            output,
            force,
        } => convert(&input, &output, force),
        Command::BenchPasses { volume, runs } => bench_passes::run(&volume, runs),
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
