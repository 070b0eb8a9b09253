//! A queue of queries (points the descriptor and the network are evaluated at) and the chunks
//! the gather, network and resolve passes cover it in: the render's collisions, point mode's
//! queries and gen-data's points all go through it. A chunk holds at most [`CHUNK_QUERIES`]
//! descriptor records, so memory stays bounded whatever the image size (a 1024^2 frame's
//! descriptors would take ~2.4 GB at once).

use crate::bind::{GroupLayout, Kernel, Slot};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};

/// The most queries one chunk covers (its records take `CHUNK_QUERIES * RECORD_STRIDE * 4` bytes,
/// 76 MB).
pub const CHUNK_QUERIES: u32 = 1 << 15;

/// Group 0 of `dispatch_args.wgsl`: [`ArgsParams`], the queue's length, the arguments.
pub const ARGS_GROUP: GroupLayout = GroupLayout {
    module: "dispatch_args",
    group: 0,
    slots: &[Slot::Uniform, Slot::Storage, Slot::StorageReadWrite],
};

/// A point the descriptor and the network are evaluated at: collision point, view direction and
/// the stencil frame's Y axis (Z = omega x Y), in world units of the unit cube, and (for the
/// render) the pixel it belongs to (`Query` of `mrpnn_frame.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct PointQuery {
    /// The point u.
    pub u: [f32; 3],
    /// The pixel whose running mean receives the network's term (render only).
    pub pixel: u32,
    /// Unit view direction omega (camera to medium).
    pub omega: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Unit vector orthogonal to omega: the stencil frame's Y axis.
    pub y_axis: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

crate::gpu_struct!(
    PointQuery,
    "mrpnn_frame",
    "Query",
    [u, pixel, omega, y_axis]
);

impl PointQuery {
    /// A query at `u` looking along `omega` with frame axis `y_axis`.
    pub fn new(u: [f32; 3], omega: [f32; 3], y_axis: [f32; 3]) -> PointQuery {
        PointQuery {
            u,
            pixel: 0,
            omega,
            _pad0: 0,
            y_axis,
            _pad1: 0,
        }
    }
}

/// `ChunkParams` of `mrpnn_frame.wgsl`: the first query of a chunk.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ChunkParams {
    /// Index of the chunk's first query.
    pub base: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(ChunkParams, "mrpnn_frame", "ChunkParams", [base]);

/// Uniforms of `dispatch_args.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ArgsParams {
    /// Chunks to write arguments for.
    pub chunks: u32,
    /// Queries per chunk.
    pub chunk_size: u32,
    /// Invocations per workgroup of the passes the arguments dispatch.
    pub workgroup: u32,
    /// Padding.
    pub _pad: u32,
}

crate::gpu_struct!(
    ArgsParams,
    "dispatch_args",
    "ArgsParams",
    [chunks, chunk_size, workgroup]
);

/// A queue's buffers: the queries, their count (and, for the render, the evaluations counter)
/// and one chunk's records and outputs, with one small uniform per chunk.
pub struct Queue {
    /// The queries (`PointQuery`), up to the capacity.
    pub queries: wgpu::Buffer,
    /// `[count, evaluations]` (u32).
    pub counters: wgpu::Buffer,
    /// One chunk's descriptor records (`RECORD_STRIDE` floats each).
    pub records: wgpu::Buffer,
    /// One chunk's network outputs (vec4 each).
    pub s_ms: wgpu::Buffer,
    /// Per chunk, its [`ChunkParams`] uniform.
    pub chunks: Vec<wgpu::Buffer>,
    /// Queries per chunk (at most [`CHUNK_QUERIES`]).
    pub chunk_size: u32,
}

impl Queue {
    /// A queue for up to `capacity` queries (at least 1).
    pub fn new(ctx: &GpuContext, capacity: u32) -> Result<Queue, RenderError> {
        let capacity = capacity.max(1);
        let chunk_size = capacity.min(CHUNK_QUERIES);
        let n_chunks = capacity.div_ceil(chunk_size);
        let record_bytes = chunk_size as u64 * super::RECORD_STRIDE as u64 * 4;
        let query_bytes = capacity as u64 * std::mem::size_of::<PointQuery>() as u64;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if query_bytes.max(record_bytes) > limit {
            return Err(RenderError::InvalidParameter(format!(
                "{capacity} queries need {} bytes of queue; this adapter allows {limit}",
                query_bytes.max(record_bytes)
            )));
        }
        ctx.checked("allocating the query queue", || Queue {
            queries: ctx.storage_zeroed("queries", query_bytes),
            counters: ctx.storage_zeroed("query counters", 8),
            records: ctx.storage_zeroed("descriptor records", record_bytes),
            s_ms: ctx.storage_zeroed("network outputs", chunk_size as u64 * 16),
            chunks: (0..n_chunks)
                .map(|c| {
                    ctx.uniform(
                        "chunk",
                        &ChunkParams {
                            base: c * chunk_size,
                            _pad: [0; 3],
                        },
                    )
                })
                .collect(),
            chunk_size,
        })
    }

    /// Queries in chunk `c` of a queue holding `count` (for the host's own dispatches).
    pub fn chunk_len(&self, c: usize, count: u32) -> u32 {
        count
            .saturating_sub(c as u32 * self.chunk_size)
            .min(self.chunk_size)
    }

    /// Uploads host queries (their count into `counters[0]`).
    pub fn upload(&self, ctx: &GpuContext, queries: &[PointQuery]) {
        ctx.queue
            .write_buffer(&self.queries, 0, bytemuck::cast_slice(queries));
        ctx.queue.write_buffer(
            &self.counters,
            0,
            bytemuck::bytes_of(&(queries.len() as u32)),
        );
    }
}

/// The indirect arguments of a queue's chunks, computed on the GPU from its length.
pub struct ChunkArgs {
    /// Three u32 per chunk (`dispatch_workgroups_indirect` at offset 12 c).
    pub buffer: wgpu::Buffer,
    group: wgpu::BindGroup,
    chunks: u32,
}

impl ChunkArgs {
    /// The arguments buffer for `queue`, for passes of `workgroup` invocations.
    pub fn new(ctx: &GpuContext, queue: &Queue, workgroup: u32) -> ChunkArgs {
        let chunks = queue.chunks.len() as u32;
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk dispatch arguments"),
            size: chunks as u64 * 12,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
            mapped_at_creation: false,
        });
        let params = ctx.uniform(
            "chunk argument params",
            &ArgsParams {
                chunks,
                chunk_size: queue.chunk_size,
                workgroup,
                _pad: 0,
            },
        );
        let group = ctx.bind_group(
            &ARGS_GROUP,
            &[
                params.as_entire_binding(),
                queue.counters.as_entire_binding(),
                buffer.as_entire_binding(),
            ],
        );
        ChunkArgs {
            buffer,
            group,
            chunks,
        }
    }

    /// Encodes the pass that writes the arguments (with timestamps if given).
    pub fn encode(
        &self,
        kernel: &Kernel,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        kernel.encode_timed(
            encoder,
            &[Some(&self.group)],
            crate::bind::Dispatch::Covering([self.chunks, 1, 1]),
            timestamps,
        );
    }
}

/// Compiles `dispatch_args.wgsl`.
pub fn args_kernel(ctx: &GpuContext) -> Result<Kernel, RenderError> {
    ctx.kernel("dispatch_args", "main", &[Some(&ARGS_GROUP)])
}
