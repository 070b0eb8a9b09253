#![no_main]
//! Arbitrary bytes as a safetensors weights file: an error or complete weights, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mrpnn_nn::Weights::from_bytes(data);
});
