//! The adapter's peak rate of plain fused multiply-adds (`shaders/bench/fma_peak.wgsl`), the
//! yardstick for the MRPNN kernel's achieved rate (`mrpnn bench-report` times it).

use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::Kernel;
use crate::{GpuContext, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};
use web_time::Instant;

bind_group! {
    /// The benchmark's bindings (`bench/fma_peak.wgsl`).
    pub struct FmaBindings in "bench/fma_peak" as Pass {
        /// [`FmaParams`].
        params: Uniform,
        /// One value per invocation, so the work cannot be optimised away.
        sink: StorageReadWrite,
    }
}

/// Uniforms of `bench/fma_peak.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FmaParams {
    /// Rounds of the loop.
    pub iterations: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(FmaParams, "bench/fma_peak", "FmaParams", [iterations]);

/// Scalar FMAs per invocation per iteration of the shader's loop.
const FMAS_PER_ITERATION: f64 = 16.0;

/// The microbenchmark, ready to time: `invocations` invocations of `iterations` rounds each.
pub struct FmaPeak {
    kernel: Kernel,
    group: Group,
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
        let kernel = ctx.kernel(
            &wgsl::compose("bench/fma_peak")?,
            "main",
            &[FmaBindings::layout()],
        )?;
        let params = ctx.uniform(
            "fma params",
            &FmaParams {
                iterations,
                _pad: [0; 3],
            },
        );
        let sink = ctx.storage_zeroed("fma sink", invocations as u64 * size_of::<f32>() as u64);
        let group = ctx.group(FmaBindings {
            params: &params,
            sink: &sink,
        });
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
            .encode(&mut encoder, &[&self.group], [self.invocations, 1, 1]);
        ctx.submit("the FMA benchmark", encoder)?;
        ctx.wait()?;
        Ok(t.elapsed().as_secs_f64())
    }
}
