//! Seeded, deterministic procedural volumes: a cumulus-like cloud (the embedded default scene)
//! and simple analytic shapes for tests.
//!
//! Only `+`, `*`, `floor` and comparisons are used on `f32`, so the same seed gives the same
//! grid, bit for bit, on every platform.

use crate::DenseGrid;

/// Resolution of the embedded default cloud, voxels per axis.
pub const DEFAULT_CLOUD_RESOLUTION: usize = 128;

/// The embedded default scene's cloud: `cumulus(DEFAULT_CLOUD_RESOLUTION, 1)`.
pub fn default_cloud() -> DenseGrid {
    cumulus(DEFAULT_CLOUD_RESOLUTION, 1)
}

/// SplitMix64: a small, well-mixed generator for placing blobs.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
    }
}

fn hash3(x: i32, y: i32, z: i32, seed: u64) -> f32 {
    let mut h = SplitMix(
        seed ^ (x as u32 as u64).wrapping_mul(0x8DA6_B343)
            ^ (y as u32 as u64).wrapping_mul(0xD816_3841) << 17
            ^ (z as u32 as u64).wrapping_mul(0xCB1A_B31F) << 34,
    );
    (h.next_u64() >> 40) as f32 / (1u64 << 24) as f32
}

fn fade(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// Smooth value noise in [0, 1) with unit lattice spacing.
fn value_noise(p: [f32; 3], seed: u64) -> f32 {
    let i = p.map(|v| v.floor());
    let f = [fade(p[0] - i[0]), fade(p[1] - i[1]), fade(p[2] - i[2])];
    let (x, y, z) = (i[0] as i32, i[1] as i32, i[2] as i32);
    let mut acc = 0.0;
    for corner in 0..8 {
        let (dx, dy, dz) = (corner & 1, (corner >> 1) & 1, corner >> 2);
        let w = (if dx == 1 { f[0] } else { 1.0 - f[0] })
            * (if dy == 1 { f[1] } else { 1.0 - f[1] })
            * (if dz == 1 { f[2] } else { 1.0 - f[2] });
        acc += w * hash3(x + dx, y + dy, z + dz, seed);
    }
    acc
}

/// Fractal sum of `octaves` value-noise octaves, in [0, 1).
fn fbm(p: [f32; 3], octaves: u32, seed: u64) -> f32 {
    let (mut sum, mut amp, mut norm, mut freq) = (0.0, 0.5, 0.0, 1.0);
    for o in 0..octaves {
        sum += amp * value_noise(p.map(|v| v * freq), seed.wrapping_add(o as u64 * 7919));
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A cumulus-like cloud on a `res^3` grid with densities in [0, 1]: a cluster of blobs with a
/// flat base, its surface eroded by fractal noise, zero near the grid's faces.
pub fn cumulus(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x1234_5678);
    // Blobs: (centre, radius) in the unit cube [0, 1]^3.
    let mut blobs = vec![([0.5, 0.45, 0.5], rng.range(0.3, 0.34))];
    let n = 4 + (rng.next_u64() % 4) as usize;
    for _ in 0..n {
        let r = rng.range(0.14, 0.22);
        let c = [
            rng.range(0.25, 0.75),
            rng.range(0.42, 0.62),
            rng.range(0.25, 0.75),
        ];
        blobs.push((c, r));
    }
    let base = 0.24f32;
    let noise_seed = rng.next_u64();
    let mut data = vec![0f32; res * res * res];
    let inv = 1.0 / res as f32;
    for z in 0..res {
        for y in 0..res {
            for x in 0..res {
                let p = [
                    (x as f32 + 0.5) * inv,
                    (y as f32 + 0.5) * inv,
                    (z as f32 + 0.5) * inv,
                ];
                let mut shape = f32::NEG_INFINITY;
                for (c, r) in &blobs {
                    let d = [(p[0] - c[0]) / r, (p[1] - c[1]) / r, (p[2] - c[2]) / r];
                    shape = shape.max(1.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
                }
                if shape < -0.6 {
                    continue;
                }
                let n = fbm(p.map(|v| v * 8.0), 5, noise_seed);
                let d = shape + 1.1 * (n - 0.5) - 0.05;
                let flat_base = smoothstep(base, base + 0.06, p[1]);
                let margin = p
                    .iter()
                    .map(|v| smoothstep(0.0, 0.06, v.min(1.0 - v)))
                    .fold(1.0, f32::min);
                data[x + res * (y + res * z)] = smoothstep(0.0, 0.3, d) * flat_base * margin;
            }
        }
    }
    DenseGrid::new([res; 3], data).expect("procedural densities are finite and non-negative")
}

/// A grid of `dims` voxels all of density `value` (a homogeneous medium).
pub fn constant(dims: [usize; 3], value: f32) -> DenseGrid {
    DenseGrid::new(dims, vec![value; dims[0] * dims[1] * dims[2]]).expect("valid constant grid")
}

/// A solid ball of density 1 and radius `radius` (in units of the grid's side) on a `res^3` grid.
pub fn sphere(res: usize, radius: f32) -> DenseGrid {
    let mut data = vec![0f32; res * res * res];
    for z in 0..res {
        for y in 0..res {
            for x in 0..res {
                let p = [x, y, z].map(|v| (v as f32 + 0.5) / res as f32 - 0.5);
                if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= radius * radius {
                    data[x + res * (y + res * z)] = 1.0;
                }
            }
        }
    }
    DenseGrid::new([res; 3], data).expect("valid sphere grid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cumulus_is_deterministic_bounded_and_cloud_like() {
        let a = cumulus(32, 7);
        assert_eq!(a, cumulus(32, 7));
        assert_ne!(a, cumulus(32, 8));
        let s = a.stats();
        assert!(s.min >= 0.0 && s.max <= 1.0, "{s:?}");
        let fill = s.nonzero as f64 / (32.0 * 32.0 * 32.0);
        assert!(fill > 0.05 && fill < 0.6, "fill {fill}");
        assert!(s.max > 0.9, "the core is dense: {s:?}");
        // Zero on the grid's faces.
        for i in 0..32 {
            for j in 0..32 {
                assert_eq!(a.get(0, i, j), 0.0);
                assert_eq!(a.get(i, 31, j), 0.0);
            }
        }
    }
}
