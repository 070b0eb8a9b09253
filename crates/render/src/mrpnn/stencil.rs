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
        /// The phase LUT at each point's direction toward the camera ([`camera_phases`]).
        camera_phase: Uniform,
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

/// Per stencil point (four to a vec4, in order), the phase LUT at the point's direction toward
/// the camera and its half-angle: constant per point and g, so looked up once per LUT rather
/// than per query. 0 for the points along the light (theirs depends on the light) and the
/// centre. `texel(i, j)` reads the LUT ([`crate::features::phase_lut::lookup`]).
pub fn camera_phases(
    points: &[StencilPoint],
    texel: impl Fn(usize, usize) -> f32,
) -> Vec<[f32; 4]> {
    let mut out = vec![[0.0f32; 4]; points.len().div_ceil(4)];
    for (p, sp) in points.iter().enumerate().skip(1) {
        if sp.along_light == 0 {
            out[p / 4][p % 4] =
                crate::features::phase_lut::lookup(&texel, sp.direction[0], sp.half_angle);
        }
    }
    out
}

/// Angular half-size of a stencil point of mip level `mip` at distance `radius`, radians
/// (algorithm.md section 4).
fn half_angle(mip: u32, radius: f32) -> f32 {
    atan2_accurate(
        0.5 * (mip as f32).exp2() / sizes::MIP0_RESOLUTION as f32,
        radius,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{phase_lut, phase_series};

    /// Where the LUT comes from the GPU pass (|g| past the series' reach), the camera's values
    /// come from the pass's CPU twin at the texels they read: at a g both reach, the two
    /// sources must agree to the quadrature's own error (up to ~1e-3 near g 0.86, see
    /// `phase_series`), and every point off the light ray must be looked up.
    #[test]
    fn camera_phases_from_the_series_and_from_the_quadrature_agree() {
        let points = stencil_points(&mrpnn_nn::Stencil::mrpnn());
        let g = 0.857;
        let n = sizes::PHASE_LUT_RESOLUTION as usize;
        let series = phase_series::phase_lut(g).unwrap();
        let from_series = camera_phases(&points, |i, j| series[i + n * j]);
        let (params, nodes) = (
            phase_lut::PhaseLutParams::new(g),
            phase_lut::phase_lut_nodes(),
        );
        let from_quadrature = camera_phases(&points, |i, j| {
            phase_lut::phase_lut_texel(&params, &nodes, i as u32, j as u32)
        });
        let mut worst = 0.0f32;
        for (p, sp) in points.iter().enumerate() {
            let (a, b) = (from_series[p / 4][p % 4], from_quadrature[p / 4][p % 4]);
            if p == 0 || sp.along_light == 1 {
                assert_eq!(
                    (a, b),
                    (0.0, 0.0),
                    "point {p} is not the camera's to look up"
                );
            } else {
                assert!(a > 0.0, "point {p}: {a}");
                worst = worst.max((a - b).abs() / a);
            }
        }
        eprintln!("series against quadrature, worst relative difference {worst:e}");
        assert!(
            worst < 2e-3,
            "series and quadrature differ by {worst} (relative)"
        );
    }
}
