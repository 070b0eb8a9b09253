//! The network of algorithm.md section 5 on the GPU (the generated module `network`, see
//! [`crate::network_code`]): its weights as the bind group every MRPNN pass takes
//! ([`NetworkWeights`], swappable), and the network pass over descriptor records
//! ([`NetworkPass`], `shaders/network_pass.wgsl`), which also evaluates given descriptors
//! ([`NetworkPass::evaluate`]). The CPU twin is `mrpnn_nn::Network`.

use super::queue::Queue;
use crate::bind::{GroupLayout, Kernel, Slot};
use crate::network_code::{Shape, WEIGHT_BINDINGS, WeightPacking};
use crate::{GpuContext, RenderError, readback, shader};
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::{Descriptor, FEATURES, Weights};

/// Group 2 of the network pass (the generated `network` and `network_lanes`): the weights'
/// uniform buffers.
pub const NETWORK_GROUP: GroupLayout = GroupLayout {
    module: "network",
    group: 2,
    slots: &[Slot::Uniform; WEIGHT_BINDINGS],
};

/// Group 2 of the network pass with its weights in textures (`network_textures`).
pub const NETWORK_TEXTURES_GROUP: GroupLayout = GroupLayout {
    module: "network_textures",
    group: 2,
    slots: &[Slot::Texture1d; WEIGHT_BINDINGS],
};

/// Group 2 of the f16 network (`network_half`): the weights' storage buffers.
pub const NETWORK_HALF_GROUP: GroupLayout = GroupLayout {
    module: "network_half",
    group: 2,
    slots: &[Slot::Storage; WEIGHT_BINDINGS],
};

/// Group 2 of the f16 network with its weights in textures (`network_textures_half`).
pub const NETWORK_TEXTURES_HALF_GROUP: GroupLayout = GroupLayout {
    module: "network_textures_half",
    group: 2,
    slots: &[Slot::Texture1d; WEIGHT_BINDINGS],
};

/// The weights' bind group layout of a shape.
fn weights_layout(shape: Shape) -> &'static GroupLayout {
    match (shape.texture, shape.half) {
        (true, false) => &NETWORK_TEXTURES_GROUP,
        (true, true) => &NETWORK_TEXTURES_HALF_GROUP,
        (false, false) => &NETWORK_GROUP,
        (false, true) => &NETWORK_HALF_GROUP,
    }
}

/// The network's arithmetic precision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// f16 where the adapter has `SHADER_F16` and is not a CPU (lavapipe converts every f16
    /// operation to f32 and back, which measures slower: docs/performance.md), else f32.
    #[default]
    Auto,
    /// f32 everywhere: the reference.
    F32,
    /// Weights and activations in f16 (see [`Shape::half`]); an error without `SHADER_F16`.
    F16,
}

impl Precision {
    /// Whether the network runs in f16 on `ctx`'s adapter.
    pub fn half_on(self, ctx: &GpuContext) -> bool {
        match self {
            Precision::F32 => false,
            Precision::F16 => true,
            Precision::Auto => {
                ctx.device.features().contains(wgpu::Features::SHADER_F16)
                    && ctx.adapter_info.device_type != wgpu::DeviceType::Cpu
            }
        }
    }

    /// The network shape for `ctx`'s adapter at this precision.
    pub fn shape_on(self, ctx: &GpuContext) -> Shape {
        Shape::for_device(&ctx.adapter_info, ctx.device.features()).with_half(self.half_on(ctx))
    }
}

option_names!(Precision, "precision", Auto => "auto", F32 => "f32", F16 => "f16");

/// Group 3 of `network_pass.wgsl`: the chunk's records, [`NetworkParams`], the chunk, the
/// records' count, the chunk's outputs.
pub const NETWORK_PASS_GROUP: GroupLayout = GroupLayout {
    module: "network_pass",
    group: 3,
    slots: &[
        Slot::Texture2d,
        Slot::Uniform,
        Slot::Uniform,
        Slot::Storage,
        Slot::StorageReadWrite,
    ],
};

/// Uniforms of `network_pass.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct NetworkParams {
    /// Single-scattering albedo (the output channels).
    pub albedo: [f32; 3],
    /// 1: each record's own grey albedo instead.
    pub record_albedo: u32,
}

crate::gpu_struct!(
    NetworkParams,
    "network_pass",
    "NetworkParams",
    [albedo, record_albedo]
);

/// A network's weights on the GPU, ready to bind at group 2 of the network pass: in the
/// uniform buffers or the textures of [`WeightPacking`], as the device's shape wants.
pub struct NetworkWeights {
    shape: Shape,
    group: wgpu::BindGroup,
}

impl NetworkWeights {
    /// Uploads checked weights for the device's f32 shape ([`Shape::for_device`]).
    pub fn upload(ctx: &GpuContext, weights: &Weights) -> NetworkWeights {
        Self::upload_for(
            ctx,
            weights,
            Shape::for_device(&ctx.adapter_info, ctx.device.features()),
        )
    }

    /// Uploads checked weights for `shape`.
    pub fn upload_for(ctx: &GpuContext, weights: &Weights, shape: Shape) -> NetworkWeights {
        use wgpu::util::DeviceExt;
        let packed = WeightPacking::new().pack(weights);
        // The bytes of one binding: f32 vec4s, or their f16 conversions.
        let bytes = |b: &Vec<[f32; 4]>| -> Vec<u8> {
            if shape.half {
                let h: Vec<u16> = b
                    .iter()
                    .flatten()
                    .map(|&x| half::f16::from_f32(x).to_bits())
                    .collect();
                bytemuck::cast_slice(&h).to_vec()
            } else {
                bytemuck::cast_slice(b).to_vec()
            }
        };
        let group = if shape.texture {
            let views: Vec<wgpu::TextureView> = packed
                .iter()
                .map(|b| {
                    ctx.device
                        .create_texture_with_data(
                            &ctx.queue,
                            &wgpu::TextureDescriptor {
                                label: Some("network weights"),
                                size: wgpu::Extent3d {
                                    width: b.len() as u32,
                                    height: 1,
                                    depth_or_array_layers: 1,
                                },
                                mip_level_count: 1,
                                sample_count: 1,
                                dimension: wgpu::TextureDimension::D1,
                                format: if shape.half {
                                    wgpu::TextureFormat::Rgba16Float
                                } else {
                                    wgpu::TextureFormat::Rgba32Float
                                },
                                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                                view_formats: &[],
                            },
                            wgpu::util::TextureDataOrder::LayerMajor,
                            &bytes(b),
                        )
                        .create_view(&Default::default())
                })
                .collect();
            let resources: Vec<wgpu::BindingResource> = views
                .iter()
                .map(wgpu::BindingResource::TextureView)
                .collect();
            ctx.bind_group(weights_layout(shape), &resources)
        } else {
            let buffers: Vec<wgpu::Buffer> = packed
                .iter()
                .map(|b| {
                    ctx.device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("network weights"),
                            contents: &bytes(b),
                            usage: if shape.half {
                                wgpu::BufferUsages::STORAGE
                            } else {
                                wgpu::BufferUsages::UNIFORM
                            },
                        })
                })
                .collect();
            let resources: Vec<wgpu::BindingResource> =
                buffers.iter().map(|b| b.as_entire_binding()).collect();
            ctx.bind_group(weights_layout(shape), &resources)
        };
        NetworkWeights { shape, group }
    }

    /// The shape the weights were uploaded for.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The bind group (group 2 of the network pass).
    pub fn group(&self) -> &wgpu::BindGroup {
        &self.group
    }
}

/// The network pass.
pub struct NetworkPass {
    kernel: Kernel,
    shape: Shape,
}

impl NetworkPass {
    /// Compiles the kernel with the network shaped for the device ([`Shape::for_device`]).
    pub fn new(ctx: &GpuContext) -> Result<NetworkPass, RenderError> {
        Self::with_shape(
            ctx,
            Shape::for_device(&ctx.adapter_info, ctx.device.features()),
        )
    }

    /// Compiles the kernel with the network's code shaped as `shape`; an f16 shape on an
    /// adapter without `SHADER_F16` is [`RenderError::Unsupported`].
    pub fn with_shape(ctx: &GpuContext, shape: Shape) -> Result<NetworkPass, RenderError> {
        if shape.half && !ctx.device.features().contains(wgpu::Features::SHADER_F16) {
            return Err(RenderError::Unsupported {
                adapter: ctx.adapter_info.name.clone(),
                problem: "the f16 network needs SHADER_F16; use --precision f32".into(),
            });
        }
        let network = shape.module();
        Ok(NetworkPass {
            kernel: ctx.kernel_with(
                "network_pass",
                "main",
                &[
                    None,
                    None,
                    Some(weights_layout(shape)),
                    Some(&NETWORK_PASS_GROUP),
                ],
                &[(shader::NETWORK, network)],
            )?,
            shape,
        })
    }

    /// How the pass's network reads its weights.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Checks that `weights` were uploaded for this pass's shape.
    pub fn check(&self, weights: &NetworkWeights) -> Result<(), RenderError> {
        if weights.shape() == self.shape {
            Ok(())
        } else {
            Err(RenderError::InvalidParameter(format!(
                "the weights were uploaded for {:?}, the network pass reads {:?}",
                weights.shape(),
                self.shape
            )))
        }
    }

    /// The kernel (for indirect dispatches).
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// One bind group per chunk of `queue`, with `params`.
    pub fn groups(
        &self,
        ctx: &GpuContext,
        queue: &Queue,
        params: &NetworkParams,
    ) -> Vec<wgpu::BindGroup> {
        let params = ctx.uniform("network params", params);
        queue
            .chunks
            .iter()
            .map(|chunk| {
                ctx.bind_group(
                    &NETWORK_PASS_GROUP,
                    &[
                        wgpu::BindingResource::TextureView(&queue.records_view),
                        params.as_entire_binding(),
                        chunk.as_entire_binding(),
                        queue.counters.as_entire_binding(),
                        queue.s_ms.as_entire_binding(),
                    ],
                )
            })
            .collect()
    }

    /// S_ms for each (descriptor, grey albedo): the records uploaded, the pass run chunk by
    /// chunk.
    pub fn evaluate(
        &self,
        ctx: &GpuContext,
        weights: &NetworkWeights,
        inputs: &[(Descriptor, f32)],
    ) -> Result<Vec<f32>, RenderError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        self.check(weights)?;
        let queue = Queue::new(ctx, inputs.len() as u32)?;
        ctx.queue.write_buffer(
            &queue.counters,
            0,
            bytemuck::bytes_of(&(inputs.len() as u32)),
        );
        let params = NetworkParams {
            albedo: [1.0; 3],
            record_albedo: 1,
        };
        let groups = self.groups(ctx, &queue, &params);
        let mut out = Vec::with_capacity(inputs.len());
        for (c, group) in groups.iter().enumerate() {
            let n = queue.chunk_len(c, inputs.len() as u32) as usize;
            let first = c * queue.chunk_size as usize;
            let mut flat = Vec::with_capacity(n * super::RECORD_STRIDE);
            for (d, a) in &inputs[first..first + n] {
                flat.extend_from_slice(&d.density);
                flat.extend_from_slice(&d.transmittance);
                flat.extend_from_slice(&d.phase);
                flat.extend_from_slice(&[d.g, d.gamma, *a]);
                flat.resize(flat.len() + super::RECORD_STRIDE - FEATURES - 3, 0.0);
            }
            queue.write_records(ctx, &flat);
            let mut encoder = ctx.encoder();
            self.kernel.encode(
                &mut encoder,
                &[None, None, Some(weights.group()), Some(group)],
                [n as u32, 1, 1],
            );
            ctx.submit("the network pass", encoder)?;
            let s = readback::read_buffer_f32(ctx, &queue.s_ms, n as u64 * 16)?;
            out.extend(s.chunks_exact(4).map(|v| v[0]));
        }
        Ok(out)
    }
}
