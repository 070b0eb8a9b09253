//! What the descriptor reads (`shaders/mrpnn/descriptor.wgsl`): the stencil of algorithm.md
//! section 3 on the GPU, with the per-point constants the gather would otherwise recompute, and
//! the features group ([`FeaturesBindings`]) every descriptor gather binds.

use crate::gpu::bind::bind_group;
use crate::sizes;
use crate::twin::atan2_accurate;
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::{POINTS, Stencil};

bind_group! {
    /// The precomputed features every descriptor gather reads (`mrpnn/descriptor.wgsl`).
    pub struct FeaturesBindings in "mrpnn/descriptor" as Features {
        /// The density mips (9 levels).
        mips: Texture3d,
        /// The transmittance fields (8 levels, one z range per light slot).
        transmittance: Texture3d,
        /// The phase LUT.
        phase_lut: Texture2d,
        /// The stencil's points, [`StencilPoint`] each.
        stencil: Uniform,
        /// Linear within a level, nearest level, zero outside (the filtered lookups).
        zero_border: Sampler,
        /// Linear within a level, nearest level, clamped to the edge.
        clamp_edge: Sampler,
    }
}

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
    "mrpnn/descriptor",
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
        let norm = (offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2]).sqrt();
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
    atan2_accurate(
        0.5 * (mip as f32).exp2() / sizes::MIP0_RESOLUTION as f32,
        radius,
    )
}
