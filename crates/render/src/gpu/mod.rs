//! The bottom of the crate, knowing no pass: the wgpu device ([`GpuContext`], a Vulkan adapter
//! picked by preference, with only the features and limits the renderer needs), bind groups
//! declared once by name ([`bind`]), kernels ([`kernel`]), the pass recorder and timer
//! ([`recorder`]), structs shared with WGSL ([`gpu_struct`]), read-backs and the WGSL composer
//! ([`shader`]).

pub mod bind;
pub mod gpu_struct;
pub mod kernel;
pub(crate) mod readback;
pub mod recorder;
pub mod shader;

use crate::RenderError;
use std::collections::HashMap;
use std::sync::Mutex;

/// Which adapter to use. Read from the `MRPNN_ADAPTER` environment variable by
/// [`AdapterChoice::from_env`]: `auto` (default), `gpu`, `cpu`, or any other text to match
/// against adapter names (case-insensitive).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A real GPU (discrete, then integrated, then virtual) if present, else a software one.
    Auto,
    /// A real GPU only.
    Hardware,
    /// A software rasteriser only (lavapipe).
    Software,
    /// The first adapter whose name contains this text (case-insensitive).
    NameContains(String),
}

impl AdapterChoice {
    /// The environment variable that overrides the adapter choice.
    pub const ENV_VAR: &'static str = "MRPNN_ADAPTER";

    /// The choice named by `MRPNN_ADAPTER`, or [`AdapterChoice::Auto`].
    pub fn from_env() -> AdapterChoice {
        match std::env::var(Self::ENV_VAR) {
            Ok(v) => Self::parse(&v),
            Err(_) => AdapterChoice::Auto,
        }
    }

    /// Parses `auto`, `gpu`/`hardware`, `cpu`/`software`, or a name fragment.
    pub fn parse(text: &str) -> AdapterChoice {
        match text.trim().to_ascii_lowercase().as_str() {
            "" | "auto" => AdapterChoice::Auto,
            "gpu" | "hardware" => AdapterChoice::Hardware,
            "cpu" | "software" | "lavapipe" => AdapterChoice::Software,
            other => AdapterChoice::NameContains(other.to_string()),
        }
    }
}

/// A device and queue on one Vulkan adapter, and the bind group layouts made on it.
pub struct GpuContext {
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is.
    pub adapter_info: wgpu::AdapterInfo,
    /// Bind group layouts by (module, role), shared by every kernel and bind group.
    pub(crate) layouts: Mutex<HashMap<(&'static str, bind::Role), wgpu::BindGroupLayout>>,
    /// Whether linear filtering is exact in f32, once measured
    /// (`crate::shared::filter_probe::filtering_is_exact`).
    pub(crate) filtering_exact: std::sync::OnceLock<bool>,
}

#[cfg(not(target_arch = "wasm32"))]
fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The features the renderer cannot do without.
pub const REQUIRED_FEATURES: wgpu::Features = wgpu::Features::FLOAT32_FILTERABLE;

/// The features it uses where the adapter has them: timestamps for benchmarks, subgroups for the
/// network's `lanes` shape on lavapipe, f16 for the half-precision network, clamp-to-border
/// addressing for the filtered descriptor lookups.
pub const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY
    .union(wgpu::Features::SUBGROUP)
    .union(wgpu::Features::SHADER_F16)
    .union(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER);

impl GpuContext {
    /// Whether the device has shader f16 (`SHADER_F16`, for [`crate::Precision::F16`]).
    pub fn has_f16(&self) -> bool {
        self.device.features().contains(wgpu::Features::SHADER_F16)
    }

    /// Opens the adapter chosen by `MRPNN_ADAPTER` (see [`AdapterChoice`]). Native only: a
    /// page gets its device from the browser ([`Self::from_device`]).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn new() -> Result<GpuContext, RenderError> {
        Self::with_choice(&AdapterChoice::from_env())
    }

    /// Opens an adapter by an explicit choice. Only Vulkan is used: wgpu's GL backend cannot
    /// write 3D storage textures correctly.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn with_choice(choice: &AdapterChoice) -> Result<GpuContext, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(desc);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN));
        let found: Vec<String> = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?})", i.name, i.device_type)
            })
            .collect();
        adapters.retain(|a| {
            let info = a.get_info();
            match choice {
                AdapterChoice::Auto => true,
                AdapterChoice::Hardware => info.device_type != wgpu::DeviceType::Cpu,
                AdapterChoice::Software => info.device_type == wgpu::DeviceType::Cpu,
                AdapterChoice::NameContains(s) => info.name.to_ascii_lowercase().contains(s),
            }
        });
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        let adapter = adapters.into_iter().next().ok_or_else(|| {
            RenderError::NoAdapter(if found.is_empty() {
                "no Vulkan adapter found; install a Vulkan driver (for software rendering on \
                 Debian/Ubuntu: apt-get install mesa-vulkan-drivers libvulkan1)"
                    .to_string()
            } else {
                format!(
                    "none matches {}={choice:?}; found: {}",
                    AdapterChoice::ENV_VAR,
                    found.join(", ")
                )
            })
        })?;
        pollster::block_on(Self::open(adapter))
    }

    /// The device of `adapter` with [`REQUIRED_FEATURES`], the [`OPTIONAL_FEATURES`] it has and
    /// WebGPU's default limits; an error naming what it lacks.
    async fn open(adapter: wgpu::Adapter) -> Result<GpuContext, RenderError> {
        let info = adapter.get_info();
        let missing = REQUIRED_FEATURES - adapter.features();
        if !missing.is_empty() {
            return Err(RenderError::Unsupported {
                adapter: info.name.clone(),
                problem: format!("missing features {missing:?}"),
            });
        }
        let limits = wgpu::Limits::default();
        if !limits.check_limits(&adapter.limits()) {
            return Err(RenderError::Unsupported {
                adapter: info.name.clone(),
                problem: "it does not reach WebGPU's default limits".into(),
            });
        }
        let optional = adapter.features() & OPTIONAL_FEATURES;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("mrpnn"),
                required_features: REQUIRED_FEATURES | optional,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| RenderError::Gpu(format!("request_device on {}: {e}", info.name)))?;
        Self::from_device(device, queue, info)
    }

    /// The page's WebGPU device, as [`Self::open`] makes it; an error naming what is missing
    /// where the browser cannot give it.
    #[cfg(target_arch = "wasm32")]
    pub async fn for_page() -> Result<GpuContext, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::BROWSER_WEBGPU;
        let instance = wgpu::Instance::new(desc);
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions::default())
            .await
            .map_err(|e| {
                RenderError::NoAdapter(format!("this browser gives no WebGPU adapter ({e})"))
            })?;
        Self::open(adapter).await
    }

    /// Wraps a device created elsewhere (e.g. by eframe), checking that it has the features the
    /// renderer needs.
    pub fn from_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter_info: wgpu::AdapterInfo,
    ) -> Result<GpuContext, RenderError> {
        let missing = REQUIRED_FEATURES - device.features();
        if !missing.is_empty() {
            return Err(RenderError::Unsupported {
                adapter: adapter_info.name.clone(),
                problem: format!("the device lacks {missing:?}"),
            });
        }
        Ok(GpuContext {
            device,
            queue,
            adapter_info,
            layouts: Mutex::default(),
            filtering_exact: Default::default(),
        })
    }

    /// Human-readable adapter description: name, type and driver.
    pub fn describe(&self) -> String {
        let i = &self.adapter_info;
        format!(
            "{} ({:?}, {:?}, {} {})",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        )
    }

    /// Blocks until all submitted work has finished.
    pub fn wait(&self) -> Result<(), RenderError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Gpu(format!("poll: {e}")))
    }

    /// Runs `f` inside a validation and out-of-memory error scope (see [`crate::platform::scoped`]).
    pub fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, RenderError> {
        use crate::platform::scoped;
        let ((out, v), o) = scoped(&self.device, wgpu::ErrorFilter::OutOfMemory, || {
            scoped(&self.device, wgpu::ErrorFilter::Validation, f)
        });
        match (v, o) {
            (Some(e), _) | (None, Some(e)) => Err(RenderError::Gpu(format!("{what}: {e}"))),
            (None, None) => Ok(out),
        }
    }
}
