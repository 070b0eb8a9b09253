//! A sparse density grid: 8^3 leaves (OpenVDB's leaf nodes) keyed by their origin, each with
//! the mask of its active voxels, so that a volume costs memory by its active voxels and not
//! its bounding box. What the OpenVDB writer ([`crate::openvdb::write`]) takes, and what large
//! procedural volumes are built as.

use crate::{DenseGrid, VolumeError, VoxelAxes};
use std::collections::BTreeMap;

/// Voxels along a leaf's side.
pub const LEAF_SIDE: i32 = 8;
/// Voxels in a leaf.
pub const LEAF_VOXELS: usize = 512;
/// Largest axis of a sparse grid's active box, voxels: the renderer's brick index holds at
/// most 2048 bricks of 16 voxels per axis (a GPU's 3D texture limit).
pub const MAX_SPARSE_AXIS: usize = 1 << 15;

/// Where voxel `i` of the leaf at `origin` is: `origin + (i >> 6, (i >> 3) & 7, i & 7)` (x
/// slowest, as OpenVDB orders a leaf).
pub fn leaf_voxel(origin: [i32; 3], i: usize) -> [i32; 3] {
    [
        origin[0] + (i >> 6) as i32,
        origin[1] + ((i >> 3) & 7) as i32,
        origin[2] + (i & 7) as i32,
    ]
}

/// Which voxel of its leaf index point `p` is ([`leaf_voxel`]'s `i`).
pub fn leaf_index(p: [i32; 3]) -> usize {
    (((p[0] & 7) << 6) | ((p[1] & 7) << 3) | (p[2] & 7)) as usize
}

/// The leaf holding index point `p`: its origin.
pub fn leaf_origin(p: [i32; 3]) -> [i32; 3] {
    p.map(|v| v & !(LEAF_SIDE - 1))
}

/// One 8^3 block of voxels, voxel `i` at [`leaf_voxel`]`(origin, i)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// Bit `i` set: voxel `i` is active.
    pub mask: [u64; 8],
    /// The densities (inactive voxels hold 0, the background).
    pub values: Box<[f32; LEAF_VOXELS]>,
}

impl Leaf {
    /// A leaf of `values` whose active voxels are those above zero; `None` if there are none.
    pub fn from_values(values: Box<[f32; LEAF_VOXELS]>) -> Option<Leaf> {
        let mut mask = [0u64; 8];
        for (i, v) in values.iter().enumerate() {
            if *v > 0.0 {
                mask[i >> 6] |= 1 << (i & 63);
            }
        }
        mask.iter()
            .any(|w| *w != 0)
            .then_some(Leaf { mask, values })
    }

    /// Active voxels.
    pub fn active(&self) -> u64 {
        self.mask.iter().map(|w| w.count_ones() as u64).sum()
    }

    fn is_active(&self, i: usize) -> bool {
        self.mask[i >> 6] >> (i & 63) & 1 == 1
    }

    /// The inclusive index box of its active voxels, the leaf at `origin`; `None` if none.
    fn active_bounds(&self, origin: [i32; 3]) -> Option<([i32; 3], [i32; 3])> {
        (0..LEAF_VOXELS)
            .filter(|i| self.is_active(*i))
            .map(|i| leaf_voxel(origin, i))
            .fold(None, |b, p| Some(union(b, (p, p))))
    }
}

/// The smallest box holding `b` (if any) and `c`.
fn union(b: Option<([i32; 3], [i32; 3])>, c: ([i32; 3], [i32; 3])) -> ([i32; 3], [i32; 3]) {
    match b {
        None => c,
        Some((lo, hi)) => (
            [0, 1, 2].map(|a| lo[a].min(c.0[a])),
            [0, 1, 2].map(|a| hi[a].max(c.1[a])),
        ),
    }
}

/// A sparse grid of non-negative, finite densities: leaves by origin (multiples of 8, index
/// space), the background 0, and how its voxels step through space.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseGrid {
    axes: VoxelAxes,
    leaves: BTreeMap<[i32; 3], Leaf>,
    /// The active voxels' inclusive index box, kept as leaves go in.
    bounds: Option<([i32; 3], [i32; 3])>,
}

impl SparseGrid {
    /// An empty grid whose voxels have the given physical size per axis.
    pub fn new(voxel_size: [f64; 3]) -> Result<SparseGrid, VolumeError> {
        let axes = VoxelAxes::scale(voxel_size).map_err(|problem| VolumeError::InvalidGrid {
            path: None,
            problem,
        })?;
        Ok(Self::with_axes(axes))
    }

    /// An empty grid whose voxels step along `axes`.
    pub fn with_axes(axes: VoxelAxes) -> SparseGrid {
        SparseGrid {
            axes,
            leaves: BTreeMap::new(),
            bounds: None,
        }
    }

    /// The grid of `dense`'s voxels above zero, the dense box at index origin (0, 0, 0).
    pub fn from_dense(dense: &DenseGrid) -> SparseGrid {
        let mut out = SparseGrid::with_axes(dense.axes());
        let [nx, ny, nz] = dense.dims();
        let side = LEAF_SIDE as usize;
        for ox in (0..nx).step_by(side) {
            for oy in (0..ny).step_by(side) {
                for oz in (0..nz).step_by(side) {
                    let mut values = Box::new([0f32; LEAF_VOXELS]);
                    let origin = [ox, oy, oz].map(|c| c as i32);
                    for (i, v) in values.iter_mut().enumerate() {
                        let [x, y, z] = leaf_voxel(origin, i).map(|c| c as usize);
                        if x < nx && y < ny && z < nz {
                            *v = dense.get(x, y, z);
                        }
                    }
                    if let Some(leaf) = Leaf::from_values(values) {
                        out.put(origin, leaf);
                    }
                }
            }
        }
        out
    }

    /// Puts `leaf` at `origin` (each a multiple of 8), replacing what was there; its values
    /// must be finite and non-negative, and zero where inactive.
    pub fn insert(&mut self, origin: [i32; 3], leaf: Leaf) -> Result<(), VolumeError> {
        let invalid = |problem: String| VolumeError::InvalidGrid {
            path: None,
            problem,
        };
        if origin.iter().any(|c| c.rem_euclid(LEAF_SIDE) != 0) {
            return Err(invalid(format!(
                "leaf origin {origin:?} is not a multiple of 8"
            )));
        }
        for (i, &v) in leaf.values.iter().enumerate() {
            let active = leaf.is_active(i);
            if !v.is_finite() || v < 0.0 || (!active && v != 0.0) {
                return Err(invalid(format!(
                    "leaf at {origin:?}, voxel {i}: {v} ({}); densities must be finite and >= 0, and 0 where inactive",
                    if active { "active" } else { "inactive" }
                )));
            }
        }
        self.put(origin, leaf);
        Ok(())
    }

    /// Puts a checked leaf in, keeping the bounds (found again over every leaf when a leaf is
    /// replaced, which may shrink them).
    fn put(&mut self, origin: [i32; 3], leaf: Leaf) {
        let added = leaf.active_bounds(origin);
        if self.leaves.insert(origin, leaf).is_some() {
            self.bounds = self
                .leaves
                .iter()
                .filter_map(|(o, l)| l.active_bounds(*o))
                .fold(None, |b, c| Some(union(b, c)));
        } else if let Some(c) = added {
            self.bounds = Some(union(self.bounds, c));
        }
    }

    /// The physical size of a voxel per axis.
    pub fn voxel_size(&self) -> [f64; 3] {
        self.axes.voxel_size()
    }

    /// How its voxels step through space.
    pub fn axes(&self) -> VoxelAxes {
        self.axes
    }

    /// The leaves in origin order (x, then y, then z).
    pub fn leaves(&self) -> impl Iterator<Item = (&[i32; 3], &Leaf)> {
        self.leaves.iter()
    }

    /// The leaf at `origin`, if any.
    pub fn leaf(&self, origin: [i32; 3]) -> Option<&Leaf> {
        self.leaves.get(&origin)
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// Active voxels over all leaves.
    pub fn active_voxels(&self) -> u64 {
        self.leaves.values().map(Leaf::active).sum()
    }

    /// Voxels per axis of the active box ([`Self::active_bounds`]; 1 x 1 x 1 when empty).
    pub fn dims(&self) -> [usize; 3] {
        match self.active_bounds() {
            Some((lo, hi)) => [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as usize),
            None => [1; 3],
        }
    }

    /// Where the active box sits in the renderer's unit cube (as a dense grid of that box).
    pub fn placement(&self) -> crate::Placement {
        crate::Placement::fit(self.dims(), &self.axes)
    }

    /// The density of voxel `p` (index space; 0 where no leaf is).
    pub fn get(&self, p: [i32; 3]) -> f32 {
        self.leaves
            .get(&leaf_origin(p))
            .map_or(0.0, |l| l.values[leaf_index(p)])
    }

    /// The active box as a dense grid (what the dense readers would hold there), refused over
    /// the dense grids' limits.
    pub fn to_dense(&self) -> Result<DenseGrid, VolumeError> {
        let Some((lo, _)) = self.active_bounds() else {
            return DenseGrid::new([1; 3], vec![0.0]);
        };
        let dims = self.dims();
        crate::grid::check_dims(dims)?;
        let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let p = [x, y, z].map(|v| v as i32);
                    data.push(self.get([p[0] + lo[0], p[1] + lo[1], p[2] + lo[2]]));
                }
            }
        }
        DenseGrid::with_axes(dims, self.axes, data)
    }

    /// The inclusive index box of the active voxels; `None` for an empty grid.
    pub fn active_bounds(&self) -> Option<([i32; 3], [i32; 3])> {
        self.bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dense_grid_keeps_its_nonzero_voxels_only() {
        let mut data = vec![0f32; 20 * 9 * 3];
        data[0] = 0.5;
        data[19 + 20 * (8 + 9 * 2)] = 2.0;
        let dense = DenseGrid::new([20, 9, 3], data).unwrap();
        let sparse = SparseGrid::from_dense(&dense);
        assert_eq!(sparse.leaf_count(), 2);
        assert_eq!(sparse.active_voxels(), 2);
        assert_eq!(sparse.active_bounds(), Some(([0, 0, 0], [19, 8, 2])));
        let (origin, leaf) = sparse.leaves().last().unwrap();
        assert_eq!(*origin, [16, 8, 0]);
        assert_eq!(leaf.values[(3 << 6) | 2], 2.0);
    }

    /// The bounds follow the leaves: they grow as leaves go in and shrink when a leaf is
    /// replaced by one with fewer active voxels.
    #[test]
    fn the_active_box_follows_inserts_and_replacements() {
        let leaf = |i: usize| {
            let mut v = Box::new([0f32; LEAF_VOXELS]);
            v[i] = 1.0;
            Leaf::from_values(v).unwrap()
        };
        let mut g = SparseGrid::new([1.0; 3]).unwrap();
        assert_eq!(g.active_bounds(), None);
        g.insert([0, 0, 0], leaf(0)).unwrap();
        g.insert([16, -8, 0], leaf(511)).unwrap();
        assert_eq!(g.active_bounds(), Some(([0, -1, 0], [23, 0, 7])));
        g.insert([16, -8, 0], leaf(0)).unwrap();
        assert_eq!(g.active_bounds(), Some(([0, -8, 0], [16, 0, 0])));
        assert_eq!(g.dims(), [17, 9, 1]);
    }

    #[test]
    fn bad_leaves_are_refused_with_the_reason() {
        let mut grid = SparseGrid::new([1.0; 3]).unwrap();
        let mut values = Box::new([0f32; LEAF_VOXELS]);
        values[7] = 1.0;
        let leaf = Leaf::from_values(values).unwrap();
        let e = grid.insert([4, 0, 0], leaf.clone()).unwrap_err();
        assert!(e.to_string().contains("multiple of 8"), "{e}");
        let mut nan = leaf.clone();
        nan.values[7] = f32::NAN;
        let e = grid.insert([0, 0, 0], nan).unwrap_err();
        assert!(e.to_string().contains("voxel 7: NaN"), "{e}");
        let mut stray = leaf;
        stray.values[8] = 0.5;
        let e = grid.insert([0, 0, 0], stray).unwrap_err();
        assert!(e.to_string().contains("inactive"), "{e}");
        assert!(SparseGrid::new([1.0, 0.0, 1.0]).is_err());
    }
}
