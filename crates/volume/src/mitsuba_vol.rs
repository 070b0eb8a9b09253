//! Mitsuba's `.vol` grid format (version 3, float32, one channel).
//!
//! Layout: `"VOL"`, u8 version 3, i32 encoding (1 = float32), i32 xres, yres, zres, i32 channels,
//! 6 f32 bounding box (min xyz, max xyz), then `xres*yres*zres*channels` little-endian f32 with
//! x fastest, then y, then z. The bounding box sets the voxel size (the aspect ratio).

use crate::bytes::{ByteReader, write_file_atomic};
use crate::{DenseGrid, VolumeError};
use std::path::Path;

/// Parses a `.vol` file's bytes.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<DenseGrid, VolumeError> {
    let mut r = ByteReader::new(path, bytes);
    let magic = r.take(3, "the magic number")?;
    if magic != b"VOL" {
        return Err(r.error(format!(
            "not a Mitsuba .vol file (magic {magic:?}, expected \"VOL\")"
        )));
    }
    let version = r.u8("the version")?;
    if version != 3 {
        return Err(r.error(format!(
            "unsupported .vol version {version} (only 3 is read)"
        )));
    }
    let encoding = r.i32("the encoding")?;
    if encoding != 1 {
        return Err(r.error(format!(
            "unsupported .vol encoding {encoding} (only 1 = float32 is read)"
        )));
    }
    let mut dims = [0usize; 3];
    for (a, d) in dims.iter_mut().enumerate() {
        let v = r.i32("the resolution")?;
        if v <= 0 {
            return Err(r.error(format!("resolution {v} on axis {a} must be positive")));
        }
        *d = v as usize;
    }
    let channels = r.i32("the channel count")?;
    if channels != 1 {
        return Err(r.error(format!(
            "{channels} channels: only single-channel (density) .vol files are read"
        )));
    }
    let mut bbox = [0f32; 6];
    for b in bbox.iter_mut() {
        *b = r.f32("the bounding box")?;
    }
    crate::grid::check_dims(dims).map_err(|e| e.in_file(path))?;
    let mut voxel = [1.0f64; 3];
    for a in 0..3 {
        let extent = bbox[a + 3] as f64 - bbox[a] as f64;
        if !extent.is_finite() || extent <= 0.0 {
            return Err(r.error(format!(
                "bounding box {:?}..{:?} is empty or not finite on axis {a}",
                &bbox[..3],
                &bbox[3..]
            )));
        }
        voxel[a] = extent / dims[a] as f64;
    }
    let n = dims[0] * dims[1] * dims[2];
    let data = r.f32s(n, "the voxel data")?;
    if r.remaining() != 0 {
        return Err(r.error(format!(
            "{} unexpected bytes after the voxel data",
            r.remaining()
        )));
    }
    DenseGrid::with_voxel_size(dims, voxel, data).map_err(|e| e.in_file(path))
}

/// Encodes a grid as `.vol`, its bounding box being its placement in the unit cube.
pub fn encode(grid: &DenseGrid) -> Vec<u8> {
    let d = grid.dims();
    let p = grid.placement();
    let mut out = Vec::with_capacity(48 + grid.data().len() * 4);
    out.extend_from_slice(b"VOL");
    out.push(3);
    out.extend_from_slice(&1i32.to_le_bytes());
    for v in d {
        out.extend_from_slice(&(v as i32).to_le_bytes());
    }
    out.extend_from_slice(&1i32.to_le_bytes());
    for v in p.min.iter().chain(p.max.iter()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in grid.data() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Writes a grid as `.vol` (see [`encode`]).
pub fn write(grid: &DenseGrid, path: &Path) -> Result<(), VolumeError> {
    write_file_atomic(path, &encode(grid))
}
