//! The display pass (`shaders/tonemap.wgsl`): a radiance buffer into an rgba8unorm texture,
//! alone, split against a second image, or as a difference to it.

use crate::bind::{GroupLayout, Kernel, Slot};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::ToneMap;

/// Group 0 of `tonemap.wgsl`: the radiance, [`TonemapParams`], the target, the other image.
pub const TONEMAP_GROUP: GroupLayout = GroupLayout {
    module: "tonemap",
    group: 0,
    slots: &[
        Slot::Storage,
        Slot::Uniform,
        Slot::StorageTexture2dRgba8,
        Slot::Storage,
    ],
};

/// Uniforms of `tonemap.wgsl`.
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
    "tonemap",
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
            kernel: ctx.kernel("tonemap", "main", &[Some(&TONEMAP_GROUP)])?,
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
        let group = ctx.bind_group(
            &TONEMAP_GROUP,
            &[
                radiance.as_entire_binding(),
                uniform.as_entire_binding(),
                wgpu::BindingResource::TextureView(target),
                other.as_entire_binding(),
            ],
        );
        self.kernel
            .encode(encoder, &[Some(&group)], [width, height, 1]);
    }
}
