//! Plain-Rust twins of the deterministic GPU passes, written to mirror the WGSL operation by
//! operation in f32, so that tests can compare GPU output against them to a few ulps.

use crate::params::{PhaseLutParams, ResampleParams, TransmittanceParams};
use crate::spec;
use mrpnn_volume::DenseGrid;

/// pi times the normalized Henyey-Greenstein phase (spec section 1); `common.wgsl` `hg_pi`.
pub fn hg_pi(c: f32, g: f32) -> f32 {
    let d = (1.0f32 + g * g - 2.0 * g * c).max(1e-12);
    (1.0 - g * g) / (4.0 * d * d.sqrt())
}

fn lerp(a: f32, b: f32, w: f32) -> f32 {
    a + w * (b - a)
}

fn trilinear(q: [f32; 3], fetch: impl Fn(i32, i32, i32) -> f32) -> f32 {
    let f = q.map(|v| v - 0.5);
    let fl = f.map(f32::floor);
    let w = [f[0] - fl[0], f[1] - fl[1], f[2] - fl[2]];
    let i = fl.map(|v| v as i32);
    let c = |dx, dy, dz| fetch(i[0] + dx, i[1] + dy, i[2] + dz);
    let x00 = lerp(c(0, 0, 0), c(1, 0, 0), w[0]);
    let x10 = lerp(c(0, 1, 0), c(1, 1, 0), w[0]);
    let x01 = lerp(c(0, 0, 1), c(1, 0, 1), w[0]);
    let x11 = lerp(c(0, 1, 1), c(1, 1, 1), w[0]);
    lerp(lerp(x00, x10, w[1]), lerp(x01, x11, w[1]), w[2])
}

/// Trilinear sample of a cubic x-fastest level of side `res` at texel coordinates `q`, zero
/// outside; `common.wgsl` `trilinear_zero`.
pub fn trilinear_zero(data: &[f32], res: usize, q: [f32; 3]) -> f32 {
    let r = res as i32;
    trilinear(q, |x, y, z| {
        if x < 0 || y < 0 || z < 0 || x >= r || y >= r || z >= r {
            0.0
        } else {
            data[x as usize + res * (y as usize + res * z as usize)]
        }
    })
}

/// Trilinear sample of a grid at texel coordinates `q`, clamped to the edge;
/// `common.wgsl` `trilinear_clamp`.
pub fn trilinear_clamp(grid: &DenseGrid, q: [f32; 3]) -> f32 {
    let d = grid.dims().map(|v| v as i32);
    trilinear(q, |x, y, z| {
        grid.get(
            x.clamp(0, d[0] - 1) as usize,
            y.clamp(0, d[1] - 1) as usize,
            z.clamp(0, d[2] - 1) as usize,
        )
    })
}

/// Distance from `x` inside the unit cube to its exit along `d`; `common.wgsl`.
pub fn cube_exit_distance(x: [f32; 3], d: [f32; 3]) -> f32 {
    let mut s = 1e30f32;
    for a in 0..3 {
        if d[a] > 0.0 {
            s = s.min((0.5 - x[a]) / d[a]);
        } else if d[a] < 0.0 {
            s = s.min((-0.5 - x[a]) / d[a]);
        }
    }
    s.max(0.0)
}

fn input_density(grid: &DenseGrid, p: &ResampleParams, x: [f32; 3]) -> f32 {
    let rel = [
        x[0] - p.grid_min[0],
        x[1] - p.grid_min[1],
        x[2] - p.grid_min[2],
    ];
    if (0..3).any(|a| rel[a] < 0.0 || rel[a] > p.grid_size[a]) {
        return 0.0;
    }
    trilinear_clamp(
        grid,
        [
            rel[0] * p.grid_scale[0],
            rel[1] * p.grid_scale[1],
            rel[2] * p.grid_scale[2],
        ],
    )
}

/// Density mip level 0 voxel (i, j, k); `density_mips.wgsl` `resample_level0`.
pub fn mip0_voxel(grid: &DenseGrid, p: &ResampleParams, id: [u32; 3]) -> f32 {
    let s = p.supersample;
    let mut sum = 0.0f32;
    for c in 0..s {
        for b in 0..s {
            for a in 0..s {
                let fine = [id[0] * s + a, id[1] * s + b, id[2] * s + c].map(|v| v as f32 + 0.5);
                sum += input_density(grid, p, fine.map(|v| v / p.fine_res - 0.5));
            }
        }
    }
    sum / (s * s * s) as f32
}

/// The whole mip chain, level k of side `256 >> k`, x fastest; `density_mips.wgsl`.
pub fn density_mips(grid: &DenseGrid) -> Vec<Vec<f32>> {
    let p = ResampleParams::for_grid(grid);
    let n = spec::MIP0_RESOLUTION as usize;
    let mut level0 = vec![0f32; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                level0[i + n * (j + n * k)] = mip0_voxel(grid, &p, [i as u32, j as u32, k as u32]);
            }
        }
    }
    let mut levels = vec![level0];
    for level in 1..spec::MIP_LEVELS {
        let fine = levels.last().expect("level 0 exists");
        let nf = spec::level_resolution(spec::MIP0_RESOLUTION, level - 1) as usize;
        let nc = spec::level_resolution(spec::MIP0_RESOLUTION, level) as usize;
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

/// Transmittance of voxel `id` of level `p.level`; `transmittance_fields.wgsl`.
pub fn transmittance_voxel(mips: &[Vec<f32>], p: &TransmittanceParams, id: [u32; 3]) -> f32 {
    let res = spec::level_resolution(spec::TRANSMITTANCE_RESOLUTION, p.level) as f32;
    let x = id.map(|v| (v as f32 + 0.5) / res - 0.5);
    let l = p.light;
    let delta = cube_exit_distance(x, l) / p.steps as f32;
    let mip = p.level as usize + 1;
    let mip_res = spec::level_resolution(spec::MIP0_RESOLUTION, mip as u32) as usize;
    let mut sum = 0.0f32;
    for k in 1..=p.steps {
        let t = k as f32 * delta;
        let q = [0, 1, 2].map(|a| (x[a] + t * l[a] + 0.5) * mip_res as f32);
        sum += trilinear_zero(&mips[mip], mip_res, q);
    }
    (-p.extinction * delta * sum).exp()
}

/// `phase_lut.wgsl` `sin_accurate`: the same polynomial for small |x|.
fn sin_accurate(x: f32) -> f32 {
    if x.abs() < 0.5 {
        let x2 = x * x;
        return x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
    }
    x.sin()
}

/// `phase_lut.wgsl` `atan_small`.
fn atan_small(t: f32) -> f32 {
    let t2 = t * t;
    let mut p = -1.0f32 / 19.0;
    for k in [17.0f32, -15.0, 13.0, -11.0, 9.0, -7.0, 5.0, -3.0, 1.0] {
        p = 1.0 / k + t2 * p;
    }
    t * p
}

/// `phase_lut.wgsl` `atan2_accurate` (y >= 0).
pub(crate) fn atan2_accurate(y: f32, x: f32) -> f32 {
    let pi = std::f32::consts::PI;
    let ax = x.abs();
    if y <= 0.0 && ax <= 0.0 {
        return 0.0;
    }
    let swap = y > ax;
    let t = if swap { ax / y } else { y / ax };
    let mut r = if t > 0.414_213_56 {
        0.25 * pi + atan_small((t - 1.0) / (t + 1.0))
    } else {
        atan_small(t)
    };
    if swap {
        r = 0.5 * pi - r;
    }
    if x < 0.0 {
        r = pi - r;
    }
    r
}

pub(crate) fn acos_accurate(c: f32) -> f32 {
    atan2_accurate(((1.0 - c) * (1.0 + c)).max(0.0).sqrt(), c)
}

fn asin_accurate(x: f32) -> f32 {
    atan2_accurate(x, ((1.0 - x) * (1.0 + x)).max(0.0).sqrt())
}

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

/// The majorant grid: for each cell of `block^3` grid voxels, the largest density the
/// trilinear field takes in it (the maximum over the cell's voxels and their one-voxel
/// neighbourhood, since interpolation reaches half a voxel beyond the cell's centres).
/// Returns the cell counts per axis and the maxima, x fastest.
pub fn majorant_grid(grid: &DenseGrid, block: usize) -> ([u32; 3], Vec<f32>) {
    let dims = grid.dims();
    let cells = dims.map(|d| d.div_ceil(block));
    let mut out = vec![0f32; cells[0] * cells[1] * cells[2]];
    // Separable max filter: first a running max over [i - 1, i + 1] per axis, then per cell.
    let data = grid.data();
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
    let mut dilated = data.to_vec();
    for axis in 0..3 {
        let src = dilated.clone();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let p = [x, y, z];
                    let mut m = src[idx(x, y, z)];
                    for off in [-1i64, 1] {
                        let q = p[axis] as i64 + off;
                        if q >= 0 && (q as usize) < dims[axis] {
                            let mut r = p;
                            r[axis] = q as usize;
                            m = m.max(src[idx(r[0], r[1], r[2])]);
                        }
                    }
                    dilated[idx(x, y, z)] = m;
                }
            }
        }
    }
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let c = (x / block) + cells[0] * ((y / block) + cells[1] * (z / block));
                out[c] = out[c].max(dilated[idx(x, y, z)]);
            }
        }
    }
    (cells.map(|c| c as u32), out)
}

/// Trilinear sample of a cubic x-fastest level at texel coordinates `q`, clamped to the edge;
/// `common.wgsl` `trilinear_clamp` on the feature textures.
pub fn trilinear_clamp_cube(data: &[f32], res: usize, q: [f32; 3]) -> f32 {
    let hi = res as i32 - 1;
    trilinear(q, |x, y, z| {
        data[x.clamp(0, hi) as usize
            + res * (y.clamp(0, hi) as usize + res * z.clamp(0, hi) as usize)]
    })
}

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
    let n = spec::PHASE_LUT_RESOLUTION as usize;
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

/// The scene parameters the descriptor depends on.
#[derive(Clone, Copy, Debug)]
pub struct DescriptorInputs {
    /// Unit direction toward the light.
    pub light: [f32; 3],
    /// Extinction per unit density.
    pub density_scale: f32,
    /// HG asymmetry.
    pub g: f32,
}

/// The descriptor at collision `u` for view direction `omega` and frame (omega, y, omega x y);
/// `mrpnn.wgsl` `gather_descriptor`.
pub fn descriptor(
    f: &FeatureData,
    stencil: &mrpnn_nn::Stencil,
    inputs: &DescriptorInputs,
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
    let (mut density, mut transmittance, mut phase) = (Vec::new(), Vec::new(), Vec::new());
    let mut index = 0;
    for layer in &stencil.layers {
        let m = layer.mip as usize;
        let offsets: Vec<([f32; 3], f32, bool)> = if layer.points.is_empty() {
            layer
                .distances
                .iter()
                .map(|&d| ([0.0; 3], d, true))
                .collect()
        } else {
            layer
                .points
                .iter()
                .map(|&p| (p, layer.radius, false))
                .collect()
        };
        for (p, r, along_light) in offsets {
            let v: [f32; 3] = if along_light {
                [0, 1, 2].map(|a| u[a] + r * l[a])
            } else {
                [0, 1, 2]
                    .map(|a| u[a] + r * (omega[a] * p[0] + y_axis[a] * p[1] + z_axis[a] * p[2]))
            };
            let data = &f.mips[m];
            let res = cube_res(data);
            let rho = trilinear_zero(data, res, v.map(|c| (c + 0.5) * res as f32));
            density.push((1.0 + inputs.density_scale * rho / 64.0).ln());
            transmittance.push(transmittance_at(f, v, m.saturating_sub(1), l));
            phase.push(if index == 0 {
                (1.0 + hg_pi(cos_ol, inputs.g)).ln()
            } else {
                let dhat = if along_light {
                    l
                } else {
                    let d = [v[0] - u[0], v[1] - u[1], v[2] - u[2]];
                    let n = dot3(d, d).sqrt();
                    d.map(|c| c / n)
                };
                let a = atan2_accurate(0.5 * (m as f32).exp2() / 256.0, r);
                (1.0 + lut(f, dot3(omega, dhat), a) * lut(f, dot3(l, dhat), a)).ln()
            });
            index += 1;
        }
    }
    mrpnn_nn::Descriptor {
        density,
        transmittance,
        phase,
        g: inputs.g,
        gamma: acos_accurate(cos_ol.clamp(-1.0, 1.0)),
    }
}
