#![no_main]
//! Arbitrary bytes as a file for the openvdb reader: an error or a grid, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mrpnn_volume::openvdb::parse(std::path::Path::new("fuzz"), data);
});
