//! The display pass (`shaders/tonemap.wgsl`): a radiance buffer into an rgba8unorm texture.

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
    /// tone-mapped into `target` (an rgba8unorm storage texture of the same size).
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        radiance: &wgpu::Buffer,
        width: u32,
        height: u32,
        exposure: f32,
        tone_map: ToneMap,
        target: &wgpu::TextureView,
    ) {
        let params = Params {
            width,
            height,
            scale: exposure.exp2(),
            mode: (tone_map == ToneMap::Clamp) as u32,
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
            ],
        });
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
    }
}
