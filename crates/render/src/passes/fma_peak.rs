//! The adapter's peak rate of plain fused multiply-adds (`shaders/fma_peak.wgsl`), the
//! yardstick for the MRPNN kernel's achieved rate (`mrpnn bench-report` times it).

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

/// The microbenchmark, ready to time: `invocations` invocations of `iterations` rounds each.
pub struct FmaPeak {
    kernel: crate::bind::Kernel,
    group: wgpu::BindGroup,
    invocations: u32,
    iterations: u32,
}

impl FmaPeak {
    /// Compiles the kernel and allocates its buffers.
    pub fn new(
        ctx: &GpuContext,
        invocations: u32,
        iterations: u32,
    ) -> Result<FmaPeak, RenderError> {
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
        Ok(FmaPeak {
            kernel,
            group,
            invocations,
            iterations,
        })
    }

    /// Scalar FMAs one dispatch performs.
    pub fn fmas(&self) -> f64 {
        self.invocations as f64 * self.iterations as f64 * FMAS_PER_ITERATION
    }

    /// Runs one dispatch and waits; returns its wall time, seconds.
    pub fn run(&self, ctx: &GpuContext) -> Result<f64, RenderError> {
        let t = Instant::now();
        let mut encoder = ctx.encoder();
        self.kernel
            .encode(&mut encoder, &[Some(&self.group)], [self.invocations, 1, 1]);
        ctx.submit("the FMA benchmark", encoder)?;
        ctx.wait()?;
        Ok(t.elapsed().as_secs_f64())
    }
}
