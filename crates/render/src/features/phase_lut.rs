//! The phase LUT of algorithm.md section 2 (`shaders/features/phase_lut.wgsl`): 512^2 texels of the
//! pi-scaled HG phase averaged over a stencil point's footprint, by deterministic quadrature.
//! Parameters, quadrature nodes, host pass and CPU twin.

use crate::gpu::bind::{Bindings, bind_group};
use crate::gpu::kernel::{Dispatch, Kernel};
use crate::gpu::recorder::Recorder;
use crate::twin::{acos_accurate, asin_accurate, atan2_accurate, hg_pi, lerp, sin_accurate};
use crate::{GpuContext, RenderError, sizes, wgsl};
use bytemuck::{Pod, Zeroable};

/// The pass's name (for its time).
pub const PASS: &str = "phase LUT";

bind_group! {
    /// The pass's bindings (`features/phase_lut.wgsl`).
    pub struct PhaseLutBindings in "features/phase_lut" as Pass {
        /// The LUT written.
        lut: StorageTexture2dR32,
        /// [`PhaseLutParams`].
        params: Uniform,
        /// The quadrature nodes ([`phase_lut_nodes`]).
        nodes: Storage,
    }
}

/// Uniforms of `phase_lut.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct PhaseLutParams {
    /// Henyey-Greenstein asymmetry.
    pub g: f32,
    /// Texels per side.
    pub resolution: u32,
    /// Gauss-Legendre nodes of the outer integral.
    pub angle_nodes: u32,
    /// Gauss-Legendre nodes of the inner integral.
    pub beta_nodes: u32,
    /// Largest half-angle, radians.
    pub max_half_angle: f32,
    /// Padding.
    pub _pad: [f32; 3],
}

impl PhaseLutParams {
    /// The LUT of algorithm.md section 2 for asymmetry `g`.
    pub fn new(g: f32) -> PhaseLutParams {
        PhaseLutParams {
            g,
            resolution: sizes::PHASE_LUT_RESOLUTION,
            angle_nodes: sizes::PHASE_LUT_ANGLE_NODES,
            beta_nodes: sizes::PHASE_LUT_BETA_NODES,
            max_half_angle: sizes::PHASE_LUT_MAX_HALF_ANGLE,
            _pad: [0.0; 3],
        }
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1): the f64 rule of
/// [`super::phase_series::gauss_legendre_f64`] rounded to f32.
pub fn gauss_legendre(n: u32) -> Vec<[f32; 2]> {
    super::phase_series::gauss_legendre_f64(n as usize)
        .into_iter()
        .map(|[x, w]| [x as f32, w as f32])
        .collect()
}

/// The phase LUT's node table: polar-angle nodes then azimuth nodes.
pub fn phase_lut_nodes() -> Vec<[f32; 2]> {
    let mut v = gauss_legendre(sizes::PHASE_LUT_ANGLE_NODES);
    v.extend(gauss_legendre(sizes::PHASE_LUT_BETA_NODES));
    v
}

crate::gpu_struct!(
    PhaseLutParams,
    "features/phase_lut",
    "PhaseLutParams",
    [g, resolution, angle_nodes, beta_nodes, max_half_angle]
);

/// The pass's kernel and its node table.
pub struct PhaseLut {
    kernel: Kernel,
    nodes: wgpu::Buffer,
}

impl PhaseLut {
    /// Compiles the kernel and uploads the nodes.
    pub fn new(ctx: &GpuContext) -> Result<PhaseLut, RenderError> {
        Ok(PhaseLut {
            kernel: ctx.kernel(
                &wgsl::compose("features/phase_lut")?,
                "main",
                &[PhaseLutBindings::layout()],
            )?,
            nodes: ctx.storage(
                "phase LUT quadrature nodes",
                bytemuck::cast_slice(&phase_lut_nodes()),
            ),
        })
    }

    /// Records the LUT of asymmetry `g` into `out` (r32float, 512^2).
    pub fn record(&self, ctx: &GpuContext, rec: &mut Recorder, g: f32, out: &wgpu::Texture) {
        let params = ctx.uniform("phase LUT params", &PhaseLutParams::new(g));
        let view = out.create_view(&Default::default());
        let group = ctx.group(PhaseLutBindings {
            lut: &view,
            params: &params,
            nodes: &self.nodes,
        });
        let n = sizes::PHASE_LUT_RESOLUTION;
        rec.dispatch(PASS, &self.kernel, &[&group], Dispatch::Covering([n, n, 1]));
    }
}

/// The LUT read at cosine `c` and half-angle `a` from its texels (`texel(i, j)`: cosine index,
/// half-angle index): bilinear, clamped; `lut()` of `shaders/mrpnn/descriptor_exact.wgsl`.
pub fn lookup(texel: impl Fn(usize, usize) -> f32, c: f32, a: f32) -> f32 {
    let n = sizes::PHASE_LUT_RESOLUTION as usize;
    let q = [
        (c * 0.5 + 0.5) * n as f32 - 0.5,
        a / sizes::PHASE_LUT_MAX_HALF_ANGLE * n as f32 - 0.5,
    ];
    let fl = q.map(f32::floor);
    let w = [q[0] - fl[0], q[1] - fl[1]];
    let hi = n as i32 - 1;
    let i0 = fl.map(|v| (v as i32).clamp(0, hi) as usize);
    let i1 = fl.map(|v| (v as i32 + 1).clamp(0, hi) as usize);
    let x0 = lerp(texel(i0[0], i0[1]), texel(i1[0], i0[1]), w[0]);
    let x1 = lerp(texel(i0[0], i1[1]), texel(i1[0], i1[1]), w[0]);
    lerp(x0, x1, w[1])
}

// ---- CPU twin ----

fn hg_pi_angle(phi: f32, g: f32) -> f32 {
    let sh = sin_accurate(0.5 * phi);
    let d = ((1.0 - g) * (1.0 - g) + 4.0 * g * sh * sh).max(1e-12);
    (1.0 - g * g) / (4.0 * d * d.sqrt())
}

fn ball_depth(h: f32, radius: f32) -> f32 {
    let sin_psi = 2.0 * (h * (1.0 - h)).max(0.0).sqrt();
    let cos_psi = 1.0 - 2.0 * h;
    let disc = (radius - sin_psi) * (radius + sin_psi);
    if disc <= 0.0 {
        return 0.0;
    }
    let sq = disc.sqrt();
    let s1 = cos_psi + sq;
    if s1 <= 0.0 {
        return 0.0;
    }
    let s0 = cos_psi - sq;
    if s0 > 0.0 {
        return 2.0 * sq * (s1 * s1 + s1 * s0 + s0 * s0) / 3.0;
    }
    s1 * s1 * s1 / 3.0
}

fn ring_integral(
    p: &PhaseLutParams,
    nodes: &[[f32; 2]],
    phi: f32,
    theta: f32,
    sin_theta: f32,
    radius: f32,
    hav_psi_max: f32,
) -> f32 {
    let sd = sin_accurate(0.5 * (phi - theta));
    let hav_d = sd * sd;
    let ss = sin_accurate(phi) * sin_theta;
    let mut beta_max = std::f32::consts::PI;
    if radius < 1.0 {
        if hav_d >= hav_psi_max {
            return 0.0;
        }
        if ss > 0.0 {
            let eta = (hav_psi_max - hav_d) / ss;
            if eta < 1.0 {
                beta_max = 2.0 * asin_accurate(eta.sqrt());
            }
        }
    }
    let mut sum = 0.0f32;
    for n in &nodes[p.angle_nodes as usize..(p.angle_nodes + p.beta_nodes) as usize] {
        let beta = beta_max * (1.0 - n[0] * n[0]);
        let sb = sin_accurate(0.5 * beta);
        sum += n[1] * (2.0 * beta_max * n[0]) * ball_depth(hav_d + ss * sb * sb, radius);
    }
    2.0 * sum
}

/// Phase LUT texel (i, j) (cosine index, half-angle index); `phase_lut.wgsl`.
pub fn phase_lut_texel(p: &PhaseLutParams, nodes: &[[f32; 2]], i: u32, j: u32) -> f32 {
    let pi = std::f32::consts::PI;
    let res = p.resolution as f32;
    let mut g = p.g;
    let mut c = (i as f32 + 0.5) / res * 2.0 - 1.0;
    if g < 0.0 {
        g = -g;
        c = -c;
    }
    let a = (j as f32 + 0.5) / res * p.max_half_angle;
    let radius = a.tan();
    let theta = acos_accurate(c);
    let sin_theta = (1.0 - c * c).max(0.0).sqrt();
    let (mut psi_max, mut hav_psi_max) = (pi, 1.0f32);
    if radius < 1.0 {
        psi_max = asin_accurate(radius);
        hav_psi_max = radius * radius / (2.0 * (1.0 + (1.0 - radius * radius).sqrt()));
    }
    let phi_lo = (theta - psi_max).max(0.0);
    let phi_hi = (theta + psi_max).min(pi);
    let w = (1.0 - g) / g.max(1e-6).sqrt();
    let peaked = g >= 0.01 && phi_lo < 2.0 * w;
    let (mut s_lo, mut s_hi) = (phi_lo, phi_hi);
    if peaked {
        s_lo = atan2_accurate(phi_lo, w);
        s_hi = atan2_accurate(phi_hi, w);
    }
    let (mut den, mut num) = (0.0f32, 0.0f32);
    for n in &nodes[..p.angle_nodes as usize] {
        let s = s_lo + (s_hi - s_lo) * n[0];
        let (mut phi, mut jac) = (s, 1.0f32);
        if peaked {
            let t = s.tan();
            phi = w * t;
            jac = w * (1.0 + t * t);
        }
        let h = n[1]
            * jac
            * sin_accurate(phi)
            * ring_integral(p, nodes, phi, theta, sin_theta, radius, hav_psi_max);
        den += h;
        num += hg_pi_angle(phi, g) * h;
    }
    if den <= 0.0 {
        return hg_pi(c, g);
    }
    num / den
}

#[cfg(test)]
mod tests {
    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let nodes = super::gauss_legendre(8);
        let sum: f64 = nodes.iter().map(|n| n[1] as f64).sum();
        assert!((sum - 1.0).abs() < 1e-6);
        // Degree 15 is exact for 8 nodes: int_0^1 x^15 = 1/16.
        let i: f64 = nodes
            .iter()
            .map(|n| n[1] as f64 * (n[0] as f64).powi(15))
            .sum();
        assert!((i - 1.0 / 16.0).abs() < 1e-6, "{i}");
    }
}
