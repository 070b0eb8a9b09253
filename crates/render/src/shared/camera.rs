//! The uniforms every image-making kernel shares (`shaders/shared/camera.wgsl`): what the
//! camera ([`crate::settings::Camera`]) sees ([`ViewUniform`]), how the scene is lit
//! ([`LightingUniform`]), and the image's accumulation buffer ([`accumulation_bytes`]).

use crate::{GpuContext, RenderError, RenderSettings};
use bytemuck::{Pod, Zeroable};

/// `View` of `shaders/shared/camera.wgsl`: the camera, the image it fills and the random seed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ViewUniform {
    /// Eye position.
    pub origin: [f32; 3],
    /// Image width, pixels.
    pub width: u32,
    /// Unit view direction.
    pub forward: [f32; 3],
    /// Image height, pixels.
    pub height: u32,
    /// Right vector (scaled, see [`crate::settings::Camera`]).
    pub right: [f32; 3],
    /// 1 to jitter samples inside pixels.
    pub jitter: u32,
    /// Up vector (scaled).
    pub up: [f32; 3],
    /// Seed of the random streams.
    pub seed: u32,
}

crate::gpu_struct!(
    ViewUniform,
    "shared/camera",
    "View",
    [origin, width, forward, height, right, jitter, up, seed]
);

/// `Lighting` of `shaders/shared/camera.wgsl`: the sun and the medium's optics (the sky is
/// [`crate::shared::lights`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct LightingUniform {
    /// Unit vector toward the sun.
    pub sun_dir: [f32; 3],
    /// Henyey-Greenstein asymmetry.
    pub g: f32,
    /// Sun intensity `I` per channel (irradiance `pi * I`).
    pub sun_intensity: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Single-scattering albedo.
    pub albedo: [f32; 3],
    /// Padding.
    pub _pad2: u32,
}

crate::gpu_struct!(
    LightingUniform,
    "shared/camera",
    "Lighting",
    [sun_dir, g, sun_intensity, albedo]
);

impl ViewUniform {
    /// The view of `settings` with a seed and jitter.
    pub fn new(settings: &RenderSettings, seed: u32, jitter: bool) -> ViewUniform {
        let c = settings.camera;
        ViewUniform {
            origin: c.origin,
            width: settings.width,
            forward: c.forward,
            height: settings.height,
            right: c.right,
            jitter: jitter as u32,
            up: c.up,
            seed,
        }
    }
}

impl LightingUniform {
    /// The lighting and optics of `settings`.
    pub fn new(settings: &RenderSettings) -> LightingUniform {
        LightingUniform {
            sun_dir: settings.sun_direction,
            g: settings.g,
            sun_intensity: settings.sun_intensity,
            albedo: settings.albedo,
            ..Zeroable::zeroed()
        }
    }
}

/// Bytes of a running-mean image of `w x h` pixels (a vec4 each), checked against the
/// adapter's storage buffer limit.
pub(crate) fn accumulation_bytes(ctx: &GpuContext, w: u32, h: u32) -> Result<u64, RenderError> {
    if w == 0 || h == 0 {
        return Err(RenderError::InvalidParameter(format!(
            "{w} x {h} pixels: both must be >= 1"
        )));
    }
    let bytes = w as u64 * h as u64 * size_of::<[f32; 4]>() as u64;
    let limit = ctx.device.limits().max_storage_buffer_binding_size;
    if bytes > limit {
        return Err(RenderError::InvalidParameter(format!(
            "{w} x {h} pixels need {bytes} bytes of accumulation buffer; this adapter allows {limit}"
        )));
    }
    Ok(bytes)
}
