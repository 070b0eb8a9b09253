//! How the feature passes read their textures (`shaders/features/lookups_exact.wgsl` or
//! `lookups_filtered.wgsl`): through a sampler where the adapter's filtering is exact in f32
//! (the same values, for fewer instructions: 3.3x faster mips and 1.6x faster fields on
//! lavapipe, docs/performance.md), by hand from texel loads everywhere else.

use crate::shared::filter_probe::filtering_is_exact;
use crate::{GpuContext, RenderError};

/// The texture reads of the passes on one adapter: the import to compile with and the sampler
/// to bind.
pub struct FeatureLookups {
    /// `(import, module)` for `wgsl::compose_with`.
    pub alias: (&'static str, &'static str),
    /// Linear, nearest level, clamped to the edge or (`zero_border`) a transparent black
    /// border; read only by the filtered lookups.
    pub sampler: wgpu::Sampler,
}

impl FeatureLookups {
    /// The reads for `ctx`; `zero_border`: the pass reads zero outside its textures (the
    /// filtered reads then also need `ADDRESS_MODE_CLAMP_TO_BORDER`).
    pub fn new(ctx: &GpuContext, zero_border: bool) -> Result<FeatureLookups, RenderError> {
        let border = ctx
            .device
            .features()
            .contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER);
        let filtered = (border || !zero_border) && filtering_is_exact(ctx)?;
        let (address_mode, border_color) = if zero_border && border {
            (
                wgpu::AddressMode::ClampToBorder,
                Some(wgpu::SamplerBorderColor::TransparentBlack),
            )
        } else {
            (wgpu::AddressMode::ClampToEdge, None)
        };
        let sampler = linear_sampler(ctx, "feature pass reads", address_mode, border_color);
        let module = if filtered {
            "features/lookups_filtered"
        } else {
            "features/lookups_exact"
        };
        Ok(FeatureLookups {
            alias: ("features/lookups_exact", module),
            sampler,
        })
    }
}

/// A sampler linear within a level, taking the nearest level, with `address_mode` on every
/// axis (the feature passes' and the descriptor's filtered reads).
pub(crate) fn linear_sampler(
    ctx: &GpuContext,
    label: &str,
    address_mode: wgpu::AddressMode,
    border_color: Option<wgpu::SamplerBorderColor>,
) -> wgpu::Sampler {
    ctx.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: address_mode,
        address_mode_v: address_mode,
        address_mode_w: address_mode,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Nearest,
        border_color,
        ..Default::default()
    })
}
