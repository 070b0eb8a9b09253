//! The display pass (`shaders/display/tonemap.wgsl`): a radiance buffer into an rgba8unorm
//! texture, alone, split against a second image, or as a difference to it.

use crate::gpu::bind::{Bindings, bind_group};
use crate::gpu::kernel::Kernel;
use crate::{GpuContext, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::ToneMap;

bind_group! {
    /// The display pass's bindings (`display/tonemap.wgsl`).
    pub struct TonemapBindings in "display/tonemap" as Pass {
        /// The radiance (vec4 per pixel).
        radiance: Storage,
        /// [`TonemapParams`].
        params: Uniform,
        /// The rgba8unorm image written.
        target_tex: StorageTexture2dRgba8,
        /// The second image of the split and difference views.
        other: Storage,
    }
}

/// Uniforms of `display/tonemap.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TonemapParams {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// `2^exposure`.
    pub scale: f32,
    /// 0: ACES fitted, 1: clamp.
    pub mode: u32,
    /// 0: image, 1: split, 2: difference.
    pub view: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(
    TonemapParams,
    "display/tonemap",
    "TonemapParams",
    [width, height, scale, mode, view]
);

/// What the display shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    /// The image.
    #[default]
    Image,
    /// Left half the image, right half the other image.
    Split,
    /// The difference of the displayed values, x4 (red: brighter than the other, blue: darker).
    Difference,
}

/// The compiled display pass.
pub struct Tonemapper {
    kernel: Kernel,
}

impl Tonemapper {
    /// Compiles the pass.
    pub fn new(ctx: &GpuContext) -> Result<Tonemapper, RenderError> {
        Ok(Tonemapper {
            kernel: ctx.kernel(
                &wgsl::compose("display/tonemap")?,
                "main",
                &[TonemapBindings::layout()],
            )?,
        })
    }

    /// Encodes the pass: `radiance` (vec4 per pixel, `width x height`) times `2^exposure`,
    /// tone-mapped into `target` (an rgba8unorm storage texture of the same size); `other`
    /// (same layout) is the second image of the split and difference views.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        radiance: &wgpu::Buffer,
        other: &wgpu::Buffer,
        view: View,
        (width, height): (u32, u32),
        exposure: f32,
        tone_map: ToneMap,
        target: &wgpu::TextureView,
    ) {
        let view = match view {
            View::Image => 0,
            View::Split => 1,
            View::Difference => 2,
        };
        let params = TonemapParams {
            width,
            height,
            scale: exposure.exp2(),
            mode: (tone_map == ToneMap::Clamp) as u32,
            view,
            _pad: [0; 3],
        };
        let uniform = ctx.uniform("tonemap params", &params);
        let group = ctx.group(TonemapBindings {
            radiance,
            params: &uniform,
            target_tex: target,
            other,
        });
        self.kernel.encode(encoder, &[&group], [width, height, 1]);
    }
}
