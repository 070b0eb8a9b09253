#![no_main]
//! Arbitrary bytes as a file for the openvdb reader, dense and sparse: an error or a grid, never
//! a panic. The reader's budget of 2^26 voxels (256 MiB) keeps its one allocation that the file
//! size does not bound (densifying tiles, or splitting them into leaves) under
//! `-malloc_limit_mb=512`, so any larger allocation is a finding.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz");
    let _ = mrpnn_volume::openvdb::parse_within(path, data, 1 << 26);
    let _ = mrpnn_volume::openvdb::parse_sparse(path, data, 1 << 26);
});
