//! The MRPNN renderer (`shaders/mrpnn.wgsl`): one kernel per frame with the descriptor and the
//! whole network fused in, plus point and network evaluation modes.

use crate::{GpuContext, PrecomputedFeatures, RenderError, RenderSettings, VolumeGpu, shaders};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::Image;
use mrpnn_nn::{Descriptor, Stencil, Weights};
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Params {
    cam_origin: [f32; 3],
    width: u32,
    cam_forward: [f32; 3],
    height: u32,
    cam_right: [f32; 3],
    frame: u32,
    cam_up: [f32; 3],
    seed: u32,
    sun_dir: [f32; 3],
    g: f32,
    sun_intensity: [f32; 3],
    network_enabled: u32,
    sky: [f32; 3],
    jitter: u32,
    albedo: [f32; 3],
    query_count: u32,
    row_offset: u32,
    row_count: u32,
    _pad: [u32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct StencilPoint {
    point: [f32; 3],
    radius: f32,
    mip: u32,
    along_light: u32,
    _pad: [u32; 2],
}

/// One point-mode query: collision point, view direction and the frame's Y axis
/// (Z = omega x Y), all in world units of the unit cube.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct PointQuery {
    /// The point u.
    pub u: [f32; 3],
    /// Padding.
    pub _pad0: f32,
    /// Unit view direction omega (camera to medium).
    pub omega: [f32; 3],
    /// Padding.
    pub _pad1: f32,
    /// Unit vector orthogonal to omega: the stencil frame's Y axis.
    pub y_axis: [f32; 3],
    /// Padding.
    pub _pad2: f32,
}

impl PointQuery {
    /// A query at `u` looking along `omega` with frame axis `y_axis`.
    pub fn new(u: [f32; 3], omega: [f32; 3], y_axis: [f32; 3]) -> PointQuery {
        PointQuery {
            u,
            _pad0: 0.0,
            omega,
            _pad1: 0.0,
            y_axis,
            _pad2: 0.0,
        }
    }
}

/// What the kernel computed at one query point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The 576 stencil features (g and gamma filled from the settings and the query).
    pub descriptor: Descriptor,
    /// Decoded S_ms per channel.
    pub s_ms: [f32; 3],
}

const QUERY_STRIDE: usize = 580;

/// A progressive MRPNN render in flight: its running-mean buffer and frame count.
pub struct MrpnnProgress {
    params: Params,
    uniform: wgpu::Buffer,
    _medium: wgpu::Buffer,
    accum: wgpu::Buffer,
    evaluations: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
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
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("evaluations readback"),
            size: 4,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.evaluations, 0, &staging, 0, 4);
        ctx.queue.submit([enc.finish()]);
        staging.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        ctx.wait()?;
        let v = u32::from_le_bytes(
            staging
                .slice(..)
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(format!("map: {e}")))?[..4]
                .try_into()
                .unwrap(),
        );
        Ok(v as u64)
    }

    /// Reads the mean image back.
    pub fn image(&self, ctx: &GpuContext) -> Result<Image, RenderError> {
        let data = crate::readback::read_buffer_f32(ctx, &self.accum, self.bytes)?;
        Ok(Image {
            width: self.params.width,
            height: self.params.height,
            pixels: data.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect(),
        })
    }
}

/// Whether the network runs (MRPNN) or is forced to zero (single scattering only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NetworkMode {
    /// The full method.
    Enabled,
    /// S_ms = 0: only the single scattering term remains (the baseline of the oracle test).
    SingleScatterOnly,
}

/// The compiled kernel and the network's weights on the GPU.
pub struct NeuralRenderer {
    render: wgpu::ComputePipeline,
    points: wgpu::ComputePipeline,
    network: wgpu::ComputePipeline,
    weights: wgpu::Buffer,
    offsets: wgpu::Buffer,
    stencil: wgpu::Buffer,
}

fn storage_init(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        })
}

fn params_for(
    settings: &RenderSettings,
    frame: u32,
    seed: u32,
    mode: NetworkMode,
    jitter: bool,
    query_count: u32,
) -> Params {
    let c = settings.camera;
    Params {
        cam_origin: c.origin,
        width: settings.width,
        cam_forward: c.forward,
        height: settings.height,
        cam_right: c.right,
        frame,
        cam_up: c.up,
        seed,
        sun_dir: settings.sun_direction,
        g: settings.g,
        sun_intensity: settings.sun_intensity,
        network_enabled: (mode == NetworkMode::Enabled) as u32,
        sky: settings.sky,
        jitter: jitter as u32,
        albedo: settings.albedo,
        query_count,
        row_offset: 0,
        row_count: settings.height,
        _pad: [0; 2],
    }
}

impl NeuralRenderer {
    /// Compiles the kernel and uploads the weights and the stencil.
    pub fn new(ctx: &GpuContext, weights: &Weights) -> Result<NeuralRenderer, RenderError> {
        let src = shaders::mrpnn();
        let (flat, offsets) = weights.gpu_layout();
        let offsets: Vec<u32> = offsets.iter().map(|(_, o)| *o).collect();
        let stencil = Stencil::mrpnn();
        let mut points = Vec::with_capacity(mrpnn_nn::POINTS);
        for layer in &stencil.layers {
            for p in &layer.points {
                points.push(StencilPoint {
                    point: *p,
                    radius: layer.radius,
                    mip: layer.mip,
                    along_light: 0,
                    _pad: [0; 2],
                });
            }
            for d in &layer.distances {
                points.push(StencilPoint {
                    point: [1.0, 0.0, 0.0],
                    radius: *d,
                    mip: layer.mip,
                    along_light: 1,
                    _pad: [0; 2],
                });
            }
        }
        Ok(NeuralRenderer {
            render: ctx.compute_pipeline("mrpnn/render", &src, "render")?,
            points: ctx.compute_pipeline("mrpnn/evaluate_points", &src, "evaluate_points")?,
            network: ctx.compute_pipeline("mrpnn/evaluate_network", &src, "evaluate_network")?,
            weights: storage_init(ctx, "network weights", bytemuck::cast_slice(&flat)),
            offsets: storage_init(ctx, "tensor offsets", bytemuck::cast_slice(&offsets)),
            stencil: storage_init(ctx, "stencil", bytemuck::cast_slice(&points)),
        })
    }

    fn common_entries<'a>(
        &'a self,
        volume: &'a VolumeGpu,
        features: &'a FeatureViews,
        medium: &'a wgpu::Buffer,
        params: &'a wgpu::Buffer,
    ) -> Vec<wgpu::BindGroupEntry<'a>> {
        use wgpu::BindingResource as R;
        vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: R::TextureView(&volume.density_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: R::Sampler(&volume.sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: R::TextureView(&volume.majorant_view),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: medium.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: R::TextureView(&features.mips),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: R::TextureView(&features.transmittance),
            },
            wgpu::BindGroupEntry {
                binding: 6,
                resource: R::TextureView(&features.phase_lut),
            },
            wgpu::BindGroupEntry {
                binding: 7,
                resource: self.weights.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 8,
                resource: self.offsets.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 9,
                resource: self.stencil.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 10,
                resource: params.as_entire_binding(),
            },
        ]
    }

    /// Renders `frames` frames of 1 sample per pixel and returns their mean. The features must
    /// be up to date for `settings` (see [`PrecomputedFeatures::update`]).
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
        features: &PrecomputedFeatures,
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
        let mut p = self.start(ctx, volume, features, settings, seed, mode)?;
        for frame in 0..frames {
            self.advance(ctx, &mut p, 1)?;
            progress(frame + 1, frames);
        }
        p.image(ctx)
    }

    /// Starts a progressive render with no frames yet.
    pub fn start(
        &self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
        features: &PrecomputedFeatures,
        settings: &RenderSettings,
        seed: u32,
        mode: NetworkMode,
    ) -> Result<MrpnnProgress, RenderError> {
        let (w, h) = (settings.width, settings.height);
        if w == 0 || h == 0 {
            return Err(RenderError::InvalidParameter(format!(
                "{w} x {h} pixels: both must be >= 1"
            )));
        }
        let bytes = w as u64 * h as u64 * 16;
        if bytes > ctx.device.limits().max_storage_buffer_binding_size {
            return Err(RenderError::InvalidParameter(format!(
                "{w} x {h} pixels exceed this adapter's storage buffer limit"
            )));
        }
        let views = FeatureViews::new(features);
        let medium = uniform(
            ctx,
            bytemuck::bytes_of(&volume.medium_params(settings.density_scale)),
        );
        let params = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mrpnn params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let accum = ctx.checked("allocating the accumulation buffer", || {
            storage_init(ctx, "mrpnn accumulation", &vec![0u8; bytes as usize])
        })?;
        let evaluations = storage_init(ctx, "network evaluations", &[0u8; 4]);
        let mut entries = self.common_entries(volume, &views, &medium, &params);
        entries.push(wgpu::BindGroupEntry {
            binding: 11,
            resource: accum.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 16,
            resource: evaluations.as_entire_binding(),
        });
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mrpnn render"),
            layout: &self.render.get_bind_group_layout(0),
            entries: &entries,
        });
        Ok(MrpnnProgress {
            params: params_for(settings, 0, seed, mode, true, 0),
            uniform: params,
            _medium: medium,
            evaluations,
            accum,
            bind_group,
            bytes,
            next_row: 0,
        })
    }

    /// Adds `frames` frames and waits for them.
    pub fn advance(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        frames: u32,
    ) -> Result<(), RenderError> {
        for _ in 0..frames {
            self.advance_rows(ctx, p, p.params.height)?;
        }
        Ok(())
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
        let h = p.params.height;
        p.params.row_offset = p.next_row;
        p.params.row_count = rows.clamp(1, h - p.next_row);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&p.params));
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.render);
            pass.set_bind_group(0, &p.bind_group, &[]);
            pass.dispatch_workgroups(
                p.params.width.div_ceil(8),
                p.params.row_count.div_ceil(8),
                1,
            );
        }
        ctx.checked("the MRPNN render pass", || ctx.queue.submit([enc.finish()]))?;
        ctx.wait()?;
        p.next_row += p.params.row_count;
        if p.next_row >= h {
            p.next_row = 0;
            p.params.frame += 1;
        }
        Ok(())
    }

    /// Evaluates the descriptor and the network at given points (point mode).
    pub fn evaluate_points(
        &self,
        ctx: &GpuContext,
        volume: &VolumeGpu,
        features: &PrecomputedFeatures,
        settings: &RenderSettings,
        queries: &[PointQuery],
    ) -> Result<Vec<PointResult>, RenderError> {
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        let views = FeatureViews::new(features);
        let medium = uniform(
            ctx,
            bytemuck::bytes_of(&volume.medium_params(settings.density_scale)),
        );
        let params = uniform(
            ctx,
            bytemuck::bytes_of(&params_for(
                settings,
                0,
                0,
                NetworkMode::Enabled,
                false,
                queries.len() as u32,
            )),
        );
        let qbuf = storage_init(ctx, "queries", bytemuck::cast_slice(queries));
        let out_bytes = (queries.len() * QUERY_STRIDE * 4) as u64;
        let out = storage_init(ctx, "query results", &vec![0u8; out_bytes as usize]);
        // The point mode does no tracking: its layout has no density, sampler or majorant.
        let mut entries: Vec<wgpu::BindGroupEntry> = self
            .common_entries(volume, &views, &medium, &params)
            .into_iter()
            .filter(|e| e.binding >= 3)
            .collect();
        entries.push(wgpu::BindGroupEntry {
            binding: 12,
            resource: qbuf.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 13,
            resource: out.as_entire_binding(),
        });
        let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mrpnn points"),
            layout: &self.points.get_bind_group_layout(0),
            entries: &entries,
        });
        self.dispatch(ctx, &self.points, &bg, queries.len() as u32)?;
        let data = crate::readback::read_buffer_f32(ctx, &out, out_bytes)?;
        Ok(data
            .chunks_exact(QUERY_STRIDE)
            .zip(queries)
            .map(|(r, q)| {
                let cos = q.omega[0] * settings.sun_direction[0]
                    + q.omega[1] * settings.sun_direction[1]
                    + q.omega[2] * settings.sun_direction[2];
                PointResult {
                    descriptor: Descriptor {
                        density: r[..192].to_vec(),
                        transmittance: r[192..384].to_vec(),
                        phase: r[384..576].to_vec(),
                        g: settings.g,
                        gamma: cos.clamp(-1.0, 1.0).acos(),
                    },
                    s_ms: [r[576], r[577], r[578]],
                }
            })
            .collect())
    }

    /// Evaluates the network alone on given descriptors, one grey albedo each; returns S_ms.
    pub fn evaluate_network(
        &self,
        ctx: &GpuContext,
        inputs: &[(Descriptor, f32)],
    ) -> Result<Vec<f32>, RenderError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        let mut flat = Vec::with_capacity(inputs.len() * QUERY_STRIDE);
        for (d, a) in inputs {
            flat.extend_from_slice(&d.density);
            flat.extend_from_slice(&d.transmittance);
            flat.extend_from_slice(&d.phase);
            flat.extend_from_slice(&[d.g, d.gamma, *a, 0.0]);
        }
        let params = Params {
            query_count: inputs.len() as u32,
            ..Zeroable::zeroed()
        };
        let params = uniform(ctx, bytemuck::bytes_of(&params));
        let input = storage_init(ctx, "descriptors", bytemuck::cast_slice(&flat));
        let out_bytes = inputs.len() as u64 * 4;
        let out = storage_init(ctx, "network outputs", &vec![0u8; out_bytes as usize]);
        let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mrpnn network"),
            layout: &self.network.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: self.weights.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 8,
                    resource: self.offsets.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 10,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 14,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 15,
                    resource: out.as_entire_binding(),
                },
            ],
        });
        self.dispatch(ctx, &self.network, &bg, inputs.len() as u32)?;
        crate::readback::read_buffer_f32(ctx, &out, out_bytes)
    }

    fn dispatch(
        &self,
        ctx: &GpuContext,
        pipeline: &wgpu::ComputePipeline,
        bg: &wgpu::BindGroup,
        n: u32,
    ) -> Result<(), RenderError> {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(n.div_ceil(64), 1, 1);
        }
        ctx.checked("the MRPNN evaluation pass", || {
            ctx.queue.submit([enc.finish()])
        })?;
        ctx.wait()
    }
}

fn uniform(ctx: &GpuContext, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("uniform"),
            contents: bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        })
}

struct FeatureViews {
    mips: wgpu::TextureView,
    transmittance: wgpu::TextureView,
    phase_lut: wgpu::TextureView,
}

impl FeatureViews {
    fn new(f: &PrecomputedFeatures) -> FeatureViews {
        FeatureViews {
            mips: f.mips_texture().create_view(&Default::default()),
            transmittance: f.transmittance_texture().create_view(&Default::default()),
            phase_lut: f.phase_lut_texture().create_view(&Default::default()),
        }
    }
}
