#![no_main]
//! Sidecar text and raw bytes (split by the first byte pair's length) for the raw + JSON reader.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let n = (u16::from_le_bytes([data[0], data[1]]) as usize).min(data.len() - 2);
    let (json, raw) = data[2..].split_at(n);
    let Ok(text) = std::str::from_utf8(json) else {
        return;
    };
    if let Ok(s) = mrpnn_volume::raw_json::parse_sidecar(Path::new("fuzz.json"), text) {
        let _ = mrpnn_volume::raw_json::grid_from(&s, Path::new("fuzz.raw"), raw);
    }
});
