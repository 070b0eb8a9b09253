//! The GPU side of MRPNN: a wgpu context on a Vulkan adapter (a real GPU, or lavapipe), the
//! WGSL passes of `shaders/`, and a plain-Rust twin of every deterministic pass, which the tests
//! compare against. [`Renderer`] is the simple entry point.
//!
//! Where things are (the folders mirror `shaders/`):
//! - [`gpu`]: the bottom, knowing no pass: the device, bind groups declared once by name
//!   ([`gpu::bind`]), kernels, the pass recorder and timer, the WGSL composer;
//! - [`wgsl`]: the crate's WGSL, the `shaders/` files and the generated modules;
//! - [`shared`]: what several kernels bind: the camera, the medium, the lights;
//! - [`features`]: the precomputed features of algorithm.md section 2;
//! - [`mrpnn`]: the renderer of algorithm.md section 6; a frame is
//!   [`mrpnn::frame`]'s `NeuralKernel::record_band`, the place to start reading;
//! - [`reference`]: the path tracer; [`labels`]: the training labels' walks;
//!   [`display`]: the tone map; [`bench`]: the FMA peak;
//! - [`GpuScene`] ties a volume to its lights and features, brought up to date by
//!   [`GpuScene::prepare`].

#[macro_use]
mod names;
mod platform;

pub mod bench;
pub mod display;
mod error;
pub mod features;
pub mod gpu;
pub mod labels;
pub mod mrpnn;
pub mod reference;
mod renderer;
mod scene;
pub mod settings;
pub mod shared;
pub mod sizes;
pub mod twin;
pub mod wgsl;

#[cfg(test)]
mod contracts;

pub use error::RenderError;
pub use features::{FeatureInputs, RebuildCounts, Rebuilt};
pub use gpu::recorder::PassTimes;
pub use gpu::{AdapterChoice, GpuContext};
pub use labels::label_walks::{
    CollisionRay, LabelWalker, PointLabel, WalkQuery, WalkSettings, WalkStats,
};
pub use mrpnn::descriptor::{DescriptorPass, Lookups};
pub use mrpnn::frame::{FrameBreakdown, KernelOptions, MrpnnProgress, NetworkMode, NeuralKernel};
pub use mrpnn::network::{NetworkPass, NetworkWeights, Precision};
pub use mrpnn::points::PointResult;
pub use mrpnn::queue::PointQuery;
pub use mrpnn_sky::{EnvMap, Sky, SkySource};
pub use reference::path_trace::{
    EnvironmentSampling, PathTraceProgress, PathTraceStats, PathTracer, ReferenceEstimate, Sampling,
};
pub use renderer::Renderer;
pub use scene::{GpuScene, Products, SceneInputs};
pub use settings::RenderSettings;
pub use shared::medium::{
    AtlasFormat, BRICK_SIDE, Bricks, CPU_ADAPTER_TEXTURE_BYTES, Majorant, MediumSource, VolumeGpu,
    atlas_for,
};
