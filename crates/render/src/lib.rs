//! The GPU side of MRPNN: a wgpu context on a Vulkan adapter (a real GPU, or lavapipe); the
//! WGSL passes of `shaders/` (composed with their imports, [`shader`]) with their bind-group and
//! struct contracts ([`bind`], [`gpu_struct`]); [`GpuScene`], one volume with the precomputed
//! features of algorithm.md section 2 cached by their inputs; the kernels that take it
//! ([`passes`]: the MRPNN renderer, the reference path tracer, the descriptor pass, the label
//! walks); and a plain-Rust twin of every deterministic pass, which the tests compare against.
//! [`Renderer`] is the simple entry point.

pub mod bind;
pub mod camera;
pub mod environment;
mod error;
pub mod gpu;
pub mod gpu_struct;
pub mod network_code;
pub mod passes;
mod readback;
mod renderer;
mod scene;
pub mod settings;
pub mod shader;
pub mod sizes;
pub mod twin;
pub mod volume;

pub use error::RenderError;
pub use gpu::{AdapterChoice, GpuContext};
pub use mrpnn_sky::{EnvMap, Sky, SkySource};
pub use passes::descriptor::{DescriptorPass, Lookups};
pub use passes::label_walks::{
    CollisionRay, LabelWalker, PointLabel, WalkQuery, WalkSettings, WalkStats,
};
pub use passes::mrpnn::{KernelOptions, MrpnnProgress, NetworkMode, NeuralKernel, PointResult};
pub use passes::network::{NetworkPass, NetworkWeights, Precision};
pub use passes::path_trace::{
    EnvironmentSampling, PathTraceProgress, PathTraceStats, PathTracer, ReferenceEstimate, Sampling,
};
pub use passes::queue::PointQuery;
pub use renderer::Renderer;
pub use scene::{FeatureInputs, GpuScene, PassTimes, RebuildCounts, Rebuilt};
pub use settings::RenderSettings;
pub use volume::{Majorant, VolumeGpu};
