//! The MRPNN viewer: real-time MRPNN in a window (native, `mrpnn-viewer`) or a page (WebGPU,
//! `crates/web`), with live sliders and the reference path tracer one key (R) away.

mod app;
mod controls;
mod files;
mod pacing;
mod playback;
mod session;
mod shown;

#[cfg(not(target_arch = "wasm32"))]
pub use app::run;
#[cfg(target_arch = "wasm32")]
pub use app::web_app;

use std::path::PathBuf;

/// Command line of the viewer.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "mrpnn-viewer", version, about = "Real-time MRPNN viewer")]
pub struct Args {
    /// A scene file (.toml) or a volume (.vdb, .vol, .bin, .raw/.json, or a sequence of them:
    /// cloud.####.vdb); default: the embedded cloud.
    pub input: Option<PathBuf>,
    /// Network weights (safetensors); default: the shipped weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// A fixed square render size, pixels; default: the image fills the viewport panel, at the
    /// resolution scale of the controls (or the automatic one that holds a frame time).
    #[arg(long, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub size: Option<u32>,
    /// Frames to accumulate before idling.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub target_spp: u32,
    /// Start in reference (path tracer) mode.
    #[arg(long)]
    pub reference: bool,
    /// Save a screenshot of the window to this PNG after --frames frames, then exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Frames to accumulate before the screenshot.
    #[arg(long, default_value_t = 8)]
    pub frames: u32,
    /// At --frames frames, also save the image (STEM.exr, STEM.png) and the scene (STEM.toml).
    #[arg(long)]
    pub save_as: Option<PathBuf>,
    /// Play a volume sequence (a volume path with a frame pattern, cloud.####.vdb) from its
    /// first frame; with --screenshot, the screenshot waits for --frames of its frames.
    #[arg(long)]
    pub play: bool,
    /// After the screenshot, change g and check that only the phase LUT is rebuilt (exit 1 if not).
    #[arg(long)]
    pub check_rebuilds: bool,
}
