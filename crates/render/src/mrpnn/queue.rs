//! A queue of queries (points the descriptor and the network are evaluated at) and the chunks
//! the gather, network and resolve passes cover it in: the render's collisions, point mode's
//! queries and gen-data's points all go through it. A chunk holds at most [`CHUNK_QUERIES`]
//! descriptor records, so memory stays bounded whatever the image size (a 1024^2 frame's
//! descriptors would take ~2.4 GB at once). The chunks' indirect dispatch arguments are
//! computed on the GPU from the queue's length ([`ChunkArgs`], `shaders/mrpnn/chunk_args.wgsl`).

use super::layout::{
    QUEUE_COUNTER_BYTES, QueueCounter, RECORD_STRIDE, RECORD_VEC4S, RECORDS_PER_ROW, record_texel,
};
use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::{INDIRECT_ARGS_BYTES, Kernel};
use crate::gpu::readback;
use crate::{GpuContext, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};

/// The most queries one chunk covers (its records take `CHUNK_QUERIES * RECORD_STRIDE * 4` bytes,
/// 76 MB).
pub const CHUNK_QUERIES: u32 = 1 << 15;

/// Bytes of one network output (S_ms per channel, a vec4).
const S_MS_BYTES: u64 = size_of::<[f32; 4]>() as u64;

bind_group! {
    /// The chunk arguments pass's bindings (`mrpnn/chunk_args.wgsl`).
    pub struct ChunkArgsBindings in "mrpnn/chunk_args" as Pass {
        /// [`ArgsParams`].
        params: Uniform,
        /// The queue's counters (its length).
        query_count: Storage,
        /// The arguments, one [`crate::gpu::kernel::IndirectArgs`] per chunk.
        args: StorageReadWrite,
    }
}

/// A point the descriptor and the network are evaluated at: collision point, view direction and
/// the stencil frame's Y axis (Z = omega x Y), in world units of the unit cube, and (for the
/// render) the pixel it belongs to (`Query` of `mrpnn/frame.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct PointQuery {
    /// The point u.
    pub u: [f32; 3],
    /// The pixel whose running mean receives the network's term (render only).
    pub pixel: u32,
    /// Unit view direction omega (camera to medium).
    pub omega: [f32; 3],
    /// The light slot it is lit by (0: the sun, or point mode's single light).
    pub light_slot: u32,
    /// Unit vector orthogonal to omega: the stencil frame's Y axis.
    pub y_axis: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

crate::gpu_struct!(
    PointQuery,
    "mrpnn/frame",
    "Query",
    [u, pixel, omega, light_slot, y_axis]
);

impl PointQuery {
    /// A query at `u` looking along `omega` with frame axis `y_axis`.
    pub fn new(u: [f32; 3], omega: [f32; 3], y_axis: [f32; 3]) -> PointQuery {
        PointQuery {
            u,
            pixel: 0,
            omega,
            light_slot: 0,
            y_axis,
            _pad1: 0,
        }
    }
}

/// `ChunkParams` of `mrpnn/frame.wgsl`: the first query of a chunk.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ChunkParams {
    /// Index of the chunk's first query.
    pub base: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(ChunkParams, "mrpnn/frame", "ChunkParams", [base]);

/// Uniforms of `mrpnn/chunk_args.wgsl`.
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
    "mrpnn/chunk_args",
    "ArgsParams",
    [chunks, chunk_size, workgroup]
);

/// A queue's buffers: the queries, their counters ([`QueueCounter`]) and one chunk's records
/// and outputs, with one small uniform per chunk.
pub struct Queue {
    /// The queries (`PointQuery`), up to the capacity.
    pub queries: wgpu::Buffer,
    /// The counters, one u32 per [`QueueCounter`].
    pub counters: wgpu::Buffer,
    /// One chunk's descriptor records: `RECORD_VEC4S` texels each, [`RECORDS_PER_ROW`] records
    /// per row of an `rgba32float` texture (lavapipe reads and writes a storage buffer one lane at
    /// a time, a texture a vector at a time).
    pub records: wgpu::Texture,
    /// Its view.
    pub records_view: wgpu::TextureView,
    /// One chunk's network outputs (vec4 each).
    pub s_ms: wgpu::Buffer,
    /// Per chunk, its [`ChunkParams`] uniform.
    pub chunks: Vec<wgpu::Buffer>,
    /// Queries per chunk (at most [`CHUNK_QUERIES`]).
    pub chunk_size: u32,
    capacity: u32,
}

impl Queue {
    /// A queue for up to `capacity` queries (at least 1).
    pub fn new(ctx: &GpuContext, capacity: u32) -> Result<Queue, RenderError> {
        let capacity = capacity.max(1);
        let chunk_size = capacity.min(CHUNK_QUERIES);
        let n_chunks = capacity.div_ceil(chunk_size);
        let query_bytes = capacity as u64 * size_of::<PointQuery>() as u64;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if query_bytes > limit {
            return Err(RenderError::InvalidParameter(format!(
                "{capacity} queries need {query_bytes} bytes of queue; this adapter allows {limit}"
            )));
        }
        ctx.checked("allocating the query queue", || {
            let records = ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("descriptor records"),
                size: wgpu::Extent3d {
                    width: RECORDS_PER_ROW * RECORD_VEC4S,
                    height: chunk_size.div_ceil(RECORDS_PER_ROW),
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            Queue {
                queries: ctx.storage_zeroed("queries", query_bytes),
                counters: ctx.storage_zeroed("query counters", QUEUE_COUNTER_BYTES),
                records_view: records.create_view(&Default::default()),
                records,
                s_ms: ctx.storage_zeroed("network outputs", chunk_size as u64 * S_MS_BYTES),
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
                capacity,
            }
        })
    }

    /// The most queries it holds.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// Zeroes every counter (the queue starts over for a new render).
    pub fn clear_counters(&self, ctx: &GpuContext) {
        ctx.queue
            .write_buffer(&self.counters, 0, &[0u8; QUEUE_COUNTER_BYTES as usize]);
    }

    /// Queries in chunk `c` of a queue holding `count` (for the host's own dispatches).
    pub fn chunk_len(&self, c: usize, count: u32) -> u32 {
        count
            .saturating_sub(c as u32 * self.chunk_size)
            .min(self.chunk_size)
    }

    /// Encodes clearing the length (before a band queues its collisions).
    pub fn clear_length(&self, encoder: &mut wgpu::CommandEncoder) {
        let at = QueueCounter::Length.index() as u64 * size_of::<u32>() as u64;
        encoder.clear_buffer(&self.counters, at, Some(size_of::<u32>() as u64));
    }

    /// Sets the length (queries the host wrote itself).
    pub fn set_length(&self, ctx: &GpuContext, length: u32) {
        let at = QueueCounter::Length.index() as u64 * size_of::<u32>() as u64;
        ctx.queue
            .write_buffer(&self.counters, at, bytemuck::bytes_of(&length));
    }

    /// Reads counter `c` back.
    pub fn read_counter(&self, ctx: &GpuContext, c: QueueCounter) -> Result<u32, RenderError> {
        Ok(readback::read_buffer_u32(ctx, &self.counters, QUEUE_COUNTER_BYTES)?[c.index()])
    }

    /// Uploads host records (`RECORD_STRIDE` floats each) into the chunk's records.
    pub fn write_records(&self, ctx: &GpuContext, flat: &[f32]) {
        let n = flat.len() / RECORD_STRIDE;
        let row_texels = (RECORDS_PER_ROW * RECORD_VEC4S) as usize;
        let rows = n.div_ceil(RECORDS_PER_ROW as usize);
        let mut texels = vec![0f32; rows * row_texels * 4];
        for (r, rec) in flat.chunks_exact(RECORD_STRIDE).enumerate() {
            let (x, y) = record_texel(r as u32, 0);
            let at = (y as usize * row_texels + x as usize) * 4;
            texels[at..at + RECORD_STRIDE].copy_from_slice(rec);
        }
        ctx.queue.write_texture(
            self.records.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_texels as u32 * size_of::<[f32; 4]>() as u32),
                rows_per_image: Some(rows as u32),
            },
            wgpu::Extent3d {
                width: row_texels as u32,
                height: rows as u32,
                depth_or_array_layers: 1,
            },
        );
    }

    /// The chunk's first `n` records, read back (`RECORD_STRIDE` floats each).
    pub fn read_records(&self, ctx: &GpuContext, n: u32) -> Result<Vec<f32>, RenderError> {
        let texels = readback::read_f32_level(ctx, &self.records, 0, 4)?;
        let row_floats = (RECORDS_PER_ROW * RECORD_VEC4S * 4) as usize;
        let mut out = Vec::with_capacity(n as usize * RECORD_STRIDE);
        for r in 0..n {
            let (x, y) = record_texel(r, 0);
            let at = y as usize * row_floats + x as usize * 4;
            out.extend_from_slice(&texels[at..at + RECORD_STRIDE]);
        }
        Ok(out)
    }

    /// The chunk's first `n` network outputs, read back.
    pub fn read_s_ms(&self, ctx: &GpuContext, n: u32) -> Result<Vec<[f32; 4]>, RenderError> {
        let v = readback::read_buffer_f32(ctx, &self.s_ms, n as u64 * S_MS_BYTES)?;
        Ok(v.chunks_exact(4)
            .map(|s| [s[0], s[1], s[2], s[3]])
            .collect())
    }

    /// Uploads host queries (and sets the length to their count).
    pub fn upload(&self, ctx: &GpuContext, queries: &[PointQuery]) {
        ctx.queue
            .write_buffer(&self.queries, 0, bytemuck::cast_slice(queries));
        self.set_length(ctx, queries.len() as u32);
    }
}

/// The indirect arguments of a queue's chunks, computed on the GPU from its length.
pub struct ChunkArgs {
    /// One [`crate::gpu::kernel::IndirectArgs`] per chunk.
    pub buffer: wgpu::Buffer,
    /// The arguments pass's bind group.
    pub group: Group,
    /// Chunks.
    pub chunks: u32,
}

impl ChunkArgs {
    /// The arguments buffer for `queue`, for passes of `workgroup` invocations.
    pub fn new(ctx: &GpuContext, queue: &Queue, workgroup: u32) -> ChunkArgs {
        let chunks = queue.chunks.len() as u32;
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk dispatch arguments"),
            size: chunks as u64 * INDIRECT_ARGS_BYTES,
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
        let group = ctx.group(ChunkArgsBindings {
            params: &params,
            query_count: &queue.counters,
            args: &buffer,
        });
        ChunkArgs {
            buffer,
            group,
            chunks,
        }
    }

    /// Where chunk `c`'s arguments are in [`Self::buffer`], bytes.
    pub fn offset(c: usize) -> u64 {
        c as u64 * INDIRECT_ARGS_BYTES
    }
}

/// Compiles `mrpnn/chunk_args.wgsl`.
pub fn args_kernel(ctx: &GpuContext) -> Result<Kernel, RenderError> {
    ctx.kernel(
        &wgsl::compose("mrpnn/chunk_args")?,
        "main",
        &[ChunkArgsBindings::layout()],
    )
}
