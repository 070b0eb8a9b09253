//! Seeded, deterministic procedural volumes: a cumulus-like cloud (the embedded default scene),
//! stratus, wispy and dense-core clouds, generators made differently (cellular Worley cumulus,
//! ridged fBm, layered decks, plumes, fragments, eroded cumulus, towering cumulus, anvils,
//! domain-warped fBm, level-set clouds), analytic shapes, and the
//! paper's blur / noise-mixing augmentations.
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
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f32, hi: f32) -> f32 {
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
pub(crate) fn fbm(p: [f32; 3], octaves: u32, seed: u64) -> f32 {
    let (mut sum, mut amp, mut norm, mut freq) = (0.0, 0.5, 0.0, 1.0);
    for o in 0..octaves {
        sum += amp * value_noise(p.map(|v| v * freq), seed.wrapping_add(o as u64 * 7919));
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

pub(crate) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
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

/// Samples `f(p)` at every voxel centre p in [0, 1]^3 of a `res^3` grid (negative values
/// clamp to 0).
fn field(res: usize, f: impl Fn([f32; 3]) -> f32) -> DenseGrid {
    let inv = 1.0 / res as f32;
    let mut data = vec![0f32; res * res * res];
    for z in 0..res {
        for y in 0..res {
            for x in 0..res {
                let p = [x, y, z].map(|v| (v as f32 + 0.5) * inv);
                data[x + res * (y + res * z)] = f(p).max(0.0);
            }
        }
    }
    DenseGrid::new([res; 3], data).expect("procedural densities are finite and non-negative")
}

/// Fades to zero within 0.06 of the grid's faces.
fn face_margin(p: [f32; 3]) -> f32 {
    p.iter()
        .map(|v| smoothstep(0.0, 0.06, v.min(1.0 - v)))
        .fold(1.0, f32::min)
}

/// A stratus-like layer: a wide slab of noisy thickness with a soft top and a lumpy base.
pub fn stratus(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x5747_4154);
    let (centre, half) = (rng.range(0.38, 0.55), rng.range(0.08, 0.14));
    let noise_seed = rng.next_u64();
    field(res, |p| {
        let n = fbm(p.map(|v| v * 6.0), 5, noise_seed);
        let thickness = half * (0.5 + 1.2 * n);
        let d = 1.0 - (p[1] - centre).abs() / thickness.max(1e-3);
        smoothstep(0.0, 0.4, d) * face_margin(p)
    })
}

/// Wispy, fragmented cloud: thin noise filaments (low fill, sharp density changes).
pub fn wispy(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x5749_5350);
    let noise_seed = rng.next_u64();
    let warp_seed = rng.next_u64();
    let c = [
        rng.range(0.4, 0.6),
        rng.range(0.4, 0.6),
        rng.range(0.4, 0.6),
    ];
    field(res, |p| {
        let w = fbm(p.map(|v| v * 3.0), 3, warp_seed);
        let q = [p[0] + 0.3 * w, p[1] - 0.2 * w, p[2] + 0.25 * w];
        let n = fbm(q.map(|v| v * 10.0), 4, noise_seed);
        let r2 = (p[0] - c[0]).powi(2) + 2.0 * (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
        let envelope = smoothstep(0.16, 0.04, r2);
        smoothstep(0.55, 0.7, n) * envelope * face_margin(p)
    })
}

/// A cumulus with a dense core: density ramps up to 1 toward the blobs' centres and the base
/// is thin, so optical depth varies strongly inside.
pub fn dense_core(res: usize, seed: u64) -> DenseGrid {
    let base = cumulus(res, seed ^ 0xC0DE);
    let c = 0.5 * res as f32;
    let data = base
        .data()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y, z) = (i % res, (i / res) % res, i / (res * res));
            let r = [x, y, z]
                .map(|a| (a as f32 + 0.5 - c) / c)
                .iter()
                .map(|a| a * a)
                .sum::<f32>()
                .sqrt();
            v * (0.15 + 0.85 * smoothstep(0.8, 0.1, r))
        })
        .collect();
    DenseGrid::new([res; 3], data).expect("finite")
}

/// The union of balls (centre, radius): the largest `1 - |p - c|^2 / r^2` over them (1 at a
/// centre, 0 on its sphere, negative outside every ball).
fn ball_union(p: [f32; 3], balls: &[([f32; 3], f32)]) -> f32 {
    balls
        .iter()
        .map(|(c, r)| {
            let d2 = (0..3).map(|a| (p[a] - c[a]) * (p[a] - c[a])).sum::<f32>();
            1.0 - d2 / (r * r)
        })
        .fold(f32::NEG_INFINITY, f32::max)
}

/// Squared distance to the nearest feature point (one jittered point per unit cell), Worley's
/// F1 squared, for p in cell units: 0 at a cell's point, about 0.3 and more between points.
fn worley2(p: [f32; 3], seed: u64) -> f32 {
    let c = p.map(|v| v.floor());
    let mut best = f32::MAX;
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let cell = [c[0] as i32 + dx, c[1] as i32 + dy, c[2] as i32 + dz];
                let mut d2 = 0.0;
                for (a, &k) in cell.iter().enumerate() {
                    let jitter = hash3(cell[0], cell[1], cell[2], seed.wrapping_add(a as u64 * 31));
                    let q = k as f32 + jitter;
                    d2 += (p[a] - q) * (p[a] - q);
                }
                best = best.min(d2);
            }
        }
    }
    best
}

/// Billows in [0, 1]: 1 at the feature points, falling off toward the cell borders (rounded
/// lumps, the cauliflower look of Worley-based cloud modelling).
fn billows(p: [f32; 3], seed: u64) -> f32 {
    (1.0 - worley2(p, seed) * 1.6).max(0.0)
}

/// A cellular (Worley) cumulus: a few large lobes whose surface is made of rounded billows at
/// two scales (cauliflower tops), over a sharp flat base, with a sharper edge than [`cumulus`].
pub fn cellular(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x4345_4C4C);
    let mut lobes = vec![([0.5, 0.42, 0.5], rng.range(0.24, 0.3))];
    for _ in 0..2 + (rng.next_u64() % 3) as usize {
        let c = [
            rng.range(0.3, 0.7),
            rng.range(0.42, 0.6),
            rng.range(0.3, 0.7),
        ];
        lobes.push((c, rng.range(0.12, 0.2)));
    }
    let base = rng.range(0.22, 0.32);
    let (coarse, fine) = (rng.next_u64(), rng.next_u64());
    field(res, |p| {
        let shape = ball_union(p, &lobes);
        if shape < -0.8 {
            return 0.0;
        }
        let b =
            0.7 * billows(p.map(|v| v * 7.0), coarse) + 0.3 * billows(p.map(|v| v * 17.0), fine);
        let d = shape + 0.9 * (b - 0.45);
        smoothstep(0.0, 0.12, d) * smoothstep(base, base + 0.015, p[1]) * face_margin(p)
    })
}

/// `sum ((p - 0.5) / axes)^2`: below 1 inside the ellipsoid of semi-axes `axes` centred in
/// the unit cube, 1 on its surface.
fn ellipsoid_radius2(p: [f32; 3], axes: [f32; 3]) -> f32 {
    (0..3)
        .map(|a| ((p[a] - 0.5) / axes[a]) * ((p[a] - 0.5) / axes[a]))
        .sum::<f32>()
}

/// Ridged multifractal fBm (sharp crests where a noise octave crosses its middle) inside a
/// flattened ellipsoid, thresholded: a spectrum and a threshold unlike [`cumulus`]'s.
pub fn ridged(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x5249_4447);
    let threshold = rng.range(0.5, 0.62);
    let axes = [
        rng.range(0.3, 0.4),
        rng.range(0.16, 0.24),
        rng.range(0.3, 0.4),
    ];
    let noise_seed = rng.next_u64();
    field(res, |p| {
        let e = ellipsoid_radius2(p, axes);
        if e > 1.0 {
            return 0.0;
        }
        let (mut sum, mut amp, mut weight, mut freq) = (0.0, 0.5, 1.0, 5.0);
        for o in 0..4u64 {
            let n = value_noise(p.map(|v| v * freq), noise_seed.wrapping_add(o * 104_729));
            let ridge = 1.0 - (2.0 * n - 1.0).abs();
            let r = ridge * ridge * weight;
            sum += amp * r;
            weight = (r * 2.0).min(1.0);
            amp *= 0.5;
            freq *= 2.1;
        }
        smoothstep(threshold, threshold + 0.12, sum + 0.35 * (1.0 - e)) * face_margin(p)
    })
}

/// Layered stratus decks: two to four thin sheets at different heights with gaps between,
/// each broken by holes where a 2D noise falls below a threshold.
pub fn deck(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x4445_434B);
    let n = 2 + (rng.next_u64() % 3) as usize;
    let layers: Vec<(f32, f32, f32, u64)> = (0..n)
        .map(|i| {
            let centre = 0.2 + 0.6 * (i as f32 + rng.range(0.3, 0.7)) / n as f32;
            (
                centre,
                rng.range(0.025, 0.05),
                rng.range(0.3, 0.9),
                rng.next_u64(),
            )
        })
        .collect();
    let holes = rng.range(0.4, 0.55);
    field(res, |p| {
        let mut v: f32 = 0.0;
        for &(centre, half, density, s) in &layers {
            let n = fbm([p[0] * 5.0, centre * 9.0, p[2] * 5.0], 4, s);
            let t = half * (0.6 + 0.8 * n);
            let d = 1.0 - (p[1] - centre).abs() / t;
            v = v.max(density * smoothstep(0.0, 0.5, d) * smoothstep(holes, holes + 0.1, n));
        }
        v * face_margin(p)
    })
}

/// A smoke-like plume: a column rising from near the bottom, widening and bending as it rises,
/// its radius and density modulated by domain-warped turbulence, thinning toward the top.
pub fn plume(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x504C_554D);
    let foot = [rng.range(0.4, 0.6), rng.range(0.4, 0.6)];
    let drift = [rng.range(-0.5, 0.5), rng.range(-0.5, 0.5)];
    let (warp_seed, noise_seed) = (rng.next_u64(), rng.next_u64());
    field(res, |p| {
        let h = ((p[1] - 0.08) / 0.84).clamp(0.0, 1.0);
        if p[1] < 0.08 || p[1] > 0.92 {
            return 0.0;
        }
        let w = fbm(p.map(|v| v * 3.0), 3, warp_seed) - 0.5;
        let c = [
            foot[0] + drift[0] * h * h + 0.12 * w,
            foot[1] + drift[1] * h * h - 0.1 * w,
        ];
        let radius = 0.04 + 0.22 * h;
        let r2 =
            ((p[0] - c[0]) * (p[0] - c[0]) + (p[2] - c[1]) * (p[2] - c[1])) / (radius * radius);
        let turbulence = fbm(p.map(|v| v * 9.0), 4, noise_seed);
        let d = 1.0 - r2 + 0.8 * (turbulence - 0.5);
        smoothstep(0.0, 0.5, d) * (1.0 - 0.7 * h) * face_margin(p)
    })
}

/// Fragments: 20 to 40 small eroded puffs scattered through a wide region (broken cumulus,
/// much empty space between dense bits).
pub fn fragments(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x4652_4147);
    let n = 20 + (rng.next_u64() % 21) as usize;
    let puffs: Vec<([f32; 3], f32)> = (0..n)
        .map(|_| {
            let c = [
                rng.range(0.15, 0.85),
                rng.range(0.3, 0.7),
                rng.range(0.15, 0.85),
            ];
            (c, rng.range(0.03, 0.08))
        })
        .collect();
    let noise_seed = rng.next_u64();
    field(res, |p| {
        let shape = ball_union(p, &puffs);
        if shape < -1.0 {
            return 0.0;
        }
        let n = fbm(p.map(|v| v * 14.0), 3, noise_seed);
        smoothstep(0.0, 0.3, shape + 0.9 * (n - 0.5)) * face_margin(p)
    })
}

/// A [`cumulus`] eroded from its surface inward by high-frequency Worley cells: the density
/// falls to zero in the cells' gaps near the surface, leaving a pitted, crumbling edge.
pub fn eroded(res: usize, seed: u64) -> DenseGrid {
    let base = cumulus(res, seed ^ 0xE40D);
    let erosion_seed = seed ^ 0x5EED;
    let inv = 1.0 / res as f32;
    let data = base
        .data()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if v <= 0.0 {
                return 0.0;
            }
            let p = [i % res, (i / res) % res, i / (res * res)].map(|a| (a as f32 + 0.5) * inv);
            let cells = billows(p.map(|c| c * 16.0), erosion_seed);
            // Thin density (the surface) is eroded most; the core keeps most of its density.
            (v - 0.7 * (1.0 - cells) * (1.0 - v)).max(0.0)
        })
        .collect();
    DenseGrid::new([res; 3], data).expect("finite")
}

/// A towering cumulus (congestus): a stack of four to seven blobs rising from a flat base,
/// narrowing and drifting sideways as they rise, their surface displaced by fBm and their
/// density ramping up over a wide band inside: taller than wide, unlike the other clouds.
pub fn towers(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x544F_5752);
    let n = 4 + (rng.next_u64() % 4) as usize;
    let base = rng.range(0.08, 0.14);
    let top = rng.range(0.78, 0.9);
    let drift = [rng.range(-0.15, 0.15), rng.range(-0.15, 0.15)];
    let blobs: Vec<([f32; 3], f32)> = (0..n)
        .map(|i| {
            let t = i as f32 / (n - 1) as f32;
            let r = (0.2 - 0.09 * t) * rng.range(0.85, 1.15);
            let y = base + r * 0.7 + t * (top - base - 0.2);
            let c = [
                0.5 + drift[0] * t + rng.range(-0.05, 0.05),
                y,
                0.5 + drift[1] * t + rng.range(-0.05, 0.05),
            ];
            (c, r)
        })
        .collect();
    let noise_seed = rng.next_u64();
    field(res, |p| {
        let shape = ball_union(p, &blobs);
        if shape < -0.8 {
            return 0.0;
        }
        let n = fbm(p.map(|v| v * 10.0), 4, noise_seed);
        let d = shape + 0.8 * (n - 0.5);
        smoothstep(0.0, 0.6, d) * smoothstep(base, base + 0.03, p[1]) * face_margin(p)
    })
}

/// A cumulonimbus anvil: a narrow turbulent column under a wide flat sheet that thins toward
/// its rim and is sheared downwind, its detail stretched horizontally (fibrous): a thin, wide
/// and a thick, narrow part in one volume.
pub fn anvil(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x414E_5649);
    let axis = [rng.range(0.4, 0.6), rng.range(0.4, 0.6)];
    let column = rng.range(0.08, 0.13);
    let sheet = rng.range(0.66, 0.78);
    let (reach, half) = (rng.range(0.3, 0.42), rng.range(0.06, 0.1));
    let shear = [rng.range(-0.12, 0.12), rng.range(-0.12, 0.12)];
    let (column_seed, sheet_seed) = (rng.next_u64(), rng.next_u64());
    field(res, |p| {
        let (dx, dz) = (p[0] - axis[0], p[2] - axis[1]);
        let widen = 1.0 + 0.8 * smoothstep(0.1, sheet, p[1]);
        let rc = column * widen;
        let col = if p[1] > 0.1 && p[1] < sheet {
            1.0 - (dx * dx + dz * dz) / (rc * rc)
        } else {
            f32::NEG_INFINITY
        };
        // The sheet tilts with height by `shear` and its centre sits `shear` downwind of the
        // column's axis.
        let (sx, sz) = (
            dx - shear[0] * (p[1] - sheet),
            dz - shear[1] * (p[1] - sheet),
        );
        let rr = ((sx - shear[0]) * (sx - shear[0]) + (sz - shear[1]) * (sz - shear[1])).sqrt();
        let thickness = half * (1.0 - rr / reach);
        let lay = if thickness > 0.0 {
            1.0 - (p[1] - sheet).abs() / thickness
        } else {
            f32::NEG_INFINITY
        };
        let shape = col.max(lay);
        if shape < -1.0 {
            return 0.0;
        }
        let fibres = fbm([p[0] * 4.0, p[1] * 18.0, p[2] * 4.0], 4, sheet_seed);
        let turbulence = fbm(p.map(|v| v * 9.0), 4, column_seed);
        let n = if lay > col { fibres } else { turbulence };
        smoothstep(0.0, 0.35, shape + 1.4 * (n - 0.5)) * face_margin(p)
    })
}

/// A vector of three fBm fields (seeds `seed + k * 0x9E37`, k = 0, 1, 2) minus one half.
fn fbm3(p: [f32; 3], octaves: u32, seed: u64) -> [f32; 3] {
    [0, 1, 2].map(|k| fbm(p, octaves, seed.wrapping_add(k * 0x9E37)) - 0.5)
}

/// Twice domain-warped fBm (the noise looked up at a point moved by noise that is itself
/// moved by noise), thresholded inside an ellipsoid: swirled, advected-looking structure with a
/// spectrum none of the other generators has.
pub fn warped(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x5741_5250);
    let threshold = rng.range(0.44, 0.5);
    let axes = [
        rng.range(0.3, 0.4),
        rng.range(0.2, 0.3),
        rng.range(0.3, 0.4),
    ];
    let strength = rng.range(0.25, 0.45);
    let (s1, s2, s3) = (rng.next_u64(), rng.next_u64(), rng.next_u64());
    field(res, |p| {
        let e = ellipsoid_radius2(p, axes);
        if e > 1.0 {
            return 0.0;
        }
        let q = fbm3(p.map(|v| v * 2.5), 3, s1);
        let r = fbm3([0, 1, 2].map(|a| p[a] * 2.5 + 4.0 * strength * q[a]), 3, s2);
        let n = fbm([0, 1, 2].map(|a| p[a] * 6.0 + 3.0 * strength * r[a]), 4, s3);
        smoothstep(threshold, threshold + 0.08, n) * smoothstep(1.0, 0.5, e) * face_margin(p)
    })
}

/// A level-set cloud: 10 to 18 ellipsoids joined by a smooth minimum of their signed
/// distances, the surface displaced by fBm, and the density rising linearly with depth below
/// the surface over a band of 0.04 to 0.16 of the grid: a sharp edge over a smooth ramp, the
/// way modelled production clouds are made.
pub fn level_set(res: usize, seed: u64) -> DenseGrid {
    let mut rng = SplitMix(seed ^ 0x4C45_5645);
    let n = 10 + (rng.next_u64() % 9) as usize;
    let ellipsoids: Vec<([f32; 3], [f32; 3])> = (0..n)
        .map(|_| {
            let c = [
                rng.range(0.3, 0.7),
                rng.range(0.35, 0.6),
                rng.range(0.3, 0.7),
            ];
            let r = rng.range(0.07, 0.16);
            (
                c,
                [
                    r * rng.range(0.8, 1.5),
                    r * rng.range(0.6, 1.0),
                    r * rng.range(0.8, 1.5),
                ],
            )
        })
        .collect();
    let depth = rng.range(0.04, 0.16);
    let blend = rng.range(0.03, 0.08);
    let noise_seed = rng.next_u64();
    field(res, |p| {
        let sd = ellipsoids
            .iter()
            .map(|(c, r)| {
                let q = [0, 1, 2].map(|a| (p[a] - c[a]) / r[a]);
                let e = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
                (e - 1.0) * r[0].min(r[1]).min(r[2])
            })
            // Polynomial smooth minimum (blend width `blend`).
            .reduce(|sd, d| {
                let h = (0.5 + 0.5 * (sd - d) / blend).clamp(0.0, 1.0);
                sd + (d - sd) * h - blend * h * (1.0 - h)
            })
            .expect("at least ten ellipsoids");
        if sd > 0.1 {
            return 0.0;
        }
        let displaced = sd + 0.06 * (fbm(p.map(|v| v * 12.0), 4, noise_seed) - 0.5);
        (-displaced / depth).clamp(0.0, 1.0) * face_margin(p)
    })
}

/// Analytic test and training shapes of uniform density 1 with a soft (one-voxel) edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A ball of radius 0.35.
    Sphere,
    /// An axis-aligned box, 0.6 x 0.4 x 0.5.
    Box,
    /// A torus of radii 0.28 / 0.1 in the xz plane.
    Torus,
    /// A hollow spherical shell, radii 0.25..0.38.
    Shell,
    /// A model-like solid with sharp edges: a stepped block with a cylindrical hole and a
    /// spire.
    Model,
}

/// Signed distance (negative inside, units of the grid side) of `shape` at p in [-0.5, 0.5]^3.
fn shape_distance(shape: Shape, p: [f32; 3]) -> f32 {
    let len = |v: [f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let boxd = |p: [f32; 3], h: [f32; 3]| {
        let q = [p[0].abs() - h[0], p[1].abs() - h[1], p[2].abs() - h[2]];
        let outside = len(q.map(|v| v.max(0.0)));
        outside + q[0].max(q[1]).max(q[2]).min(0.0)
    };
    match shape {
        Shape::Sphere => len(p) - 0.35,
        Shape::Box => boxd(p, [0.3, 0.2, 0.25]),
        Shape::Torus => {
            let ring = (p[0] * p[0] + p[2] * p[2]).sqrt() - 0.28;
            (ring * ring + p[1] * p[1]).sqrt() - 0.1
        }
        Shape::Shell => (len(p) - 0.315).abs() - 0.065,
        Shape::Model => {
            let lower = boxd([p[0], p[1] + 0.2, p[2]], [0.35, 0.1, 0.3]);
            let upper = boxd([p[0] - 0.1, p[1] - 0.02, p[2]], [0.18, 0.12, 0.18]);
            let spire = boxd([p[0] + 0.2, p[1] - 0.05, p[2] + 0.15], [0.05, 0.3, 0.05]);
            let hole = (p[1] * p[1] + (p[2] + 0.0).powi(2)).sqrt() - 0.07;
            lower.min(upper).min(spire).max(-hole)
        }
    }
}

/// `shape` on a `res^3` grid: density 1 inside, 0 outside, linear over one voxel at the edge.
pub fn shape(shape: Shape, res: usize) -> DenseGrid {
    let voxel = 1.0 / res as f32;
    field(res, |p| {
        let d = shape_distance(shape, p.map(|v| v - 0.5));
        (0.5 - d / voxel).clamp(0.0, 1.0)
    })
}

/// `grid` with every density (in [0, 1]) raised to `exponent`: below 1 the thin fringe fills
/// in to a hard edge while the interior keeps its variation; above 1 the fringe widens and
/// fades. The voxel size is kept.
pub fn remap(grid: &DenseGrid, exponent: f32) -> DenseGrid {
    let data = grid
        .data()
        .iter()
        .map(|v| v.max(0.0).powf(exponent))
        .collect();
    DenseGrid::with_axes(grid.dims(), grid.axes(), data).expect("finite")
}

/// The paper's augmentations: `blur` passes of a 3^3 box filter, then the density multiplied by
/// `1 - noise + noise * fbm` (noise in [0, 1]).
pub fn augment(grid: &DenseGrid, blur: u32, noise: f32, seed: u64) -> DenseGrid {
    let [nx, ny, nz] = grid.dims();
    let mut data = grid.data().to_vec();
    for _ in 0..blur {
        for axis in 0..3 {
            let stride = [1, nx, nx * ny][axis];
            let n = [nx, ny, nz][axis];
            let src = data.clone();
            for (i, v) in data.iter_mut().enumerate() {
                let c = (i / stride) % n;
                let mut sum = src[i];
                let mut count = 1.0;
                if c > 0 {
                    sum += src[i - stride];
                    count += 1.0;
                }
                if c + 1 < n {
                    sum += src[i + stride];
                    count += 1.0;
                }
                *v = sum / count;
            }
        }
    }
    if noise > 0.0 {
        let inv = [nx, ny, nz].map(|n| 1.0 / n as f32);
        for (i, v) in data.iter_mut().enumerate() {
            let p = [
                (i % nx) as f32 * inv[0],
                ((i / nx) % ny) as f32 * inv[1],
                (i / (nx * ny)) as f32 * inv[2],
            ];
            *v *= 1.0 - noise + noise * fbm(p.map(|x| x * 12.0), 4, seed);
        }
    }
    DenseGrid::with_axes(grid.dims(), grid.axes(), data).expect("finite")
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

    #[test]
    fn training_family_is_deterministic_and_non_empty() {
        let grids = [
            stratus(24, 3),
            wispy(24, 3),
            dense_core(24, 3),
            shape(Shape::Sphere, 24),
            shape(Shape::Box, 24),
            shape(Shape::Torus, 24),
            shape(Shape::Shell, 24),
            shape(Shape::Model, 24),
            augment(&cumulus(24, 3), 2, 0.5, 9),
            towers(24, 3),
            anvil(24, 3),
            warped(24, 3),
            level_set(24, 3),
        ];
        for (i, g) in grids.iter().enumerate() {
            let s = g.stats();
            assert!(
                s.nonzero > 50 && s.max <= 1.0 && s.min >= 0.0,
                "grid {i}: {s:?}"
            );
        }
        assert_eq!(stratus(24, 3), grids[0]);
        assert_eq!(augment(&cumulus(24, 3), 2, 0.5, 9), grids[8]);
        assert_eq!(level_set(24, 3), grids[12]);
        assert_ne!(level_set(24, 4), grids[12]);
    }

    #[test]
    fn remap_keeps_empty_voxels_and_the_order_of_densities() {
        let base = cumulus(24, 3);
        let (sharp, soft) = (remap(&base, 0.35), remap(&base, 2.5));
        for ((b, h), f) in base.data().iter().zip(sharp.data()).zip(soft.data()) {
            assert_eq!(*b == 0.0, *h == 0.0);
            // A thin density rises toward 1 under an exponent below 1 and falls above it.
            assert!(*h >= *b && *f <= *b && *h <= 1.0, "{b} -> {h}, {f}");
        }
        let thin = |g: &DenseGrid| g.data().iter().filter(|v| **v > 0.0 && **v < 0.2).count();
        assert!(thin(&sharp) < thin(&base) && thin(&base) < thin(&soft));
    }
}
