//! The precomputed features of spec section 2 on the GPU, each a cache keyed by its inputs:
//! density mips (key: the volume), transmittance fields (key: mips, light direction, density
//! scale), phase LUT (key: g). [`PrecomputedFeatures::update`] rebuilds only what changed and
//! reports it; [`RebuildCounts`] counts every rebuild (tests use it to prove caching).

use crate::params::{PhaseLutParams, TransmittanceParams, phase_lut_nodes};
use crate::volume_gpu::VolumeGpu;
use crate::{GpuContext, RenderError, readback, shaders, spec};
use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

/// The scene parameters the features depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureInputs {
    /// Direction toward the light (normalised here; must be finite and non-zero).
    pub light: [f32; 3],
    /// Extinction per unit density and unit-cube length (`eps`); finite, >= 0.
    pub density_scale: f32,
    /// Henyey-Greenstein asymmetry, -1 < g < 1.
    pub g: f32,
}

impl FeatureInputs {
    /// Checks the ranges and returns the unit light direction.
    pub fn validate(&self) -> Result<[f32; 3], RenderError> {
        let [x, y, z] = self.light;
        let len = (x * x + y * y + z * z).sqrt();
        if !len.is_finite() || len < 1e-20 {
            return Err(RenderError::InvalidParameter(format!(
                "light direction {:?} must be finite and non-zero",
                self.light
            )));
        }
        if !self.density_scale.is_finite() || self.density_scale < 0.0 {
            return Err(RenderError::InvalidParameter(format!(
                "density_scale {} must be finite and >= 0",
                self.density_scale
            )));
        }
        if !(self.g > -1.0 && self.g < 1.0) {
            return Err(RenderError::InvalidParameter(format!(
                "g {} must lie strictly between -1 and 1",
                self.g
            )));
        }
        Ok([x / len, y / len, z / len])
    }
}

/// How many times each feature has been built since creation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RebuildCounts {
    /// Density mip chain builds.
    pub density_mips: u32,
    /// Transmittance field builds.
    pub transmittance_fields: u32,
    /// Phase LUT builds.
    pub phase_lut: u32,
}

/// Wall time of each pass that ran in one call (`None`: cache hit, not rebuilt).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// The density mips pass.
    pub density_mips: Option<Duration>,
    /// The transmittance fields pass.
    pub transmittance_fields: Option<Duration>,
    /// The phase LUT pass.
    pub phase_lut: Option<Duration>,
}

impl PassTimes {
    fn merge(self, other: PassTimes) -> PassTimes {
        PassTimes {
            density_mips: other.density_mips.or(self.density_mips),
            transmittance_fields: other.transmittance_fields.or(self.transmittance_fields),
            phase_lut: other.phase_lut.or(self.phase_lut),
        }
    }

    /// One line for a status bar, e.g. `rebuilt phase LUT (12.3 ms)` or `nothing rebuilt`.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = [
            ("density mips", self.density_mips),
            ("transmittance fields", self.transmittance_fields),
            ("phase LUT", self.phase_lut),
        ]
        .iter()
        .filter_map(|(n, t)| t.map(|t| format!("{n} ({:.1} ms)", t.as_secs_f64() * 1e3)))
        .collect();
        if parts.is_empty() {
            "nothing rebuilt".into()
        } else {
            format!("rebuilt {}", parts.join(", "))
        }
    }
}

struct Pipelines {
    resample: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    transmittance: wgpu::ComputePipeline,
    phase_lut: wgpu::ComputePipeline,
}

#[derive(Clone, Copy, PartialEq)]
struct TransmittanceKey {
    volume: u64,
    light: [u32; 3],
    density_scale: u32,
}

/// The GPU textures of spec section 2 and the passes that fill them.
pub struct PrecomputedFeatures {
    pipelines: Pipelines,
    mips: wgpu::Texture,
    transmittance: wgpu::Texture,
    phase_lut: wgpu::Texture,
    lut_nodes: wgpu::Buffer,
    volume_key: Option<u64>,
    transmittance_key: Option<TransmittanceKey>,
    lut_key: Option<u32>,
    counts: RebuildCounts,
}

fn cube_texture(ctx: &GpuContext, label: &str, res: u32, levels: u32) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: res,
            height: res,
            depth_or_array_layers: res,
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn level_view(t: &wgpu::Texture, level: u32) -> wgpu::TextureView {
    t.create_view(&wgpu::TextureViewDescriptor {
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

fn groups(n: u32, size: u32) -> u32 {
    n.div_ceil(size)
}

impl PrecomputedFeatures {
    /// Compiles the passes and allocates the feature textures (about 83 MiB).
    pub fn new(ctx: &GpuContext) -> Result<PrecomputedFeatures, RenderError> {
        let mips_src = shaders::density_mips();
        let pipelines = Pipelines {
            resample: ctx.compute_pipeline(
                "density_mips/resample_level0",
                &mips_src,
                "resample_level0",
            )?,
            reduce: ctx.compute_pipeline("density_mips/reduce", &mips_src, "reduce")?,
            transmittance: ctx.compute_pipeline(
                "transmittance_fields",
                &shaders::transmittance_fields(),
                "main",
            )?,
            phase_lut: ctx.compute_pipeline("phase_lut", &shaders::phase_lut(), "main")?,
        };
        let (mips, transmittance, phase_lut, lut_nodes) =
            ctx.checked("allocating the feature textures", || {
                let mips =
                    cube_texture(ctx, "density mips", spec::MIP0_RESOLUTION, spec::MIP_LEVELS);
                let transmittance = cube_texture(
                    ctx,
                    "transmittance fields",
                    spec::TRANSMITTANCE_RESOLUTION,
                    spec::TRANSMITTANCE_LEVELS,
                );
                let phase_lut = ctx.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("phase LUT"),
                    size: wgpu::Extent3d {
                        width: spec::PHASE_LUT_RESOLUTION,
                        height: spec::PHASE_LUT_RESOLUTION,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::R32Float,
                    usage: wgpu::TextureUsages::STORAGE_BINDING
                        | wgpu::TextureUsages::TEXTURE_BINDING
                        | wgpu::TextureUsages::COPY_SRC,
                    view_formats: &[],
                });
                let lut_nodes = ctx
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("phase LUT quadrature nodes"),
                        contents: bytemuck::cast_slice(&phase_lut_nodes()),
                        usage: wgpu::BufferUsages::STORAGE,
                    });
                (mips, transmittance, phase_lut, lut_nodes)
            })?;
        Ok(PrecomputedFeatures {
            pipelines,
            mips,
            transmittance,
            phase_lut,
            lut_nodes,
            volume_key: None,
            transmittance_key: None,
            lut_key: None,
            counts: RebuildCounts::default(),
        })
    }

    /// How many times each feature has been built.
    pub fn counts(&self) -> RebuildCounts {
        self.counts
    }

    /// Forgets every cache key, so the next calls rebuild everything (for benchmarks).
    pub fn invalidate(&mut self) {
        self.volume_key = None;
        self.transmittance_key = None;
        self.lut_key = None;
    }

    /// Rebuilds the density mips from `volume`, unless they were built from the same grid.
    pub fn set_volume(
        &mut self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
    ) -> Result<PassTimes, RenderError> {
        let key = volume.key;
        if self.volume_key == Some(key) {
            return Ok(PassTimes::default());
        }
        let start = Instant::now();
        let params = volume.resample;
        let uniform = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("resample params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let level0 = level_view(&self.mips, 0);
            let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("resample"),
                layout: &self.pipelines.resample.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&volume.density_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&level0),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: uniform.as_entire_binding(),
                    },
                ],
            });
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipelines.resample);
            pass.set_bind_group(0, &bg, &[]);
            let g = groups(spec::MIP0_RESOLUTION, 4);
            pass.dispatch_workgroups(g, g, g);
        }
        for level in 1..spec::MIP_LEVELS {
            let finer = level_view(&self.mips, level - 1);
            let coarser = level_view(&self.mips, level);
            let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("reduce"),
                layout: &self.pipelines.reduce.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&finer),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(&coarser),
                    },
                ],
            });
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipelines.reduce);
            pass.set_bind_group(0, &bg, &[]);
            let g = groups(spec::level_resolution(spec::MIP0_RESOLUTION, level), 4);
            pass.dispatch_workgroups(g, g, g);
        }
        ctx.checked("the density mips pass", || ctx.queue.submit([enc.finish()]))?;
        ctx.wait()?;
        self.volume_key = Some(key);
        self.transmittance_key = None;
        self.counts.density_mips += 1;
        Ok(PassTimes {
            density_mips: Some(start.elapsed()),
            ..Default::default()
        })
    }

    /// Rebuilds the transmittance fields and the phase LUT where their inputs changed.
    /// Needs a volume ([`Self::set_volume`]) first.
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        inputs: &FeatureInputs,
    ) -> Result<PassTimes, RenderError> {
        let light = inputs.validate()?;
        let volume = self.volume_key.ok_or_else(|| {
            RenderError::InvalidParameter("no volume loaded (call set_volume first)".into())
        })?;
        let mut times = PassTimes::default();
        let key = TransmittanceKey {
            volume,
            light: light.map(f32::to_bits),
            density_scale: inputs.density_scale.to_bits(),
        };
        if self.transmittance_key != Some(key) {
            times = times.merge(self.build_transmittance(ctx, light, inputs.density_scale)?);
            self.transmittance_key = Some(key);
        }
        if self.lut_key != Some(inputs.g.to_bits()) {
            times = times.merge(self.build_phase_lut(ctx, inputs.g)?);
            self.lut_key = Some(inputs.g.to_bits());
        }
        Ok(times)
    }

    fn build_transmittance(
        &mut self,
        ctx: &GpuContext,
        light: [f32; 3],
        density_scale: f32,
    ) -> Result<PassTimes, RenderError> {
        let start = Instant::now();
        let mips_view = self.mips.create_view(&Default::default());
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        for level in 0..spec::TRANSMITTANCE_LEVELS {
            let params = TransmittanceParams::new(light, density_scale, level);
            let uniform = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("transmittance params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let out = level_view(&self.transmittance, level);
            let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("transmittance"),
                layout: &self.pipelines.transmittance.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&mips_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&out),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: uniform.as_entire_binding(),
                    },
                ],
            });
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipelines.transmittance);
            pass.set_bind_group(0, &bg, &[]);
            let g = groups(
                spec::level_resolution(spec::TRANSMITTANCE_RESOLUTION, level),
                4,
            );
            pass.dispatch_workgroups(g, g, g);
        }
        ctx.checked("the transmittance fields pass", || {
            ctx.queue.submit([enc.finish()])
        })?;
        ctx.wait()?;
        self.counts.transmittance_fields += 1;
        Ok(PassTimes {
            transmittance_fields: Some(start.elapsed()),
            ..Default::default()
        })
    }

    fn build_phase_lut(&mut self, ctx: &GpuContext, g: f32) -> Result<PassTimes, RenderError> {
        let start = Instant::now();
        let uniform = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("phase LUT params"),
                contents: bytemuck::bytes_of(&PhaseLutParams::new(g)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let view = self.phase_lut.create_view(&Default::default());
        let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("phase LUT"),
            layout: &self.pipelines.phase_lut.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.lut_nodes.as_entire_binding(),
                },
            ],
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipelines.phase_lut);
            pass.set_bind_group(0, &bg, &[]);
            let n = groups(spec::PHASE_LUT_RESOLUTION, 8);
            pass.dispatch_workgroups(n, n, 1);
        }
        ctx.checked("the phase LUT pass", || ctx.queue.submit([enc.finish()]))?;
        ctx.wait()?;
        self.counts.phase_lut += 1;
        Ok(PassTimes {
            phase_lut: Some(start.elapsed()),
            ..Default::default()
        })
    }

    /// The density mips: r32float, 256^3, 9 levels.
    pub fn mips_texture(&self) -> &wgpu::Texture {
        &self.mips
    }

    /// The transmittance fields: r32float, 128^3, 8 levels.
    pub fn transmittance_texture(&self) -> &wgpu::Texture {
        &self.transmittance
    }

    /// The phase LUT: r32float, 512^2 (x: cosine, y: half-angle).
    pub fn phase_lut_texture(&self) -> &wgpu::Texture {
        &self.phase_lut
    }

    /// Reads density mip `level` back (x fastest), for tests and tools.
    pub fn read_density_mip(&self, ctx: &GpuContext, level: u32) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.mips, level)
    }

    /// Reads transmittance level `level` back (x fastest), for tests and tools.
    pub fn read_transmittance(
        &self,
        ctx: &GpuContext,
        level: u32,
    ) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.transmittance, level)
    }

    /// Reads every feature back (for the CPU descriptor twin in tests and tools).
    pub fn read_all(&self, ctx: &GpuContext) -> Result<crate::cpu::FeatureData, RenderError> {
        Ok(crate::cpu::FeatureData {
            mips: (0..spec::MIP_LEVELS)
                .map(|l| self.read_density_mip(ctx, l))
                .collect::<Result<_, _>>()?,
            transmittance: (0..spec::TRANSMITTANCE_LEVELS)
                .map(|l| self.read_transmittance(ctx, l))
                .collect::<Result<_, _>>()?,
            phase_lut: self.read_phase_lut(ctx)?,
        })
    }

    /// Reads the phase LUT back (index `i + 512 * j`), for tests and tools.
    pub fn read_phase_lut(&self, ctx: &GpuContext) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.phase_lut, 0)
    }
}
