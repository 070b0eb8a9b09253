//! The reference volumetric path tracer (`shaders/reference/path_trace.wgsl`): progressive,
//! unbiased up to its bounce cap, with per-pixel standard errors. Stateless: a render takes a
//! [`GpuScene`] and brings what it uses up to date (the volume and the lights, no precomputed
//! features).

use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::Kernel;
use crate::gpu::readback;
use crate::shared::camera::{LightingUniform, ViewUniform, accumulation_bytes};
use crate::shared::counters::{WORK_COUNTER_BYTES, WorkCounter, WorkCounts};
use crate::shared::lights::LightsBindings;
use crate::shared::medium::MediumBindings;
use crate::{GpuContext, GpuScene, Products, RenderError, RenderSettings, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use web_time::Instant;

bind_group! {
    /// The path tracer's own bindings (`reference/path_trace.wgsl`).
    pub struct PathTraceBindings in "reference/path_trace" as Pass {
        /// [`PathTraceParams`].
        params: Uniform,
        /// The running mean (vec4 per pixel).
        accum_mean: StorageReadWrite,
        /// The running M2 (Welford).
        accum_m2: StorageReadWrite,
        /// The work counters ([`WorkCounter`]).
        stats: StorageReadWrite,
        /// One batch's paths.
        batch: StorageReadWrite,
    }
}

/// Uniforms of `reference/path_trace.wgsl`.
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
    "reference/path_trace",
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
        let module = wgsl::compose("reference/path_trace")?;
        Ok(PathTracer {
            kernel: ctx.kernel(
                &module,
                "main",
                &[
                    MediumBindings::layout(),
                    LightsBindings::layout(),
                    PathTraceBindings::layout(),
                ],
            )?,
            accumulate: ctx.kernel(&module, "accumulate", &[PathTraceBindings::layout()])?,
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

    /// Renders `sampling.spp` samples per pixel (`scene` brought up to date for `settings`
    /// first). `progress(done, total)` is called after each dispatch.
    pub fn render(
        &self,
        ctx: &GpuContext,
        scene: &mut GpuScene,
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
        let per_dispatch = batch_capacity(p.pixels);
        while p.samples < sampling.spp {
            let n = per_dispatch.min(sampling.spp - p.samples);
            self.advance(ctx, &mut p, n)?;
            progress(p.samples, sampling.spp);
        }
        p.estimate(ctx)
    }

    /// Starts a progressive render with no samples yet, after bringing `scene`'s lights up to
    /// date for `settings` ([`GpuScene::prepare`] for [`Products::Reference`]).
    pub fn start(
        &self,
        ctx: &GpuContext,
        scene: &mut GpuScene,
        settings: &RenderSettings,
        seed: u32,
        jitter: bool,
    ) -> Result<PathTraceProgress, RenderError> {
        let bytes = accumulation_bytes(ctx, settings.width, settings.height)?;
        scene.prepare(ctx, settings, Products::Reference)?;
        let pixels = bytes / size_of::<[f32; 4]>() as u64;
        let (mean, m2) = ctx.checked("allocating the accumulation buffers", || {
            (
                ctx.storage_zeroed("accum mean", bytes),
                ctx.storage_zeroed("accum m2", bytes),
            )
        })?;
        let stats = ctx.storage_zeroed("path stats", WORK_COUNTER_BYTES);
        let batch_capacity = batch_capacity(pixels);
        let batch = ctx.checked("allocating the path batch", || {
            ctx.storage_zeroed("path batch", bytes * batch_capacity as u64)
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
            medium: scene.medium_group(ctx, settings.density_scale),
            lights: scene.lights_group()?.clone(),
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
        ctx.queue
            .write_buffer(&p.stats, 0, &[0u8; WORK_COUNTER_BYTES as usize]);
        let mut encoder = ctx.encoder();
        // Batches of one path per invocation (see path_trace.wgsl's `main`), each followed by
        // the pass that adds them to the running means in sample order.
        let mut done = 0;
        while done < samples.max(1) {
            let n = (samples.max(1) - done).min(p.batch_capacity);
            p.params.sample_index = p.samples + done;
            p.params.batch_size = n;
            let uniform = ctx.uniform("path trace params", &p.params);
            let io = ctx.group(PathTraceBindings {
                params: &uniform,
                accum_mean: &p.mean,
                accum_m2: &p.m2,
                stats: &p.stats,
                batch: &p.batch,
            });
            let (w, h) = (p.params.view.width, p.params.view.height);
            self.kernel
                .encode(&mut encoder, &[&p.medium, &p.lights, &io], [w, h, n]);
            self.accumulate.encode(&mut encoder, &[&io], [w * h, 1, 1]);
            done += n;
        }
        ctx.submit("the path tracing pass", encoder)?;
        let s = WorkCounts::read(ctx, &p.stats)?;
        p.totals.paths += s.get(WorkCounter::Paths);
        p.totals.vertices += s.get(WorkCounter::Vertices);
        p.totals.lookups += s.get(WorkCounter::Lookups);
        p.totals.bounce_capped += s.get(WorkCounter::BounceCapped);
        p.totals.step_capped += s.get(WorkCounter::StepCapped);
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
    medium: Group,
    lights: Group,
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
        let bytes = self.pixels * size_of::<[f32; 4]>() as u64;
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
