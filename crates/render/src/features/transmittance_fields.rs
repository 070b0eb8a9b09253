//! The transmittance fields of algorithm.md section 2 (`shaders/features/transmittance_fields.wgsl`):
//! level t (128 >> t per side) holds the transmittance toward the light from each voxel centre
//! through density mip t + 1 at extinction `density_scale / 1.73^(t+1)`. The pass integrates
//! the optical depth along the columns of a light-aligned grid and resamples it to the voxels
//! ([`optical_depth_level`] is its CPU twin), keeping it in a texture of its own, and then
//! exponentiates it (`shaders/features/transmittance_extinction.wgsl`; [`transmittance_level`]
//! is the twin of both), so that a density scale change redoes only the exponentiation;
//! [`march_voxel`] is the 128-step march the shipped weights were trained with, the definition
//! the propagation is tested against (`transmittance_propagation_is_within_tolerance_of_the_march`).

use super::lookups::FeatureLookups;
use crate::features::density_mips::level_view;
use crate::gpu::bind::{Bindings, bind_group};
use crate::gpu::kernel::{Dispatch, Kernel};
use crate::gpu::recorder::Recorder;
use crate::twin::{cube_exit_distance, trilinear, trilinear_zero};
use crate::{GpuContext, RenderError, sizes, wgsl};
use bytemuck::{Pod, Zeroable};

/// The pass's name (for its time).
pub const PASS: &str = "transmittance fields";

/// The name of the part a density scale change alone redoes (for its time).
pub const EXTINCTION_PASS: &str = "transmittance extinction";

bind_group! {
    /// Both entry points' bindings (`features/transmittance_fields.wgsl`).
    pub struct FieldBindings in "features/transmittance_fields" as Pass {
        /// The density mips.
        mips: Texture3d,
        /// The level's optical depths written.
        depth_level: StorageTexture3dR32,
        /// [`FieldParams`].
        params: Uniform,
        /// The light-aligned grid's optical depths.
        depth: StorageReadWrite,
        /// Zero outside (the filtered reads, [`super::lookups`]).
        zero_border: Sampler,
    }
}

bind_group! {
    /// `features/transmittance_extinction.wgsl`'s bindings.
    pub struct ExtinctionBindings in "features/transmittance_extinction" as Pass {
        /// The level's optical depths.
        depth_level: Texture3d,
        /// The level's fields written.
        out_level: StorageTexture3dR32,
        /// [`ExtinctionParams`].
        params: Uniform,
    }
}

/// Uniforms of `transmittance_extinction.wgsl` for one level of one light slot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ExtinctionParams {
    /// `density_scale / 1.73^(level + 1)`.
    pub extinction: f32,
    /// First z texel of the light's fields in the level.
    pub z_offset: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

crate::gpu_struct!(
    ExtinctionParams,
    "features/transmittance_extinction",
    "ExtinctionParams",
    [extinction, z_offset]
);

impl ExtinctionParams {
    /// Parameters of level `level` of light slot `slot` at a density scale.
    pub fn new(density_scale: f32, level: u32, slot: u32) -> ExtinctionParams {
        let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
        ExtinctionParams {
            extinction: extinction(density_scale, level),
            z_offset: slot * res,
            _pad: [0; 2],
        }
    }
}

/// The extinction of level `level`'s fields, `density_scale / 1.73^(level + 1)`.
pub fn extinction(density_scale: f32, level: u32) -> f32 {
    (density_scale as f64 / sizes::BETA_BASE.powi(level as i32 + 1)) as f32
}

/// Uniforms of `transmittance_fields.wgsl` for one level.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FieldParams {
    /// Unit vector toward the light.
    pub light: [f32; 3],
    /// Level being written.
    pub level: u32,
    /// First axis of the light frame.
    pub e1: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Second axis of the light frame.
    pub e2: [f32; 3],
    /// Points per axis of the light-aligned grid.
    pub points: u32,
    /// First z texel of the light's fields in the output texture.
    pub z_offset: u32,
    /// Grid points per unit length of the light-aligned grid.
    pub grid_resolution: f32,
    /// Padding.
    pub _pad: [u32; 2],
}

crate::gpu_struct!(
    FieldParams,
    "features/transmittance_fields",
    "FieldParams",
    [light, level, e1, e2, points, z_offset, grid_resolution]
);

impl FieldParams {
    /// Parameters of level `level` of light slot `slot` for a unit `light`.
    pub fn new(light: [f32; 3], level: u32, slot: u32) -> FieldParams {
        let [e1, e2] = light_frame(light);
        let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
        let grid = grid_resolution(level);
        FieldParams {
            light,
            level,
            e1,
            _pad0: 0,
            e2,
            points: grid_points(res, grid),
            z_offset: slot * res,
            grid_resolution: grid as f32,
            _pad: [0; 2],
        }
    }
}

/// The light-aligned grid is at least this fine (points per unit length): on the coarse
/// levels one column per voxel would average D over a whole voxel's width across the light.
pub const MIN_GRID_RESOLUTION: u32 = 64;

/// Points per unit length of level `level`'s light-aligned grid: 128 (level 0's resolution) on
/// levels 0..=3, whose error against the march at 64 reached 0.14 (level 1, an oblique light;
/// 0.05 at 128), and [`MIN_GRID_RESOLUTION`] below, where the fields are smooth at that scale.
/// A level's cost grows as the cube of its grid resolution, not of its own.
pub fn grid_resolution(level: u32) -> u32 {
    let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
    if level <= 3 {
        sizes::TRANSMITTANCE_RESOLUTION
    } else {
        res.max(MIN_GRID_RESOLUTION)
    }
}

/// Points per axis of the light-aligned grid of a level of side `res` at `grid` points per
/// unit length (a multiple of `res`): it spans the cube's diagonal (sqrt 3) with a point of
/// margin at each end, and its parity puts points on the voxel centres' lines, so that an
/// axis-aligned light reads D without interpolating across the light.
pub fn grid_points(res: u32, grid: u32) -> u32 {
    let n = (3f64.sqrt() * grid as f64).ceil() as u32 + 3;
    let s = grid / res;
    if (n + s * (res - 1) + 1).is_multiple_of(2) {
        n
    } else {
        n + 1
    }
}

/// Two unit vectors that make a right-handed orthonormal frame (e1, e2, light) with `light`.
pub fn light_frame(light: [f32; 3]) -> [[f32; 3]; 2] {
    let l = glam::Vec3::from(light);
    let helper = if l.z.abs() < 0.9 {
        glam::Vec3::Z
    } else {
        glam::Vec3::X
    };
    let e1 = helper.cross(l).normalize();
    let e2 = l.cross(e1);
    [e1.into(), e2.into()]
}

/// The pass's kernels and their scratch optical depths.
pub struct TransmittanceFields {
    columns: Kernel,
    resample: Kernel,
    extinguish: Kernel,
    depth: wgpu::Buffer,
    lookups: FeatureLookups,
}

impl TransmittanceFields {
    /// Compiles the kernels and allocates the light-aligned grid (level 0's, reused by every
    /// level: 4 bytes per point, 226^3 points, 46 MB).
    pub fn new(ctx: &GpuContext) -> Result<TransmittanceFields, RenderError> {
        let n = (0..sizes::TRANSMITTANCE_LEVELS)
            .map(|l| {
                grid_points(
                    sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, l),
                    grid_resolution(l),
                )
            })
            .max()
            .expect("levels") as u64;
        let lookups = FeatureLookups::new(ctx, true)?;
        let module = wgsl::compose_with("features/transmittance_fields", &[lookups.alias])?;
        let kernel = |entry| ctx.kernel(&module, entry, &[FieldBindings::layout()]);
        let extinction = wgsl::compose("features/transmittance_extinction")?;
        Ok(TransmittanceFields {
            columns: kernel("columns")?,
            resample: kernel("resample")?,
            extinguish: ctx.kernel(&extinction, "extinguish", &[ExtinctionBindings::layout()])?,
            lookups,
            depth: ctx.checked("allocating the light-aligned optical depth grid", || {
                ctx.storage_zeroed(
                    "transmittance optical depth",
                    size_of::<f32>() as u64 * n * n * n,
                )
            })?,
        })
    }

    /// Records every level of light slot `slot` of `depth` (the optical depths; r32float,
    /// 128 x 128 x 128 * slots, 8 levels; slot s of level t is its z range [s R, (s + 1) R))
    /// from `mips` for the unit `light` direction, then [`Self::record_extinction`].
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        ctx: &GpuContext,
        rec: &mut Recorder,
        mips: &wgpu::Texture,
        light: [f32; 3],
        density_scale: f32,
        (depth, out): (&wgpu::Texture, &wgpu::Texture),
        slot: u32,
    ) {
        let mips_view = mips.create_view(&Default::default());
        for level in 0..sizes::TRANSMITTANCE_LEVELS {
            let p = FieldParams::new(light, level, slot);
            let params = ctx.uniform("transmittance params", &p);
            let target = level_view(depth, level);
            let group = ctx.group(FieldBindings {
                mips: &mips_view,
                depth_level: &target,
                params: &params,
                depth: &self.depth,
                zero_border: &self.lookups.sampler,
            });
            let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
            let columns = Dispatch::Covering([p.points, p.points, 1]);
            rec.dispatch(PASS, &self.columns, &[&group], columns);
            rec.dispatch(
                PASS,
                &self.resample,
                &[&group],
                Dispatch::Covering([res; 3]),
            );
        }
        self.record_extinction(ctx, rec, density_scale, (depth, out), slot);
    }

    /// Records every level of light slot `slot` of `out`, the fields, from the slot's optical
    /// depths in `depth` (as [`Self::record`] wrote them) at the density scale.
    pub fn record_extinction(
        &self,
        ctx: &GpuContext,
        rec: &mut Recorder,
        density_scale: f32,
        (depth, out): (&wgpu::Texture, &wgpu::Texture),
        slot: u32,
    ) {
        for level in 0..sizes::TRANSMITTANCE_LEVELS {
            let p = ExtinctionParams::new(density_scale, level, slot);
            let params = ctx.uniform("transmittance extinction params", &p);
            let (source, target) = (level_view(depth, level), level_view(out, level));
            let group = ctx.group(ExtinctionBindings {
                depth_level: &source,
                out_level: &target,
                params: &params,
            });
            let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
            rec.dispatch(
                EXTINCTION_PASS,
                &self.extinguish,
                &[&group],
                Dispatch::Covering([res; 3]),
            );
        }
    }
}

// ---- CPU twins ----

/// Transmittance level `level` (x fastest) for the unit `light` from the mips (index =
/// level), as `transmittance_fields.wgsl` and `transmittance_extinction.wgsl` compute it.
pub fn transmittance_level(
    mips: &[Vec<f32>],
    light: [f32; 3],
    density_scale: f32,
    level: u32,
) -> Vec<f32> {
    let k = extinction(density_scale, level);
    optical_depth_level(mips, light, level)
        .into_iter()
        .map(|d| (-k * d).exp())
        .collect()
}

/// Optical depth level `level` (x fastest) for the unit `light` from the mips (index =
/// level), as `transmittance_fields.wgsl` computes it.
pub fn optical_depth_level(mips: &[Vec<f32>], light: [f32; 3], level: u32) -> Vec<f32> {
    let p = FieldParams::new(light, level, 0);
    let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level) as usize;
    let rf = res as f32;
    let mip = &mips[level as usize + 1];
    let n = p.points as i32;
    let half = 0.5 * (p.points - 1) as f32;
    let (l, e1, e2) = (p.light, p.e1, p.e2);
    let g = p.grid_resolution;
    let point = |q: [f32; 3]| {
        let c = q.map(|v| v - half);
        [0, 1, 2].map(|a| (c[0] * e1[a] + c[1] * e2[a] + c[2] * l[a]) / g)
    };
    let ls = l.map(|v| if v.abs() < 1e-30 { 1e-30 } else { v });
    let plane = (n * n) as usize;
    let mut depth = vec![0f32; plane * n as usize];
    // One 8 x 8 workgroup of columns at a time, for its shared span of steps.
    for gj in (0..n).step_by(8) {
        for gi in (0..n).step_by(8) {
            let (mut first, mut last) = (n, -1);
            let lanes: Vec<(i32, i32)> = (gj..(gj + 8).min(n))
                .flat_map(|j| (gi..(gi + 8).min(n)).map(move |i| (i, j)))
                .collect();
            for &(i, j) in &lanes {
                let o = point([i as f32, j as f32, 0.0]);
                let a = [0, 1, 2].map(|k| (-0.5 - o[k]) / ls[k] * g);
                let b = [0, 1, 2].map(|k| (0.5 - o[k]) / ls[k] * g);
                let t_in = (0..3).map(|k| a[k].min(b[k])).fold(f32::MIN, f32::max);
                let t_out = (0..3).map(|k| a[k].max(b[k])).fold(f32::MAX, f32::min);
                if t_in < t_out {
                    first = first.min((t_in.floor() as i32).max(0));
                    last = last.max((t_out.ceil() as i32).min(n - 1));
                }
            }
            for &(i, j) in &lanes {
                let column = (i + n * j) as usize;
                let mut d = 0f32;
                for k in (first..=last).rev() {
                    let mut sum = 0f32;
                    for s in 0..2 {
                        let q = point([i as f32, j as f32, k as f32 + 0.25 + 0.5 * s as f32]);
                        if q.iter().all(|v| v.abs() <= 0.5) {
                            sum += trilinear_zero(mip, res, q.map(|v| (v + 0.5) * rf));
                        }
                    }
                    if k < n - 1 {
                        d += 0.5 * sum / g;
                    }
                    depth[column + plane * k as usize] = d;
                }
                for k in 0..first.min(last + 1).max(0) {
                    depth[column + plane * k as usize] = d;
                }
            }
        }
    }
    let at = |x: i32, y: i32, z: i32| {
        let c = [x, y, z].map(|v| v.clamp(0, n - 1) as usize);
        depth[c[0] + n as usize * (c[1] + n as usize * c[2])]
    };
    let mut out = Vec::with_capacity(res * res * res);
    for z in 0..res {
        for y in 0..res {
            for x in 0..res {
                let v = [x, y, z].map(|k| (k as f32 + 0.5) / rf - 0.5);
                let dot = |e: [f32; 3]| v[0] * e[0] + v[1] * e[1] + v[2] * e[2];
                let q = [dot(e1), dot(e2), dot(l)].map(|u| u * g + half);
                out.push(trilinear(q.map(|u| u + 0.5), at));
            }
        }
    }
    out
}

/// Transmittance of voxel `id` of level `level` by the 128-step march of algorithm.md section
/// 2 (right-endpoint sum over the whole ray to the cube exit), the fields' definition.
pub fn march_voxel(
    mips: &[Vec<f32>],
    light: [f32; 3],
    density_scale: f32,
    level: u32,
    id: [u32; 3],
) -> f32 {
    let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level) as f32;
    let x = id.map(|v| (v as f32 + 0.5) / res - 0.5);
    let l = light;
    let steps = sizes::TRANSMITTANCE_STEPS;
    let delta = cube_exit_distance(x, l) / steps as f32;
    let mip = level as usize + 1;
    let mip_res = sizes::level_resolution(sizes::MIP0_RESOLUTION, mip as u32) as usize;
    let mut sum = 0.0f32;
    for k in 1..=steps {
        let t = k as f32 * delta;
        let q = [0, 1, 2].map(|a| (x[a] + t * l[a] + 0.5) * mip_res as f32);
        sum += trilinear_zero(&mips[mip], mip_res, q);
    }
    (-extinction(density_scale, level) * delta * sum).exp()
}
