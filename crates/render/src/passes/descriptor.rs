//! The descriptor of algorithm.md section 4 (`shaders/descriptor.wgsl`): the stencil
//! (algorithm.md section 3) on the GPU, the feature textures' bind group every descriptor
//! gather reads ([`DESCRIPTOR_GROUP`]), the gather pass over a queue of queries ([`Gather`],
//! `shaders/descriptor_gather.wgsl`), the weights-free descriptor pass gen-data uses
//! ([`DescriptorPass`]), and the CPU twin ([`descriptor`]).

use super::queue::{PointQuery, Queue};
use crate::bind::{GroupLayout, Kernel, Slot};
use crate::twin::{
    acos_accurate, atan2_accurate, hg_pi, lerp, trilinear_clamp_cube, trilinear_zero,
};
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, sizes};
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::{Descriptor, POINTS, Stencil};

/// Group 1 of the MRPNN kernels (`descriptor.wgsl`): density mips, transmittance fields, phase
/// LUT, the stencil, the zero-border and clamp-to-edge samplers.
pub const DESCRIPTOR_GROUP: GroupLayout = GroupLayout {
    module: "descriptor",
    group: 1,
    slots: &[
        Slot::Texture3d,
        Slot::Texture3d,
        Slot::Texture2d,
        Slot::Uniform,
        Slot::Sampler,
        Slot::Sampler,
        Slot::Uniform,
    ],
};

/// How the gather reads the feature textures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Lookups {
    /// Texel loads interpolated in f32 (`descriptor_exact.wgsl`), as the CPU twin: the
    /// reference, and the default.
    #[default]
    Exact,
    /// One filtered sampler read per feature (`descriptor_filtered.wgsl`): fewer instructions
    /// where the texture unit interpolates, at the unit's weight precision (see
    /// docs/performance.md for its error against [`Lookups::Exact`]). Needs
    /// `ADDRESS_MODE_CLAMP_TO_BORDER` (the density reads zero outside the grid).
    Filtered,
}

impl Lookups {
    /// The import that provides the lookups.
    fn module(self) -> &'static str {
        match self {
            Lookups::Exact => "descriptor_exact",
            Lookups::Filtered => "descriptor_filtered",
        }
    }
}

option_names!(Lookups, "lookups", Exact => "exact", Filtered => "filtered");

/// Group 3 of `descriptor_gather.wgsl`: [`GatherParams`], the chunk, the queries, their
/// count, the chunk's records.
pub const GATHER_GROUP: GroupLayout = GroupLayout {
    module: "descriptor_gather",
    group: 3,
    slots: &[
        Slot::Uniform,
        Slot::Uniform,
        Slot::Storage,
        Slot::Storage,
        Slot::StorageTexture2dRgba32,
    ],
};

/// One stencil point as the shader reads it, with what the gather would otherwise recompute for
/// every query: the point's footprint half-angle, its direction and its textures' sizes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct StencilPoint {
    /// Offset from the collision in the view frame, `radius * point` (low-frequency layers),
    /// or `(radius, 0, 0)` along the light; unit-cube lengths.
    pub offset: [f32; 3],
    /// Angular half-size of the point's footprint, `atan(0.5 * 2^mip / 256 / radius)`, radians.
    pub half_angle: f32,
    /// Unit direction of the offset in the view frame (`(1, 0, 0)` along the light and for
    /// the centre point).
    pub direction: [f32; 3],
    /// 1 for the layers along the light.
    pub along_light: u32,
    /// Density mip level.
    pub mip: u32,
    /// Texels per side of that mip level.
    pub mip_texels: u32,
    /// Transmittance level read there, `max(mip - 1, 0)`.
    pub transmittance_level: u32,
    /// Texels per side of that transmittance level.
    pub transmittance_texels: u32,
}

crate::gpu_struct!(
    StencilPoint,
    "descriptor",
    "StencilPoint",
    [
        offset,
        half_angle,
        direction,
        along_light,
        mip,
        mip_texels,
        transmittance_level,
        transmittance_texels
    ]
);

/// The stencil's points in order, as the shader reads them.
pub fn stencil_points(stencil: &Stencil) -> Vec<StencilPoint> {
    let mut points = Vec::with_capacity(POINTS);
    let mut point = |offset: [f32; 3], radius: f32, mip: u32, along_light: bool| {
        let norm = dot3(offset, offset).sqrt();
        let direction = if along_light || norm == 0.0 {
            [1.0, 0.0, 0.0]
        } else {
            offset.map(|c| c / norm)
        };
        let transmittance_level = mip.saturating_sub(1);
        points.push(StencilPoint {
            offset,
            half_angle: half_angle(mip, radius),
            direction,
            along_light: along_light as u32,
            mip,
            mip_texels: sizes::level_resolution(sizes::MIP0_RESOLUTION, mip),
            transmittance_level,
            transmittance_texels: sizes::level_resolution(
                sizes::TRANSMITTANCE_RESOLUTION,
                transmittance_level,
            ),
        });
    };
    for layer in &stencil.layers {
        for p in &layer.points {
            point(p.map(|c| layer.radius * c), layer.radius, layer.mip, false);
        }
        for d in &layer.distances {
            point([*d, 0.0, 0.0], *d, layer.mip, true);
        }
    }
    points
}

/// Angular half-size of a stencil point of mip level `mip` at distance `radius`, radians
/// (algorithm.md section 4).
fn half_angle(mip: u32, radius: f32) -> f32 {
    atan2_accurate(0.5 * (mip as f32).exp2() / 256.0, radius)
}

/// Uniforms of `descriptor_gather.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GatherParams {
    /// Unit vector toward the light (used as given).
    pub light: [f32; 3],
    /// HG asymmetry.
    pub g: f32,
    /// Single-scattering albedo (its first channel goes into the records).
    pub albedo: [f32; 3],
    /// Extinction per unit density.
    pub density_scale: f32,
}

crate::gpu_struct!(
    GatherParams,
    "descriptor_gather",
    "GatherParams",
    [light, g, albedo, density_scale]
);

impl GatherParams {
    /// The parameters of `inputs` (checked; the light is used as given) and an albedo.
    pub fn new(inputs: &FeatureInputs, albedo: [f32; 3]) -> Result<GatherParams, RenderError> {
        inputs.validate()?;
        Ok(GatherParams {
            light: inputs.light,
            g: inputs.g,
            albedo,
            density_scale: inputs.density_scale,
        })
    }
}

/// The descriptor in a record (its first FEATURES floats), with g and gamma for the query's view
/// direction.
pub fn record_descriptor(record: &[f32], inputs: &FeatureInputs, omega: [f32; 3]) -> Descriptor {
    let l = inputs.light;
    let cos = omega[0] * l[0] + omega[1] * l[1] + omega[2] * l[2];
    Descriptor {
        density: record[..POINTS].to_vec(),
        transmittance: record[POINTS..2 * POINTS].to_vec(),
        phase: record[2 * POINTS..3 * POINTS].to_vec(),
        g: inputs.g,
        gamma: cos.clamp(-1.0, 1.0).acos(),
    }
}

/// The gather pass (`descriptor_gather.wgsl`): descriptor records for a queue's chunks.
pub struct Gather {
    kernel: Kernel,
}

impl Gather {
    /// Compiles the kernel with exact lookups.
    pub fn new(ctx: &GpuContext) -> Result<Gather, RenderError> {
        Self::with_lookups(ctx, Lookups::Exact)
    }

    /// Compiles the kernel with `lookups`; [`Lookups::Filtered`] fails with
    /// [`RenderError::Unsupported`] on an adapter without clamp-to-border addressing.
    pub fn with_lookups(ctx: &GpuContext, lookups: Lookups) -> Result<Gather, RenderError> {
        let border = wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER;
        if lookups == Lookups::Filtered && !ctx.device.features().contains(border) {
            return Err(RenderError::Unsupported {
                adapter: ctx.adapter_info.name.clone(),
                problem: format!(
                    "filtered lookups need {border:?} (the density reads zero outside the grid); \
                     use the exact lookups"
                ),
            });
        }
        Ok(Gather {
            kernel: ctx.kernel_with(
                "descriptor_gather",
                "main",
                &[None, Some(&DESCRIPTOR_GROUP), None, Some(&GATHER_GROUP)],
                &[("descriptor_exact", lookups.module())],
            )?,
        })
    }

    /// The kernel (for indirect dispatches).
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// One bind group per chunk of `queue`, with `params`.
    pub fn groups(
        &self,
        ctx: &GpuContext,
        queue: &Queue,
        params: &GatherParams,
    ) -> Vec<wgpu::BindGroup> {
        let params = ctx.uniform("gather params", params);
        queue
            .chunks
            .iter()
            .map(|chunk| {
                ctx.bind_group(
                    &GATHER_GROUP,
                    &[
                        params.as_entire_binding(),
                        chunk.as_entire_binding(),
                        queue.queries.as_entire_binding(),
                        queue.counters.as_entire_binding(),
                        wgpu::BindingResource::TextureView(&queue.records_view),
                    ],
                )
            })
            .collect()
    }
}

/// The weights-free descriptor pass: descriptors at given points, e.g. for training data.
pub struct DescriptorPass {
    gather: Gather,
}

impl DescriptorPass {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<DescriptorPass, RenderError> {
        Ok(DescriptorPass {
            gather: Gather::new(ctx)?,
        })
    }

    /// The descriptor at each query; `scene`'s features must be up to date for `inputs`
    /// ([`GpuScene::update`]).
    pub fn gather(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        inputs: &FeatureInputs,
        queries: &[PointQuery],
    ) -> Result<Vec<Descriptor>, RenderError> {
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        let params = GatherParams::new(inputs, [1.0; 3])?;
        let queue = Queue::new(ctx, queries.len() as u32)?;
        queue.upload(ctx, queries);
        let groups = self.gather.groups(ctx, &queue, &params);
        let mut out = Vec::with_capacity(queries.len());
        for (c, group) in groups.iter().enumerate() {
            let n = queue.chunk_len(c, queries.len() as u32);
            let mut encoder = ctx.encoder();
            self.gather.kernel.encode(
                &mut encoder,
                &[None, Some(scene.descriptor_group()?), None, Some(group)],
                [n, 1, 1],
            );
            ctx.submit("the descriptor pass", encoder)?;
            let records = queue.read_records(ctx, n)?;
            let first = c * queue.chunk_size as usize;
            out.extend(
                records
                    .chunks_exact(super::RECORD_STRIDE)
                    .zip(&queries[first..])
                    .map(|(r, q)| record_descriptor(r, inputs, q.omega)),
            );
        }
        Ok(out)
    }
}

// ---- CPU twin ----

/// CPU copies of the precomputed features (read back from the GPU), for the descriptor twin.
#[derive(Clone, Debug)]
pub struct FeatureData {
    /// Density mip levels, level k of side 256 >> k.
    pub mips: Vec<Vec<f32>>,
    /// Transmittance levels, level t of side 128 >> t.
    pub transmittance: Vec<Vec<f32>>,
    /// The phase LUT, index i + 512 j.
    pub phase_lut: Vec<f32>,
}

fn dot3(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cube_res(data: &[f32]) -> usize {
    (data.len() as f64).cbrt().round() as usize
}

fn transmittance_at(f: &FeatureData, v: [f32; 3], t: usize, l: [f32; 3]) -> f32 {
    let mut p = v;
    if v.iter().any(|c| c.abs() > 0.5) {
        let (mut t_in, mut t_out) = (f32::NEG_INFINITY, f32::INFINITY);
        for a in 0..3 {
            let inv = 1.0 / l[a];
            let (x, y) = ((-0.5 - v[a]) * inv, (0.5 - v[a]) * inv);
            t_in = t_in.max(x.min(y));
            t_out = t_out.min(x.max(y));
        }
        if t_out < t_in.max(0.0) {
            return 1.0;
        }
        let s = t_in.max(0.0);
        p = [v[0] + s * l[0], v[1] + s * l[1], v[2] + s * l[2]];
    }
    let data = &f.transmittance[t];
    let res = cube_res(data);
    trilinear_clamp_cube(data, res, p.map(|c| (c + 0.5) * res as f32))
}

fn lut(f: &FeatureData, c: f32, a: f32) -> f32 {
    let n = sizes::PHASE_LUT_RESOLUTION as usize;
    let q = [
        (c * 0.5 + 0.5) * n as f32 - 0.5,
        a / (std::f32::consts::PI / 3.0) * n as f32 - 0.5,
    ];
    let fl = q.map(f32::floor);
    let w = [q[0] - fl[0], q[1] - fl[1]];
    let hi = n as i32 - 1;
    let i0 = fl.map(|v| (v as i32).clamp(0, hi) as usize);
    let i1 = fl.map(|v| (v as i32 + 1).clamp(0, hi) as usize);
    let at = |x: usize, y: usize| f.phase_lut[x + n * y];
    let x0 = lerp(at(i0[0], i0[1]), at(i1[0], i0[1]), w[0]);
    let x1 = lerp(at(i0[0], i1[1]), at(i1[0], i1[1]), w[0]);
    lerp(x0, x1, w[1])
}

/// The descriptor at collision `u` for view direction `omega` and frame (omega, y, omega x y);
/// `descriptor.wgsl` `gather_descriptor` (`inputs.light` must be a unit vector).
pub fn descriptor(
    f: &FeatureData,
    stencil: &mrpnn_nn::Stencil,
    inputs: &FeatureInputs,
    u: [f32; 3],
    omega: [f32; 3],
    y_axis: [f32; 3],
) -> mrpnn_nn::Descriptor {
    let l = inputs.light;
    let z_axis = [
        omega[1] * y_axis[2] - omega[2] * y_axis[1],
        omega[2] * y_axis[0] - omega[0] * y_axis[2],
        omega[0] * y_axis[1] - omega[1] * y_axis[0],
    ];
    let cos_ol = dot3(omega, l);
    // The light in the view frame: l . dhat for a direction given in that frame.
    let l_frame = [cos_ol, dot3(y_axis, l), dot3(z_axis, l)];
    let (mut density, mut transmittance, mut phase) = (Vec::new(), Vec::new(), Vec::new());
    for (index, sp) in stencil_points(stencil).iter().enumerate() {
        let o = sp.offset;
        let v: [f32; 3] = if sp.along_light == 1 {
            [0, 1, 2].map(|a| u[a] + o[0] * l[a])
        } else {
            [0, 1, 2].map(|a| u[a] + (omega[a] * o[0] + y_axis[a] * o[1] + z_axis[a] * o[2]))
        };
        let data = &f.mips[sp.mip as usize];
        let res = sp.mip_texels as usize;
        let rho = trilinear_zero(data, res, v.map(|c| (c + 0.5) * res as f32));
        density.push((1.0 + inputs.density_scale * rho / 64.0).ln());
        transmittance.push(transmittance_at(f, v, sp.transmittance_level as usize, l));
        phase.push(if index == 0 {
            (1.0 + hg_pi(cos_ol, inputs.g)).ln()
        } else {
            // dhat = normalize(v - u), in the view frame `direction` (or l on the light ray).
            let (to_camera, to_light) = if sp.along_light == 1 {
                (cos_ol, 1.0)
            } else {
                (sp.direction[0], dot3(sp.direction, l_frame))
            };
            let a = sp.half_angle;
            (1.0 + lut(f, to_camera, a) * lut(f, to_light, a)).ln()
        });
    }
    mrpnn_nn::Descriptor {
        density,
        transmittance,
        phase,
        g: inputs.g,
        gamma: acos_accurate(cos_ol.clamp(-1.0, 1.0)),
    }
}
