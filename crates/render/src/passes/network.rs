//! The network of algorithm.md section 5 on the GPU (`shaders/network.wgsl`): its weights as a
//! bind group that any MRPNN kernel takes ([`NetworkWeights`], swappable), and the network alone
//! on given descriptors ([`NetworkEval`], `shaders/network_eval.wgsl`). The CPU twin is
//! `mrpnn_nn::Network`.

use crate::bind::{GroupLayout, Kernel, Slot};
use crate::{GpuContext, RenderError, readback};
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::{Descriptor, FEATURES, Weights};

/// Group 2 of the MRPNN kernels (`network.wgsl`): the weights, the tensor table.
pub const NETWORK_GROUP: GroupLayout = GroupLayout {
    module: "network",
    group: 2,
    slots: &[Slot::Storage, Slot::Storage],
};

/// Group 3 of `network_eval.wgsl`: [`NetworkParams`], the descriptors, the outputs.
pub const NETWORK_EVAL_GROUP: GroupLayout = GroupLayout {
    module: "network_eval",
    group: 3,
    slots: &[Slot::Uniform, Slot::Storage, Slot::StorageReadWrite],
};

/// Uniforms of `network_eval.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct NetworkParams {
    /// Descriptors in the dispatch.
    pub query_count: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(
    NetworkParams,
    "network_eval",
    "NetworkParams",
    [query_count]
);

/// A network's weights on the GPU, ready to bind at group 2 of any MRPNN kernel.
pub struct NetworkWeights {
    group: wgpu::BindGroup,
}

impl NetworkWeights {
    /// Uploads checked weights: every tensor with its rows padded to whole vec4s, and the
    /// table of (offset in vec4s, rows, columns, 0) per tensor that `network.wgsl` reads.
    pub fn upload(ctx: &GpuContext, weights: &Weights) -> NetworkWeights {
        let (flat, offsets) = weights.gpu_layout();
        let table: Vec<[u32; 4]> = offsets
            .iter()
            .map(|(spec, offset)| [*offset, spec.rows as u32, spec.cols as u32, 0])
            .collect();
        let weights = ctx.storage("network weights", bytemuck::cast_slice(&flat));
        let tensors = ctx.storage("network tensor table", bytemuck::cast_slice(&table));
        NetworkWeights {
            group: ctx.bind_group(
                &NETWORK_GROUP,
                &[weights.as_entire_binding(), tensors.as_entire_binding()],
            ),
        }
    }

    /// The bind group ([`NETWORK_GROUP`]).
    pub fn group(&self) -> &wgpu::BindGroup {
        &self.group
    }
}

/// The network alone on given descriptors.
pub struct NetworkEval {
    kernel: Kernel,
}

impl NetworkEval {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<NetworkEval, RenderError> {
        Ok(NetworkEval {
            kernel: ctx.kernel(
                "network_eval",
                "main",
                &[None, None, Some(&NETWORK_GROUP), Some(&NETWORK_EVAL_GROUP)],
            )?,
        })
    }

    /// S_ms for each (descriptor, grey albedo).
    pub fn evaluate(
        &self,
        ctx: &GpuContext,
        weights: &NetworkWeights,
        inputs: &[(Descriptor, f32)],
    ) -> Result<Vec<f32>, RenderError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        let mut flat = Vec::with_capacity(inputs.len() * super::RECORD_STRIDE);
        for (d, a) in inputs {
            flat.extend_from_slice(&d.density);
            flat.extend_from_slice(&d.transmittance);
            flat.extend_from_slice(&d.phase);
            flat.extend_from_slice(&[d.g, d.gamma, *a]);
            flat.resize(flat.len() + super::RECORD_STRIDE - FEATURES - 3, 0.0);
        }
        let params = ctx.uniform(
            "network params",
            &NetworkParams {
                query_count: inputs.len() as u32,
                _pad: [0; 3],
            },
        );
        let descriptors = ctx.storage("descriptors", bytemuck::cast_slice(&flat));
        let bytes = inputs.len() as u64 * 4;
        let out = ctx.storage_zeroed("network outputs", bytes);
        let io = ctx.bind_group(
            &NETWORK_EVAL_GROUP,
            &[
                params.as_entire_binding(),
                descriptors.as_entire_binding(),
                out.as_entire_binding(),
            ],
        );
        let mut encoder = ctx.encoder();
        self.kernel.encode(
            &mut encoder,
            &[None, None, Some(weights.group()), Some(&io)],
            [inputs.len() as u32, 1, 1],
        );
        ctx.submit("the network pass", encoder)?;
        readback::read_buffer_f32(ctx, &out, bytes)
    }
}
