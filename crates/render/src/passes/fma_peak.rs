//! Adapter microbenchmarks (`shaders/fma_peak.wgsl`): the peak rate of plain fused
//! multiply-adds, the yardstick for the MRPNN kernel's achieved rate.

use crate::bind::{GroupLayout, Slot};
use crate::{GpuContext, RenderError};
use bytemuck::{Pod, Zeroable};
use std::time::Instant;

/// Group 0 of `fma_peak.wgsl`: [`FmaParams`], the sink.
pub const FMA_GROUP: GroupLayout = GroupLayout {
    module: "fma_peak",
    group: 0,
    slots: &[Slot::Uniform, Slot::StorageReadWrite],
};

/// Uniforms of `fma_peak.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FmaParams {
    /// Rounds of the loop.
    pub iterations: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(FmaParams, "fma_peak", "FmaParams", [iterations]);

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
    let kernel = ctx.kernel("fma_peak", "main", &[Some(&FMA_GROUP)])?;
    let params = ctx.uniform(
        "fma params",
        &FmaParams {
            iterations,
            _pad: [0; 3],
        },
    );
    let sink = ctx.storage_zeroed("fma sink", invocations as u64 * 4);
    let group = ctx.bind_group(
        &FMA_GROUP,
        &[params.as_entire_binding(), sink.as_entire_binding()],
    );
    let mut times = Vec::new();
    for run in 0..=runs {
        let t = Instant::now();
        let mut encoder = ctx.encoder();
        kernel.encode(&mut encoder, &[Some(&group)], [invocations, 1, 1]);
        ctx.submit("the FMA benchmark", encoder)?;
        ctx.wait()?;
        if run > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    Ok(invocations as f64 * iterations as f64 * FMAS_PER_ITERATION / median)
}
