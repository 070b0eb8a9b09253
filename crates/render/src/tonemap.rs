//! The display pass (`shaders/tonemap.wgsl`): a radiance buffer into an rgba8unorm texture,
//! alone, split against a second image, or as a difference to it.

use crate::{GpuContext, RenderError, shaders};
use bytemuck::{Pod, Zeroable};
use mrpnn_imaging::ToneMap;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    width: u32,
    height: u32,
    scale: f32,
    mode: u32,
    view: u32,
    _pad: [u32; 3],
}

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
    pipeline: wgpu::ComputePipeline,
}

impl Tonemapper {
    /// Compiles the pass.
    pub fn new(ctx: &GpuContext) -> Result<Tonemapper, RenderError> {
        Ok(Tonemapper {
            pipeline: ctx.compute_pipeline("tonemap", &shaders::tonemap(), "main")?,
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
        let params = Params {
            width,
            height,
            scale: exposure.exp2(),
            mode: (tone_map == ToneMap::Clamp) as u32,
            view,
            _pad: [0; 3],
        };
        let uniform = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tonemap params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: radiance.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(target),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: other.as_entire_binding(),
                },
            ],
        });
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
    }
}
