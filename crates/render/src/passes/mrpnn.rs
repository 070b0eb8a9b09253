//! The MRPNN renderer of algorithm.md section 6 (`shaders/mrpnn_render.wgsl`): one kernel per
//! frame with the descriptor and the whole network fused in, and the same code at given points
//! (`shaders/mrpnn_points.wgsl`). Stateless: a render takes a [`GpuScene`] and the
//! [`NetworkWeights`] to use.

use super::descriptor::{
    DESCRIPTOR_GROUP, POINTS_GROUP, PointParams, PointQuery, record_descriptor, run_points,
};
use super::network::{NETWORK_GROUP, NetworkWeights};
use crate::bind::{GroupLayout, Kernel, Slot};
use crate::camera::{LightingUniform, ViewUniform};
use crate::volume::MEDIUM_GROUP;
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, RenderSettings, readback};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use mrpnn_nn::{Descriptor, FEATURES};

/// Group 3 of `mrpnn_render.wgsl`: [`MrpnnParams`], the accumulation, the evaluation counter.
pub const RENDER_GROUP: GroupLayout = GroupLayout {
    module: "mrpnn_render",
    group: 3,
    slots: &[
        Slot::Uniform,
        Slot::StorageReadWrite,
        Slot::StorageReadWrite,
    ],
};

/// Uniforms of `mrpnn_render.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MrpnnParams {
    /// The camera, image and seed.
    pub view: ViewUniform,
    /// Sun, sky and optics.
    pub lighting: LightingUniform,
    /// Frames accumulated before this one.
    pub frame: u32,
    /// 1: evaluate the network; 0: single scattering only.
    pub network_enabled: u32,
    /// First row of the band this dispatch renders.
    pub row_offset: u32,
    /// Rows in the band.
    pub row_count: u32,
}

crate::gpu_struct!(
    MrpnnParams,
    "mrpnn_render",
    "Params",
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

/// A progressive MRPNN render in flight: its running-mean buffer and frame count.
pub struct MrpnnProgress {
    params: MrpnnParams,
    uniform: wgpu::Buffer,
    accum: wgpu::Buffer,
    evaluations: wgpu::Buffer,
    groups: [wgpu::BindGroup; 4],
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

    /// Network evaluations so far (pixels whose camera ray hit the medium, summed over frames);
    /// a read-back, so call it rarely.
    pub fn network_evaluations(&self, ctx: &GpuContext) -> Result<u64, RenderError> {
        let v = readback::read_buffer_u32(ctx, &self.evaluations, 4)?;
        Ok(v[0] as u64)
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
    render: Kernel,
    points: Kernel,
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

impl NeuralKernel {
    /// Compiles the kernels.
    pub fn new(ctx: &GpuContext) -> Result<NeuralKernel, RenderError> {
        Ok(NeuralKernel {
            render: ctx.kernel(
                "mrpnn_render",
                "main",
                &[
                    Some(&MEDIUM_GROUP),
                    Some(&DESCRIPTOR_GROUP),
                    Some(&NETWORK_GROUP),
                    Some(&RENDER_GROUP),
                ],
            )?,
            points: ctx.kernel(
                "mrpnn_points",
                "main",
                &[
                    None,
                    Some(&DESCRIPTOR_GROUP),
                    Some(&NETWORK_GROUP),
                    Some(&POINTS_GROUP),
                ],
            )?,
        })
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
        let params = MrpnnParams {
            view: ViewUniform::new(settings, seed, true),
            lighting: LightingUniform::new(settings),
            frame: 0,
            network_enabled: (mode == NetworkMode::Enabled) as u32,
            row_offset: 0,
            row_count: h,
        };
        let uniform = ctx.uniform("mrpnn params", &params);
        let (accum, evaluations) = ctx.checked("allocating the accumulation buffer", || {
            (
                ctx.storage_zeroed("mrpnn accumulation", bytes),
                ctx.storage_zeroed("network evaluations", 4),
            )
        })?;
        let io = ctx.bind_group(
            &RENDER_GROUP,
            &[
                uniform.as_entire_binding(),
                accum.as_entire_binding(),
                evaluations.as_entire_binding(),
            ],
        );
        Ok(MrpnnProgress {
            params,
            uniform,
            accum,
            evaluations,
            groups: [
                scene.medium_group(ctx, settings.density_scale),
                scene.descriptor_group()?.clone(),
                weights.group().clone(),
                io,
            ],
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

    fn submit_rows(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        let h = p.params.view.height;
        p.params.row_offset = p.next_row;
        p.params.row_count = rows.clamp(1, h - p.next_row);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&p.params));
        let mut encoder = ctx.encoder();
        let [a, b, c, d] = &p.groups;
        self.render.encode(
            &mut encoder,
            &[Some(a), Some(b), Some(c), Some(d)],
            [p.params.view.width, p.params.row_count, 1],
        );
        ctx.submit("the MRPNN render pass", encoder)?;
        p.next_row += p.params.row_count;
        if p.next_row >= h {
            p.next_row = 0;
            p.params.frame += 1;
        }
        Ok(())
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
        let inputs = FeatureInputs::of(settings);
        let params = PointParams {
            light: settings.sun_direction,
            g: settings.g,
            albedo: settings.albedo,
            density_scale: settings.density_scale,
            query_count: queries.len() as u32,
            _pad: [0; 3],
        };
        let records = run_points(
            ctx,
            &self.points,
            scene,
            Some(weights.group()),
            params,
            queries,
        )?;
        Ok(records
            .chunks_exact(super::RECORD_STRIDE)
            .zip(queries)
            .map(|(r, q)| PointResult {
                descriptor: record_descriptor(r, &inputs, q.omega),
                s_ms: [r[FEATURES], r[FEATURES + 1], r[FEATURES + 2]],
            })
            .collect())
    }
}
