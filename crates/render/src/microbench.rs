//! Adapter microbenchmarks (`shaders/fma_peak.wgsl`): the peak rate of plain fused
//! multiply-adds, the yardstick for the MRPNN kernel's achieved rate.

use crate::{GpuContext, RenderError, shaders};
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Scalar FMAs per invocation per iteration of the shader's loop.
const FMAS_PER_ITERATION: f64 = 16.0;

/// Measures the adapter's FMA rate (scalar FMAs per second, wall clock around one dispatch of
/// `invocations` x `iterations` rounds); the median of `runs` dispatches after a warm-up.
pub fn fma_rate(
    ctx: &GpuContext,
    invocations: u32,
    iterations: u32,
    runs: u32,
) -> Result<f64, RenderError> {
    let pipeline = ctx.compute_pipeline("fma peak", &shaders::fma_peak(), "main")?;
    let params = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fma params"),
            contents: bytemuck::cast_slice(&[iterations, 0, 0, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let sink = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("fma sink"),
        size: invocations as u64 * 4,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("fma peak"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: params.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: sink.as_entire_binding(),
            },
        ],
    });
    let mut times = Vec::new();
    for run in 0..=runs {
        let t = Instant::now();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bg, &[]);
            pass.dispatch_workgroups(invocations.div_ceil(64), 1, 1);
        }
        ctx.queue.submit([enc.finish()]);
        ctx.wait()?;
        if run > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    Ok(invocations as f64 * iterations as f64 * FMAS_PER_ITERATION / median)
}
