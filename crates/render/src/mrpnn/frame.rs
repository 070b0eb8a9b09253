//! One MRPNN frame (algorithm.md section 6), read top to bottom in
//! [`NeuralKernel::record_band`]: `mrpnn/track.wgsl` (camera rays, collisions, direct light,
//! and a queue of the collisions the network must see), `mrpnn/chunk_args.wgsl` (the queue's
//! chunks), then per chunk `mrpnn/gather.wgsl`, `mrpnn/network_pass.wgsl` and
//! `mrpnn/resolve.wgsl` (the network's term into each pixel's running mean), dispatched
//! indirectly so that whole workgroups of collisions evaluate the network together; one submit
//! per band of rows. [`NeuralKernel`] holds the compiled kernels, [`MrpnnProgress`] a
//! progressive render's buffers and bind groups, made once at [`NeuralKernel::start`].

use super::descriptor::{Gather, Lookups};
use super::network::{NetworkParams, NetworkPass, NetworkWeights, Precision};
use super::queue::{self, ChunkArgs, Queue};
use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::{Dispatch, Kernel};
use crate::gpu::readback;
use crate::gpu::recorder::{PassTimes, Recorder};
use crate::mrpnn::descriptor::GatherParams;
use crate::mrpnn::layout::QueueCounter;
use crate::shared::camera::{LightingUniform, ViewUniform, accumulation_bytes};
use crate::shared::lights::LightsBindings;
use crate::shared::medium::MediumBindings;
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, RenderSettings, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use std::sync::Arc;

/// Whether the network runs (MRPNN) or is forced to zero (single scattering only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NetworkMode {
    /// The full method.
    Enabled,
    /// S_ms = 0: only the single scattering term remains (the baseline of the oracle test).
    SingleScatterOnly,
}

/// What the MRPNN kernels are compiled with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KernelOptions {
    /// How the descriptor gather reads the feature textures.
    pub lookups: Lookups,
    /// The network's arithmetic.
    pub precision: Precision,
}

/// The compiled MRPNN kernels (render and point mode).
pub struct NeuralKernel {
    lookups: Lookups,
    pub(crate) track: Kernel,
    pub(crate) args: Kernel,
    pub(crate) gather: Gather,
    pub(crate) network: NetworkPass,
    pub(crate) resolve: Kernel,
    /// The queue of the last render started, for the next one of the same size: its buffers
    /// are scratch, and a fresh one costs its first frame the zeroing of its records (on
    /// lavapipe, about that frame's time again).
    spare_queue: std::sync::Mutex<Option<Arc<Queue>>>,
}

impl NeuralKernel {
    /// Compiles the kernels with the default options.
    pub fn new(ctx: &GpuContext) -> Result<NeuralKernel, RenderError> {
        Self::with_options(ctx, KernelOptions::default())
    }

    /// Compiles the kernels with `options`.
    pub fn with_options(
        ctx: &GpuContext,
        options: KernelOptions,
    ) -> Result<NeuralKernel, RenderError> {
        let gather = Gather::with_lookups(ctx, options.lookups)?;
        let network = NetworkPass::with_shape(ctx, options.precision.shape_on(ctx))?;
        // The chunks' indirect arguments are counted in workgroups of the gather's width.
        debug_assert_eq!(
            gather.kernel().workgroup_width(),
            network.kernel().workgroup_width()
        );
        Ok(NeuralKernel {
            lookups: gather.lookups(),
            track: ctx.kernel(
                &wgsl::compose("mrpnn/track")?,
                "main",
                &[
                    MediumBindings::layout(),
                    LightsBindings::layout(),
                    TrackBindings::layout(),
                ],
            )?,
            args: queue::args_kernel(ctx)?,
            gather,
            network,
            resolve: ctx.kernel(
                &wgsl::compose("mrpnn/resolve")?,
                "main",
                &[LightsBindings::layout(), ResolveBindings::layout()],
            )?,
            spare_queue: Default::default(),
        })
    }

    /// A queue for `capacity` queries: the spare one if it has that capacity and no render
    /// holds it any more (its counters cleared), else a new one, kept as the spare.
    fn queue_for(&self, ctx: &GpuContext, capacity: u32) -> Result<Arc<Queue>, RenderError> {
        let mut spare = self.spare_queue.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(q) = spare.as_ref()
            && q.capacity() == capacity
            && Arc::strong_count(q) == 1
        {
            q.clear_counters(ctx);
            return Ok(q.clone());
        }
        // On the web wgpu's handles are neither Send nor Sync, and the page has one thread.
        #[cfg_attr(target_arch = "wasm32", allow(clippy::arc_with_non_send_sync))]
        let q = Arc::new(Queue::new(ctx, capacity)?);
        *spare = Some(q.clone());
        Ok(q)
    }

    /// Uploads checked `weights` in the form this kernel's network reads.
    pub fn upload_weights(&self, ctx: &GpuContext, weights: &mrpnn_nn::Weights) -> NetworkWeights {
        NetworkWeights::upload_for(ctx, weights, self.network.shape())
    }

    /// The network's shape (whether it runs in f16, how it reads its weights).
    pub fn network_shape(&self) -> super::network::shape::Shape {
        self.network.shape()
    }

    /// What the kernels were compiled with, e.g. "exact lookups, f32 generated/network_textures".
    pub fn describe(&self) -> String {
        let shape = self.network.shape();
        format!(
            "{} lookups, {} {}",
            self.lookups,
            if shape.half { "f16" } else { "f32" },
            shape.module()
        )
    }
}

bind_group! {
    /// The track pass's own bindings (`mrpnn/track.wgsl`).
    pub struct TrackBindings in "mrpnn/track" as Pass {
        /// [`FrameParams`].
        params: Uniform,
        /// The running mean radiance (vec4 per pixel).
        accum: StorageReadWrite,
        /// The queue's queries.
        queries: StorageReadWrite,
        /// The queue's counters.
        counters: StorageReadWrite,
    }
}

bind_group! {
    /// The resolve pass's own bindings (`mrpnn/resolve.wgsl`).
    pub struct ResolveBindings in "mrpnn/resolve" as Pass {
        /// [`FrameParams`].
        params: Uniform,
        /// The chunk's [`super::queue::ChunkParams`].
        chunk: Uniform,
        /// The queue's counters (its length).
        query_count: Storage,
        /// The queue's queries.
        queries: Storage,
        /// The chunk's network outputs.
        s_ms: Storage,
        /// The running mean radiance.
        accum: StorageReadWrite,
    }
}

/// `FrameParams` of `mrpnn/frame.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameParams {
    /// The camera, image and seed.
    pub view: ViewUniform,
    /// Sun, sky and optics.
    pub lighting: LightingUniform,
    /// Frames accumulated before this one.
    pub frame: u32,
    /// 1: queue collisions for the network; 0: single scattering only.
    pub network_enabled: u32,
    /// First row of the band this frame's passes render.
    pub row_offset: u32,
    /// Rows in the band.
    pub row_count: u32,
}

crate::gpu_struct!(
    FrameParams,
    "mrpnn/frame",
    "FrameParams",
    [
        view,
        lighting,
        frame,
        network_enabled,
        row_offset,
        row_count
    ]
);

/// The passes of a frame, by the names they are recorded (and timed) under.
pub mod pass {
    /// Camera rays, delta tracking, the shadow rays, the queue (`mrpnn/track.wgsl`).
    pub const TRACK: &str = "track";
    /// The chunks' dispatch arguments (`mrpnn/chunk_args.wgsl`).
    pub const CHUNKS: &str = "chunks";
    /// The descriptors (`mrpnn/gather.wgsl`).
    pub const GATHER: &str = "gather";
    /// The network (`mrpnn/network_pass.wgsl`).
    pub const NETWORK: &str = "network";
    /// The network's term into the running means (`mrpnn/resolve.wgsl`).
    pub const RESOLVE: &str = "resolve";
}

/// Where one MRPNN frame's time goes (ms per pass, summed over chunks), and how it was
/// measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameBreakdown {
    /// [`pass::TRACK`].
    pub track_ms: f64,
    /// [`pass::CHUNKS`].
    pub chunks_ms: f64,
    /// [`pass::GATHER`].
    pub gather_ms: f64,
    /// [`pass::NETWORK`].
    pub network_ms: f64,
    /// [`pass::RESOLVE`].
    pub resolve_ms: f64,
    /// Collisions the network evaluated.
    pub queries: u32,
    /// GPU timestamps (true) or wall clock around each pass and its wait (false).
    pub gpu_timestamps: bool,
}

impl FrameBreakdown {
    fn new(times: &PassTimes, queries: u32) -> FrameBreakdown {
        let ms = |name| times.ms(name).unwrap_or(0.0);
        FrameBreakdown {
            track_ms: ms(pass::TRACK),
            chunks_ms: ms(pass::CHUNKS),
            gather_ms: ms(pass::GATHER),
            network_ms: ms(pass::NETWORK),
            resolve_ms: ms(pass::RESOLVE),
            queries,
            gpu_timestamps: times.gpu_timestamps,
        }
    }

    /// The whole frame, ms.
    pub fn total_ms(&self) -> f64 {
        self.track_ms + self.chunks_ms + self.gather_ms + self.network_ms + self.resolve_ms
    }
}

/// One chunk's bind groups.
struct ChunkGroups {
    gather: Group,
    network: Group,
    resolve: Group,
}

/// A progressive MRPNN render in flight: its buffers, bind groups and frame count.
pub struct MrpnnProgress {
    params: FrameParams,
    uniform: wgpu::Buffer,
    accum: wgpu::Buffer,
    queue: Arc<Queue>,
    args: ChunkArgs,
    medium: Group,
    lights: Group,
    features: Group,
    weights: Group,
    track: Group,
    chunks: Vec<ChunkGroups>,
    bytes: u64,
    next_row: u32,
}

impl MrpnnProgress {
    /// Frames accumulated.
    pub fn frames(&self) -> u32 {
        self.params.frame
    }

    /// Rows of the frame in progress still to render (its height at a frame boundary).
    pub fn rows_left(&self) -> u32 {
        self.params.view.height - self.next_row
    }

    /// The running mean radiance (vec4 per pixel), for display passes.
    pub fn mean_buffer(&self) -> &wgpu::Buffer {
        &self.accum
    }

    /// Network evaluations so far (pixels whose camera ray hit the lit medium, summed over
    /// frames); a read-back, so call it rarely.
    pub fn network_evaluations(&self, ctx: &GpuContext) -> Result<u64, RenderError> {
        Ok(self.queue.read_counter(ctx, QueueCounter::Evaluations)? as u64)
    }

    /// Reads the mean image back.
    pub fn image(&self, ctx: &GpuContext) -> Result<Image, RenderError> {
        let data = readback::read_buffer_f32(ctx, &self.accum, self.bytes)?;
        Ok(self.image_of(data))
    }

    /// [`Self::image`] without blocking (for a page, whose GPU answers between its tasks).
    pub async fn image_async(&self, ctx: &GpuContext) -> Result<Image, RenderError> {
        let data = readback::read_buffer_f32_async(ctx, &self.accum, self.bytes).await?;
        Ok(self.image_of(data))
    }

    fn image_of(&self, data: Vec<f32>) -> Image {
        Image {
            width: self.params.view.width,
            height: self.params.view.height,
            pixels: data.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect(),
        }
    }
}

impl NeuralKernel {
    /// Renders `frames` frames of 1 sample per pixel and returns their mean. `scene` must be
    /// prepared for `settings` ([`GpuScene::prepare`]).
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        weights: &NetworkWeights,
        settings: &RenderSettings,
        frames: u32,
        seed: u32,
        mode: NetworkMode,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<Image, RenderError> {
        if frames == 0 {
            return Err(RenderError::InvalidParameter(
                "0 frames: must be >= 1".into(),
            ));
        }
        let mut p = self.start(ctx, scene, weights, settings, seed, mode)?;
        for frame in 0..frames {
            self.advance(ctx, &mut p, 1)?;
            progress(frame + 1, frames);
        }
        p.image(ctx)
    }

    /// Starts a progressive render with no frames yet (`scene` as for [`Self::render`]): the
    /// buffers and every bind group of its frames.
    pub fn start(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        weights: &NetworkWeights,
        settings: &RenderSettings,
        seed: u32,
        mode: NetworkMode,
    ) -> Result<MrpnnProgress, RenderError> {
        let (w, h) = (settings.width, settings.height);
        let bytes = accumulation_bytes(ctx, w, h)?;
        self.network.check(weights)?;
        let params = FrameParams {
            view: ViewUniform::new(settings, seed, true),
            lighting: LightingUniform::new(settings),
            frame: 0,
            network_enabled: (mode == NetworkMode::Enabled) as u32,
            row_offset: 0,
            row_count: h,
        };
        let uniform = ctx.uniform("frame params", &params);
        let accum = ctx.checked("allocating the accumulation buffer", || {
            ctx.storage_zeroed("mrpnn accumulation", bytes)
        })?;
        // A collision queues a pair (sun, sky) when both light it.
        let queue = self.queue_for(ctx, 2 * w * h)?;
        let args = ChunkArgs::new(ctx, &queue, self.gather.kernel().workgroup_width());
        let track = ctx.group(TrackBindings {
            params: &uniform,
            accum: &accum,
            queries: &queue.queries,
            counters: &queue.counters,
        });
        let gather = self.gather.groups(
            ctx,
            &queue,
            &GatherParams::new(&FeatureInputs::of(settings), settings.albedo)?,
        );
        let network = self.network.groups(
            ctx,
            &queue,
            &NetworkParams {
                albedo: settings.albedo,
                record_albedo: 0,
            },
        );
        let chunks = gather
            .into_iter()
            .zip(network)
            .zip(&queue.chunks)
            .map(|((gather, network), chunk)| ChunkGroups {
                gather,
                network,
                resolve: ctx.group(ResolveBindings {
                    params: &uniform,
                    chunk,
                    query_count: &queue.counters,
                    queries: &queue.queries,
                    s_ms: &queue.s_ms,
                    accum: &accum,
                }),
            })
            .collect();
        Ok(MrpnnProgress {
            params,
            uniform,
            accum,
            medium: scene.medium_group(ctx, settings.density_scale),
            lights: scene.lights_group()?.clone(),
            features: scene.features_group()?.clone(),
            weights: weights.group().clone(),
            track,
            chunks,
            queue,
            args,
            bytes,
            next_row: 0,
        })
    }

    /// Records one band of rows of the frame in progress: the whole MRPNN frame when the band
    /// is the image.
    fn record_band(&self, rec: &mut Recorder, p: &MrpnnProgress) {
        p.queue.clear_length(rec.encoder());
        rec.dispatch(
            pass::TRACK,
            &self.track,
            &[&p.medium, &p.lights, &p.track],
            Dispatch::Covering([p.params.view.width, p.params.row_count, 1]),
        );
        if p.params.network_enabled == 0 {
            return;
        }
        rec.dispatch(
            pass::CHUNKS,
            &self.args,
            &[&p.args.group],
            Dispatch::Covering([p.args.chunks, 1, 1]),
        );
        for (c, chunk) in p.chunks.iter().enumerate() {
            let at = Dispatch::Indirect(&p.args.buffer, ChunkArgs::offset(c));
            let gather = [&p.features, &p.lights, &chunk.gather];
            rec.dispatch(pass::GATHER, self.gather.kernel(), &gather, at);
            let network = [&p.weights, &chunk.network];
            rec.dispatch(pass::NETWORK, self.network.kernel(), &network, at);
            rec.dispatch(
                pass::RESOLVE,
                &self.resolve,
                &[&p.lights, &chunk.resolve],
                at,
            );
        }
    }

    /// Records and submits the next `rows` rows (at least one) with `rec`; the frame counts as
    /// done once its last row is in.
    fn submit_band<'c>(
        &self,
        ctx: &'c GpuContext,
        mut rec: Recorder<'c>,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<PassTimes, RenderError> {
        let h = p.params.view.height;
        p.params.row_offset = p.next_row;
        p.params.row_count = rows.clamp(1, h - p.next_row);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&p.params));
        self.record_band(&mut rec, p);
        let times = rec.submit("the MRPNN frame")?;
        p.next_row += p.params.row_count;
        if p.next_row >= h {
            p.next_row = 0;
            p.params.frame += 1;
        }
        Ok(times)
    }

    /// Adds `frames` frames and waits for them (one submit per frame, one wait).
    pub fn advance(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        frames: u32,
    ) -> Result<(), RenderError> {
        for _ in 0..frames {
            let rows = p.params.view.height;
            self.submit_band(ctx, Recorder::new(ctx), p, rows)?;
        }
        ctx.wait()
    }

    /// Renders the next `rows` rows of the frame in progress (at least one) and waits. Lets a
    /// UI spend a bounded time per refresh; the image equals that of whole-frame rendering.
    pub fn advance_rows(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        self.submit_band(ctx, Recorder::new(ctx), p, rows)?;
        ctx.wait()
    }

    /// Renders one more whole frame of `p` and says where its time went (see
    /// [`crate::gpu::recorder`] for how). The frame counts like any other.
    pub fn profile_frame(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
    ) -> Result<FrameBreakdown, RenderError> {
        if p.next_row != 0 {
            return Err(RenderError::InvalidParameter(
                "profile_frame needs a frame boundary (a band is in progress)".into(),
            ));
        }
        let rows = p.params.view.height;
        let times = self.submit_band(ctx, Recorder::timed(ctx)?, p, rows)?;
        let queries = p.queue.read_counter(ctx, QueueCounter::Length)?;
        Ok(FrameBreakdown::new(&times, queries))
    }
}
