//! Shared by the GPU tests: the adapter, or a clear skip.

use mrpnn_render::GpuContext;

/// The test GPU context. Without a Vulkan adapter the test is skipped with a message, unless
/// `MRPNN_REQUIRE_GPU=1` (set by `.ci/run`), where a missing adapter is a failure.
pub fn gpu_or_skip(test: &str) -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) if std::env::var("MRPNN_REQUIRE_GPU").as_deref() != Ok("1") => {
            eprintln!("SKIPPED {test}: {e} (set MRPNN_REQUIRE_GPU=1 to make this a failure)");
            None
        }
        Err(e) => panic!("{test}: {e}"),
    }
}

/// A small deterministic generator for picking sample voxels (not every test file uses it).
#[allow(dead_code)]
pub struct Lcg(pub u64);

#[allow(dead_code)]
impl Lcg {
    pub fn below(&mut self, n: u32) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as u32
    }
}
