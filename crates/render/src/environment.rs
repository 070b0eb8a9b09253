//! The environment light on the GPU (`shaders/environment.wgsl`, group 2 of the Monte Carlo
//! kernels): a resolved [`mrpnn_sky::Environment`]'s texels and CDFs in storage buffers.

use crate::bind::{GroupLayout, Slot};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use mrpnn_sky::{Environment, luminance};

/// Group 2 of the path tracer and the MRPNN track pass: [`EnvParams`], the texels, the CDFs
/// (the marginal, then the conditional rows).
pub const ENVIRONMENT_GROUP: GroupLayout = GroupLayout {
    module: "environment",
    group: 2,
    slots: &[Slot::Uniform, Slot::Storage, Slot::Storage],
};

/// `EnvParams` of `environment.wgsl`.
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
    "environment",
    "EnvParams",
    [width, height, integral, rotation_cos, rotation_sin]
);

/// An environment uploaded for the kernels.
pub struct EnvironmentGpu {
    /// Its bind group ([`ENVIRONMENT_GROUP`]).
    pub group: wgpu::BindGroup,
    /// The resolved environment (for the CPU side: sampling the MRPNN sky directions).
    pub environment: Environment,
}

impl EnvironmentGpu {
    /// Resolves and uploads the sky of `settings` (for its sun direction).
    pub fn for_settings(
        ctx: &GpuContext,
        settings: &crate::RenderSettings,
    ) -> Result<EnvironmentGpu, RenderError> {
        let environment = settings
            .sky
            .environment(settings.sun_direction)
            .map_err(|e| RenderError::InvalidParameter(e.to_string()))?;
        Self::upload(ctx, environment)
    }

    /// Uploads `environment`; an error if its texels exceed the adapter's storage limit.
    pub fn upload(
        ctx: &GpuContext,
        environment: Environment,
    ) -> Result<EnvironmentGpu, RenderError> {
        let map = &environment.map;
        let bytes = map.texels.len() as u64 * 16;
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
        let group = ctx.checked("uploading the environment map", || {
            let uniform = ctx.uniform("environment params", &params);
            let texels = ctx.storage("environment texels", bytemuck::cast_slice(&texels));
            let cdfs: Vec<f32> = environment
                .marginal_cdf
                .iter()
                .chain(&environment.conditional_cdf)
                .copied()
                .collect();
            let cdfs = ctx.storage("environment CDFs", bytemuck::cast_slice(&cdfs));
            ctx.bind_group(
                &ENVIRONMENT_GROUP,
                &[
                    uniform.as_entire_binding(),
                    texels.as_entire_binding(),
                    cdfs.as_entire_binding(),
                ],
            )
        })?;
        Ok(EnvironmentGpu { group, environment })
    }
}
