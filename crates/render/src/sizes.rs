//! Fixed sizes of the precomputed features (algorithm.md section 2). The network was trained on these:
//! they are not settings.

/// Resolution of density mip level 0, voxels per axis (one voxel = 1/256 of the cube).
pub const MIP0_RESOLUTION: u32 = 256;
/// Density mip levels, 256^3 down to 1^3.
pub const MIP_LEVELS: u32 = 9;
/// Resolution of transmittance level 0, voxels per axis.
pub const TRANSMITTANCE_RESOLUTION: u32 = 128;
/// Transmittance levels, 128^3 down to 1^3.
pub const TRANSMITTANCE_LEVELS: u32 = 8;
/// March steps per transmittance voxel.
pub const TRANSMITTANCE_STEPS: u32 = 128;
/// Per-level extinction scaling: level t divides the density scale by `BETA_BASE^(t+1)`.
pub const BETA_BASE: f64 = 1.73;
/// Phase LUT texels per side.
pub const PHASE_LUT_RESOLUTION: u32 = 512;
/// Largest stencil half-angle the phase LUT covers, radians (60 degrees).
pub const PHASE_LUT_MAX_HALF_ANGLE: f32 = std::f32::consts::PI / 3.0;
/// Gauss-Legendre nodes of the phase LUT's outer (polar angle) integral.
pub const PHASE_LUT_ANGLE_NODES: u32 = 32;
/// Gauss-Legendre nodes of the phase LUT's inner (azimuth) integral.
pub const PHASE_LUT_BETA_NODES: u32 = 24;

/// Resolution of a cubic level: `base >> level`, at least 1.
pub fn level_resolution(base: u32, level: u32) -> u32 {
    (base >> level).max(1)
}

fn chain_voxels(base: u32, levels: u32) -> u64 {
    (0..levels)
        .map(|l| (level_resolution(base, l) as u64).pow(3))
        .sum()
}

/// GPU memory the renderer needs for a medium of `medium_bytes` (its bricks, brick index and
/// majorant grid, `Bricks::gpu_bytes`), bytes: the medium plus the mips, the sun's
/// transmittance fields and their optical depths, and the phase LUT (all f32).
pub fn gpu_memory_bytes(medium_bytes: u64) -> u64 {
    medium_bytes
        + size_of::<f32>() as u64
            * (chain_voxels(MIP0_RESOLUTION, MIP_LEVELS)
                + 2 * chain_voxels(TRANSMITTANCE_RESOLUTION, TRANSMITTANCE_LEVELS)
                + (PHASE_LUT_RESOLUTION as u64).pow(2))
}
