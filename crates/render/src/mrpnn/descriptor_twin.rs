//! The CPU twin of the descriptor gather (`shaders/mrpnn/gather.wgsl` with
//! `descriptor_exact.wgsl`): the descriptor of algorithm.md section 4 from features read back
//! from the GPU, operation by operation as the shader computes it.

use super::stencil::stencil_points;
use crate::twin::{acos_accurate, hg_pi, trilinear_clamp_cube, trilinear_zero};
use crate::{FeatureInputs, sizes};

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
    crate::features::phase_lut::lookup(|i, j| f.phase_lut[i + n * j], c, a)
}

/// The descriptor at collision `u` for view direction `omega` and frame (omega, y, omega x y);
/// `gather.wgsl` `gather_descriptor` (`inputs.light` must be a unit vector).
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
        density.push((1.0 + inputs.density_scale * rho / mrpnn_nn::DENSITY_NORMALISER).ln());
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
