//! The network of algorithm.md section 5 on the GPU: its code generated from `crates/nn` per
//! [`Shape`] ([`codegen`], [`dense`], with the weights placed by [`packing`]), its weights as a
//! bind group ([`NetworkWeights`], swappable), and the network pass over descriptor records
//! ([`NetworkPass`], `shaders/mrpnn/network_pass.wgsl`), which also evaluates given
//! descriptors ([`NetworkPass::evaluate`]). The CPU twin is `mrpnn_nn::Network`.

pub mod codegen;
mod dense;
pub mod packing;
pub mod shape;

use super::layout::{RECORD_STRIDE, push_record};
use super::queue::Queue;
use crate::gpu::bind::{Bindings, Group, GroupLayout, bind_group};
use crate::gpu::kernel::Kernel;
use crate::{GpuContext, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::{Descriptor, Weights};
use packing::{WEIGHT_BINDINGS, WeightPacking};
use shape::Shape;

// The weights groups below name four bindings.
const _: () = assert!(WEIGHT_BINDINGS == 4);

bind_group! {
    /// The weights of the f32 shapes that read uniform buffers (`generated/network`,
    /// `generated/network_lanes`).
    pub struct UniformWeights in "generated/network" as Weights {
        /// Weight binding 0.
        w0: Uniform,
        /// Weight binding 1.
        w1: Uniform,
        /// Weight binding 2.
        w2: Uniform,
        /// Weight binding 3.
        w3: Uniform,
    }
}

bind_group! {
    /// The weights of the f16 shape that reads storage buffers (`generated/network_half`).
    pub struct StorageWeights in "generated/network_half" as Weights {
        /// Weight binding 0.
        w0: Storage,
        /// Weight binding 1.
        w1: Storage,
        /// Weight binding 2.
        w2: Storage,
        /// Weight binding 3.
        w3: Storage,
    }
}

bind_group! {
    /// The weights of the shapes that read textures, f32 or f16 (`generated/network_textures`,
    /// `generated/network_textures_half`).
    pub struct TextureWeights in "generated/network_textures" as Weights {
        /// Weight binding 0.
        w0: Texture1d,
        /// Weight binding 1.
        w1: Texture1d,
        /// Weight binding 2.
        w2: Texture1d,
        /// Weight binding 3.
        w3: Texture1d,
    }
}

/// The weights' bind group layout of a shape.
pub fn weights_layout(shape: Shape) -> &'static GroupLayout {
    match (shape.texture, shape.half) {
        (true, _) => TextureWeights::layout(),
        (false, false) => UniformWeights::layout(),
        (false, true) => StorageWeights::layout(),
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

bind_group! {
    /// The network pass's own bindings (`mrpnn/network_pass.wgsl`; `descriptors` is declared
    /// by the generated network module).
    pub struct NetworkPassBindings in "mrpnn/network_pass" as Pass {
        /// The chunk's descriptor records.
        descriptors: Texture2d,
        /// [`NetworkParams`].
        params: Uniform,
        /// The chunk's [`super::queue::ChunkParams`].
        chunk: Uniform,
        /// The queue's counters (its length).
        query_count: Storage,
        /// The chunk's outputs, S_ms per channel (vec4 each).
        s_ms: StorageReadWrite,
    }
}

/// Uniforms of `mrpnn/network_pass.wgsl`.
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
    "mrpnn/network_pass",
    "NetworkParams",
    [albedo, record_albedo]
);

/// A network's weights on the GPU, ready to bind as the network pass's weights: in the
/// uniform buffers or the textures of [`WeightPacking`], as the device's shape wants.
pub struct NetworkWeights {
    shape: Shape,
    group: Group,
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
            ctx.group(TextureWeights {
                w0: &views[0],
                w1: &views[1],
                w2: &views[2],
                w3: &views[3],
            })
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
            let [w0, w1, w2, w3] = [0, 1, 2, 3].map(|i| &buffers[i]);
            if shape.half {
                ctx.group(StorageWeights { w0, w1, w2, w3 })
            } else {
                ctx.group(UniformWeights { w0, w1, w2, w3 })
            }
        };
        NetworkWeights { shape, group }
    }

    /// The shape the weights were uploaded for.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The bind group (the network pass's weights).
    pub fn group(&self) -> &Group {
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
            kernel: ctx.kernel(
                &wgsl::compose_with("mrpnn/network_pass", &[(wgsl::NETWORK, network)])?,
                "main",
                &[weights_layout(shape), NetworkPassBindings::layout()],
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
    pub fn groups(&self, ctx: &GpuContext, queue: &Queue, params: &NetworkParams) -> Vec<Group> {
        let params = ctx.uniform("network params", params);
        queue
            .chunks
            .iter()
            .map(|chunk| {
                ctx.group(NetworkPassBindings {
                    descriptors: &queue.records_view,
                    params: &params,
                    chunk,
                    query_count: &queue.counters,
                    s_ms: &queue.s_ms,
                })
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
        queue.set_length(ctx, inputs.len() as u32);
        let params = NetworkParams {
            albedo: [1.0; 3],
            record_albedo: 1,
        };
        let groups = self.groups(ctx, &queue, &params);
        let mut out = Vec::with_capacity(inputs.len());
        for (c, group) in groups.iter().enumerate() {
            let n = queue.chunk_len(c, inputs.len() as u32);
            let first = c * queue.chunk_size as usize;
            let mut flat = Vec::with_capacity(n as usize * RECORD_STRIDE);
            for (d, a) in &inputs[first..first + n as usize] {
                push_record(&mut flat, d, *a);
            }
            queue.write_records(ctx, &flat);
            let mut encoder = ctx.encoder();
            self.kernel
                .encode(&mut encoder, &[weights.group(), group], [n, 1, 1]);
            ctx.submit("the network pass", encoder)?;
            out.extend(queue.read_s_ms(ctx, n)?.iter().map(|v| v[0]));
        }
        Ok(out)
    }
}
