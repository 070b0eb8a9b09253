//! Density grids for MRPNN.
//!
//! A [`DenseGrid`] is a box of non-negative, finite `f32` densities together with its
//! [`Placement`] in the renderer's unit cube `[-0.5, 0.5]^3` (y up). Loaders read OpenVDB
//! `.vdb` fog volumes, Mitsuba `.vol`, the MRPNN authors' `.bin`, and raw `f32` with a JSON
//! sidecar; writers produce `.vdb` (sparse, from a [`SparseGrid`]), `.vol` and `.bin`. [`procedural`] makes seeded clouds, among them the
//! embedded default scene.
//!
//! Every loader validates what it reads: a truncated file, a wrong magic number, NaN, infinite
//! or negative voxels, a zero-size or over-large grid give a [`VolumeError`] that names the file
//! and the problem, never a panic.

pub mod authors_bin;
mod bytes;
pub mod cloudscape;
mod error;
mod grid;
mod load;
pub mod mitsuba_vol;
pub mod openvdb;
pub mod procedural;
pub mod raw_json;
pub mod sequence;
pub mod sparse;
mod transform;

pub use error::VolumeError;
pub use grid::{DenseGrid, GridStats, MAX_AXIS, MAX_VOXELS};
pub use load::{
    BUILTIN_VOLUMES, DENSE_LOAD_VOXELS, Volume, VolumeFormat, load, load_source, load_volume, save,
    volume_from_bytes,
};
pub use sparse::SparseGrid;
pub use transform::{Placement, VoxelAxes};
