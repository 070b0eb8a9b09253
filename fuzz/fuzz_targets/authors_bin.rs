#![no_main]
//! Arbitrary bytes as a file for the authors_bin reader: an error or a grid, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mrpnn_volume::authors_bin::parse(std::path::Path::new("fuzz"), data);
});
