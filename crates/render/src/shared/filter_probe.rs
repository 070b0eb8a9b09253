//! Whether the adapter's texture filtering is exact (f32 weights, as lavapipe's) or fixed point
//! (8 sub-texel bits on most GPUs), measured once per context (`shaders/shared/filter_probe.wgsl`):
//! passes may read through a sampler where it is exact, and must interpolate by hand where not.

use crate::gpu::bind::{Bindings, bind_group};
use crate::gpu::readback;
use crate::{GpuContext, RenderError, wgsl};

bind_group! {
    /// The probe's bindings (`shared/filter_probe.wgsl`).
    pub struct FilterProbeBindings in "shared/filter_probe" as Pass {
        /// A 2 x 1 r32float ramp: 0, then 1.
        ramp: Texture2d,
        /// Linear, clamped to the edge.
        ramp_sampler: Sampler,
        /// Texture-space u of each sample.
        coords: Storage,
        /// The samples.
        samples: StorageReadWrite,
    }
}

/// Samples the probe takes: fractions spread over (0, 1), none a multiple of 1/256.
const PROBES: usize = 64;

/// Largest error of a sample that exact f32 filtering allows (fixed-point weights err by up to
/// 1/512).
const EXACT: f32 = 1e-5;

/// Whether linear filtering on `ctx`'s adapter returns the f32 lerp of the texels (to [`EXACT`]),
/// measured by a dispatch the first time a context is asked; `false` (interpolate by hand) where
/// the measurement cannot be waited for (a page).
pub fn filtering_is_exact(ctx: &GpuContext) -> Result<bool, RenderError> {
    if let Some(exact) = ctx.filtering_exact.get() {
        return Ok(*exact);
    }
    if !crate::platform::CAN_WAIT {
        return Ok(*ctx.filtering_exact.get_or_init(|| false));
    }
    let exact = measure(ctx)?;
    Ok(*ctx.filtering_exact.get_or_init(|| exact))
}

fn measure(ctx: &GpuContext) -> Result<bool, RenderError> {
    use wgpu::util::DeviceExt;
    let fractions: Vec<f32> = (0..PROBES)
        .map(|i| (i as f32 + 0.5) / PROBES as f32 + 1.0 / 1031.0)
        .collect();
    // Texel centres are at u = 0.25 and 0.75: a fraction f of the way is u = 0.25 + f / 2.
    let coords: Vec<f32> = fractions.iter().map(|f| 0.25 + 0.5 * f).collect();
    let ramp = ctx.device.create_texture_with_data(
        &ctx.queue,
        &wgpu::TextureDescriptor {
            label: Some("filter probe ramp"),
            size: wgpu::Extent3d {
                width: 2,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&[0.0f32, 1.0]),
    );
    let sampler = ctx.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("filter probe"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let coords_buffer = ctx.storage("filter probe coords", bytemuck::cast_slice(&coords));
    let bytes = (PROBES * size_of::<f32>()) as u64;
    let samples = ctx.storage_zeroed("filter probe samples", bytes);
    let kernel = ctx.kernel(
        &wgsl::compose("shared/filter_probe")?,
        "main",
        &[FilterProbeBindings::layout()],
    )?;
    let group = ctx.group(FilterProbeBindings {
        ramp: &ramp.create_view(&Default::default()),
        ramp_sampler: &sampler,
        coords: &coords_buffer,
        samples: &samples,
    });
    let mut encoder = ctx.encoder();
    kernel.encode(&mut encoder, &[&group], [PROBES as u32, 1, 1]);
    ctx.submit("the filter probe", encoder)?;
    let got = readback::read_buffer_f32(ctx, &samples, bytes)?;
    Ok(got
        .iter()
        .zip(&fractions)
        .all(|(g, f)| (g - f).abs() <= EXACT))
}
