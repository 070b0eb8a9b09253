//! The options every command that runs the MRPNN kernel takes: how the descriptor is gathered
//! and the network's precision.

use mrpnn_render::{KernelOptions, Lookups, Precision};

/// `--lookups` and `--precision`.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct KernelArgs {
    /// How the descriptor gather reads the feature textures: auto (filtered where the
    /// adapter's filtering is exact in f32, as lavapipe's; else exact), exact (texel loads in
    /// f32, the reference) or filtered (one sampler read each; needs clamp-to-border
    /// addressing).
    #[arg(long, default_value_t = Lookups::Auto)]
    pub lookups: Lookups,
    /// The network's arithmetic: auto (f16 on GPUs with SHADER_F16, f32 on CPU adapters, where
    /// f16 measures slower), f32 (the reference) or f16.
    #[arg(long, default_value_t = Precision::Auto)]
    pub precision: Precision,
}

impl KernelArgs {
    /// The kernel options these arguments ask for.
    pub fn options(&self) -> KernelOptions {
        KernelOptions {
            lookups: self.lookups,
            precision: self.precision,
        }
    }

    /// The same options as command-line arguments (for a child process).
    pub fn as_args(&self) -> [String; 4] {
        [
            "--lookups".into(),
            self.lookups.to_string(),
            "--precision".into(),
            self.precision.to_string(),
        ]
    }
}
