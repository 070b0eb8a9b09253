//! The density mips of algorithm.md section 2 (`shaders/features/density_mips.wgsl`): level 0
//! is the input resampled to 256^3, level k the 2x2x2 box average of level k - 1. Host pass and
//! CPU twin.

use super::lookups::FeatureLookups;
use crate::gpu::bind::{Bindings, bind_group};
use crate::gpu::kernel::{Dispatch, Kernel};
use crate::gpu::recorder::Recorder;
use crate::shared::medium::MediumBindings;
use crate::twin::trilinear_clamp;
use crate::{GpuContext, RenderError, VolumeGpu, sizes, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_volume::{DenseGrid, Placement};

/// The pass's name (for its time).
pub const PASS: &str = "density mips";

bind_group! {
    /// Both entry points' bindings (`features/density_mips.wgsl`).
    pub struct DensityMipsBindings in "features/density_mips" as Pass {
        /// The level read: the input's bricks (resample_level0, the medium's atlas, found
        /// through the medium group's brick index) or the finer level (reduce).
        read_level: Texture3d,
        /// The level written.
        write_level: StorageTexture3dR32,
        /// [`ResampleParams`] (resample_level0 only).
        params: Uniform,
        /// Clamped to the edge (the filtered reads, [`super::lookups`]).
        clamp_edge: Sampler,
    }
}

/// Uniforms of `density_mips.wgsl`'s `resample_level0` (the grid's placement is the medium's).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ResampleParams {
    /// Point samples per level-0 voxel and axis.
    pub supersample: u32,
    /// `256 * supersample`.
    pub fine_res: f32,
    /// Padding.
    pub _pad: [u32; 2],
}

impl ResampleParams {
    /// The resampling of a grid placed at `p`: supersample `max(1, next_pow2(n) / 256)`, n the
    /// grid's voxels per unit length where they are densest (its longest axis's voxels for
    /// cubic voxels, axis-aligned or rotated).
    pub fn for_placement(p: &Placement) -> ResampleParams {
        // Rounding in the placement must not push an exact power of two to the next one.
        let n = (p.voxels_per_unit() * (1.0 - 1e-6)).ceil().max(1.0) as u32;
        let supersample = (n.next_power_of_two() / sizes::MIP0_RESOLUTION).max(1);
        ResampleParams {
            supersample,
            fine_res: (sizes::MIP0_RESOLUTION * supersample) as f32,
            _pad: [0; 2],
        }
    }
}

crate::gpu_struct!(
    ResampleParams,
    "features/density_mips",
    "ResampleParams",
    [supersample, fine_res]
);

/// The two kernels of the pass.
pub struct DensityMips {
    resample: Kernel,
    reduce: Kernel,
    lookups: FeatureLookups,
}

/// One mip level of `t` as a view (storage or sampled).
pub(crate) fn level_view(t: &wgpu::Texture, level: u32) -> wgpu::TextureView {
    t.create_view(&wgpu::TextureViewDescriptor {
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

impl DensityMips {
    /// Compiles the kernels.
    pub fn new(ctx: &GpuContext) -> Result<DensityMips, RenderError> {
        let lookups = FeatureLookups::new(ctx, false)?;
        let module = wgsl::compose_with("features/density_mips", &[lookups.alias])?;
        let layouts = [DensityMipsBindings::layout()];
        let with_medium = [DensityMipsBindings::layout(), MediumBindings::layout()];
        Ok(DensityMips {
            resample: ctx.kernel(&module, "resample_level0", &with_medium)?,
            reduce: ctx.kernel(&module, "reduce", &layouts)?,
            lookups,
        })
    }

    /// Records the whole chain from `volume` into `mips` (r32float, 256^3, 9 levels).
    pub fn record(
        &self,
        ctx: &GpuContext,
        rec: &mut Recorder,
        volume: &VolumeGpu,
        mips: &wgpu::Texture,
    ) {
        let params = ctx.uniform(
            "resample params",
            &ResampleParams::for_placement(&volume.placement()),
        );
        let level0 = level_view(mips, 0);
        let group = ctx.group(DensityMipsBindings {
            read_level: volume.atlas(),
            write_level: &level0,
            params: &params,
            clamp_edge: &self.lookups.sampler,
        });
        let medium = volume.medium_group(ctx, 0.0);
        let n = sizes::MIP0_RESOLUTION;
        rec.dispatch(
            PASS,
            &self.resample,
            &[&group, &medium],
            Dispatch::Covering([n; 3]),
        );
        for level in 1..sizes::MIP_LEVELS {
            let finer = level_view(mips, level - 1);
            let coarser = level_view(mips, level);
            let group = ctx.group(DensityMipsBindings {
                read_level: &finer,
                write_level: &coarser,
                params: &params,
                clamp_edge: &self.lookups.sampler,
            });
            let n = sizes::level_resolution(sizes::MIP0_RESOLUTION, level);
            rec.dispatch(PASS, &self.reduce, &[&group], Dispatch::Covering([n; 3]));
        }
    }
}

// ---- CPU twin ----

fn input_density(grid: &DenseGrid, placement: &Placement, x: [f32; 3]) -> f32 {
    let q = placement.grid_point(x);
    let dims = grid.dims();
    if (0..3).any(|a| !(q[a] >= 0.0 && q[a] <= dims[a] as f32)) {
        return 0.0;
    }
    trilinear_clamp(grid, q)
}

/// Density mip level 0 voxel (i, j, k); `density_mips.wgsl` `resample_level0`.
pub fn mip0_voxel(grid: &DenseGrid, placement: &Placement, id: [u32; 3]) -> f32 {
    let p = ResampleParams::for_placement(placement);
    let s = p.supersample;
    let mut sum = 0.0f32;
    for c in 0..s {
        for b in 0..s {
            for a in 0..s {
                let fine = [id[0] * s + a, id[1] * s + b, id[2] * s + c].map(|v| v as f32 + 0.5);
                sum += input_density(grid, placement, fine.map(|v| v / p.fine_res - 0.5));
            }
        }
    }
    sum / (s * s * s) as f32
}

/// The whole mip chain, level k of side `256 >> k`, x fastest; `density_mips.wgsl`.
pub fn density_mips(grid: &DenseGrid) -> Vec<Vec<f32>> {
    let p = grid.placement();
    let n = sizes::MIP0_RESOLUTION as usize;
    let mut level0 = vec![0f32; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                level0[i + n * (j + n * k)] = mip0_voxel(grid, &p, [i as u32, j as u32, k as u32]);
            }
        }
    }
    let mut levels = vec![level0];
    for level in 1..sizes::MIP_LEVELS {
        let fine = levels.last().expect("level 0 exists");
        let nf = sizes::level_resolution(sizes::MIP0_RESOLUTION, level - 1) as usize;
        let nc = sizes::level_resolution(sizes::MIP0_RESOLUTION, level) as usize;
        let at = |x: usize, y: usize, z: usize| fine[x + nf * (y + nf * z)];
        let mut coarse = vec![0f32; nc * nc * nc];
        for z in 0..nc {
            for y in 0..nc {
                for x in 0..nc {
                    let (a, b, c) = (2 * x, 2 * y, 2 * z);
                    let s = at(a, b, c)
                        + at(a + 1, b, c)
                        + at(a, b + 1, c)
                        + at(a + 1, b + 1, c)
                        + at(a, b, c + 1)
                        + at(a + 1, b, c + 1)
                        + at(a, b + 1, c + 1)
                        + at(a + 1, b + 1, c + 1);
                    coarse[x + nc * (y + nc * z)] = s * 0.125;
                }
            }
        }
        levels.push(coarse);
    }
    levels
}
