//! The uniform blocks of the passes, built in one place so the GPU pass and its CPU twin use
//! the same f32 values.

use crate::spec;
use bytemuck::{Pod, Zeroable};
use mrpnn_volume::DenseGrid;

/// Uniforms of `density_mips.wgsl`'s `resample_level0` (layout matches the WGSL struct).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ResampleParams {
    /// Minimum corner of the grid's box in the unit cube.
    pub grid_min: [f32; 3],
    /// Point samples per level-0 voxel and axis.
    pub supersample: u32,
    /// Input voxels per unit length along each axis.
    pub grid_scale: [f32; 3],
    /// `256 * supersample`.
    pub fine_res: f32,
    /// Size of the grid's box in the unit cube.
    pub grid_size: [f32; 3],
    /// Padding.
    pub _pad: f32,
}

impl ResampleParams {
    /// The resampling of `grid` to mip level 0: supersample `max(1, next_pow2(longest) / 256)`.
    pub fn for_grid(grid: &DenseGrid) -> ResampleParams {
        let dims = grid.dims();
        let p = grid.placement();
        let size = p.size();
        let longest = *dims.iter().max().expect("3 axes") as u32;
        let supersample = (longest.next_power_of_two() / spec::MIP0_RESOLUTION).max(1);
        ResampleParams {
            grid_min: p.min,
            supersample,
            grid_scale: [0, 1, 2].map(|a| dims[a] as f32 / size[a]),
            fine_res: (spec::MIP0_RESOLUTION * supersample) as f32,
            grid_size: size,
            _pad: 0.0,
        }
    }
}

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
            extinction: (density_scale as f64 / spec::BETA_BASE.powi(level as i32 + 1)) as f32,
            steps: spec::TRANSMITTANCE_STEPS,
            _pad: [0; 2],
        }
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
    /// The LUT of spec section 2 for asymmetry `g`.
    pub fn new(g: f32) -> PhaseLutParams {
        PhaseLutParams {
            g,
            resolution: spec::PHASE_LUT_RESOLUTION,
            angle_nodes: spec::PHASE_LUT_ANGLE_NODES,
            beta_nodes: spec::PHASE_LUT_BETA_NODES,
            max_half_angle: spec::PHASE_LUT_MAX_HALF_ANGLE_DEGREES.to_radians() as f32,
            _pad: [0.0; 3],
        }
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1), computed in f64.
pub fn gauss_legendre(n: u32) -> Vec<[f32; 2]> {
    let n = n as usize;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Newton iteration on P_n from the Chebyshev-like initial guess.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push([(0.5 * (x + 1.0)) as f32, (0.5 * w) as f32]);
    }
    out
}

/// The phase LUT's node table: polar-angle nodes then azimuth nodes.
pub fn phase_lut_nodes() -> Vec<[f32; 2]> {
    let mut v = gauss_legendre(spec::PHASE_LUT_ANGLE_NODES);
    v.extend(gauss_legendre(spec::PHASE_LUT_BETA_NODES));
    v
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

/// Uniforms of `medium.wgsl` (layout matches its `MediumParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MediumParams {
    /// Minimum corner of the grid's box in the unit cube.
    pub box_min: [f32; 3],
    /// Extinction per unit density, per unit length.
    pub density_scale: f32,
    /// Size of the grid's box.
    pub box_size: [f32; 3],
    /// Grid voxels per majorant cell along each axis.
    pub block: f32,
    /// Grid voxels per axis.
    pub grid_dims: [f32; 3],
    /// Cap on cell steps plus tentative collisions per tracked ray.
    pub max_track_steps: u32,
    /// Majorant cells per axis.
    pub majorant_dims: [u32; 3],
    /// Padding.
    pub _pad: u32,
}

/// A pinhole camera: origin, forward, and right/up scaled to the image plane's half extents
/// at unit distance, so pixel (sx, sy) in [-1, 1]^2 looks along `forward + sx*right + sy*up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub origin: [f32; 3],
    /// Unit view direction.
    pub forward: [f32; 3],
    /// Right vector times `tan(fov_y / 2) * aspect`.
    pub right: [f32; 3],
    /// Up vector times `tan(fov_y / 2)`.
    pub up: [f32; 3],
}

fn normalize(v: glam::Vec3) -> glam::Vec3 {
    v.normalize_or_zero()
}

impl Camera {
    /// The camera of a (validated) scene's `[camera]` section.
    pub fn from_scene(c: &mrpnn_scene::CameraSection) -> Camera {
        let origin = glam::Vec3::from(c.position);
        let forward = normalize(glam::Vec3::from(c.look_at) - origin);
        let right = normalize(forward.cross(glam::Vec3::from(c.up)));
        let up = right.cross(forward);
        let half = (c.fov_y_degrees.to_radians() * 0.5).tan();
        let aspect = c.width as f32 / c.height as f32;
        Camera {
            origin: origin.into(),
            forward: forward.into(),
            right: (right * half * aspect).into(),
            up: (up * half).into(),
        }
    }

    /// Unit direction through image position (x, y) in pixels (y down), as the shaders do.
    pub fn ray(&self, width: u32, height: u32, x: f32, y: f32) -> [f32; 3] {
        let sx = 2.0 * x / width as f32 - 1.0;
        let sy = 1.0 - 2.0 * y / height as f32;
        let d = glam::Vec3::from(self.forward)
            + sx * glam::Vec3::from(self.right)
            + sy * glam::Vec3::from(self.up);
        d.normalize().into()
    }
}

/// Uniforms of `path_trace.wgsl` (layout matches its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct PathTraceParams {
    /// Camera origin.
    pub cam_origin: [f32; 3],
    /// Image width.
    pub width: u32,
    /// Camera forward.
    pub cam_forward: [f32; 3],
    /// Image height.
    pub height: u32,
    /// Camera right (scaled).
    pub cam_right: [f32; 3],
    /// Samples accumulated before this dispatch.
    pub sample_index: u32,
    /// Camera up (scaled).
    pub cam_up: [f32; 3],
    /// Samples per pixel in this dispatch.
    pub samples_per_dispatch: u32,
    /// Unit direction toward the sun.
    pub sun_dir: [f32; 3],
    /// HG asymmetry.
    pub g: f32,
    /// Sun intensity `I` per channel.
    pub sun_intensity: [f32; 3],
    /// Most scattering vertices per path.
    pub max_bounces: u32,
    /// Sky radiance.
    pub sky: [f32; 3],
    /// Random seed.
    pub seed: u32,
    /// Single-scattering albedo.
    pub albedo: [f32; 3],
    /// 1 to jitter samples inside pixels.
    pub jitter: u32,
}
