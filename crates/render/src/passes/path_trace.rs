//! The reference volumetric path tracer (`shaders/path_trace.wgsl`): progressive, unbiased up
//! to its bounce cap, with per-pixel standard errors. Stateless: a render takes a [`GpuScene`]
//! (it uses the volume only, no precomputed features).

use crate::bind::{GroupLayout, Kernel, Slot};
use crate::camera::{LightingUniform, ViewUniform};
use crate::environment::{ENVIRONMENT_GROUP, EnvironmentGpu};
use crate::passes::mrpnn::image_bytes;
use crate::volume::MEDIUM_GROUP;
use crate::{GpuContext, GpuScene, RenderError, RenderSettings, readback};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use std::time::Instant;

/// Group 1 of `path_trace.wgsl`: [`PathTraceParams`], the running mean, the running M2, the
/// work counters.
pub const PATH_TRACE_GROUP: GroupLayout = GroupLayout {
    module: "path_trace",
    group: 1,
    slots: &[
        Slot::Uniform,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
    ],
};

/// Uniforms of `path_trace.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct PathTraceParams {
    /// The camera, image and seed.
    pub view: ViewUniform,
    /// Sun, sky and optics.
    pub lighting: LightingUniform,
    /// Samples accumulated before this dispatch (each dispatch adds one).
    pub sample_index: u32,
    /// 1: environment next-event estimation with MIS; 0: escapes only.
    pub environment_nee: u32,
    /// Most scattering vertices per path.
    pub max_bounces: u32,
    /// Samples in this batch.
    pub batch_size: u32,
}

crate::gpu_struct!(
    PathTraceParams,
    "path_trace",
    "Params",
    [
        view,
        lighting,
        sample_index,
        environment_nee,
        max_bounces,
        batch_size
    ]
);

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

/// How the path tracer estimates light from the environment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EnvironmentSampling {
    /// At every scattering vertex a direction drawn from the map's distribution, combined by
    /// MIS (power heuristic) with the paths that escape toward it (the default).
    #[default]
    NextEventMis,
    /// Only escaped paths see the environment (unbiased too, noisier on peaked maps).
    EscapeOnly,
}

/// The compiled path-tracing kernel.
pub struct PathTracer {
    kernel: Kernel,
    accumulate: Kernel,
    environment: EnvironmentSampling,
}

/// Samples per batch for an image of `pixels` pixels: enough for [`PATHS_PER_DISPATCH`]
/// paths, at least 1, at most 64.
fn batch_capacity(pixels: u64) -> u32 {
    (PATHS_PER_DISPATCH as u64 / pixels).clamp(1, 64) as u32
}

/// Paths per dispatch we aim for: large enough to keep a GPU busy, small enough that progress
/// is reported often and a dispatch never runs for long on a software rasteriser.
const PATHS_PER_DISPATCH: u32 = 1 << 16;

impl PathTracer {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<PathTracer, RenderError> {
        Ok(PathTracer {
            kernel: ctx.kernel(
                "path_trace",
                "main",
                &[
                    Some(&MEDIUM_GROUP),
                    Some(&PATH_TRACE_GROUP),
                    Some(&ENVIRONMENT_GROUP),
                ],
            )?,
            accumulate: ctx.kernel("path_trace", "accumulate", &[None, Some(&PATH_TRACE_GROUP)])?,
            environment: EnvironmentSampling::default(),
        })
    }

    /// The same kernel estimating the environment's light with `sampling`.
    pub fn with_environment_sampling(self, sampling: EnvironmentSampling) -> PathTracer {
        PathTracer {
            environment: sampling,
            ..self
        }
    }

    /// Renders `sampling.spp` samples per pixel. `progress(done, total)` is called after each
    /// dispatch.
    pub fn render(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        settings: &RenderSettings,
        sampling: Sampling,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<ReferenceEstimate, RenderError> {
        if sampling.spp == 0 {
            return Err(RenderError::InvalidParameter(
                "0 samples per pixel: must be >= 1".into(),
            ));
        }
        let mut p = self.start(ctx, scene, settings, sampling.seed, sampling.jitter)?;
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
        scene: &GpuScene,
        settings: &RenderSettings,
        seed: u32,
        jitter: bool,
    ) -> Result<PathTraceProgress, RenderError> {
        let bytes = image_bytes(ctx, settings.width, settings.height)?;
        let pixels = bytes / 16;
        let (mean, m2) = ctx.checked("allocating the accumulation buffers", || {
            (
                ctx.storage_zeroed("accum mean", bytes),
                ctx.storage_zeroed("accum m2", bytes),
            )
        })?;
        let environment = EnvironmentGpu::for_settings(ctx, settings)?;
        let stats = ctx.storage_zeroed("path stats", 32);
        let batch_capacity = batch_capacity(pixels);
        let batch = ctx.checked("allocating the path batch", || {
            ctx.storage_zeroed("path batch", 16 * pixels * batch_capacity as u64)
        })?;
        let params = PathTraceParams {
            view: ViewUniform::new(settings, seed, jitter),
            lighting: LightingUniform::new(settings),
            sample_index: 0,
            environment_nee: (self.environment == EnvironmentSampling::NextEventMis) as u32,
            max_bounces: settings.max_bounces,
            batch_size: 1,
        };
        Ok(PathTraceProgress {
            params,
            pixels,
            samples: 0,
            mean,
            m2,
            stats,
            batch,
            batch_capacity,
            groups: [
                scene.medium_group(ctx, settings.density_scale),
                environment.group,
            ],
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
        ctx.queue.write_buffer(&p.stats, 0, &[0u8; 32]);
        let mut encoder = ctx.encoder();
        let [medium, environment] = &p.groups;
        // Batches of one path per invocation (see path_trace.wgsl's `main`), each followed by
        // the pass that adds them to the running means in sample order.
        let mut done = 0;
        while done < samples.max(1) {
            let n = (samples.max(1) - done).min(p.batch_capacity);
            p.params.sample_index = p.samples + done;
            p.params.batch_size = n;
            let uniform = ctx.uniform("path trace params", &p.params);
            let io = ctx.bind_group(
                &PATH_TRACE_GROUP,
                &[
                    uniform.as_entire_binding(),
                    p.mean.as_entire_binding(),
                    p.m2.as_entire_binding(),
                    p.stats.as_entire_binding(),
                    p.batch.as_entire_binding(),
                ],
            );
            let (w, h) = (p.params.view.width, p.params.view.height);
            self.kernel.encode(
                &mut encoder,
                &[Some(medium), Some(&io), Some(environment)],
                [w, h, n],
            );
            self.accumulate
                .encode(&mut encoder, &[None, Some(&io)], [w * h, 1, 1]);
            done += n;
        }
        ctx.submit("the path tracing pass", encoder)?;
        let s = readback::read_buffer_u32(ctx, &p.stats, 32)?;
        p.totals.paths += s[0] as u64;
        p.totals.vertices += s[1] as u64;
        p.totals.lookups += s[2] as u64;
        p.totals.bounce_capped += s[3] as u64;
        p.totals.step_capped += s[4] as u64;
        p.samples += samples.max(1);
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
    batch: wgpu::Buffer,
    batch_capacity: u32,
    groups: [wgpu::BindGroup; 2],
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
        let (w, h) = (self.params.view.width, self.params.view.height);
        let mean_data = readback::read_buffer_f32(ctx, &self.mean, bytes)?;
        let m2_data = readback::read_buffer_f32(ctx, &self.m2, bytes)?;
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
