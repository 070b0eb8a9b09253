use crate::{Placement, VolumeError, VoxelAxes};

/// Largest accepted size of one grid axis, in voxels (the GPU's 3D texture limit we request).
pub const MAX_AXIS: usize = 2048;
/// Largest accepted number of voxels in one grid (4 GiB of `f32`).
pub const MAX_VOXELS: usize = 1 << 30;

/// Summary figures of a grid's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridStats {
    /// Smallest voxel value.
    pub min: f32,
    /// Largest voxel value.
    pub max: f32,
    /// Mean over all voxels.
    pub mean: f64,
    /// Voxels with a value above zero.
    pub nonzero: u64,
}

/// A dense box of densities `rho` (unitless; extinction is `density_scale * rho` per unit-cube
/// length), stored x fastest: index `x + nx * (y + ny * z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseGrid {
    dims: [usize; 3],
    axes: VoxelAxes,
    data: Vec<f32>,
    active_voxels: u64,
}

impl DenseGrid {
    /// Builds a grid of cubic voxels from x-fastest data, validating dimensions and values.
    pub fn new(dims: [usize; 3], data: Vec<f32>) -> Result<DenseGrid, VolumeError> {
        Self::with_voxel_size(dims, [1.0; 3], data)
    }

    /// Builds a grid whose voxels have the given physical size per axis (sets the aspect ratio
    /// of its placement), validating dimensions, voxel size and values.
    pub fn with_voxel_size(
        dims: [usize; 3],
        voxel_size: [f64; 3],
        data: Vec<f32>,
    ) -> Result<DenseGrid, VolumeError> {
        Self::with_axes(dims, VoxelAxes::scale(voxel_size).map_err(invalid)?, data)
    }

    /// Builds a grid whose voxels step along `axes` (rotated, sheared or scaled), validating
    /// dimensions and values.
    pub fn with_axes(
        dims: [usize; 3],
        axes: VoxelAxes,
        data: Vec<f32>,
    ) -> Result<DenseGrid, VolumeError> {
        check_dims(dims)?;
        let expected = dims[0] * dims[1] * dims[2];
        if data.len() != expected {
            return Err(invalid(format!(
                "{} values given for a {} x {} x {} grid ({} expected)",
                data.len(),
                dims[0],
                dims[1],
                dims[2],
                expected
            )));
        }
        if let Some((i, v)) = data.iter().enumerate().find(|(_, v)| !is_density(**v)) {
            let at = [
                i % dims[0],
                (i / dims[0]) % dims[1],
                i / (dims[0] * dims[1]),
            ];
            return Err(bad_density(at, *v));
        }
        let active_voxels = data.iter().filter(|v| **v > 0.0).count() as u64;
        Ok(DenseGrid {
            dims,
            axes,
            data,
            active_voxels,
        })
    }

    /// Overrides the active-voxel count (sparse formats know it from their topology).
    pub fn set_active_voxels(&mut self, count: u64) {
        self.active_voxels = count;
    }

    /// Voxel counts along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Physical length of a voxel step along index x, y, z (only the ratios matter; the voxel
    /// size of an axis-aligned grid).
    pub fn voxel_size(&self) -> [f64; 3] {
        self.axes.voxel_size()
    }

    /// How its voxels step through space.
    pub fn axes(&self) -> VoxelAxes {
        self.axes
    }

    /// The densities, x fastest.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Number of voxels the source counted as active (for dense formats: those above zero).
    pub fn active_voxels(&self) -> u64 {
        self.active_voxels
    }

    /// Density of voxel (x, y, z); panics if out of range.
    pub fn get(&self, x: usize, y: usize, z: usize) -> f32 {
        self.data[x + self.dims[0] * (y + self.dims[1] * z)]
    }

    /// Where the grid sits in the unit cube.
    pub fn placement(&self) -> Placement {
        Placement::fit(self.dims, &self.axes)
    }

    /// Minimum, maximum, mean and count of voxels above zero.
    pub fn stats(&self) -> GridStats {
        let mut min = f32::INFINITY;
        let mut max = f32::NEG_INFINITY;
        let mut sum = 0.0f64;
        let mut nonzero = 0u64;
        for &v in &self.data {
            min = min.min(v);
            max = max.max(v);
            sum += v as f64;
            nonzero += (v > 0.0) as u64;
        }
        GridStats {
            min,
            max,
            mean: sum / self.data.len() as f64,
            nonzero,
        }
    }

    /// A copy with every density multiplied by `factor` (e.g. to normalise to [0, 1]).
    pub fn scaled(&self, factor: f32) -> Result<DenseGrid, VolumeError> {
        let mut g = DenseGrid::with_axes(
            self.dims,
            self.axes,
            self.data.iter().map(|v| v * factor).collect(),
        )?;
        g.active_voxels = self.active_voxels;
        Ok(g)
    }
}

pub(crate) fn check_dims(dims: [usize; 3]) -> Result<(), VolumeError> {
    if dims.contains(&0) {
        return Err(invalid(format!(
            "the grid is empty ({} x {} x {} voxels)",
            dims[0], dims[1], dims[2]
        )));
    }
    if dims.iter().any(|&d| d > MAX_AXIS) {
        return Err(invalid(format!(
            "{} x {} x {} voxels: an axis exceeds the limit of {MAX_AXIS}",
            dims[0], dims[1], dims[2]
        )));
    }
    let total = dims[0] as u128 * dims[1] as u128 * dims[2] as u128;
    if total > MAX_VOXELS as u128 {
        return Err(invalid(format!(
            "{} x {} x {} = {total} voxels exceeds the limit of {MAX_VOXELS}",
            dims[0], dims[1], dims[2]
        )));
    }
    Ok(())
}

/// `Ok` if `v` is a valid density (finite, >= 0); else the error naming voxel `at` (x, y, z).
pub(crate) fn check_density(at: [usize; 3], v: f32) -> Result<(), VolumeError> {
    if is_density(v) {
        Ok(())
    } else {
        Err(bad_density(at, v))
    }
}

fn is_density(v: f32) -> bool {
    v.is_finite() && v >= 0.0
}

fn bad_density([x, y, z]: [usize; 3], v: f32) -> VolumeError {
    let what = if v.is_nan() {
        "NaN"
    } else if v.is_infinite() {
        "infinite"
    } else {
        "negative"
    };
    invalid(format!(
        "voxel ({x}, {y}, {z}) is {what} ({v}); densities must be finite and >= 0"
    ))
}

fn invalid(problem: String) -> VolumeError {
    VolumeError::InvalidGrid {
        path: None,
        problem,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_values_naming_the_voxel() {
        let mut data = vec![0.5f32; 8];
        data[5] = f32::NAN;
        let e = DenseGrid::new([2, 2, 2], data.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("voxel (1, 0, 1) is NaN"), "{e}");
        data[5] = -1.0;
        let e = DenseGrid::new([2, 2, 2], data.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("negative"), "{e}");
        data[5] = f32::INFINITY;
        let e = DenseGrid::new([2, 2, 2], data).unwrap_err().to_string();
        assert!(e.contains("infinite"), "{e}");
    }

    #[test]
    fn rejects_empty_and_over_large() {
        assert!(
            DenseGrid::new([0, 4, 4], vec![])
                .unwrap_err()
                .to_string()
                .contains("empty")
        );
        let e = check_dims([4096, 1, 1]).unwrap_err().to_string();
        assert!(e.contains("limit"), "{e}");
        let e = check_dims([2048, 2048, 2048]).unwrap_err().to_string();
        assert!(e.contains("exceeds"), "{e}");
    }
}
