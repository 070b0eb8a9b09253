//! How a grid's voxels sit in space: the linear part of its index-to-world map, and where that
//! puts the grid in the renderer's unit cube.

/// The physical displacement of one voxel step along each index axis (any units: only ratios
/// and angles matter; the translation is dropped, [`Placement`] centres the grid). Axis-aligned
/// grids step `voxel_size[a]` along world axis a; rotated, sheared or non-uniformly scaled ones
/// (OpenVDB's `AffineMap`) by any invertible set of steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelAxes {
    steps: [[f64; 3]; 3],
}

impl VoxelAxes {
    /// Axis-aligned voxels of `voxel_size` per axis; an error unless each is finite and > 0.
    pub fn scale(voxel_size: [f64; 3]) -> Result<VoxelAxes, String> {
        if voxel_size.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(format!(
                "voxel size {voxel_size:?}: each must be finite and > 0"
            ));
        }
        Ok(VoxelAxes {
            steps: [0, 1, 2].map(|a| {
                let mut s = [0.0; 3];
                s[a] = voxel_size[a];
                s
            }),
        })
    }

    /// Voxel steps `steps[a]` (the world displacement of index axis a); an error unless they
    /// are finite and span space (not flat: |det| above 1e-9 of the product of their lengths).
    pub fn new(steps: [[f64; 3]; 3]) -> Result<VoxelAxes, String> {
        if steps.iter().flatten().any(|v| !v.is_finite()) {
            return Err(format!("voxel steps {steps:?} are not all finite"));
        }
        let axes = VoxelAxes { steps };
        let lengths: f64 = axes.voxel_size().iter().product();
        if axes.determinant().abs() <= 1e-9 * lengths {
            return Err(format!(
                "voxel steps {steps:?} are flat (the grid's transform cannot be inverted)"
            ));
        }
        Ok(axes)
    }

    /// The world displacement of one step along each index axis.
    pub fn steps(&self) -> [[f64; 3]; 3] {
        self.steps
    }

    /// The length of each index axis's step (the voxel size of an axis-aligned grid).
    pub fn voxel_size(&self) -> [f64; 3] {
        self.steps
            .map(|s| (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt())
    }

    /// The voxel size where every step lies along its own world axis, positive (what formats
    /// without a rotation can store); `None` for rotated, sheared or mirrored grids.
    pub fn axis_aligned_size(&self) -> Option<[f64; 3]> {
        let size = self.voxel_size();
        let largest = size.iter().cloned().fold(0.0, f64::max);
        let aligned = (0..3).all(|a| {
            self.steps[a][a] > 0.0
                && (0..3).all(|w| w == a || self.steps[a][w].abs() <= 1e-9 * largest)
        });
        aligned.then(|| [0, 1, 2].map(|a| self.steps[a][a]))
    }

    /// The world displacement of index displacement `q`.
    pub fn apply(&self, q: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|w| (0..3).map(|a| q[a] * self.steps[a][w]).sum())
    }

    fn determinant(&self) -> f64 {
        let [a, b, c] = self.steps;
        a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
    }

    /// Rows of the inverse map: index displacement `q[a] = dot(rows[a], world displacement)`.
    pub fn inverse_rows(&self) -> [[f64; 3]; 3] {
        let [a, b, c] = self.steps;
        let det = self.determinant();
        let cross = |u: [f64; 3], v: [f64; 3]| {
            [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ]
        };
        // The rows of the inverse of the matrix whose rows are the steps are the reciprocal
        // basis's columns: q_a = (e_b x e_c) . v / det, cyclically.
        [cross(b, c), cross(c, a), cross(a, b)].map(|r| r.map(|v| v / det))
    }
}

impl Default for VoxelAxes {
    fn default() -> Self {
        VoxelAxes::scale([1.0; 3]).expect("unit voxels")
    }
}

/// Where a grid sits in the renderer's unit cube `[-0.5, 0.5]^3`, in world units.
///
/// The grid's physical box (voxel counts along its voxel steps, a parallelepiped when it is
/// rotated or sheared) is scaled uniformly so that the longest axis of its world bounding box
/// spans the cube, and centred: shape and aspect ratio are preserved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Minimum corner of the grid's world bounding box, world units.
    pub min: [f32; 3],
    /// Maximum corner of the grid's world bounding box, world units.
    pub max: [f32; 3],
    /// The world point of the grid's corner (voxel-corner coordinates 0, 0, 0).
    pub origin: [f32; 3],
    /// Rows of the map from a world displacement to voxel-corner coordinates (voxels per world
    /// unit): `q[a] = dot(to_grid[a], p - origin)`.
    pub to_grid: [[f32; 3]; 3],
}

impl Placement {
    /// Fits a grid of `dims` voxels along `axes` into the unit cube.
    pub fn fit(dims: [usize; 3], axes: &VoxelAxes) -> Placement {
        let (lo, hi) = physical_box(dims, axes);
        let extent = [0, 1, 2].map(|a| hi[a] - lo[a]);
        let longest = extent[0].max(extent[1]).max(extent[2]);
        let centre = [0, 1, 2].map(|a| 0.5 * extent[a] + lo[a]);
        let inverse = axes.inverse_rows();
        Placement {
            min: [0, 1, 2].map(|a| ((lo[a] - centre[a]) / longest) as f32),
            max: [0, 1, 2].map(|a| ((hi[a] - centre[a]) / longest) as f32),
            origin: centre.map(|c| (-c / longest) as f32),
            to_grid: inverse.map(|row| row.map(|v| (v * longest) as f32)),
        }
    }

    /// Size of the bounding box along each axis, world units.
    pub fn size(&self) -> [f32; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }

    /// Voxel-corner coordinates of world point `p` (as `shared/medium.wgsl`'s `grid_point`).
    pub fn grid_point(&self, p: [f32; 3]) -> [f32; 3] {
        self.grid_vector([0, 1, 2].map(|a| p[a] - self.origin[a]))
    }

    /// Voxel displacement of world displacement `v` (as `shared/medium.wgsl`'s `grid_vector`).
    pub fn grid_vector(&self, v: [f32; 3]) -> [f32; 3] {
        self.to_grid
            .map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
    }

    /// Grid voxels per world unit along the world axis where they are densest (the length of
    /// `to_grid`'s column): the sampling rate that resolves the grid, rotated or not.
    pub fn voxels_per_unit(&self) -> f32 {
        (0..3)
            .map(|w| {
                let c = self.to_grid.map(|r| r[w]);
                (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
            })
            .fold(0.0, f32::max)
    }
}

/// The corners of the grid's voxel box, index space.
fn corners(dims: [usize; 3]) -> impl Iterator<Item = [f64; 3]> {
    (0..8).map(move |c| [0, 1, 2].map(|a| ((c >> a) & 1) as f64 * dims[a] as f64))
}

/// The physical bounding box of a grid of `dims` voxels along `axes`, its corner 0 at 0.
fn physical_box(dims: [usize; 3], axes: &VoxelAxes) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for w in corners(dims).map(|q| axes.apply(q)) {
        for a in 0..3 {
            lo[a] = lo[a].min(w[a]);
            hi[a] = hi[a].max(w[a]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_aligned_box_is_centred_and_fills_its_longest_axis() {
        let p = Placement::fit([10, 20, 5], &VoxelAxes::scale([2.0, 1.0, 1.0]).unwrap());
        assert_eq!(p.min, [-0.5, -0.5, -0.125]);
        assert_eq!(p.max, [0.5, 0.5, 0.125]);
        assert_eq!(p.origin, p.min);
        assert_eq!(p.grid_point(p.min), [0.0; 3]);
        assert_eq!(p.grid_point(p.max), [10.0, 20.0, 5.0]);
        assert_eq!(p.voxels_per_unit(), 20.0);
    }

    #[test]
    fn a_sheared_grid_maps_its_corners_to_its_voxel_box() {
        let axes = VoxelAxes::new([[1.0, 0.0, 0.0], [0.6, 1.0, 0.0], [0.0, -0.3, 0.8]]).unwrap();
        let dims = [8, 6, 10];
        let p = Placement::fit(dims, &axes);
        assert!((p.size().iter().cloned().fold(0.0, f32::max) - 1.0).abs() < 1e-6);
        let (lo, hi) = physical_box(dims, &axes);
        let longest = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        for q in corners(dims) {
            // The corner's world point: its physical point scaled into the cube from corner 0.
            let w = axes.apply(q);
            let world = [0, 1, 2].map(|a| (w[a] / longest) as f32 + p.origin[a]);
            let back = p.grid_point(world);
            for a in 0..3 {
                assert!((back[a] - q[a] as f32).abs() < 1e-4, "{back:?} {q:?}");
                assert!(world[a] >= p.min[a] - 1e-6 && world[a] <= p.max[a] + 1e-6);
            }
        }
    }

    #[test]
    fn flat_or_non_finite_steps_are_refused_and_rotations_are_not_axis_aligned() {
        assert!(VoxelAxes::new([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        assert!(VoxelAxes::new([[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        assert!(VoxelAxes::scale([1.0, 0.0, 1.0]).is_err());
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let rotated = VoxelAxes::new([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        assert_eq!(rotated.axis_aligned_size(), None);
        assert_eq!(
            VoxelAxes::scale([1.0, 2.0, 0.5])
                .unwrap()
                .axis_aligned_size(),
            Some([1.0, 2.0, 0.5])
        );
        let mirrored =
            VoxelAxes::new([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        assert_eq!(mirrored.axis_aligned_size(), None);
    }
}
