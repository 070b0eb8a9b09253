//! Large procedural test volumes, built sparse: a field of cumulus clouds over an extent of any
//! size (thousands of voxels per axis), leaf by leaf, never as a dense box. Each cloud is the
//! procedural cumulus of [`crate::procedural::cumulus`] (a cluster of balls with a flat base,
//! its surface eroded by fractal noise) at its own place and size; a leaf that no ball's reach
//! touches is not evaluated. What `mrpnn convert cloudscape:XxYxZ out.vdb` writes, so that big
//! volumes need no shipped fixtures.

use crate::VolumeError;
use crate::procedural::{SplitMix, fbm, smoothstep};
use crate::sparse::{LEAF_SIDE, LEAF_VOXELS, Leaf, SparseGrid, leaf_voxel};

/// A ball of one cloud: centre and radius (voxels), and the cloud's base height and size.
#[derive(Clone, Copy)]
struct Ball {
    centre: [f32; 3],
    radius: f32,
    base: f32,
    size: f32,
}

/// How far from its centre a ball still shapes the density: `1 - d^2 / r^2 >= -0.6`.
const REACH: f32 = 1.265;
/// Bricks (in leaves per side) for which the balls in reach are listed once.
const BRICK_LEAVES: i32 = 8;
/// Horizontal area per cloud, voxels^2 (sets how many clouds an extent holds).
const AREA_PER_CLOUD: f32 = 270.0 * 270.0;

/// The clouds' balls. The clouds sit anywhere over the extent, cut by its sides, and the first
/// is a tower from the ground to the top, so that the active box spans the whole extent (as a
/// production cloudscape's does) while most of it stays empty.
fn balls(extent: [usize; 3], seed: u64) -> Vec<Ball> {
    let mut rng = SplitMix(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xC10D);
    let [ex, ey, ez] = extent.map(|e| e as f32);
    let clouds = ((ex * ez / AREA_PER_CLOUD).round() as usize).max(1);
    let mut out = Vec::new();
    let tower = 100f32.min(0.3 * ey).min(0.3 * ex.min(ez));
    let (tx, tz) = (rng.range(tower, ex - tower), rng.range(tower, ez - tower));
    let storeys = (ey / (0.8 * tower)).ceil() as usize + 1;
    for k in 0..storeys {
        out.push(Ball {
            centre: [
                tx + tower * rng.range(-0.2, 0.2),
                0.5 * tower + 0.8 * tower * k as f32,
                tz + tower * rng.range(-0.2, 0.2),
            ],
            radius: 0.6 * tower,
            base: 0.0,
            size: tower,
        });
    }
    for _ in 1..clouds {
        // Cloud size (voxels), bounded so that it fits the extent's height.
        let size = rng.range(50.0, 150.0).min(0.3 * ey).min(0.3 * ex.min(ez));
        let x = rng.range(0.0, ex);
        let z = rng.range(0.0, ez);
        let base = rng
            .range(0.15 * ey, (0.55 * ey).max(0.15 * ey + 1.0))
            .min(ey - 2.2 * size);
        let base = base.max(0.05 * ey);
        let n = 4 + (rng.next_u64() % 5) as usize;
        for k in 0..n {
            let radius = size * if k == 0 { 0.85 } else { rng.range(0.45, 0.75) };
            let centre = [
                x + size * if k == 0 { 0.0 } else { rng.range(-0.8, 0.8) },
                base + size * if k == 0 { 0.6 } else { rng.range(0.35, 1.1) },
                z + size * if k == 0 { 0.0 } else { rng.range(-0.8, 0.8) },
            ];
            out.push(Ball {
                centre,
                radius,
                base,
                size,
            });
        }
    }
    out
}

/// Whether the box `lo..hi` (voxels) is within `b`'s reach.
fn in_reach(b: &Ball, lo: [f32; 3], hi: [f32; 3]) -> bool {
    let mut d2 = 0.0;
    for a in 0..3 {
        let d = (lo[a] - b.centre[a]).max(b.centre[a] - hi[a]).max(0.0);
        d2 += d * d;
    }
    d2 <= (REACH * b.radius) * (REACH * b.radius)
}

/// The density at voxel centre `p` from the balls in reach.
fn density(p: [f32; 3], balls: &[&Ball], noise_seed: u64) -> f32 {
    let mut shape = f32::NEG_INFINITY;
    let mut base = 0.0f32;
    let mut size = 1.0f32;
    for b in balls {
        let d = [0, 1, 2].map(|a| (p[a] - b.centre[a]) / b.radius);
        let s = 1.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if s > shape {
            (shape, base, size) = (s, b.base, b.size);
        }
    }
    if shape < -0.6 {
        return 0.0;
    }
    // The noise's scale follows the cloud's size (the cumulus's 8 cells across a cloud).
    let n = fbm(p.map(|v| v * 4.0 / size), 4, noise_seed);
    let d = shape + 1.1 * (n - 0.5) - 0.05;
    smoothstep(0.0, 0.3, d) * smoothstep(base, base + 0.15 * size, p[1])
}

/// A field of cumulus clouds over `extent` voxels (each axis 8 or more), seeded; `progress(done,
/// total)` over its bricks of 64^3 voxels. Voxels are cubes of size 1.
pub fn cloudscape(
    extent: [usize; 3],
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SparseGrid, VolumeError> {
    if extent.iter().any(|e| *e < 8 || *e > (1 << 20)) {
        return Err(VolumeError::InvalidGrid {
            path: None,
            problem: format!("cloudscape extent {extent:?}: each axis must be 8..=1048576 voxels"),
        });
    }
    let all = balls(extent, seed);
    let noise_seed = seed ^ 0x5EED;
    let brick = LEAF_SIDE * BRICK_LEAVES;
    let bricks = extent.map(|e| (e as i32 + brick - 1) / brick);
    let total = (bricks[0] * bricks[1] * bricks[2]) as usize;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let extent_i = extent.map(|e| e as i32);
    // Each thread takes every threads-th x slab of bricks.
    let parts: Vec<Vec<([i32; 3], Leaf)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let (all, done) = (&all, &done);
                s.spawn(move || {
                    let mut leaves = Vec::new();
                    for bx in (t as i32..bricks[0]).step_by(threads) {
                        for by in 0..bricks[1] {
                            for bz in 0..bricks[2] {
                                let lo = [bx, by, bz].map(|b| b * brick);
                                let near: Vec<&Ball> = all
                                    .iter()
                                    .filter(|b| {
                                        in_reach(
                                            b,
                                            lo.map(|v| v as f32),
                                            lo.map(|v| (v + brick) as f32),
                                        )
                                    })
                                    .collect();
                                if !near.is_empty() {
                                    brick_leaves(lo, extent_i, &near, noise_seed, &mut leaves);
                                }
                                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                                if d % 64 == 0 || d == total {
                                    progress(d, total);
                                }
                            }
                        }
                    }
                    leaves
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a cloudscape thread"))
            .collect()
    });
    let mut grid = SparseGrid::new([1.0; 3])?;
    for (origin, leaf) in parts.into_iter().flatten() {
        grid.insert(origin, leaf)?;
    }
    Ok(grid)
}

/// The non-empty leaves of the brick at `lo` (clipped to `extent`).
fn brick_leaves(
    lo: [i32; 3],
    extent: [i32; 3],
    near: &[&Ball],
    noise_seed: u64,
    out: &mut Vec<([i32; 3], Leaf)>,
) {
    let side = LEAF_SIDE;
    for lx in 0..BRICK_LEAVES {
        for ly in 0..BRICK_LEAVES {
            for lz in 0..BRICK_LEAVES {
                let origin = [lo[0] + lx * side, lo[1] + ly * side, lo[2] + lz * side];
                if (0..3).any(|a| origin[a] >= extent[a]) {
                    continue;
                }
                let (bl, bh) = (origin.map(|v| v as f32), origin.map(|v| (v + side) as f32));
                let balls: Vec<&Ball> = near
                    .iter()
                    .copied()
                    .filter(|b| in_reach(b, bl, bh))
                    .collect();
                if balls.is_empty() {
                    continue;
                }
                let mut values = Box::new([0f32; LEAF_VOXELS]);
                for (i, v) in values.iter_mut().enumerate() {
                    let p = leaf_voxel(origin, i);
                    if (0..3).all(|a| p[a] < extent[a]) {
                        *v = density(p.map(|c| c as f32 + 0.5), &balls, noise_seed);
                    }
                }
                if let Some(leaf) = Leaf::from_values(values) {
                    out.push((origin, leaf));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::{leaf_index, leaf_origin};

    /// Its leaves are what evaluating every voxel of the extent gives: skipping the leaves out
    /// of every ball's reach loses no density.
    #[test]
    fn skipped_leaves_hold_no_density() {
        let extent = [160, 96, 144];
        let grid = cloudscape(extent, 3, &|_, _| {}).unwrap();
        assert!(
            grid.active_voxels() > 10_000,
            "{} active",
            grid.active_voxels()
        );
        let all = balls(extent, 3);
        let refs: Vec<&Ball> = all.iter().collect();
        let mut active = 0u64;
        let mut misses = 0;
        for z in 0..extent[2] {
            for y in 0..extent[1] {
                for x in 0..extent[0] {
                    let v = density([x, y, z].map(|c| c as f32 + 0.5), &refs, 3 ^ 0x5EED);
                    if v > 0.0 {
                        active += 1;
                        let p = [x, y, z].map(|c| c as i32);
                        let held = grid.leaf(leaf_origin(p)).map(|l| l.values[leaf_index(p)]);
                        if held != Some(v) {
                            misses += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(misses, 0);
        assert_eq!(active, grid.active_voxels());
    }

    #[test]
    fn an_impossible_extent_is_refused() {
        let e = cloudscape([4, 100, 100], 1, &|_, _| {}).unwrap_err();
        assert!(e.to_string().contains("8..="), "{e}");
    }
}
