//! The MRPNN renderer of algorithm.md section 6. A frame is five passes in one submit:
//! `mrpnn_track.wgsl` (camera rays, collisions, direct light, and a queue of the collisions the
//! network must see), `dispatch_args.wgsl` (the queue's chunks), then per chunk
//! `descriptor_gather.wgsl`, `network_pass.wgsl` and `mrpnn_resolve.wgsl` (the network's term
//! into each pixel's running mean), dispatched indirectly so that whole workgroups of
//! collisions evaluate the network together. Point mode runs the same gather and network passes
//! on given points. Stateless: a render takes a [`GpuScene`] and the [`NetworkWeights`].

use super::descriptor::{Gather, GatherParams, Lookups, record_descriptor};
use super::network::{NetworkParams, NetworkPass, NetworkWeights, Precision};
use super::queue::{ChunkArgs, PointQuery, Queue, args_kernel};
use crate::bind::{Dispatch, GroupLayout, Kernel, Slot};
use crate::camera::{LightingUniform, ViewUniform};
use crate::environment::ENVIRONMENT_GROUP;
use crate::volume::MEDIUM_GROUP;
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, RenderSettings, readback};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use mrpnn_nn::Descriptor;

/// Group 1 of `mrpnn_track.wgsl`: [`FrameParams`], the accumulation, the queue, its counters.
pub const TRACK_GROUP: GroupLayout = GroupLayout {
    module: "mrpnn_track",
    group: 1,
    slots: &[
        Slot::Uniform,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
        Slot::Storage,
    ],
};

/// Group 0 of `mrpnn_resolve.wgsl`: [`FrameParams`], the chunk, the queue's count, the queue,
/// the chunk's outputs, the accumulation.
pub const RESOLVE_GROUP: GroupLayout = GroupLayout {
    module: "mrpnn_resolve",
    group: 0,
    slots: &[
        Slot::Uniform,
        Slot::Uniform,
        Slot::Storage,
        Slot::Storage,
        Slot::Storage,
        Slot::StorageReadWrite,
        Slot::Uniform,
    ],
};

/// `FrameParams` of `mrpnn_frame.wgsl`.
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
    "mrpnn_frame",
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

/// What the kernel computed at one query point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The stencil features (g and gamma filled from the settings and the query).
    pub descriptor: Descriptor,
    /// Decoded S_ms per channel.
    pub s_ms: [f32; 3],
}

/// Whether the network runs (MRPNN) or is forced to zero (single scattering only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NetworkMode {
    /// The full method.
    Enabled,
    /// S_ms = 0: only the single scattering term remains (the baseline of the oracle test).
    SingleScatterOnly,
}

/// The passes of a frame, for its timing breakdown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Track,
    Chunks,
    Gather,
    Network,
    Resolve,
}

/// Where one MRPNN frame's time goes (ms per pass kind, summed over chunks), and how it was
/// measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameBreakdown {
    /// Camera rays, delta tracking, the shadow ray, the queue (`mrpnn_track.wgsl`).
    pub track_ms: f64,
    /// The chunks' dispatch arguments (`dispatch_args.wgsl`).
    pub chunks_ms: f64,
    /// The descriptors (`descriptor_gather.wgsl`).
    pub gather_ms: f64,
    /// The network (`network_pass.wgsl`).
    pub network_ms: f64,
    /// The network's term into the running means (`mrpnn_resolve.wgsl`).
    pub resolve_ms: f64,
    /// Collisions the network evaluated.
    pub queries: u32,
    /// GPU timestamps (true) or wall clock around each pass and its wait (false).
    pub gpu_timestamps: bool,
}

impl FrameBreakdown {
    /// The whole frame, ms.
    pub fn total_ms(&self) -> f64 {
        self.track_ms + self.chunks_ms + self.gather_ms + self.network_ms + self.resolve_ms
    }

    fn add(&mut self, part: Part, ms: f64) {
        match part {
            Part::Track => self.track_ms += ms,
            Part::Chunks => self.chunks_ms += ms,
            Part::Gather => self.gather_ms += ms,
            Part::Network => self.network_ms += ms,
            Part::Resolve => self.resolve_ms += ms,
        }
    }
}

/// Timestamps around each pass of a frame being profiled.
struct Timer {
    set: wgpu::QuerySet,
    parts: Vec<Part>,
}

/// A progressive MRPNN render in flight: its buffers, bind groups and frame count.
pub struct MrpnnProgress {
    params: FrameParams,
    uniform: wgpu::Buffer,
    accum: wgpu::Buffer,
    queue: Queue,
    args: ChunkArgs,
    medium: wgpu::BindGroup,
    track: wgpu::BindGroup,
    environment: wgpu::BindGroup,
    descriptor: wgpu::BindGroup,
    weights: wgpu::BindGroup,
    /// Per chunk: gather, network and resolve groups.
    chunks: Vec<[wgpu::BindGroup; 3]>,
    bytes: u64,
    next_row: u32,
}

impl MrpnnProgress {
    /// Frames accumulated.
    pub fn frames(&self) -> u32 {
        self.params.frame
    }

    /// The running mean radiance (vec4 per pixel), for display passes.
    pub fn mean_buffer(&self) -> &wgpu::Buffer {
        &self.accum
    }

    /// Network evaluations so far (pixels whose camera ray hit the lit medium, summed over
    /// frames); a read-back, so call it rarely.
    pub fn network_evaluations(&self, ctx: &GpuContext) -> Result<u64, RenderError> {
        let v = readback::read_buffer_u32(ctx, &self.queue.counters, 8)?;
        Ok(v[1] as u64)
    }

    /// Reads the mean image back.
    pub fn image(&self, ctx: &GpuContext) -> Result<Image, RenderError> {
        let data = readback::read_buffer_f32(ctx, &self.accum, self.bytes)?;
        Ok(Image {
            width: self.params.view.width,
            height: self.params.view.height,
            pixels: data.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect(),
        })
    }
}

/// The compiled MRPNN kernels (render and point mode).
pub struct NeuralKernel {
    lookups: Lookups,
    track: Kernel,
    args: Kernel,
    gather: Gather,
    network: NetworkPass,
    resolve: Kernel,
}

/// Checks an image size against the adapter's storage buffer limit; returns its vec4 bytes.
pub(crate) fn image_bytes(ctx: &GpuContext, w: u32, h: u32) -> Result<u64, RenderError> {
    if w == 0 || h == 0 {
        return Err(RenderError::InvalidParameter(format!(
            "{w} x {h} pixels: both must be >= 1"
        )));
    }
    let bytes = w as u64 * h as u64 * 16;
    let limit = ctx.device.limits().max_storage_buffer_binding_size;
    if bytes > limit {
        return Err(RenderError::InvalidParameter(format!(
            "{w} x {h} pixels need {bytes} bytes of accumulation buffer; this adapter allows {limit}"
        )));
    }
    Ok(bytes)
}

/// What the MRPNN kernels are compiled with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KernelOptions {
    /// How the descriptor gather reads the feature textures.
    pub lookups: Lookups,
    /// The network's arithmetic.
    pub precision: Precision,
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
        Ok(NeuralKernel {
            lookups: options.lookups,
            track: ctx.kernel(
                "mrpnn_track",
                "main",
                &[
                    Some(&MEDIUM_GROUP),
                    Some(&TRACK_GROUP),
                    Some(&ENVIRONMENT_GROUP),
                ],
            )?,
            args: args_kernel(ctx)?,
            gather: Gather::with_lookups(ctx, options.lookups)?,
            network: NetworkPass::with_shape(ctx, options.precision.shape_on(ctx))?,
            resolve: ctx.kernel("mrpnn_resolve", "main", &[Some(&RESOLVE_GROUP)])?,
        })
    }

    /// Uploads checked `weights` in the form this kernel's network reads.
    pub fn upload_weights(&self, ctx: &GpuContext, weights: &mrpnn_nn::Weights) -> NetworkWeights {
        NetworkWeights::upload_for(ctx, weights, self.network.shape())
    }

    /// The network's shape (whether it runs in f16, how it reads its weights).
    pub fn network_shape(&self) -> crate::network_code::Shape {
        self.network.shape()
    }

    /// What the kernels were compiled with, e.g. "exact lookups, f32 network_textures".
    pub fn describe(&self) -> String {
        let shape = self.network.shape();
        format!(
            "{} lookups, {} {}",
            self.lookups,
            if shape.half { "f16" } else { "f32" },
            shape.module()
        )
    }

    /// Renders `frames` frames of 1 sample per pixel and returns their mean. `scene`'s
    /// features must be up to date for `settings` ([`GpuScene::prepare`]).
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

    /// Starts a progressive render with no frames yet (features as for [`Self::render`]).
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
        let bytes = image_bytes(ctx, w, h)?;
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
        let queue = Queue::new(ctx, 2 * w * h)?;
        let args = ChunkArgs::new(ctx, &queue, self.gather.kernel().workgroup_width());
        debug_assert_eq!(
            self.gather.kernel().workgroup_width(),
            self.network.kernel().workgroup_width()
        );
        let track = ctx.bind_group(
            &TRACK_GROUP,
            &[
                uniform.as_entire_binding(),
                accum.as_entire_binding(),
                queue.queries.as_entire_binding(),
                queue.counters.as_entire_binding(),
                scene.light_slots()?.as_entire_binding(),
            ],
        );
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
        let light_slots = scene.light_slots()?;
        let chunks = gather
            .into_iter()
            .zip(network)
            .zip(&queue.chunks)
            .map(|((g, n), chunk)| {
                let resolve = ctx.bind_group(
                    &RESOLVE_GROUP,
                    &[
                        uniform.as_entire_binding(),
                        chunk.as_entire_binding(),
                        queue.counters.as_entire_binding(),
                        queue.queries.as_entire_binding(),
                        queue.s_ms.as_entire_binding(),
                        accum.as_entire_binding(),
                        light_slots.as_entire_binding(),
                    ],
                );
                [g, n, resolve]
            })
            .collect();
        Ok(MrpnnProgress {
            params,
            uniform,
            accum,
            medium: scene.medium_group(ctx, settings.density_scale),
            track,
            environment: scene.environment_group()?.clone(),
            descriptor: scene.descriptor_group()?.clone(),
            weights: weights.group().clone(),
            chunks,
            queue,
            args,
            bytes,
            next_row: 0,
        })
    }

    /// Adds `frames` frames and waits for them (one submit per frame, one wait).
    pub fn advance(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        frames: u32,
    ) -> Result<(), RenderError> {
        for _ in 0..frames {
            self.submit_rows(ctx, p, p.params.view.height)?;
        }
        ctx.wait()
    }

    /// Renders the next `rows` rows of the frame in progress (at least one) and waits; the
    /// frame counts as done once its last row is rendered. Lets a UI spend a bounded time per
    /// refresh; the image equals that of whole-frame rendering.
    pub fn advance_rows(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        self.submit_rows(ctx, p, rows)?;
        ctx.wait()
    }

    /// Encodes and submits one band's passes (see the module docs).
    fn submit_rows(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        self.begin_band(ctx, p, rows);
        let mut encoder = ctx.encoder();
        self.encode_band(&mut encoder, p, &mut |encoder, _| {
            let _ = encoder;
            None
        });
        ctx.submit("the MRPNN frame", encoder)?;
        self.end_band(p);
        Ok(())
    }

    fn begin_band(&self, ctx: &GpuContext, p: &mut MrpnnProgress, rows: u32) {
        let h = p.params.view.height;
        p.params.row_offset = p.next_row;
        p.params.row_count = rows.clamp(1, h - p.next_row);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&p.params));
    }

    fn end_band(&self, p: &mut MrpnnProgress) {
        p.next_row += p.params.row_count;
        if p.next_row >= p.params.view.height {
            p.next_row = 0;
            p.params.frame += 1;
        }
    }

    /// Encodes a band's passes; `time(encoder, part)` gives each pass its timestamp writes.
    fn encode_band<'t>(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        p: &MrpnnProgress,
        time: &mut dyn FnMut(
            &mut wgpu::CommandEncoder,
            Part,
        ) -> Option<wgpu::ComputePassTimestampWrites<'t>>,
    ) {
        encoder.clear_buffer(&p.queue.counters, 0, Some(4));
        let t = time(encoder, Part::Track);
        self.track.encode_timed(
            encoder,
            &[Some(&p.medium), Some(&p.track), Some(&p.environment)],
            Dispatch::Covering([p.params.view.width, p.params.row_count, 1]),
            t,
        );
        if p.params.network_enabled == 1 {
            let t = time(encoder, Part::Chunks);
            p.args.encode(&self.args, encoder, t);
            for (c, [gather, network, resolve]) in p.chunks.iter().enumerate() {
                let at = Dispatch::Indirect(&p.args.buffer, c as u64 * 12);
                let t = time(encoder, Part::Gather);
                self.gather.kernel().encode_timed(
                    encoder,
                    &[None, Some(&p.descriptor), None, Some(gather)],
                    at,
                    t,
                );
                let t = time(encoder, Part::Network);
                self.network.kernel().encode_timed(
                    encoder,
                    &[None, None, Some(&p.weights), Some(network)],
                    at,
                    t,
                );
                let t = time(encoder, Part::Resolve);
                self.resolve.encode_timed(encoder, &[Some(resolve)], at, t);
            }
        }
    }

    /// Renders one more whole frame of `p` and says where its time went: GPU timestamps around
    /// every pass on a GPU that has them; else (and on lavapipe, whose timestamps do not wait for
    /// a dispatch to finish) wall clock around each pass in a submit of its own, with its wait.
    /// The frame counts like any other.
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
        ctx.wait()?;
        self.begin_band(ctx, p, p.params.view.height);
        let mut out = FrameBreakdown::default();
        let timestamps = ctx
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
            && ctx.adapter_info.device_type != wgpu::DeviceType::Cpu;
        if timestamps {
            let passes = 2 + 3 * p.chunks.len() as u32;
            let timer = Timer {
                set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("frame timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2 * passes,
                }),
                parts: Vec::new(),
            };
            let set = &timer.set;
            let mut parts = timer.parts;
            let mut encoder = ctx.encoder();
            self.encode_band(&mut encoder, p, &mut |_, part| {
                let i = 2 * parts.len() as u32;
                parts.push(part);
                Some(wgpu::ComputePassTimestampWrites {
                    query_set: set,
                    beginning_of_pass_write_index: Some(i),
                    end_of_pass_write_index: Some(i + 1),
                })
            });
            let resolved = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("frame timestamps"),
                size: 16 * passes as u64,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            encoder.resolve_query_set(set, 0..2 * parts.len() as u32, &resolved, 0);
            ctx.submit("the profiled MRPNN frame", encoder)?;
            let ticks = readback::read_buffer_u32(ctx, &resolved, 16 * parts.len() as u64)?;
            let period_ms = ctx.queue.get_timestamp_period() as f64 * 1e-6;
            for (k, part) in parts.iter().enumerate() {
                let at = |i: usize| ticks[2 * i] as u64 | (ticks[2 * i + 1] as u64) << 32;
                let dt = at(2 * k + 1).saturating_sub(at(2 * k));
                out.add(*part, dt as f64 * period_ms);
            }
            out.gpu_timestamps = true;
        } else {
            let mut pending: Option<Part> = None;
            let mut clock = std::time::Instant::now();
            let mut encoder = ctx.encoder();
            let mut result = Ok(());
            self.encode_band(&mut encoder, p, &mut |encoder, part| {
                // Close the pass before this one: submit what is encoded, wait, time it.
                let done = std::mem::replace(encoder, ctx.encoder());
                if result.is_ok() {
                    result = ctx.submit("a profiled pass", done).and_then(|_| ctx.wait());
                }
                if let Some(prev) = pending.replace(part) {
                    out.add(prev, clock.elapsed().as_secs_f64() * 1e3);
                }
                clock = std::time::Instant::now();
                None
            });
            result?;
            ctx.submit("a profiled pass", encoder)?;
            ctx.wait()?;
            if let Some(prev) = pending {
                out.add(prev, clock.elapsed().as_secs_f64() * 1e3);
            }
        }
        out.queries = readback::read_buffer_u32(ctx, &p.queue.counters, 4)?[0];
        self.end_band(p);
        Ok(out)
    }

    /// The descriptor and the network's output at given points (point mode); `scene`'s
    /// features must be up to date for `settings`.
    pub fn evaluate_points(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        weights: &NetworkWeights,
        settings: &RenderSettings,
        queries: &[PointQuery],
    ) -> Result<Vec<PointResult>, RenderError> {
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        self.network.check(weights)?;
        let inputs = FeatureInputs::of(settings);
        let queue = Queue::new(ctx, queries.len() as u32)?;
        queue.upload(ctx, queries);
        let gather = self
            .gather
            .groups(ctx, &queue, &GatherParams::new(&inputs, settings.albedo)?);
        let network = self.network.groups(
            ctx,
            &queue,
            &NetworkParams {
                albedo: settings.albedo,
                record_albedo: 0,
            },
        );
        let mut out = Vec::with_capacity(queries.len());
        for (c, (g, n)) in gather.iter().zip(&network).enumerate() {
            let len = queue.chunk_len(c, queries.len() as u32);
            let mut encoder = ctx.encoder();
            self.gather.kernel().encode(
                &mut encoder,
                &[None, Some(scene.descriptor_group()?), None, Some(g)],
                [len, 1, 1],
            );
            self.network.kernel().encode(
                &mut encoder,
                &[None, None, Some(weights.group()), Some(n)],
                [len, 1, 1],
            );
            ctx.submit("the point-mode passes", encoder)?;
            let records = queue.read_records(ctx, len)?;
            let s = readback::read_buffer_f32(ctx, &queue.s_ms, len as u64 * 16)?;
            let first = c * queue.chunk_size as usize;
            out.extend(
                records
                    .chunks_exact(super::RECORD_STRIDE)
                    .zip(s.chunks_exact(4))
                    .zip(&queries[first..])
                    .map(|((r, s), q)| PointResult {
                        descriptor: record_descriptor(r, &inputs, q.omega),
                        s_ms: [s[0], s[1], s[2]],
                    }),
            );
        }
        Ok(out)
    }
}
