//! A density grid on the GPU: the full-resolution density texture with its sampler, and the
//! majorant grid that Monte Carlo passes use to skip empty space; together the medium of
//! `shaders/shared/medium.wgsl` ([`MediumBindings`]).

use crate::gpu::bind::{Group, bind_group};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use mrpnn_volume::DenseGrid;
use std::hash::{Hash, Hasher};

bind_group! {
    /// The medium every Monte Carlo pass tracks through (`shared/medium.wgsl`).
    pub struct MediumBindings in "shared/medium" as Medium {
        /// The full-resolution density.
        density_tex: Texture3d,
        /// Its trilinear, clamp-to-edge sampler.
        density_sampler: Sampler,
        /// The majorant grid (maxima of coarse cells).
        majorant_tex: Texture3d,
        /// [`MediumParams`].
        medium: Uniform,
    }
}

/// Uniforms of `shared/medium.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MediumParams {
    /// Minimum corner of the grid's box in the unit cube.
    pub box_min: [f32; 3],
    /// Extinction per unit density, per unit length.
    pub density_scale: f32,
    /// Size of the grid's box.
    pub box_size: [f32; 3],
    /// Grid voxels per majorant cell along each axis.
    pub block: f32,
    /// Grid voxels per axis.
    pub grid_dims: [f32; 3],
    /// Cap on cell steps plus tentative collisions per tracked ray.
    pub max_track_steps: u32,
    /// Majorant cells per axis.
    pub majorant_dims: [u32; 3],
    /// Padding.
    pub _pad: u32,
}

crate::gpu_struct!(
    MediumParams,
    "shared/medium",
    "MediumParams",
    [
        box_min,
        density_scale,
        box_size,
        block,
        grid_dims,
        max_track_steps,
        majorant_dims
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

/// The density texture, sampler and majorant grid of one volume.
pub struct VolumeGpu {
    density: wgpu::Texture,
    pub(crate) density_view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    majorant_view: wgpu::TextureView,
    key: u64,
    medium: MediumParams,
    majorant: Majorant,
}

fn r32f_3d(ctx: &GpuContext, label: &str, dims: [u32; 3], data: &[f32]) -> wgpu::Texture {
    let size = wgpu::Extent3d {
        width: dims[0],
        height: dims[1],
        depth_or_array_layers: dims[2],
    };
    let t = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    write_r32f(ctx, &t, dims, data);
    t
}

/// Writes `data` (x fastest, then y, then z) into level 0 of the R32Float `texture` of `dims`
/// texels (depth 1 for a 2D texture); the texture needs `COPY_DST`.
pub(crate) fn write_r32f(ctx: &GpuContext, texture: &wgpu::Texture, dims: [u32; 3], data: &[f32]) {
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytemuck::cast_slice(data),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(dims[0] * size_of::<f32>() as u32),
            rows_per_image: Some(dims[1]),
        },
        wgpu::Extent3d {
            width: dims[0],
            height: dims[1],
            depth_or_array_layers: dims[2],
        },
    );
}

/// A hash of a grid's dimensions, voxel size and values: equal grids, equal keys.
pub fn grid_key(grid: &DenseGrid) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    grid.dims().hash(&mut h);
    grid.voxel_size().map(f64::to_bits).hash(&mut h);
    bytemuck::cast_slice::<f32, u8>(grid.data()).hash(&mut h);
    h.finish()
}

impl VolumeGpu {
    /// Uploads `grid` and builds its majorant grid.
    pub fn upload(
        ctx: &GpuContext,
        grid: &DenseGrid,
        majorant: Majorant,
    ) -> Result<VolumeGpu, RenderError> {
        let dims = grid.dims();
        let block = match majorant {
            Majorant::Grid(n) if n >= 1 => n as usize,
            Majorant::Grid(_) => {
                return Err(RenderError::InvalidParameter(
                    "majorant cell size must be >= 1".into(),
                ));
            }
            Majorant::Global => *dims.iter().max().expect("3 axes"),
        };
        let (cells, maxima) = majorant_grid(grid, block);
        let key = grid_key(grid);
        let p = grid.placement();
        let (density, majorant_tex) = ctx.checked("uploading the volume", || {
            (
                r32f_3d(
                    ctx,
                    "density (full resolution)",
                    dims.map(|d| d as u32),
                    grid.data(),
                ),
                r32f_3d(ctx, "majorant grid", cells, &maxima),
            )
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
        Ok(VolumeGpu {
            density_view: density.create_view(&Default::default()),
            density,
            sampler,
            majorant_view: majorant_tex.create_view(&Default::default()),
            key,
            majorant,
            medium: MediumParams {
                box_min: p.min,
                density_scale: 0.0,
                box_size: p.size(),
                block: block as f32,
                grid_dims: dims.map(|d| d as f32),
                max_track_steps: MAX_TRACK_STEPS,
                majorant_dims: cells,
                _pad: 0,
            },
        })
    }

    /// The medium's bind group at `density_scale`, shared by every pass that tracks through
    /// it.
    pub fn medium_group(&self, ctx: &GpuContext, density_scale: f32) -> Group {
        let params = ctx.uniform("medium params", &self.medium_params(density_scale));
        ctx.group(MediumBindings {
            density_tex: &self.density_view,
            density_sampler: &self.sampler,
            majorant_tex: &self.majorant_view,
            medium: &params,
        })
    }

    /// The medium uniforms for a density scale.
    pub fn medium_params(&self, density_scale: f32) -> MediumParams {
        MediumParams {
            density_scale,
            ..self.medium
        }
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

    /// The full-resolution density texture (r32float).
    pub fn density_texture(&self) -> &wgpu::Texture {
        &self.density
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
