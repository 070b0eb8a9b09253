//! The dense grid over the tree's active-voxel bounding box, within a memory budget.

use crate::grid::check_density;
use crate::{DenseGrid, VolumeError, VoxelAxes};
use std::path::Path;

use super::codec::bit;
use super::tree::{Leaf as TreeLeaf, Tile, Tree};
use crate::SparseGrid;
use crate::sparse::{LEAF_VOXELS, Leaf};

/// Dense voxels always accepted (256^3, 64 MiB of f32), whatever the active count.
const DENSE_FLOOR: u64 = 1 << 24;
/// Above the floor, the most dense voxels accepted per non-empty voxel. Real sparse clouds
/// fill 5-50% of their bounding box; a bounding box 64 times the non-empty count means stray
/// voxels or empty active tiles far from the medium, whose dense grid would cost memory the
/// file does not justify.
const MAX_EMPTY_RATIO: u64 = 64;

/// The cube of `size` voxels at `origin`, clipped to the box `lo..=hi`, as inclusive index
/// ranges per axis relative to `lo`; `None` if they do not overlap.
fn clip_to_box(
    origin: [i32; 3],
    size: i32,
    lo: [i64; 3],
    hi: [i64; 3],
) -> Option<[(usize, usize); 3]> {
    let mut range = [(0usize, 0usize); 3];
    for a in 0..3 {
        let s = (origin[a] as i64).max(lo[a]);
        let e = (origin[a] as i64 + size as i64 - 1).min(hi[a]);
        if s > e {
            return None;
        }
        range[a] = ((s - lo[a]) as usize, (e - lo[a]) as usize);
    }
    Some(range)
}

/// Index-space position of voxel `i` (x-major: x = i >> 6, as OpenVDB) of the leaf at `origin`.
fn leaf_voxel(origin: [i32; 3], i: usize) -> [i64; 3] {
    [
        origin[0] as i64 + (i >> 6) as i64,
        origin[1] as i64 + ((i >> 3) & 7) as i64,
        origin[2] as i64 + (i & 7) as i64,
    ]
}

/// The leaf's values inside the box `lo..=hi`, each with its position relative to `lo`.
fn leaf_values_in_box(
    leaf: &TreeLeaf,
    lo: [i64; 3],
    hi: [i64; 3],
) -> impl Iterator<Item = ([usize; 3], f32)> + '_ {
    leaf.values.iter().enumerate().filter_map(move |(i, &v)| {
        let p = leaf_voxel(leaf.origin, i);
        (0..3)
            .all(|a| p[a] >= lo[a] && p[a] <= hi[a])
            .then(|| ([0, 1, 2].map(|a| (p[a] - lo[a]) as usize), v))
    })
}

/// The inclusive index box of the tree's active voxels and tiles, and how many voxels they
/// are; an error for a grid with none.
pub(super) fn active_box(
    path: &Path,
    name: &str,
    tree: &Tree,
) -> Result<([i64; 3], [i64; 3], u64), VolumeError> {
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    let mut active = 0u64;
    let mut grow = |p: [i64; 3], size: i64| {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a] + size - 1);
        }
    };
    for t in tree.tiles.iter().filter(|t| t.active) {
        grow(t.origin.map(i64::from), t.size as i64);
        active += (t.size as u64).pow(3);
    }
    for leaf in &tree.leaves {
        for i in 0..512 {
            if bit(&leaf.mask, i) {
                grow(leaf_voxel(leaf.origin, i), 1);
                active += 1;
            }
        }
    }
    if active == 0 {
        return Err(VolumeError::format(
            path,
            format!("grid {name:?} has no active voxels"),
        ));
    }
    Ok((lo, hi, active))
}

/// A grid's problem, named with the file, the grid and where its active box starts.
fn in_grid(path: &Path, name: &str, lo: [i64; 3], e: VolumeError) -> VolumeError {
    match e {
        VolumeError::InvalidGrid { problem, .. } => VolumeError::InvalidGrid {
            path: Some(path.to_path_buf()),
            problem: format!("grid {name:?} (active bounding box from {lo:?}): {problem}"),
        },
        e => e,
    }
}

pub(super) fn densify(
    path: &Path,
    name: &str,
    tree: &Tree,
    axes: VoxelAxes,
    max_voxels: usize,
) -> Result<DenseGrid, VolumeError> {
    let (lo, hi, active) = active_box(path, name, tree)?;
    let in_grid = |e| in_grid(path, name, lo, e);
    let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as usize);
    crate::grid::check_dims(dims).map_err(|e| e.in_file(path))?;
    // Bad values are refused before the dense grid exists: a fuzzed 183 KB file had one
    // negative tile spanning 2.2 GiB.
    for t in &tree.tiles {
        if let Some(r) = clip_to_box(t.origin, t.size, lo, hi) {
            check_density([r[0].0, r[1].0, r[2].0], t.value).map_err(in_grid)?;
        }
    }
    for leaf in &tree.leaves {
        for (at, v) in leaf_values_in_box(leaf, lo, hi) {
            check_density(at, v).map_err(in_grid)?;
        }
    }
    // What the file carries: voxels with a nonzero value (active tiles of value 0 are empty
    // space, however large; a fuzzed file declared 435M such voxels around 1,669 real ones).
    // Tiles count only the part inside the box (the rest is never stored).
    let inside = |origin: [i32; 3], size: i32| -> u64 {
        clip_to_box(origin, size, lo, hi)
            .map_or(0, |r| r.iter().map(|(s, e)| (e - s + 1) as u64).product())
    };
    let occupied: u64 = tree
        .tiles
        .iter()
        .filter(|t| t.value != 0.0)
        .map(|t| inside(t.origin, t.size))
        .sum::<u64>()
        + tree
            .leaves
            .iter()
            .filter(|l| inside(l.origin, 8) > 0)
            .map(|l| l.values.iter().filter(|v| **v != 0.0).count() as u64)
            .sum::<u64>();
    let dense = (dims[0] * dims[1] * dims[2]) as u64;
    let box_size = format!(
        "{} x {} x {} voxels ({:.1} GiB dense)",
        dims[0],
        dims[1],
        dims[2],
        dense as f64 * 4.0 / (1u64 << 30) as f64
    );
    if dense > max_voxels as u64 {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: its active bounding box of {box_size} exceeds the limit of \
                 {max_voxels} voxels"
            ),
        ));
    }
    if dense > DENSE_FLOOR.max(MAX_EMPTY_RATIO.saturating_mul(occupied)) {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: its {occupied} non-empty voxels span an active bounding box of \
                 {box_size}, over {MAX_EMPTY_RATIO} times their count: voxels or empty tiles \
                 far from the medium (crop the grid, e.g. with `vdb_tool`, before loading)"
            ),
        ));
    }
    let mut data = vec![0f32; dims[0] * dims[1] * dims[2]];
    let fill = |origin: [i32; 3], size: i32, value: f32, data: &mut Vec<f32>| {
        let Some(range) = clip_to_box(origin, size, lo, hi) else {
            return;
        };
        for z in range[2].0..=range[2].1 {
            for y in range[1].0..=range[1].1 {
                let row = dims[0] * (y + dims[1] * z);
                data[row + range[0].0..=row + range[0].1].fill(value);
            }
        }
    };
    for t in &tree.tiles {
        fill(t.origin, t.size, t.value, &mut data);
    }
    for leaf in &tree.leaves {
        for ([x, y, z], v) in leaf_values_in_box(leaf, lo, hi) {
            data[x + dims[0] * (y + dims[1] * z)] = v;
        }
    }
    let mut grid = DenseGrid::with_axes(dims, axes, data).map_err(in_grid)?;
    grid.set_active_voxels(active);
    Ok(grid)
}

/// The tree as a sparse grid of its active box (what [`densify`] would hold there, every value
/// active or not, without the dense box): leaves as read, tiles with a nonzero value split into
/// leaves; refused before allocating when its leaves would hold more than `max_voxels` voxels.
pub(super) fn sparsify(
    path: &Path,
    name: &str,
    tree: &Tree,
    axes: VoxelAxes,
    max_voxels: usize,
) -> Result<SparseGrid, VolumeError> {
    let (lo, hi, _) = active_box(path, name, tree)?;
    let in_grid = |e| in_grid(path, name, lo, e);
    let extent = [0, 1, 2].map(|a| hi[a] - lo[a] + 1);
    if extent
        .iter()
        .any(|e| *e > crate::sparse::MAX_SPARSE_AXIS as i64)
    {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: its active bounding box of {} x {} x {} voxels has an axis over {} (voxels or tiles far from the medium; crop the grid before loading)",
                extent[0],
                extent[1],
                extent[2],
                crate::sparse::MAX_SPARSE_AXIS
            ),
        ));
    }
    // The leaves the tiles add, counted (and their values checked) before any is made.
    let tiles: Vec<(&Tile, [(usize, usize); 3])> = tree
        .tiles
        .iter()
        .filter(|t| t.value != 0.0)
        .filter_map(|t| clip_to_box(t.origin, t.size, lo, hi).map(|r| (t, r)))
        .collect();
    let mut leaves = tree.leaves.len() as u64;
    for (t, r) in &tiles {
        check_density([r[0].0, r[1].0, r[2].0], t.value).map_err(in_grid)?;
        leaves += (0..3)
            .map(|a| {
                let (s, e) = (r[a].0 as i64 + lo[a], r[a].1 as i64 + lo[a]);
                (e.div_euclid(8) - s.div_euclid(8) + 1) as u64
            })
            .product::<u64>();
    }
    if leaves.saturating_mul(512) > max_voxels as u64 {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: {leaves} leaves of 8^3 voxels ({:.1} GiB) exceed the limit of {max_voxels} voxels",
                leaves as f64 * 2048.0 / (1u64 << 30) as f64
            ),
        ));
    }
    for leaf in &tree.leaves {
        for (at, v) in leaf_values_in_box(leaf, lo, hi) {
            check_density(at, v).map_err(in_grid)?;
        }
    }
    let mut grid = SparseGrid::with_axes(axes);
    let inside = |p: [i64; 3]| (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a]);
    let mut values: std::collections::BTreeMap<[i32; 3], Box<[f32; LEAF_VOXELS]>> =
        std::collections::BTreeMap::new();
    for (t, r) in &tiles {
        let first = [0, 1, 2].map(|a| (r[a].0 as i64 + lo[a]) as i32);
        let last = [0, 1, 2].map(|a| (r[a].1 as i64 + lo[a]) as i32);
        for oz in (first[2] & !7..=last[2]).step_by(8) {
            for oy in (first[1] & !7..=last[1]).step_by(8) {
                for ox in (first[0] & !7..=last[0]).step_by(8) {
                    let leaf = values
                        .entry([ox, oy, oz])
                        .or_insert_with(|| Box::new([0.0; LEAF_VOXELS]));
                    for (i, v) in leaf.iter_mut().enumerate() {
                        let p = leaf_voxel([ox, oy, oz], i);
                        if (0..3).all(|a| p[a] >= first[a] as i64 && p[a] <= last[a] as i64) {
                            *v = t.value;
                        }
                    }
                }
            }
        }
    }
    for leaf in &tree.leaves {
        let values = values
            .entry(leaf.origin)
            .or_insert_with(|| Box::new([0.0; LEAF_VOXELS]));
        for (i, v) in leaf.values.iter().enumerate() {
            if inside(leaf_voxel(leaf.origin, i)) {
                values[i] = *v;
            }
        }
    }
    for (origin, v) in values {
        if let Some(leaf) = Leaf::from_values(v) {
            grid.insert(origin, leaf).map_err(in_grid)?;
        }
    }
    Ok(grid)
}
