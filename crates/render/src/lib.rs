//! The GPU side of MRPNN: a wgpu context on a Vulkan adapter (a real GPU, or lavapipe), the
//! precomputed feature passes of spec section 2 (density mips, transmittance fields, phase LUT)
//! as WGSL compute shaders with caches keyed by their inputs, and a plain-Rust twin of every
//! deterministic pass ([`cpu`]) that the tests compare against.

pub mod cpu;
mod error;
pub mod features;
pub mod gpu;
pub mod labels;
pub mod microbench;
pub mod mrpnn;
pub mod params;
pub mod path_trace;
mod readback;
mod renderer;
pub mod settings;
pub mod shaders;
pub mod spec;
pub mod tonemap;
pub mod volume_gpu;

pub use error::RenderError;
pub use features::{FeatureInputs, PassTimes, PrecomputedFeatures, RebuildCounts};
pub use gpu::{AdapterChoice, GpuContext};
pub use labels::{CollisionRay, LabelWalker, PointLabel, WalkQuery, WalkSettings, WalkStats};
pub use mrpnn::{MrpnnProgress, NetworkMode, NeuralRenderer, PointQuery, PointResult};
pub use path_trace::{PathTraceProgress, PathTraceStats, PathTracer, ReferenceEstimate, Sampling};
pub use renderer::Renderer;
pub use settings::RenderSettings;
pub use volume_gpu::{Majorant, VolumeGpu};
