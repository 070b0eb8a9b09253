//! The MRPNN authors' `.bin` grid: i32 `R`, then `R^3` little-endian f32 with index
//! `(x * R + y) * R + z` (z fastest). Cubic grids only.

use crate::bytes::{ByteReader, write_file_atomic};
use crate::{DenseGrid, VolumeError};
use std::path::Path;

/// Parses a `.bin` file's bytes.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<DenseGrid, VolumeError> {
    let mut r = ByteReader::new(path, bytes);
    let res = r.i32("the resolution")?;
    if res <= 0 {
        return Err(r.error(format!("resolution {res} must be positive")));
    }
    let n = res as usize;
    crate::grid::check_dims([n; 3]).map_err(|e| e.in_file(path))?;
    let expected = (n * n * n) as u64 * 4;
    if r.remaining() as u64 != expected {
        return Err(r.error(format!(
            "resolution {n} needs {expected} bytes of voxel data, the file has {}{}",
            r.remaining(),
            if (r.remaining() as u64) < expected {
                " (truncated)"
            } else {
                ""
            }
        )));
    }
    let src = r.f32s(n * n * n, "the voxel data")?;
    let mut data = vec![0f32; n * n * n];
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                data[x + n * (y + n * z)] = src[(x * n + y) * n + z];
            }
        }
    }
    DenseGrid::new([n; 3], data).map_err(|e| e.in_file(path))
}

/// Encodes a cubic grid as `.bin`; errors for other shapes.
pub fn encode(grid: &DenseGrid) -> Result<Vec<u8>, VolumeError> {
    let d = grid.dims();
    if d[0] != d[1] || d[1] != d[2] {
        return Err(VolumeError::InvalidGrid {
            path: None,
            problem: format!(
                "the .bin format holds only cubic grids; this one is {} x {} x {} (write .vol instead)",
                d[0], d[1], d[2]
            ),
        });
    }
    let n = d[0];
    let mut out = Vec::with_capacity(4 + n * n * n * 4);
    out.extend_from_slice(&(n as i32).to_le_bytes());
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                out.extend_from_slice(&grid.get(x, y, z).to_le_bytes());
            }
        }
    }
    Ok(out)
}

/// Writes a cubic grid as `.bin` (see [`encode`]).
pub fn write(grid: &DenseGrid, path: &Path) -> Result<(), VolumeError> {
    let bytes = encode(grid).map_err(|e| e.in_file(path))?;
    write_file_atomic(path, &bytes)
}
