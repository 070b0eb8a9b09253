//! The lights of the image-making kernels on the GPU (`shaders/shared/lights.wgsl`, the
//! [`LightsBindings`] group): a resolved [`mrpnn_sky::Environment`]'s texels and CDFs in
//! storage buffers, and the light slots an MRPNN frame predicts for (slot 0 the sun, then the
//! sky's directions, [`super::sky_directions`]).

use crate::gpu::bind::{Group, bind_group};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use mrpnn_sky::{Environment, luminance};

/// Light slots the shader's table holds (the sun and up to 15 sky directions).
pub const MAX_LIGHT_SLOTS: usize = 16;

bind_group! {
    /// The lights (`shared/lights.wgsl`).
    pub struct LightsBindings in "shared/lights" as Lights {
        /// [`EnvParams`].
        env: Uniform,
        /// Radiance per texel (rgb; w: its luminance x sin theta of its row).
        env_texels: Storage,
        /// The CDFs: the marginal, then the conditional rows.
        env_cdf: Storage,
        /// [`LightSlots`] (read-only storage: lavapipe crashed with a second uniform in the
        /// track pass's groups).
        light_slots: Storage,
    }
}

/// `EnvParams` of `shared/lights.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct EnvParams {
    /// Texels across.
    pub width: u32,
    /// Texels down.
    pub height: u32,
    /// Integral of the sampled function (0: a black map, nothing sampled).
    pub integral: f32,
    /// cos of the map-to-world turn.
    pub rotation_cos: f32,
    /// sin of the map-to-world turn.
    pub rotation_sin: f32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(
    EnvParams,
    "shared/lights",
    "EnvParams",
    [width, height, integral, rotation_cos, rotation_sin]
);

/// `LightSlot` of `shared/lights.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LightSlot {
    /// Unit vector toward the light.
    pub direction: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Intensity I per channel (irradiance pi * I).
    pub intensity: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

crate::gpu_struct!(
    LightSlot,
    "shared/lights",
    "LightSlot",
    [direction, intensity]
);

/// `LightSlots` of `shared/lights.wgsl`: slot 0 the sun (read from the frame's uniforms), slots
/// 1..=sky_count the sky's directions.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LightSlots {
    /// Sky directions in use.
    pub sky_count: u32,
    /// Padding.
    pub _pad: [u32; 3],
    /// The slots.
    pub slots: [LightSlot; MAX_LIGHT_SLOTS],
}

crate::gpu_struct!(
    LightSlots,
    "shared/lights",
    "LightSlots",
    [sky_count, slots]
);

impl Default for LightSlots {
    fn default() -> Self {
        Zeroable::zeroed()
    }
}

/// The lights uploaded for the kernels: the environment and the light slots' table.
pub struct LightsGpu {
    /// Its bind group.
    pub group: Group,
    /// The resolved environment (for the CPU side: sampling the MRPNN sky directions).
    pub environment: Environment,
    /// The light slots (rewritten with [`Self::set_slots`]; no sky slots at first).
    slots: wgpu::Buffer,
}

impl LightsGpu {
    /// Uploads `environment`; an error if its texels exceed the adapter's storage limit.
    pub fn upload(ctx: &GpuContext, environment: Environment) -> Result<LightsGpu, RenderError> {
        let map = &environment.map;
        let bytes = map.texels.len() as u64 * size_of::<[f32; 4]>() as u64;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(RenderError::InvalidParameter(format!(
                "a {} x {} environment map needs {bytes} bytes of storage; this adapter allows {limit}",
                map.width, map.height
            )));
        }
        let texels: Vec<[f32; 4]> = map
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let row = i as u32 / map.width;
                let sin_row = ((row as f32 + 0.5) / map.height as f32 * std::f32::consts::PI).sin();
                [t[0], t[1], t[2], luminance(*t) * sin_row]
            })
            .collect();
        let params = EnvParams {
            width: map.width,
            height: map.height,
            integral: environment.integral,
            rotation_cos: environment.rotation.cos(),
            rotation_sin: environment.rotation.sin(),
            _pad: [0; 3],
        };
        let (group, slots) = ctx.checked("uploading the environment map", || {
            let uniform = ctx.uniform("environment params", &params);
            let texels = ctx.storage("environment texels", bytemuck::cast_slice(&texels));
            let cdfs: Vec<f32> = environment
                .marginal_cdf
                .iter()
                .chain(&environment.conditional_cdf)
                .copied()
                .collect();
            let cdfs = ctx.storage("environment CDFs", bytemuck::cast_slice(&cdfs));
            let slots = ctx.storage("light slots", bytemuck::bytes_of(&LightSlots::default()));
            let group = ctx.group(LightsBindings {
                env: &uniform,
                env_texels: &texels,
                env_cdf: &cdfs,
                light_slots: &slots,
            });
            (group, slots)
        })?;
        Ok(LightsGpu {
            group,
            environment,
            slots,
        })
    }

    /// Replaces the light slots' table.
    pub fn set_slots(&self, ctx: &GpuContext, slots: &LightSlots) {
        ctx.queue
            .write_buffer(&self.slots, 0, bytemuck::bytes_of(slots));
    }
}
