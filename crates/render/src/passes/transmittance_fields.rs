//! The transmittance fields of algorithm.md section 2 (`shaders/transmittance_fields.wgsl`):
//! level t (128 >> t per side) holds the transmittance toward the light from each voxel centre,
//! marched through density mip t + 1 at extinction `density_scale / 1.73^(t+1)`. Host pass and
//! CPU twin.

use crate::bind::{GroupLayout, Kernel, Slot};
use crate::passes::density_mips::level_view;
use crate::twin::{cube_exit_distance, trilinear_zero};
use crate::{GpuContext, RenderError, sizes};
use bytemuck::{Pod, Zeroable};

/// Group 0: the density mips, the level written, [`TransmittanceParams`].
pub const TRANSMITTANCE_GROUP: GroupLayout = GroupLayout {
    module: "transmittance_fields",
    group: 0,
    slots: &[Slot::Texture3d, Slot::StorageTexture3dR32, Slot::Uniform],
};

/// Uniforms of `transmittance_fields.wgsl` for one level.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TransmittanceParams {
    /// Unit vector toward the light.
    pub light: [f32; 3],
    /// Level being written.
    pub level: u32,
    /// `density_scale / 1.73^(level + 1)`.
    pub extinction: f32,
    /// March steps.
    pub steps: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

impl TransmittanceParams {
    /// Parameters of level `level` for a unit `light` direction and a density scale.
    pub fn new(light: [f32; 3], density_scale: f32, level: u32) -> TransmittanceParams {
        TransmittanceParams {
            light,
            level,
            extinction: (density_scale as f64 / sizes::BETA_BASE.powi(level as i32 + 1)) as f32,
            steps: sizes::TRANSMITTANCE_STEPS,
            _pad: [0; 2],
        }
    }
}

crate::gpu_struct!(
    TransmittanceParams,
    "transmittance_fields",
    "TransmittanceParams",
    [light, level, extinction, steps]
);

/// The pass's kernel.
pub struct TransmittanceFields {
    kernel: Kernel,
}

impl TransmittanceFields {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<TransmittanceFields, RenderError> {
        Ok(TransmittanceFields {
            kernel: ctx.kernel(
                "transmittance_fields",
                "main",
                &[Some(&TRANSMITTANCE_GROUP)],
            )?,
        })
    }

    /// Encodes every level of `out` (r32float, 128^3, 8 levels) from `mips` for the unit
    /// `light` direction and the density scale.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mips: &wgpu::Texture,
        light: [f32; 3],
        density_scale: f32,
        out: &wgpu::Texture,
    ) {
        let mips_view = mips.create_view(&Default::default());
        for level in 0..sizes::TRANSMITTANCE_LEVELS {
            let params = ctx.uniform(
                "transmittance params",
                &TransmittanceParams::new(light, density_scale, level),
            );
            let target = level_view(out, level);
            let group = ctx.bind_group(
                &TRANSMITTANCE_GROUP,
                &[
                    wgpu::BindingResource::TextureView(&mips_view),
                    wgpu::BindingResource::TextureView(&target),
                    params.as_entire_binding(),
                ],
            );
            let n = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
            self.kernel.encode(encoder, &[Some(&group)], [n, n, n]);
        }
    }
}

// ---- CPU twin ----

/// Transmittance of voxel `id` of level `p.level`; `transmittance_fields.wgsl`.
pub fn transmittance_voxel(mips: &[Vec<f32>], p: &TransmittanceParams, id: [u32; 3]) -> f32 {
    let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, p.level) as f32;
    let x = id.map(|v| (v as f32 + 0.5) / res - 0.5);
    let l = p.light;
    let delta = cube_exit_distance(x, l) / p.steps as f32;
    let mip = p.level as usize + 1;
    let mip_res = sizes::level_resolution(sizes::MIP0_RESOLUTION, mip as u32) as usize;
    let mut sum = 0.0f32;
    for k in 1..=p.steps {
        let t = k as f32 * delta;
        let q = [0, 1, 2].map(|a| (x[a] + t * l[a] + 0.5) * mip_res as f32);
        sum += trilinear_zero(&mips[mip], mip_res, q);
    }
    (-p.extinction * delta * sum).exp()
}
