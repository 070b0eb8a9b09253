use crate::VolumeError;

/// Largest accepted size of one grid axis, in voxels (the GPU's 3D texture limit we request).
pub const MAX_AXIS: usize = 2048;
/// Largest accepted number of voxels in one grid (4 GiB of `f32`).
pub const MAX_VOXELS: usize = 1 << 30;

/// Where a grid sits in the renderer's unit cube `[-0.5, 0.5]^3`, in world units.
///
/// The grid's physical box (voxel counts times voxel size) is scaled uniformly so that its
/// longest axis spans the cube, and centred: aspect ratio is preserved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Minimum corner of the grid's box, world units.
    pub min: [f32; 3],
    /// Maximum corner of the grid's box, world units.
    pub max: [f32; 3],
}

impl Placement {
    /// Fits a box of physical size `extent` (any positive units) into the unit cube.
    pub fn fit(extent: [f64; 3]) -> Placement {
        let longest = extent[0].max(extent[1]).max(extent[2]);
        let mut min = [0.0f32; 3];
        let mut max = [0.0f32; 3];
        for a in 0..3 {
            let half = 0.5 * extent[a] / longest;
            min[a] = -half as f32;
            max[a] = half as f32;
        }
        Placement { min, max }
    }

    /// Size of the box along each axis, world units.
    pub fn size(&self) -> [f32; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }
}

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
    voxel_size: [f64; 3],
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
        check_dims(dims)?;
        if voxel_size.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(invalid(format!(
                "voxel size {voxel_size:?} must be finite and positive on every axis"
            )));
        }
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
            voxel_size,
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

    /// Physical voxel size along x, y, z (only the ratios matter).
    pub fn voxel_size(&self) -> [f64; 3] {
        self.voxel_size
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
        Placement::fit([
            self.dims[0] as f64 * self.voxel_size[0],
            self.dims[1] as f64 * self.voxel_size[1],
            self.dims[2] as f64 * self.voxel_size[2],
        ])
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
        let mut g = DenseGrid::with_voxel_size(
            self.dims,
            self.voxel_size,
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
    fn placement_fits_longest_axis_and_centres() {
        let p = Placement::fit([2.0, 1.0, 0.5]);
        assert_eq!(p.min, [-0.5, -0.25, -0.125]);
        assert_eq!(p.max, [0.5, 0.25, 0.125]);
    }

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
