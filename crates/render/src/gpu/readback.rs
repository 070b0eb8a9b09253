//! Copies of GPU textures back to the CPU (tests, tools; never in a per-frame path).

use crate::{GpuContext, RenderError};

/// Reads one mip level of an r32float texture (2D or 3D) as x-fastest f32 values.
pub(crate) fn read_r32f_level(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    level: u32,
) -> Result<Vec<f32>, RenderError> {
    read_f32_level(ctx, texture, level, 1)
}

/// Reads one mip level of a texture of `channels` f32 per texel (r32float: 1, rgba32float: 4)
/// as x-fastest f32 values, channels interleaved.
pub(crate) fn read_f32_level(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    level: u32,
    channels: u32,
) -> Result<Vec<f32>, RenderError> {
    let size = texture.size().mip_level_size(level, texture.dimension());
    let (w, h, d) = (size.width, size.height, size.depth_or_array_layers);
    let unpadded = w * size_of::<f32>() as u32 * channels;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * h as u64 * d as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        size,
    );
    ctx.queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    ctx.wait()?;
    let mapped = slice
        .get_mapped_range()
        .map_err(|e| RenderError::Gpu(format!("map readback buffer: {e}")))?;
    let mut out = Vec::with_capacity((w * h * d * channels) as usize);
    for row in mapped.chunks_exact(padded as usize) {
        out.extend(bytemuck::cast_slice::<u8, f32>(&row[..unpadded as usize]));
    }
    drop(mapped);
    buffer.unmap();
    Ok(out)
}

/// Reads the first `bytes` of a storage buffer (which must have COPY_SRC) as f32 values.
pub(crate) fn read_buffer_f32(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<f32>, RenderError> {
    let staging = staged(ctx, buffer, bytes);
    staging.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    ctx.wait()?;
    mapped_f32(&staging)
}

/// [`read_buffer_f32`] without blocking: the map completes when the caller's event loop lets
/// the GPU answer (a page's; natively the device is waited for).
pub(crate) async fn read_buffer_f32_async(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<f32>, RenderError> {
    let staging = staged(ctx, buffer, bytes);
    let mapped = Mapped::default();
    let done = mapped.clone();
    staging
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| done.finish(r));
    mapped.wait(ctx).await?;
    mapped_f32(&staging)
}

/// A mappable copy of the first `bytes` of `buffer`, submitted.
fn staged(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: u64) -> wgpu::Buffer {
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    staging
}

/// The f32 values of a mapped `staging` buffer, which it then unmaps.
fn mapped_f32(staging: &wgpu::Buffer) -> Result<Vec<f32>, RenderError> {
    let out = bytemuck::cast_slice::<u8, f32>(
        &staging
            .slice(..)
            .get_mapped_range()
            .map_err(|e| RenderError::Gpu(format!("map readback buffer: {e}")))?,
    )
    .to_vec();
    staging.unmap();
    Ok(out)
}

/// A map's completion as a future (the callback stores the result and wakes the waiter).
#[derive(Clone, Default)]
struct Mapped(std::sync::Arc<std::sync::Mutex<MapState>>);

/// The map's result once the callback ran, and the task waiting for it.
#[derive(Default)]
struct MapState {
    result: Option<Result<(), wgpu::BufferAsyncError>>,
    waiter: Option<std::task::Waker>,
}

impl Mapped {
    fn finish(&self, r: Result<(), wgpu::BufferAsyncError>) {
        let mut s = self.0.lock().unwrap_or_else(|e| e.into_inner());
        s.result = Some(r);
        if let Some(w) = s.waiter.take() {
            w.wake();
        }
    }

    async fn wait(&self, ctx: &GpuContext) -> Result<(), RenderError> {
        // A native device answers once waited for; a page's answers by itself, later.
        if crate::platform::CAN_WAIT {
            ctx.wait()?;
        }
        std::future::poll_fn(|cx| {
            let mut s = self.0.lock().unwrap_or_else(|e| e.into_inner());
            match s.result.take() {
                Some(r) => std::task::Poll::Ready(
                    r.map_err(|e| RenderError::Gpu(format!("map readback buffer: {e}"))),
                ),
                None => {
                    s.waiter = Some(cx.waker().clone());
                    std::task::Poll::Pending
                }
            }
        })
        .await
    }
}

/// Reads the first `bytes` of a storage buffer (which must have COPY_SRC) as u32 values.
pub(crate) fn read_buffer_u32(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<u32>, RenderError> {
    Ok(read_buffer_f32(ctx, buffer, bytes)?
        .into_iter()
        .map(f32::to_bits)
        .collect())
}
