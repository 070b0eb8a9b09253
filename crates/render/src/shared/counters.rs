//! The work counters of the Monte Carlo passes (the path tracer, the label walks): one
//! `atomic<u32>` each in an `array<atomic<u32>, WORK_COUNTERS>` the pass adds to, named the
//! same on both sides (the WGSL constants are generated from [`WorkCounter`]).

use crate::gpu::readback;
use crate::{GpuContext, RenderError};

/// One work counter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WorkCounter {
    /// Paths (walks) traced.
    Paths,
    /// Scattering vertices (collisions).
    Vertices,
    /// Density lookups (tentative collisions of delta and ratio tracking).
    Lookups,
    /// Paths stopped by the bounce cap.
    BounceCapped,
    /// Tracked rays stopped by the step cap.
    StepCapped,
}

impl WorkCounter {
    /// Every counter, in index order.
    pub const ALL: [WorkCounter; 5] = [
        WorkCounter::Paths,
        WorkCounter::Vertices,
        WorkCounter::Lookups,
        WorkCounter::BounceCapped,
        WorkCounter::StepCapped,
    ];

    fn wgsl_name(self) -> &'static str {
        match self {
            WorkCounter::Paths => "COUNT_PATHS",
            WorkCounter::Vertices => "COUNT_VERTICES",
            WorkCounter::Lookups => "COUNT_LOOKUPS",
            WorkCounter::BounceCapped => "COUNT_BOUNCE_CAPPED",
            WorkCounter::StepCapped => "COUNT_STEP_CAPPED",
        }
    }
}

/// Length of the counters array (room to spare).
pub const WORK_COUNTERS: usize = 8;

/// Bytes of the counters buffer.
pub const WORK_COUNTER_BYTES: u64 = (WORK_COUNTERS * size_of::<u32>()) as u64;

/// The counters' values, by [`WorkCounter`] index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkCounts(pub [u64; WorkCounter::ALL.len()]);

impl WorkCounts {
    /// Reads a counters buffer back.
    pub fn read(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Result<WorkCounts, RenderError> {
        let v = readback::read_buffer_u32(ctx, buffer, WORK_COUNTER_BYTES)?;
        Ok(WorkCounts(WorkCounter::ALL.map(|c| v[c as usize] as u64)))
    }

    /// One counter's value.
    pub fn get(&self, c: WorkCounter) -> u64 {
        self.0[c as usize]
    }
}

/// The WGSL of the counters' names (part of `generated/constants`).
pub fn wgsl() -> String {
    let names: String = WorkCounter::ALL
        .iter()
        .map(|c| format!("const {}: u32 = {}u;\n", c.wgsl_name(), *c as usize))
        .collect();
    format!(
        "// The Monte Carlo passes' work counters (crates/render/src/shared/counters.rs).\n\
         {names}const WORK_COUNTERS: u32 = {WORK_COUNTERS}u;\n"
    )
}
