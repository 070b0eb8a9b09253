#![no_main]
//! Arbitrary bytes as a file for the openvdb reader: an error or a grid, never a panic. The
//! reader's budget of 2^26 voxels (256 MiB) keeps its one allocation that the file size does not
//! bound (densifying tiles) under `-malloc_limit_mb=512`, so any larger allocation is a finding.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mrpnn_volume::openvdb::parse_within(std::path::Path::new("fuzz"), data, 1 << 26);
});
