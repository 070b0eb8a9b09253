//! Raw little-endian `f32` voxels with a JSON sidecar describing them.
//!
//! `cloud.raw` is described by `cloud.json` beside it (either path may be given to [`load`]):
//! ```json
//! { "dims": [64, 32, 48], "layout": "x_fastest", "voxel_size": [1.0, 1.0, 1.0], "data": "cloud.raw" }
//! ```
//! `layout` is `"x_fastest"` (default; index `x + nx*(y + ny*z)`) or `"z_fastest"`
//! (index `(x*ny + y)*nz + z`); `voxel_size` (default 1) sets the aspect ratio; `data` (default:
//! the sidecar's name with `.raw`) is relative to the sidecar.

use crate::bytes::{f32s_from_le, read_file, write_file_atomic};
use crate::{DenseGrid, VolumeError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Voxel order of a raw file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Index `x + nx * (y + ny * z)`.
    #[default]
    XFastest,
    /// Index `(x * ny + y) * nz + z`.
    ZFastest,
}

/// The JSON sidecar of a raw file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// Voxel counts along x, y, z.
    pub dims: [usize; 3],
    /// Voxel order.
    #[serde(default)]
    pub layout: Layout,
    /// Physical voxel size per axis (only ratios matter).
    #[serde(default = "unit_voxel")]
    pub voxel_size: [f64; 3],
    /// Data file, relative to the sidecar; default: the sidecar's stem with `.raw`.
    #[serde(default)]
    pub data: Option<String>,
}

fn unit_voxel() -> [f64; 3] {
    [1.0; 3]
}

/// The sidecar path for a `.raw` or `.json` path.
pub fn sidecar_path(path: &Path) -> PathBuf {
    path.with_extension("json")
}

/// Loads a raw grid given either its `.raw` or its `.json` path.
pub fn load(path: &Path) -> Result<DenseGrid, VolumeError> {
    let json_path = sidecar_path(path);
    let text = std::fs::read_to_string(&json_path).map_err(|e| VolumeError::io(&json_path, e))?;
    let sidecar = parse_sidecar(&json_path, &text)?;
    let data_path = match &sidecar.data {
        Some(name) => json_path.parent().unwrap_or(Path::new(".")).join(name),
        None => json_path.with_extension("raw"),
    };
    let bytes = read_file(&data_path)?;
    grid_from(&sidecar, &data_path, &bytes)
}

/// Parses and checks a sidecar's text (`json_path` names it in errors).
pub fn parse_sidecar(json_path: &Path, text: &str) -> Result<Sidecar, VolumeError> {
    let sidecar: Sidecar = serde_json::from_str(text)
        .map_err(|e| VolumeError::format(json_path, format!("invalid sidecar: {e}")))?;
    crate::grid::check_dims(sidecar.dims).map_err(|e| e.in_file(json_path))?;
    Ok(sidecar)
}

/// Builds the grid a checked sidecar describes from the raw file's bytes (`data_path` names
/// it in errors).
pub fn grid_from(
    sidecar: &Sidecar,
    data_path: &Path,
    bytes: &[u8],
) -> Result<DenseGrid, VolumeError> {
    let [nx, ny, nz] = sidecar.dims;
    let n = nx * ny * nz;
    if bytes.len() != n * 4 {
        return Err(VolumeError::format(
            data_path,
            format!(
                "{nx} x {ny} x {nz} f32 voxels need {} bytes, the file has {}{}",
                n * 4,
                bytes.len(),
                if bytes.len() < n * 4 {
                    " (truncated)"
                } else {
                    ""
                }
            ),
        ));
    }
    let src = f32s_from_le(bytes);
    let data = match sidecar.layout {
        Layout::XFastest => src,
        Layout::ZFastest => {
            let mut d = vec![0f32; n];
            for x in 0..nx {
                for y in 0..ny {
                    for z in 0..nz {
                        d[x + nx * (y + ny * z)] = src[(x * ny + y) * nz + z];
                    }
                }
            }
            d
        }
    };
    DenseGrid::with_voxel_size(sidecar.dims, sidecar.voxel_size, data)
        .map_err(|e| e.in_file(data_path))
}

/// Writes `grid` as `<path>.raw` (x fastest) plus its `<path>.json` sidecar.
pub fn write(grid: &DenseGrid, path: &Path) -> Result<(), VolumeError> {
    let raw_path = path.with_extension("raw");
    let json_path = sidecar_path(path);
    let sidecar = Sidecar {
        dims: grid.dims(),
        layout: Layout::XFastest,
        voxel_size: grid.voxel_size(),
        data: raw_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned()),
    };
    let bytes: Vec<u8> = grid.data().iter().flat_map(|v| v.to_le_bytes()).collect();
    write_file_atomic(&raw_path, &bytes)?;
    let text = serde_json::to_string_pretty(&sidecar).expect("sidecar serialises");
    write_file_atomic(&json_path, text.as_bytes())
}
