//! What the test crates share: the GPU context or a skip that `cargo test` shows, the files
//! beside the repository (the authors' reference weights and vectors), and a small
//! deterministic RNG.
//!
//! A skip is written to the process's stderr directly: libtest captures `eprintln!` of a
//! passing test and shows nothing, so a skipped test would read as a plain "ok". Where a
//! machine must have what a test needs (CI), `MRPNN_REQUIRE_GPU=1`, `MRPNN_REQUIRE_REFERENCE=1`
//! or `MRPNN_REQUIRE_TRAINER=1` turns the skip into a failure.

//!
//! It depends on no other crate of the workspace, so that every crate can use it in its tests.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output};

/// Says `SKIPPED test: why` where `cargo test` shows it (see the crate docs), unless
/// `require_var` is set to 1, where it panics with the reason instead.
pub fn skip(test: &str, why: &str, require_var: &str) {
    if std::env::var(require_var).as_deref() == Ok("1") {
        panic!("{test}: {why} ({require_var}=1 makes this a failure)");
    }
    let line = format!("\nSKIPPED {test}: {why} (set {require_var}=1 to make this a failure)\n");
    let _ = std::io::stderr().write_all(line.as_bytes());
}

/// The GPU context a test asked for (`GpuContext::new()`), or a visible skip when there is
/// none (a failure under `MRPNN_REQUIRE_GPU=1`).
pub fn gpu_or_skip<T, E: std::fmt::Display>(test: &str, context: Result<T, E>) -> Option<T> {
    match context {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            skip(test, &e.to_string(), "MRPNN_REQUIRE_GPU");
            None
        }
    }
}

/// The repository's root folder.
pub fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped weights' file (`assets/weights/mrpnn.safetensors`, always in the repository).
pub fn shipped_weights() -> PathBuf {
    repository().join("assets/weights/mrpnn.safetensors")
}

/// `shared/reference/NAME` beside the repository (the authors' weights and vectors, which the
/// repository must not contain), or a visible skip (a failure under
/// `MRPNN_REQUIRE_REFERENCE=1`).
pub fn reference_or_skip(test: &str, name: &str) -> Option<PathBuf> {
    let p = repository().join("../shared/reference").join(name);
    if p.exists() {
        Some(p)
    } else {
        skip(
            test,
            &format!("{} is absent (it sits beside the repository)", p.display()),
            "MRPNN_REQUIRE_REFERENCE",
        );
        None
    }
}

/// Runs `command` and returns its output, failing the test (with its stderr) unless it
/// succeeds.
pub fn output_of(command: &mut Command) -> Output {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    assert!(
        out.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A small deterministic generator (64-bit LCG) for test inputs.
pub struct Lcg(pub u64);

impl Lcg {
    fn step(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// Uniform in [0, 1) (24 bits).
    pub fn uniform(&mut self) -> f32 {
        (self.step() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// The next 31 high bits.
    pub fn bits(&mut self) -> u64 {
        self.step() >> 33
    }

    /// Uniform in 0..n.
    pub fn below(&mut self, n: u32) -> u32 {
        (self.bits() % n as u64) as u32
    }

    /// Uniform in [0, 1) with 53 bits.
    pub fn uniform_f64(&mut self) -> f64 {
        (self.step() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A random unit vector (rejection from the cube).
    pub fn unit(&mut self) -> [f32; 3] {
        loop {
            let v = [
                self.uniform() * 2.0 - 1.0,
                self.uniform() * 2.0 - 1.0,
                self.uniform() * 2.0 - 1.0,
            ];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 0.1 && n <= 1.0 {
                return v.map(|c| c / n);
            }
        }
    }
}

/// The f32 tensor `name` of safetensors file `bytes`: its shape and values (panics, naming
/// nothing more, if it is missing or not f32: a test failure).
pub fn f32_tensor(bytes: &[u8], name: &str) -> (Vec<usize>, Vec<f32>) {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let t = st.tensor(name).unwrap();
    assert_eq!(t.dtype(), safetensors::Dtype::F32, "{name}");
    let v = t
        .data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (t.shape().to_vec(), v)
}
