//! A density grid on the GPU, sparse: its non-empty bricks in an atlas with their index
//! ([`Bricks`]), read through a trilinear sampler, and the majorant grid that Monte Carlo passes
//! use to skip empty space; together the medium of `shaders/shared/medium.wgsl`
//! ([`MediumBindings`]). GPU memory grows with the bricks holding density, not the grid's box.

use crate::gpu::bind::{Group, bind_group};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use mrpnn_volume::sparse::{Leaf, leaf_index};
use mrpnn_volume::{DenseGrid, Placement, SparseGrid, Volume};
use std::hash::{Hash, Hasher};

bind_group! {
    /// The medium every Monte Carlo pass tracks through (`shared/medium.wgsl`).
    pub struct MediumBindings in "shared/medium" as Medium {
        /// The stored bricks (r32float).
        atlas: Texture3d,
        /// Its trilinear, clamp-to-edge sampler.
        density_sampler: Sampler,
        /// The majorant grid (maxima of coarse cells).
        majorant_tex: Texture3d,
        /// [`MediumParams`].
        medium: Uniform,
        /// Per brick: 0, or 1 + its atlas slot (r32uint).
        brick_index: Texture3dUint,
    }
}

/// Uniforms of `shared/medium.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MediumParams {
    /// The world point of the grid's corner (voxel-corner coordinates 0, 0, 0).
    pub grid_origin: [f32; 3],
    /// Extinction per unit density, per unit length.
    pub density_scale: f32,
    /// First row of the map from a world displacement to voxel coordinates (voxels per unit).
    pub to_grid_x: [f32; 3],
    /// Grid voxels per majorant cell along each axis.
    pub block: f32,
    /// Second row of that map.
    pub to_grid_y: [f32; 3],
    /// Cap on cell steps plus tentative collisions per tracked ray.
    pub max_track_steps: u32,
    /// Third row of that map.
    pub to_grid_z: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Grid voxels per axis.
    pub grid_dims: [f32; 3],
    /// Padding.
    pub _pad1: u32,
    /// Majorant cells per axis.
    pub majorant_dims: [u32; 3],
    /// Padding.
    pub _pad2: u32,
    /// Bricks per axis over the grid.
    pub brick_cells: [u32; 3],
    /// Padding.
    pub _pad3: u32,
    /// Brick slots per axis of the atlas.
    pub atlas_bricks: [u32; 3],
    /// Padding.
    pub _pad4: u32,
    /// 1 / the atlas's texels per axis.
    pub inv_atlas_texels: [f32; 3],
    /// Padding.
    pub _pad5: u32,
}

crate::gpu_struct!(
    MediumParams,
    "shared/medium",
    "MediumParams",
    [
        grid_origin,
        density_scale,
        to_grid_x,
        block,
        to_grid_y,
        max_track_steps,
        to_grid_z,
        grid_dims,
        majorant_dims,
        brick_cells,
        atlas_bricks,
        inv_atlas_texels
    ]
);

/// How coarse the majorant grid is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Majorant {
    /// Cells of `n^3` voxels (8 is a good default).
    Grid(u32),
    /// One cell: the global maximum (the MRPNN authors' choice; slower on sparse media).
    Global,
}

impl Default for Majorant {
    fn default() -> Self {
        Majorant::Grid(8)
    }
}

/// Caps every tracked ray's work: majorant-cell steps plus tentative collisions.
pub const MAX_TRACK_STEPS: u32 = 1 << 20;

/// Voxels per side of a brick of the sparse medium.
pub const BRICK_SIDE: u32 = 16;
/// Texels stored per side of a brick: its voxels and a one-voxel apron each way (clamped to
/// the grid's edge), so that a trilinear read anywhere in the brick stays in it.
pub const BRICK_STORED: u32 = BRICK_SIDE + 2;
const STORED: usize = BRICK_STORED as usize;
const STORED_TEXELS: usize = STORED * STORED * STORED;

/// A grid cut into bricks of [`BRICK_SIDE`]^3 voxels, the ones whose stored texels are not all
/// zero kept (a brick left out is zero everywhere a trilinear read in it reaches).
#[derive(Clone, Debug, PartialEq)]
pub struct Bricks {
    /// Grid voxels per axis.
    pub dims: [u32; 3],
    /// Bricks per axis over the grid.
    pub cells: [u32; 3],
    /// Per brick (x fastest): 0, or 1 + its slot among the stored ones.
    pub index: Vec<u32>,
    /// The stored bricks' texels, [`BRICK_STORED`]^3 each (x fastest), in slot order.
    pub stored: Vec<f32>,
}

/// Bricks as they are cut: each brick cell visited gets its stored texels from the grid's
/// voxels (clamped to the box) and is kept if any is not zero.
struct BrickCutter {
    dims: [u32; 3],
    cells: [u32; 3],
    index: Vec<u32>,
    stored: Vec<f32>,
    brick: Vec<f32>,
}

impl BrickCutter {
    fn new(dims: [u32; 3]) -> BrickCutter {
        let cells = dims.map(|d| d.div_ceil(BRICK_SIDE));
        BrickCutter {
            dims,
            cells,
            index: vec![0; cells.iter().map(|c| *c as usize).product()],
            stored: Vec::new(),
            brick: vec![0.0; STORED_TEXELS],
        }
    }

    /// Cuts brick `cell`, `voxel(p)` giving the density of box voxel `p` (each axis within
    /// the box: the apron is clamped to its edge).
    fn cut(&mut self, cell: [u32; 3], voxel: impl Fn([u32; 3]) -> f32) {
        let first = cell.map(|c| (c * BRICK_SIDE) as i64 - 1);
        let mut any = false;
        for (t, v) in self.brick.iter_mut().enumerate() {
            let local = [t % STORED, (t / STORED) % STORED, t / (STORED * STORED)];
            let p = [0, 1, 2]
                .map(|a| (first[a] + local[a] as i64).clamp(0, self.dims[a] as i64 - 1) as u32);
            *v = voxel(p);
            any |= *v != 0.0;
        }
        if any {
            self.stored.extend_from_slice(&self.brick);
            let c = cell[0] + self.cells[0] * (cell[1] + self.cells[1] * cell[2]);
            self.index[c as usize] = (self.stored.len() / STORED_TEXELS) as u32;
        }
    }

    fn done(self) -> Bricks {
        Bricks {
            dims: self.dims,
            cells: self.cells,
            index: self.index,
            stored: self.stored,
        }
    }
}

impl Bricks {
    /// The bricks of a dense grid.
    pub fn of_dense(grid: &DenseGrid) -> Bricks {
        let mut cutter = BrickCutter::new(grid.dims().map(|d| d as u32));
        let cells = cutter.cells;
        for cz in 0..cells[2] {
            for cy in 0..cells[1] {
                for cx in 0..cells[0] {
                    cutter.cut([cx, cy, cz], |p| {
                        grid.get(p[0] as usize, p[1] as usize, p[2] as usize)
                    });
                }
            }
        }
        cutter.done()
    }

    /// The bricks of a sparse grid's active box (as [`Self::of_dense`] of that box densified,
    /// without densifying it): only bricks within a voxel of a leaf are looked at.
    pub fn of_sparse(grid: &SparseGrid) -> Bricks {
        let Some((lo, hi)) = grid.active_bounds() else {
            return Bricks::of_dense(&DenseGrid::new([1; 3], vec![0.0]).expect("one voxel"));
        };
        let mut cutter = BrickCutter::new([0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u32));
        let (side, cells) = (BRICK_SIDE as i32, cutter.cells);
        // Bricks whose stored texels (a voxel beyond each face) meet a leaf, in index order.
        let mut candidates = std::collections::BTreeSet::new();
        for (origin, _) in grid.leaves() {
            let first = [0, 1, 2].map(|a| ((origin[a] - 1 - lo[a]).max(0) / side) as u32);
            let last = [0, 1, 2]
                .map(|a| (((origin[a] + 8 - lo[a]).max(0) / side) as u32).min(cells[a] - 1));
            for z in first[2]..=last[2] {
                for y in first[1]..=last[1] {
                    for x in first[0]..=last[0] {
                        candidates.insert([z, y, x]);
                    }
                }
            }
        }
        for [cz, cy, cx] in candidates {
            // The leaves the brick's texels lie in, 4 per axis at most, looked up once.
            let first = [cx, cy, cz].map(|c| c as i32 * side - 1);
            let base = [0, 1, 2].map(|a| (first[a] + lo[a]).clamp(lo[a], hi[a]) >> 3);
            let mut near: [Option<&Leaf>; 64] = [None; 64];
            for (i, slot) in near.iter_mut().enumerate() {
                let o = [i % 4, (i / 4) % 4, i / 16].map(|v| v as i32);
                *slot = grid.leaf([0, 1, 2].map(|a| (base[a] + o[a]) << 3));
            }
            cutter.cut([cx, cy, cz], |p| {
                let g = [0, 1, 2].map(|a| p[a] as i32 + lo[a]);
                let l = [0, 1, 2].map(|a| ((g[a] >> 3) - base[a]) as usize);
                near[l[0] + 4 * (l[1] + 4 * l[2])].map_or(0.0, |leaf| leaf.values[leaf_index(g)])
            });
        }
        cutter.done()
    }

    /// How many bricks [`Self::of_sparse`] stores, counted from the leaves without cutting any
    /// (a brick is stored exactly when a voxel above zero lies in it or its apron): what a
    /// volume needs, known before the seconds its cutting takes.
    pub fn count_of_sparse(grid: &SparseGrid) -> usize {
        let Some((lo, hi)) = grid.active_bounds() else {
            return 0;
        };
        let side = BRICK_SIDE as i32;
        let cells = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1 + side - 1) / side);
        let mut stored = std::collections::HashSet::new();
        // Bricks as bits r = rx + 4 ry + 16 rz, offsets from `first` (a leaf's voxels reach at
        // most 4 bricks per axis from there).
        let along: [[u64; 16]; 3] = [0, 1, 2].map(|axis| {
            std::array::from_fn(|m| {
                (0..64u64)
                    .filter(|r| m >> [r % 4, (r / 4) % 4, r / 16][axis] & 1 != 0)
                    .fold(0, |acc, r| acc | 1 << r)
            })
        });
        for (origin, leaf) in grid.leaves() {
            let first = [0, 1, 2].map(|a| (origin[a] - lo[a]).div_euclid(side) - 1);
            // Per axis and leaf coordinate: the bricks a voxel there reaches (its own, and the
            // neighbour whose apron it is in), none outside the active box.
            let reach = [0, 1, 2].map(|a| {
                [0i32, 1, 2, 3, 4, 5, 6, 7].map(|c| {
                    let p = origin[a] + c;
                    if p < lo[a] || p > hi[a] {
                        return 0;
                    }
                    let q = p - lo[a];
                    let b = q / side;
                    let mut m = 1usize << (b - first[a]);
                    if q % side == 0 && b > 0 {
                        m |= 1 << (b - 1 - first[a]);
                    }
                    if q % side == side - 1 && b + 1 < cells[a] {
                        m |= 1 << (b + 1 - first[a]);
                    }
                    along[a][m]
                })
            });
            let mut reached = 0u64;
            for (i, v) in leaf.values.iter().enumerate() {
                if *v != 0.0 {
                    reached |= reach[0][i >> 6] & reach[1][(i >> 3) & 7] & reach[2][i & 7];
                }
            }
            while reached != 0 {
                let r = reached.trailing_zeros() as i32;
                reached &= reached - 1;
                stored.insert([first[0] + r % 4, first[1] + (r / 4) % 4, first[2] + r / 16]);
            }
        }
        stored.len()
    }

    /// Whether every stored density is a half float exactly (stops at the first that is not).
    pub fn exact_in_f16(&self) -> bool {
        self.stored
            .iter()
            .all(|v| half::f16::from_f32(*v).to_f32() == *v)
    }

    /// Stored bricks.
    pub fn count(&self) -> usize {
        self.stored.len() / STORED_TEXELS
    }

    /// Bytes of GPU memory the medium of these bricks takes (atlas in `format`, index and the
    /// majorant grid of cells of `block` voxels) on an adapter whose 3D textures are at most
    /// `max_side` texels per axis; `None` if the atlas cannot hold them there.
    pub fn gpu_bytes(&self, block: u32, max_side: u32, format: AtlasFormat) -> Option<u64> {
        let slots = atlas_layout(self.count(), max_side)?;
        let texels = |d: [u32; 3]| d.iter().map(|v| *v as u64).product::<u64>();
        let majorants = texels(self.dims.map(|d| d.div_ceil(block)));
        let atlas = texels(slots.map(|s| s * BRICK_STORED));
        Some(format.bytes() * atlas + 4 * (texels(self.cells) + majorants))
    }

    fn brick(&self, slot: usize) -> &[f32] {
        &self.stored[slot * STORED_TEXELS..(slot + 1) * STORED_TEXELS]
    }

    /// The trilinear, clamp-to-edge density at grid point `q` (voxel-corner coordinates):
    /// `shared/medium.wgsl`'s `atlas_read` at `atlas_point(q)`, equal to the dense grid's read
    /// there.
    pub fn trilinear(&self, q: [f32; 3]) -> f32 {
        let side = BRICK_SIDE as f32;
        let cell = [0, 1, 2].map(|a| ((q[a].max(0.0) / side) as u32).min(self.cells[a] - 1));
        let c = cell[0] + self.cells[0] * (cell[1] + self.cells[1] * cell[2]);
        let stored = self.index[c as usize];
        if stored == 0 {
            return 0.0;
        }
        let brick = self.brick(stored as usize - 1);
        // The brick's texel coordinates: its first stored voxel is the grid's cell * side - 1.
        let local = [0, 1, 2].map(|a| q[a] - (cell[a] * BRICK_SIDE) as f32 + 1.0);
        crate::twin::trilinear(local, |x, y, z| {
            brick[x as usize + STORED * (y as usize + STORED * z as usize)]
        })
    }

    /// The majorant grid for cells of `block` voxels (a divisor of [`BRICK_SIDE`]), as
    /// [`majorant_grid`] computes it from the dense grid: each cell's maximum over its voxels
    /// and their one-voxel neighbourhood, which are its brick's stored texels. Returns the cell
    /// counts per axis and the maxima, x fastest.
    pub fn majorants(&self, block: u32) -> ([u32; 3], Vec<f32>) {
        let cells = self.dims.map(|d| d.div_ceil(block));
        let mut out = vec![0f32; cells.iter().map(|c| *c as usize).product()];
        assert!(
            BRICK_SIDE.is_multiple_of(block),
            "majorant cells divide bricks"
        );
        let per = BRICK_SIDE / block;
        let b = block as usize;
        for (c, stored) in self.index.iter().enumerate() {
            if *stored == 0 {
                continue;
            }
            let brick = self.brick(*stored as usize - 1);
            let c = c as u32;
            let cell = [
                c % self.cells[0],
                (c / self.cells[0]) % self.cells[1],
                c / (self.cells[0] * self.cells[1]),
            ];
            for k in 0..per * per * per {
                let sub = [k % per, (k / per) % per, k / (per * per)];
                let m = [0, 1, 2].map(|a| cell[a] * per + sub[a]);
                if (0..3).any(|a| m[a] >= cells[a]) {
                    continue;
                }
                // Cell m spans voxels [m b - 1, m b + b] of the grid: texels [sub b, sub b + b + 1].
                let lo = sub.map(|s| s as usize * b);
                let mut max = 0f32;
                for z in lo[2]..=lo[2] + b + 1 {
                    for y in lo[1]..=lo[1] + b + 1 {
                        for x in lo[0]..=lo[0] + b + 1 {
                            max = max.max(brick[x + STORED * (y + STORED * z)]);
                        }
                    }
                }
                let i = m[0] + cells[0] * (m[1] + cells[1] * m[2]);
                out[i as usize] = max;
            }
        }
        (cells, out)
    }

    /// The majorant grid `majorant` asks for: its cell size (voxels), cell counts and maxima
    /// ([`Self::majorants`]). The global majorant is brick-sized cells all holding the
    /// global maximum: tracking samples as with one cell, and each cell lies in one brick as
    /// the tracker needs.
    pub fn majorant_grid(
        &self,
        majorant: Majorant,
    ) -> Result<(u32, [u32; 3], Vec<f32>), RenderError> {
        match majorant {
            Majorant::Grid(n) if n >= 1 && BRICK_SIDE.is_multiple_of(n) => {
                let (cells, maxima) = self.majorants(n);
                Ok((n, cells, maxima))
            }
            Majorant::Grid(n) => Err(RenderError::InvalidParameter(format!(
                "majorant cells of {n} voxels: the size must divide the medium's bricks of {BRICK_SIDE} (1, 2, 4, 8 or 16)"
            ))),
            Majorant::Global => {
                let (cells, mut maxima) = self.majorants(BRICK_SIDE);
                let max = maxima.iter().fold(0.0f32, |m, v| m.max(*v));
                maxima.fill(max);
                Ok((BRICK_SIDE, cells, maxima))
            }
        }
    }
}

/// The bricks, sampler and majorant grid of one volume on the GPU.
pub struct VolumeGpu {
    atlas_view: wgpu::TextureView,
    index_view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    majorant_view: wgpu::TextureView,
    key: u64,
    medium: MediumParams,
    placement: Placement,
    majorant: Majorant,
    bytes: u64,
    bricks: usize,
    format: AtlasFormat,
}

fn texture_3d(
    ctx: &GpuContext,
    label: &str,
    dims: [u32; 3],
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: dims[0],
            height: dims[1],
            depth_or_array_layers: dims[2],
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
}

fn r32f_3d(ctx: &GpuContext, label: &str, dims: [u32; 3], data: &[f32]) -> wgpu::Texture {
    let t = texture_3d(ctx, label, dims, wgpu::TextureFormat::R32Float);
    write_r32f(ctx, &t, dims, data);
    t
}

/// The largest texture llvmpipe (lavapipe) makes, bytes (Mesa's `LP_MAX_TEXTURE_SIZE`, 1 GiB
/// in 22.3); wgpu does not report it. Other adapters are held to their dimension limits.
pub const CPU_ADAPTER_TEXTURE_BYTES: u64 = 1 << 30;

/// How the atlas stores densities: f32, or f16 where the f32 atlas would exceed the
/// adapter's texture size (each density rounded to 11 significant bits, a relative error of
/// at most 2^-11 = 0.05%).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtlasFormat {
    /// 4 bytes a texel, the dense grid's values exactly.
    F32,
    /// 2 bytes a texel.
    F16,
}

impl AtlasFormat {
    fn bytes(self) -> u64 {
        match self {
            AtlasFormat::F32 => 4,
            AtlasFormat::F16 => 2,
        }
    }

    fn texture(self) -> wgpu::TextureFormat {
        match self {
            AtlasFormat::F32 => wgpu::TextureFormat::R32Float,
            AtlasFormat::F16 => wgpu::TextureFormat::R16Float,
        }
    }
}

/// The atlas's slots and format for `bricks` on an adapter with 3D textures of `max_side`
/// texels per axis and at most `max_bytes` each: f16 where every density is a half float (a
/// half-float source, stored without loss in half the bytes), else f32 where it fits, else f16
/// (each density rounded to 11 significant bits: a relative error of at most 2^-12 in every
/// optical depth); an error naming the bricks, the bytes they need and what the adapter offers
/// where none fits.
pub fn atlas_for(
    bricks: &Bricks,
    max_side: u32,
    max_bytes: u64,
) -> Result<([u32; 3], AtlasFormat), RenderError> {
    let slots = atlas_layout(bricks.count(), max_side);
    let texels = slots.map(|s| {
        s.iter()
            .map(|v| (*v * BRICK_STORED) as u64)
            .product::<u64>()
    });
    let formats: &[AtlasFormat] = if bricks.exact_in_f16() {
        &[AtlasFormat::F16]
    } else {
        &[AtlasFormat::F32, AtlasFormat::F16]
    };
    for &format in formats {
        if let (Some(s), Some(t)) = (slots, texels)
            && t * format.bytes() <= max_bytes
        {
            return Ok((s, format));
        }
    }
    Err(does_not_fit(bricks.count(), max_side, max_bytes))
}

/// Whether `count` bricks fit an adapter's atlas (see [`atlas_for`]) at least in f16; the error
/// naming them otherwise. Checked from [`Bricks::count_of_sparse`] before any brick is cut.
pub fn atlas_fits(count: usize, max_side: u32, max_bytes: u64) -> Result<(), RenderError> {
    let texels = atlas_layout(count, max_side).map(|s| {
        s.iter()
            .map(|v| (*v * BRICK_STORED) as u64)
            .product::<u64>()
    });
    match texels {
        Some(t) if t * AtlasFormat::F16.bytes() <= max_bytes => Ok(()),
        _ => Err(does_not_fit(count, max_side, max_bytes)),
    }
}

fn does_not_fit(count: usize, max_side: u32, max_bytes: u64) -> RenderError {
    let active: u64 = count as u64 * (BRICK_SIDE as u64).pow(3);
    RenderError::InvalidParameter(format!(
        "the volume's {count} non-empty bricks of {BRICK_SIDE}^3 voxels (up to {active} voxels, {:.2} GB \
         as f16 with their aprons) do not fit this adapter: its 3D textures hold at most {} bricks \
         ({max_side} texels per axis) and {:.2} GB",
        (count * STORED_TEXELS * 2) as f64 / 1e9,
        ((max_side / BRICK_STORED) as u64).pow(3),
        max_bytes as f64 / 1e9
    ))
}

/// Brick slots per axis of an atlas for `count` bricks within `max_side` texels per axis, or
/// `None` if they do not fit.
fn atlas_layout(count: usize, max_side: u32) -> Option<[u32; 3]> {
    let m = (max_side / BRICK_STORED) as usize;
    let n = count.max(1);
    let x = (n as f64).cbrt().ceil() as usize;
    let x = x.clamp(1, m);
    let y = (n.div_ceil(x) as f64).sqrt().ceil() as usize;
    let y = y.clamp(1, m);
    let z = n.div_ceil(x * y);
    (z <= m).then_some([x as u32, y as u32, z as u32])
}

/// Writes `data` (x fastest, then y, then z) into level 0 of the R32Float `texture` of `dims`
/// texels (depth 1 for a 2D texture); the texture needs `COPY_DST`.
pub(crate) fn write_r32f(ctx: &GpuContext, texture: &wgpu::Texture, dims: [u32; 3], data: &[f32]) {
    write_texels(ctx, texture, dims, bytemuck::cast_slice(data));
}

/// The stored bricks into their atlas slots, one z layer of slots per write.
fn write_bricks(
    ctx: &GpuContext,
    atlas: &wgpu::Texture,
    bricks: &Bricks,
    slots: [u32; 3],
    format: AtlasFormat,
) {
    let [sx, sy, sz] = slots.map(|s| s as usize);
    let layer_dims = [sx * STORED, sy * STORED, STORED];
    let mut layer = vec![0f32; layer_dims[0] * layer_dims[1] * STORED];
    for lz in 0..sz {
        layer.fill(0.0);
        for s in lz * sx * sy..((lz + 1) * sx * sy).min(bricks.count()) {
            let (bx, by) = (s % sx, (s / sx) % sy);
            let brick = bricks.brick(s);
            for z in 0..STORED {
                for y in 0..STORED {
                    let row = &brick[STORED * (y + STORED * z)..][..STORED];
                    let at = bx * STORED + layer_dims[0] * (by * STORED + y + layer_dims[1] * z);
                    layer[at..at + STORED].copy_from_slice(row);
                }
            }
        }
        let halves: Vec<u16>;
        let bytes: &[u8] = match format {
            AtlasFormat::F32 => bytemuck::cast_slice(&layer),
            AtlasFormat::F16 => {
                halves = layer
                    .iter()
                    .map(|v| half::f16::from_f32(*v).to_bits())
                    .collect();
                bytemuck::cast_slice(&halves)
            }
        };
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: atlas,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: (lz * STORED) as u32,
                },
                aspect: wgpu::TextureAspect::All,
            },
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(layer_dims[0] as u32 * format.bytes() as u32),
                rows_per_image: Some(layer_dims[1] as u32),
            },
            wgpu::Extent3d {
                width: layer_dims[0] as u32,
                height: layer_dims[1] as u32,
                depth_or_array_layers: STORED as u32,
            },
        );
    }
}

/// Writes `data` (4-byte texels, x fastest) into level 0 of `texture` of `dims` texels.
fn write_texels(ctx: &GpuContext, texture: &wgpu::Texture, dims: [u32; 3], data: &[u8]) {
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(dims[0] * 4),
            rows_per_image: Some(dims[1]),
        },
        wgpu::Extent3d {
            width: dims[0],
            height: dims[1],
            depth_or_array_layers: dims[2],
        },
    );
}

/// A density grid the GPU medium is made from: dense, sparse, or a loaded volume of either.
pub trait MediumSource {
    /// Voxels per axis of its box.
    fn dims(&self) -> [usize; 3];
    /// Its bricks.
    fn bricks(&self) -> Bricks;
    /// How many bricks [`Self::bricks`] stores, where that is known without cutting them (a
    /// sparse grid's, [`Bricks::count_of_sparse`]); `None` for a dense grid, whose cutting is
    /// as quick as counting.
    fn stored_bricks(&self) -> Option<usize> {
        None
    }
    /// Where its box sits in the unit cube.
    fn placement(&self) -> Placement;
    /// A hash of its voxels: equal grids, equal keys.
    fn key(&self) -> u64;
}

impl MediumSource for DenseGrid {
    fn dims(&self) -> [usize; 3] {
        DenseGrid::dims(self)
    }
    fn bricks(&self) -> Bricks {
        Bricks::of_dense(self)
    }
    fn placement(&self) -> Placement {
        DenseGrid::placement(self)
    }
    fn key(&self) -> u64 {
        grid_key(self)
    }
}

impl MediumSource for SparseGrid {
    fn dims(&self) -> [usize; 3] {
        SparseGrid::dims(self)
    }
    fn bricks(&self) -> Bricks {
        Bricks::of_sparse(self)
    }
    fn stored_bricks(&self) -> Option<usize> {
        Some(Bricks::count_of_sparse(self))
    }
    fn placement(&self) -> Placement {
        SparseGrid::placement(self)
    }
    fn key(&self) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.axes()
            .steps()
            .map(|s| s.map(f64::to_bits))
            .hash(&mut h);
        for (origin, leaf) in self.leaves() {
            origin.hash(&mut h);
            bytemuck::cast_slice::<f32, u8>(&leaf.values[..]).hash(&mut h);
        }
        h.finish()
    }
}

impl MediumSource for Volume {
    fn dims(&self) -> [usize; 3] {
        Volume::dims(self)
    }
    fn bricks(&self) -> Bricks {
        match self {
            Volume::Dense(g) => g.bricks(),
            Volume::Sparse(g) => g.bricks(),
        }
    }
    fn stored_bricks(&self) -> Option<usize> {
        match self {
            Volume::Dense(g) => g.stored_bricks(),
            Volume::Sparse(g) => g.stored_bricks(),
        }
    }
    fn placement(&self) -> Placement {
        match self {
            Volume::Dense(g) => MediumSource::placement(g),
            Volume::Sparse(g) => MediumSource::placement(g),
        }
    }
    fn key(&self) -> u64 {
        match self {
            Volume::Dense(g) => MediumSource::key(g),
            Volume::Sparse(g) => MediumSource::key(g),
        }
    }
}

/// A hash of a grid's dimensions, voxel steps and values: equal grids, equal keys.
pub fn grid_key(grid: &DenseGrid) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    grid.dims().hash(&mut h);
    grid.axes()
        .steps()
        .map(|s| s.map(f64::to_bits))
        .hash(&mut h);
    bytemuck::cast_slice::<f32, u8>(grid.data()).hash(&mut h);
    h.finish()
}

impl VolumeGpu {
    /// Cuts `grid` into bricks, uploads the non-empty ones and builds its majorant grid.
    pub fn upload(
        ctx: &GpuContext,
        grid: &(impl MediumSource + ?Sized),
        majorant: Majorant,
    ) -> Result<VolumeGpu, RenderError> {
        Self::upload_keyed(ctx, grid, majorant, grid.key())
    }

    /// [`Self::upload`] of a grid whose [`MediumSource::key`] the caller has (hashing a big
    /// volume takes a while).
    pub(crate) fn upload_keyed(
        ctx: &GpuContext,
        grid: &(impl MediumSource + ?Sized),
        majorant: Majorant,
        key: u64,
    ) -> Result<VolumeGpu, RenderError> {
        let dims = grid.dims();
        let max_side = ctx.device.limits().max_texture_dimension_3d;
        if dims
            .iter()
            .any(|d| d.div_ceil(BRICK_SIDE as usize) > max_side as usize)
        {
            return Err(RenderError::InvalidParameter(format!(
                "the volume's box of {} x {} x {} voxels needs more than this adapter's {max_side} bricks of {BRICK_SIDE} per axis",
                dims[0], dims[1], dims[2]
            )));
        }
        let max_bytes = match ctx.adapter_info.device_type {
            wgpu::DeviceType::Cpu => CPU_ADAPTER_TEXTURE_BYTES,
            _ => u64::MAX,
        };
        if let Some(count) = grid.stored_bricks() {
            atlas_fits(count, max_side, max_bytes)?;
        }
        let bricks = grid.bricks();
        let dims = bricks.dims;
        let (slots, format) = atlas_for(&bricks, max_side, max_bytes)?;
        let (block, cells, maxima) = bricks.majorant_grid(majorant)?;
        let p = grid.placement();
        let atlas_dims = slots.map(|s| s * BRICK_STORED);
        let (atlas, index, majorant_tex) = ctx.checked("uploading the volume", || {
            let atlas = texture_3d(ctx, "density bricks", atlas_dims, format.texture());
            write_bricks(ctx, &atlas, &bricks, slots, format);
            let index = texture_3d(
                ctx,
                "density brick index",
                bricks.cells,
                wgpu::TextureFormat::R32Uint,
            );
            write_texels(
                ctx,
                &index,
                bricks.cells,
                bytemuck::cast_slice(&bricks.index),
            );
            (atlas, index, r32f_3d(ctx, "majorant grid", cells, &maxima))
        })?;
        let sampler = ctx.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("density (trilinear, clamp)"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        let bytes = bricks
            .gpu_bytes(block, max_side, format)
            .expect("the layout fits");
        Ok(VolumeGpu {
            atlas_view: atlas.create_view(&Default::default()),
            index_view: index.create_view(&Default::default()),
            sampler,
            majorant_view: majorant_tex.create_view(&Default::default()),
            key,
            majorant,
            bytes,
            bricks: bricks.count(),
            format,
            medium: MediumParams {
                grid_origin: p.origin,
                density_scale: 0.0,
                to_grid_x: p.to_grid[0],
                block: block as f32,
                to_grid_y: p.to_grid[1],
                max_track_steps: MAX_TRACK_STEPS,
                to_grid_z: p.to_grid[2],
                _pad0: 0,
                grid_dims: dims.map(|d| d as f32),
                _pad1: 0,
                majorant_dims: cells,
                _pad2: 0,
                brick_cells: bricks.cells,
                _pad3: 0,
                atlas_bricks: slots,
                _pad4: 0,
                inv_atlas_texels: atlas_dims.map(|d| 1.0 / d as f32),
                _pad5: 0,
            },
            placement: p,
        })
    }

    /// The medium's bind group at `density_scale`, shared by every pass that tracks through
    /// it.
    pub fn medium_group(&self, ctx: &GpuContext, density_scale: f32) -> Group {
        let params = ctx.uniform("medium params", &self.medium_params(density_scale));
        ctx.group(MediumBindings {
            atlas: &self.atlas_view,
            density_sampler: &self.sampler,
            majorant_tex: &self.majorant_view,
            medium: &params,
            brick_index: &self.index_view,
        })
    }

    /// The medium uniforms for a density scale.
    pub fn medium_params(&self, density_scale: f32) -> MediumParams {
        MediumParams {
            density_scale,
            ..self.medium
        }
    }

    /// Where its grid sits in the unit cube.
    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// The majorant it was uploaded with.
    pub fn majorant(&self) -> Majorant {
        self.majorant
    }

    /// The key of the grid it holds (see [`grid_key`]).
    pub fn key(&self) -> u64 {
        self.key
    }

    /// Voxels per axis.
    pub fn dims(&self) -> [u32; 3] {
        self.medium.grid_dims.map(|d| d as u32)
    }

    /// The atlas of stored bricks (r32float).
    pub(crate) fn atlas(&self) -> &wgpu::TextureView {
        &self.atlas_view
    }

    /// Bytes of GPU memory it holds (atlas, brick index, majorant grid).
    pub fn gpu_bytes(&self) -> u64 {
        self.bytes
    }

    /// Bricks stored in the atlas.
    pub fn stored_bricks(&self) -> usize {
        self.bricks
    }

    /// How the atlas stores densities.
    pub fn atlas_format(&self) -> AtlasFormat {
        self.format
    }
}

/// The majorant grid: for each cell of `block^3` grid voxels, the largest density the
/// trilinear field takes in it (the maximum over the cell's voxels and their one-voxel
/// neighbourhood, since interpolation reaches half a voxel beyond the cell's centres).
/// Returns the cell counts per axis and the maxima, x fastest.
pub fn majorant_grid(grid: &DenseGrid, block: usize) -> ([u32; 3], Vec<f32>) {
    let dims = grid.dims();
    let cells = dims.map(|d| d.div_ceil(block));
    let mut out = vec![0f32; cells[0] * cells[1] * cells[2]];
    // Separable max filter: first a running max over [i - 1, i + 1] per axis, then per cell.
    let data = grid.data();
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
    let mut dilated = data.to_vec();
    for axis in 0..3 {
        let src = dilated.clone();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let p = [x, y, z];
                    let mut m = src[idx(x, y, z)];
                    for off in [-1i64, 1] {
                        let q = p[axis] as i64 + off;
                        if q >= 0 && (q as usize) < dims[axis] {
                            let mut r = p;
                            r[axis] = q as usize;
                            m = m.max(src[idx(r[0], r[1], r[2])]);
                        }
                    }
                    dilated[idx(x, y, z)] = m;
                }
            }
        }
    }
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let c = (x / block) + cells[0] * ((y / block) + cells[1] * (z / block));
                out[c] = out[c].max(dilated[idx(x, y, z)]);
            }
        }
    }
    (cells.map(|c| c as u32), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::twin::trilinear_clamp;
    use mrpnn_volume::sparse::{leaf_origin, leaf_voxel};

    /// A grid with empty bricks, a partial last brick on every axis and density at its faces.
    fn grid() -> DenseGrid {
        let dims = [37, 20, 50];
        let mut data = vec![0f32; dims[0] * dims[1] * dims[2]];
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let blob = (x as f32 - 9.0).powi(2)
                        + (y as f32 - 6.0).powi(2)
                        + (z as f32 - 40.0).powi(2);
                    let v = (1.0 - blob / 60.0).max(0.0) + if x == 36 && z < 3 { 0.5 } else { 0.0 };
                    data[x + dims[0] * (y + dims[1] * z)] = v;
                }
            }
        }
        DenseGrid::new(dims, data).unwrap()
    }

    /// The bricks read as the dense grid does (trilinear, clamped to the edge), at voxel
    /// centres, corners, faces and random points; and they leave out the empty bricks.
    #[test]
    fn bricks_read_as_the_dense_grid() {
        let g = grid();
        let b = Bricks::of_dense(&g);
        assert!(
            b.count() < b.index.len(),
            "{} of {} stored",
            b.count(),
            b.index.len()
        );
        let dims = g.dims().map(|d| d as f32);
        let mut rng = mrpnn_testkit::Lcg(5);
        let mut points: Vec<[f32; 3]> = (0..20000)
            .map(|_| [0, 1, 2].map(|a| dims[a] * (rng.bits() % 10_000) as f32 / 9_999.0))
            .collect();
        points.extend([
            [0.0; 3],
            dims,
            [36.5, 0.2, 1.0],
            [16.0, 16.0, 32.0],
            [15.99, 4.0, 47.0],
        ]);
        for q in points {
            let (want, got) = (trilinear_clamp(&g, q), b.trilinear(q));
            assert!(
                (want - got).abs() <= 1e-6,
                "at {q:?}: dense {want}, bricks {got}"
            );
        }
    }

    /// Majorants from the bricks equal those from the dense grid, for every cell size the
    /// bricks allow and the global one.
    #[test]
    fn brick_majorants_are_the_dense_ones() {
        let g = grid();
        let b = Bricks::of_dense(&g);
        for block in [1u32, 2, 4, 8, 16] {
            assert_eq!(
                b.majorants(block),
                majorant_grid(&g, block as usize),
                "block {block}"
            );
        }
        // The global one: every cell holds the dense grid's one global cell's maximum.
        let (_, global) = majorant_grid(&g, 50);
        let (block, _, maxima) = b.majorant_grid(Majorant::Global).unwrap();
        assert_eq!(block, BRICK_SIDE);
        assert!(
            maxima.iter().all(|m| *m == global[0]),
            "{maxima:?} vs {global:?}"
        );
        assert!(b.majorant_grid(Majorant::Grid(3)).is_err());
    }

    #[test]
    fn a_sparse_grid_has_the_bricks_of_its_active_box() {
        let g = grid();
        let mut sparse = SparseGrid::from_dense(&g);
        // Moved off the leaf lattice's origin: the active box starts at (-13, 5, 100).
        let mut moved = SparseGrid::new([1.0; 3]).unwrap();
        let shift = [-13, 5, 100];
        for (o, leaf) in sparse.leaves() {
            for (i, v) in leaf.values.iter().enumerate() {
                if *v > 0.0 {
                    let p = leaf_voxel(*o, i);
                    let q = [0, 1, 2].map(|a| p[a] + shift[a]);
                    let origin = leaf_origin(q);
                    let mut l = moved.leaf(origin).cloned().unwrap_or(Leaf {
                        mask: [0; 8],
                        values: Box::new([0.0; 512]),
                    });
                    let j = leaf_index(q);
                    l.values[j] = *v;
                    l.mask[j >> 6] |= 1 << (j & 63);
                    moved.insert(origin, l).unwrap();
                }
            }
        }
        sparse = moved;
        // The dense grid cropped to its active box, where the sparse one's box lies.
        let cropped = SparseGrid::from_dense(&g).to_dense().unwrap();
        let (a, b) = (Bricks::of_sparse(&sparse), Bricks::of_dense(&cropped));
        assert_eq!((a.dims, a.cells, &a.index), (b.dims, b.cells, &b.index));
        assert!(a.stored == b.stored, "the stored texels differ");
        assert!(a.count() > 1);
        // Counted without cutting: the same, off the lattice and on it.
        assert_eq!(Bricks::count_of_sparse(&sparse), a.count());
        let on_lattice = SparseGrid::from_dense(&g);
        assert_eq!(
            Bricks::count_of_sparse(&on_lattice),
            Bricks::of_sparse(&on_lattice).count()
        );
        let e = atlas_fits(a.count(), 2048, 1).unwrap_err().to_string();
        assert!(
            e.contains(&format!("{} non-empty bricks", a.count())),
            "{e}"
        );
        assert!(atlas_fits(a.count(), 2048, u64::MAX).is_ok());
    }

    /// The atlas is f32 where it fits the adapter, f16 where only that fits, and otherwise an
    /// error that names the bricks, the bytes and the adapter's limits.
    #[test]
    fn the_atlas_is_f32_then_f16_then_a_clear_error() {
        let b = Bricks::of_dense(&grid());
        let f32_bytes = (atlas_layout(b.count(), 2048)
            .unwrap()
            .iter()
            .product::<u32>() as u64)
            * STORED_TEXELS as u64
            * 4;
        assert_eq!(atlas_for(&b, 2048, f32_bytes).unwrap().1, AtlasFormat::F32);
        assert_eq!(
            atlas_for(&b, 2048, f32_bytes - 1).unwrap().1,
            AtlasFormat::F16
        );
        let e = atlas_for(&b, 2048, f32_bytes / 2 - 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("{} non-empty bricks", b.count())) && e.contains("GB"),
            "{e}"
        );
        let e = atlas_for(&b, BRICK_STORED, u64::MAX)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 1 bricks"), "{e}");
    }

    #[test]
    fn half_float_densities_are_stored_half() {
        let g = grid();
        let halved: Vec<f32> = g
            .data()
            .iter()
            .map(|v| half::f16::from_f32(*v).to_f32())
            .collect();
        let half_grid = DenseGrid::new(g.dims(), halved).unwrap();
        let b = Bricks::of_dense(&half_grid);
        assert!(b.exact_in_f16() && !Bricks::of_dense(&g).exact_in_f16());
        assert_eq!(atlas_for(&b, 2048, u64::MAX).unwrap().1, AtlasFormat::F16);
    }

    #[test]
    fn atlas_layouts_hold_their_bricks_or_say_they_cannot() {
        for n in [0usize, 1, 7, 8, 9, 1000, 123_457] {
            let s = atlas_layout(n, 2048).unwrap();
            let cap = s.iter().map(|v| *v as usize).product::<usize>();
            assert!(
                cap >= n.max(1) && s.iter().all(|v| *v * BRICK_STORED <= 2048),
                "{n}: {s:?}"
            );
        }
        assert!(atlas_layout(114 * 113 * 113, 2048).is_none());
    }
}
