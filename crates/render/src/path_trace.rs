//! The reference volumetric path tracer (`shaders/path_trace.wgsl`): progressive, unbiased up
//! to its bounce cap, with per-pixel standard errors.

use crate::params::PathTraceParams;
use crate::{GpuContext, RenderError, RenderSettings, VolumeGpu, shaders};
use mrpnn_imaging::Image;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Work counters of one render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathTraceStats {
    /// Paths traced (pixels times samples).
    pub paths: u64,
    /// Scattering vertices.
    pub vertices: u64,
    /// Density lookups (tentative collisions of delta and ratio tracking).
    pub lookups: u64,
    /// Paths that reached the bounce cap (energy beyond it is dropped).
    pub bounce_capped: u64,
    /// Tracked rays stopped by the per-ray step cap (should be 0).
    pub step_capped: u64,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// A progressive estimate: the mean image and the variance of that mean per pixel.
#[derive(Clone, Debug)]
pub struct ReferenceEstimate {
    /// Mean radiance per pixel.
    pub image: Image,
    /// Estimated variance of each pixel's mean (its standard error squared).
    pub variance_of_mean: Image,
    /// Samples per pixel.
    pub samples: u32,
    /// Work done.
    pub stats: PathTraceStats,
}

/// How many samples, from which random stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampling {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the random stream (different seeds give independent estimates).
    pub seed: u32,
    /// Jitter each sample inside its pixel (antialiasing); off samples pixel centres.
    pub jitter: bool,
}

/// The compiled path-tracing pipeline.
pub struct PathTracer {
    pipeline: wgpu::ComputePipeline,
}

/// Paths per dispatch we aim for: large enough to keep a GPU busy, small enough that progress
/// is reported often and a dispatch never runs for long on a software rasteriser.
const PATHS_PER_DISPATCH: u32 = 1 << 16;

impl PathTracer {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext) -> Result<PathTracer, RenderError> {
        Ok(PathTracer {
            pipeline: ctx.compute_pipeline("path_trace", &shaders::path_trace(), "main")?,
        })
    }

    /// Renders `sampling.spp` samples per pixel. `progress(done, total)` is called after each
    /// dispatch.
    pub fn render(
        &self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
        settings: &RenderSettings,
        sampling: Sampling,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<ReferenceEstimate, RenderError> {
        if sampling.spp == 0 {
            return Err(RenderError::InvalidParameter(
                "0 samples per pixel: must be >= 1".into(),
            ));
        }
        let mut p = self.start(ctx, volume, settings, sampling.seed, sampling.jitter)?;
        let per_dispatch = (PATHS_PER_DISPATCH as u64 / p.pixels).clamp(1, 64) as u32;
        while p.samples < sampling.spp {
            let n = per_dispatch.min(sampling.spp - p.samples);
            self.advance(ctx, &mut p, n)?;
            progress(p.samples, sampling.spp);
        }
        p.estimate(ctx)
    }

    /// Starts a progressive render with no samples yet.
    pub fn start(
        &self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
        settings: &RenderSettings,
        seed: u32,
        jitter: bool,
    ) -> Result<PathTraceProgress, RenderError> {
        let (w, h) = (settings.width, settings.height);
        if w == 0 || h == 0 {
            return Err(RenderError::InvalidParameter(format!(
                "{w} x {h} pixels: both must be >= 1"
            )));
        }
        let pixels = w as u64 * h as u64;
        let bytes = pixels * 16;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(RenderError::InvalidParameter(format!(
                "{w} x {h} pixels need {bytes} bytes of accumulation buffer; this adapter allows {limit}"
            )));
        }
        let zeros = vec![0u8; bytes as usize];
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
        let make = |label| {
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: &zeros,
                    usage: storage,
                })
        };
        let (mean, m2) = ctx.checked("allocating the accumulation buffers", || {
            (make("accum mean"), make("accum m2"))
        })?;
        let stats = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("path stats"),
            size: 32,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let stats_read = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("path stats readback"),
            size: 32,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("path trace params"),
            size: std::mem::size_of::<PathTraceParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let medium = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("medium params"),
                contents: bytemuck::bytes_of(&volume.medium_params(settings.density_scale)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("path trace"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                volume.medium_entries(&medium).to_vec(),
                vec![
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: mean.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: m2.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 7,
                        resource: stats.as_entire_binding(),
                    },
                ],
            ]
            .concat(),
        });
        let c = settings.camera;
        let params = PathTraceParams {
            cam_origin: c.origin,
            width: w,
            cam_forward: c.forward,
            height: h,
            cam_right: c.right,
            sample_index: 0,
            cam_up: c.up,
            samples_per_dispatch: 1,
            sun_dir: settings.sun_direction,
            g: settings.g,
            sun_intensity: settings.sun_intensity,
            max_bounces: settings.max_bounces,
            sky: settings.sky,
            seed,
            albedo: settings.albedo,
            jitter: jitter as u32,
        };
        Ok(PathTraceProgress {
            params,
            pixels,
            samples: 0,
            mean,
            m2,
            stats,
            stats_read,
            uniform,
            _medium: medium,
            bind_group,
            totals: PathTraceStats::default(),
            started: Instant::now(),
        })
    }

    /// Adds `samples` samples per pixel (one dispatch) and waits for them.
    pub fn advance(
        &self,
        ctx: &GpuContext,
        p: &mut PathTraceProgress,
        samples: u32,
    ) -> Result<(), RenderError> {
        p.params.sample_index = p.samples;
        p.params.samples_per_dispatch = samples.max(1);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&p.params));
        ctx.queue.write_buffer(&p.stats, 0, &[0u8; 32]);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &p.bind_group, &[]);
            pass.dispatch_workgroups(p.params.width.div_ceil(8), p.params.height.div_ceil(8), 1);
        }
        enc.copy_buffer_to_buffer(&p.stats, 0, &p.stats_read, 0, 32);
        ctx.checked("the path tracing pass", || ctx.queue.submit([enc.finish()]))?;
        let slice = p.stats_read.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        ctx.wait()?;
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(format!("map stats: {e}")))?;
            let s: &[u32] = bytemuck::cast_slice(&view);
            p.totals.paths += s[0] as u64;
            p.totals.vertices += s[1] as u64;
            p.totals.lookups += s[2] as u64;
            p.totals.bounce_capped += s[3] as u64;
            p.totals.step_capped += s[4] as u64;
        }
        p.stats_read.unmap();
        p.samples += p.params.samples_per_dispatch;
        Ok(())
    }
}

/// A progressive path-traced render in flight: its accumulation buffers and counters.
pub struct PathTraceProgress {
    params: PathTraceParams,
    pixels: u64,
    samples: u32,
    mean: wgpu::Buffer,
    m2: wgpu::Buffer,
    stats: wgpu::Buffer,
    stats_read: wgpu::Buffer,
    uniform: wgpu::Buffer,
    _medium: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    totals: PathTraceStats,
    started: Instant,
}

impl PathTraceProgress {
    /// Samples per pixel so far.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// The running mean radiance (vec4 per pixel), for display passes.
    pub fn mean_buffer(&self) -> &wgpu::Buffer {
        &self.mean
    }

    /// Reads the estimate back.
    pub fn estimate(&self, ctx: &GpuContext) -> Result<ReferenceEstimate, RenderError> {
        let bytes = self.pixels * 16;
        let (w, h) = (self.params.width, self.params.height);
        let mean_data = crate::readback::read_buffer_f32(ctx, &self.mean, bytes)?;
        let m2_data = crate::readback::read_buffer_f32(ctx, &self.m2, bytes)?;
        let mut stats = self.totals;
        stats.seconds = self.started.elapsed().as_secs_f64();
        let n = self.samples as f32;
        let to_image = |data: &[f32], f: &dyn Fn(f32) -> f32| Image {
            width: w,
            height: h,
            pixels: data
                .chunks_exact(4)
                .map(|p| [f(p[0]), f(p[1]), f(p[2])])
                .collect(),
        };
        let denom = if self.samples > 1 {
            n * (n - 1.0)
        } else {
            f32::INFINITY
        };
        Ok(ReferenceEstimate {
            image: to_image(&mean_data, &|v| v),
            variance_of_mean: to_image(&m2_data, &|v| v.max(0.0) / denom),
            samples: self.samples,
            stats,
        })
    }
}
