//! A density grid on the GPU: the full-resolution density texture with its sampler, and the
//! majorant grid that Monte Carlo passes use to skip empty space.

use crate::params::MediumParams;
use crate::{GpuContext, RenderError, cpu};
use mrpnn_volume::DenseGrid;
use std::hash::{Hash, Hasher};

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
    pub(crate) density: wgpu::Texture,
    pub(crate) density_view: wgpu::TextureView,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) majorant_view: wgpu::TextureView,
    pub(crate) key: u64,
    pub(crate) resample: crate::params::ResampleParams,
    medium: MediumParams,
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
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &t,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytemuck::cast_slice(data),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(dims[0] * 4),
            rows_per_image: Some(dims[1]),
        },
        size,
    );
    t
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
        let (cells, maxima) = cpu::majorant_grid(grid, block);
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
            resample: crate::params::ResampleParams::for_grid(grid),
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

    /// Bind-group entries 0-3 of `medium.wgsl` (density, sampler, majorant grid, `medium`
    /// uniform), shared by every pass that tracks through the medium.
    pub fn medium_entries<'a>(&'a self, medium: &'a wgpu::Buffer) -> [wgpu::BindGroupEntry<'a>; 4] {
        [
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&self.density_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&self.sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&self.majorant_view),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: medium.as_entire_binding(),
            },
        ]
    }

    /// The medium uniforms for a density scale.
    pub fn medium_params(&self, density_scale: f32) -> MediumParams {
        MediumParams {
            density_scale,
            ..self.medium
        }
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
