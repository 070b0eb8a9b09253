use crate::bytes::read_file;
use crate::{DenseGrid, VolumeError, authors_bin, mitsuba_vol, openvdb, raw_json};
use std::path::Path;

/// The file formats a grid can be read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VolumeFormat {
    /// OpenVDB `.vdb` (float, double or half-float fog volume).
    OpenVdb,
    /// Mitsuba `.vol`.
    MitsubaVol,
    /// The MRPNN authors' cubic `.bin`.
    AuthorsBin,
    /// Raw f32 `.raw` with a `.json` sidecar.
    RawJson,
}

impl VolumeFormat {
    /// The format a file extension names, if any.
    pub fn from_path(path: &Path) -> Option<VolumeFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "vdb" => Some(VolumeFormat::OpenVdb),
            "vol" => Some(VolumeFormat::MitsubaVol),
            "bin" => Some(VolumeFormat::AuthorsBin),
            "raw" | "json" => Some(VolumeFormat::RawJson),
            _ => None,
        }
    }
}

fn unknown_extension(path: &Path) -> VolumeError {
    VolumeError::format(
        path,
        "unknown volume format: expected a .vdb, .vol, .bin, or .raw/.json file",
    )
}

/// Loads a grid from a file, picking the format by extension.
pub fn load(path: &Path) -> Result<DenseGrid, VolumeError> {
    match VolumeFormat::from_path(path).ok_or_else(|| unknown_extension(path))? {
        VolumeFormat::OpenVdb => openvdb::parse(path, &read_file(path)?),
        VolumeFormat::MitsubaVol => mitsuba_vol::parse(path, &read_file(path)?),
        VolumeFormat::AuthorsBin => authors_bin::parse(path, &read_file(path)?),
        VolumeFormat::RawJson => raw_json::load(path),
    }
}

/// Writes a grid to a `.vdb` (its voxels above zero, [`crate::openvdb::VdbOptions::default`]),
/// `.vol`, `.bin` or `.raw`/`.json` file, picking the format by extension.
/// Overwrites an existing file: callers that must not do so check first.
pub fn save(grid: &DenseGrid, path: &Path) -> Result<(), VolumeError> {
    let format = VolumeFormat::from_path(path).ok_or_else(|| unknown_extension(path))?;
    if format != VolumeFormat::OpenVdb && grid.axes().axis_aligned_size().is_none() {
        return Err(VolumeError::format(
            path,
            format!(
                "the grid's voxels are rotated, sheared or mirrored (steps {:?}); only .vdb keeps that, the other formats hold axis-aligned voxels",
                grid.axes().steps()
            ),
        ));
    }
    match format {
        VolumeFormat::MitsubaVol => mitsuba_vol::write(grid, path),
        VolumeFormat::AuthorsBin => authors_bin::write(grid, path),
        VolumeFormat::RawJson => raw_json::write(grid, path),
        VolumeFormat::OpenVdb => crate::openvdb::write_file(
            &crate::SparseGrid::from_dense(grid),
            crate::openvdb::VdbOptions::default(),
            path,
            &mut |_, _| {},
        ),
    }
}

/// A loaded volume: dense, or sparse where its box is too big to hold dense.
#[derive(Clone, Debug, PartialEq)]
pub enum Volume {
    /// The box of voxels.
    Dense(DenseGrid),
    /// The leaves of a `.vdb` grid whose active box holds more than [`DENSE_LOAD_VOXELS`].
    Sparse(crate::SparseGrid),
}

impl Volume {
    /// Voxels per axis of its box (a sparse grid's active box).
    pub fn dims(&self) -> [usize; 3] {
        match self {
            Volume::Dense(g) => g.dims(),
            Volume::Sparse(g) => g.dims(),
        }
    }

    /// The dense grid, or an error naming the size for a sparse one (for the tools that need
    /// every voxel at hand).
    pub fn into_dense(self) -> Result<DenseGrid, VolumeError> {
        match self {
            Volume::Dense(g) => Ok(g),
            Volume::Sparse(g) => {
                let [x, y, z] = g.dims();
                Err(VolumeError::InvalidGrid {
                    path: None,
                    problem: format!(
                        "the volume's active box of {x} x {y} x {z} voxels is held sparse; this tool needs a dense one of at most {DENSE_LOAD_VOXELS} voxels"
                    ),
                })
            }
        }
    }
}

/// Active boxes of up to this many voxels (512 MiB of f32) load dense; a bigger `.vdb` grid
/// loads sparse, as its leaves.
pub const DENSE_LOAD_VOXELS: usize = 1 << 27;

/// Loads a volume as [`load_source`] does, but a `.vdb` grid whose active box is bigger than
/// [`DENSE_LOAD_VOXELS`] (or than a dense grid may be) as its leaves, never densified.
pub fn load_volume(source: &str) -> Result<Volume, VolumeError> {
    let path = Path::new(source);
    if source.starts_with("builtin:")
        || VolumeFormat::from_path(path) != Some(VolumeFormat::OpenVdb)
    {
        return load_source(source).map(Volume::Dense);
    }
    volume_from_bytes(path, &read_file(path)?)
}

/// A volume from a file's bytes, its format by `name`'s extension (a file dropped on a page,
/// which has no file system): `.vdb` as [`load_volume`] reads it, `.vol` and `.bin`; raw data
/// needs its `.json` sidecar beside it, so it is an error naming that.
pub fn volume_from_bytes(name: &Path, bytes: &[u8]) -> Result<Volume, VolumeError> {
    match VolumeFormat::from_path(name).ok_or_else(|| unknown_extension(name))? {
        VolumeFormat::OpenVdb => openvdb::parse_volume(name, bytes, DENSE_LOAD_VOXELS),
        VolumeFormat::MitsubaVol => mitsuba_vol::parse(name, bytes).map(Volume::Dense),
        VolumeFormat::AuthorsBin => authors_bin::parse(name, bytes).map(Volume::Dense),
        VolumeFormat::RawJson => Err(VolumeError::format(
            name,
            "raw data needs its .json sidecar beside it; give a .vdb, .vol or .bin instead",
        )),
    }
}

/// Names of the built-in volumes accepted by [`load_source`] after `builtin:`.
pub const BUILTIN_VOLUMES: &[&str] = &["cloud", "model"];

/// Loads a volume named either `builtin:NAME` (see [`BUILTIN_VOLUMES`]; `builtin:cloud` is the
/// embedded default scene, `builtin:model` a sharp-edged solid, 128^3) or a file path.
pub fn load_source(source: &str) -> Result<DenseGrid, VolumeError> {
    match source.strip_prefix("builtin:") {
        Some("cloud") => Ok(crate::procedural::default_cloud()),
        Some("model") => Ok(crate::procedural::shape(
            crate::procedural::Shape::Model,
            crate::procedural::DEFAULT_CLOUD_RESOLUTION,
        )),
        Some(other) => Err(VolumeError::InvalidGrid {
            path: None,
            problem: format!(
                "unknown built-in volume {other:?}; built-ins: {}",
                BUILTIN_VOLUMES
                    .iter()
                    .map(|b| format!("builtin:{b}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
        None => load(Path::new(source)),
    }
}
