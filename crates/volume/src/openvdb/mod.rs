//! A reader of OpenVDB `.vdb` files (file format 222 and later: OpenVDB 3.0 onwards), written
//! from the format as the OpenVDB library reads it (`io/Archive.cc`, `tree/RootNode.h`,
//! `tree/InternalNode.h`, `tree/LeafNode.h`, `io/Compression.h`), and a writer of sparse ones
//! ([`write`], [`write_file`]; `write.rs` says what it writes).
//!
//! What it reads: scalar `float` and `double` trees of the standard `5_4_3` layout, also saved as
//! half floats (`_HalfFloat`), with no, zlib or Blosc compression and active-mask compression;
//! tiles at every level are expanded; instanced grids share their parent's tree; scale and
//! translate transforms set the voxel aspect ratio. The dense grid covers the active-voxel
//! bounding box and holds every value there (active or not), as `copyToDense` would.
//! Anything else (vector or point grids, rotated or frustum transforms, older files) is an error
//! naming the problem.

mod blosc;
mod codec;
mod densify;
mod header;
mod tree;
mod write;

pub use header::{GridEntry, VdbFile, read_header};
pub use write::{VdbCompression, VdbOptions, write};

use crate::{DenseGrid, MAX_VOXELS, SparseGrid, VolumeError};
use std::path::Path;
use tree::{read_grid, read_sparse_grid, read_volume};

/// Writes `grid` to the `.vdb` file `path` (through a `.partial` sibling and a rename, so a
/// failed write leaves no half file), calling `progress(leaves written, leaves)`.
pub fn write_file(
    grid: &SparseGrid,
    options: VdbOptions,
    path: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(), VolumeError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = std::path::PathBuf::from(tmp);
    let file = std::fs::File::create(&tmp).map_err(|e| VolumeError::io(&tmp, e))?;
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    if let Err(e) = write(grid, options, &mut out, progress) {
        drop(out);
        let _ = std::fs::remove_file(&tmp);
        return Err(VolumeError::io(&tmp, e));
    }
    drop(out);
    std::fs::rename(&tmp, path).map_err(|e| VolumeError::io(path, e))
}

/// Parses a `.vdb` file's bytes and returns its density grid: the grid named `density`, or else
/// the only scalar grid.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<DenseGrid, VolumeError> {
    parse_within(path, bytes, MAX_VOXELS)
}

/// [`parse`] for callers with a memory budget: refuses, before allocating, a grid whose dense
/// form would exceed `max_voxels` (4 bytes each). Tiles let a small file describe a huge dense
/// grid (a 183 KB file can declare 600M non-empty voxels), so this is the reader's only
/// allocation not bounded by the file size; the fuzz target runs with 2^26.
pub fn parse_within(
    path: &Path,
    bytes: &[u8],
    max_voxels: usize,
) -> Result<DenseGrid, VolumeError> {
    let file = read_header(path, bytes)?;
    let entry = choose_grid(path, &file)?;
    read_grid(path, bytes, &file, entry, max_voxels)
}

/// Parses a `.vdb` file's bytes and returns its density grid ([`parse`]'s choice) as a sparse
/// grid of its active box, never densified: for volumes whose box is too big to hold dense.
/// Refuses, before allocating, a grid whose leaves would hold more than `max_voxels` voxels.
pub fn parse_sparse(
    path: &Path,
    bytes: &[u8],
    max_voxels: usize,
) -> Result<SparseGrid, VolumeError> {
    let file = read_header(path, bytes)?;
    let entry = choose_grid(path, &file)?;
    read_sparse_grid(path, bytes, &file, entry, max_voxels)
}

/// Parses a `.vdb` file's bytes once and returns its density grid ([`parse`]'s choice): dense
/// where its active box holds at most `dense_voxels` voxels (as [`parse`] reads it), else
/// sparse (as [`parse_sparse`] does, within [`MAX_VOXELS`] voxels of leaves).
pub fn parse_volume(
    path: &Path,
    bytes: &[u8],
    dense_voxels: usize,
) -> Result<crate::Volume, VolumeError> {
    let file = read_header(path, bytes)?;
    let entry = choose_grid(path, &file)?;
    read_volume(path, bytes, &file, entry, dense_voxels)
}

/// Parses a `.vdb` file's bytes and returns the named grid.
pub fn parse_named(path: &Path, bytes: &[u8], name: &str) -> Result<DenseGrid, VolumeError> {
    let file = read_header(path, bytes)?;
    let entry = file.grids.iter().find(|g| g.name == name).ok_or_else(|| {
        VolumeError::format(path, format!("no grid named {name:?}; {}", list(&file)))
    })?;
    read_grid(path, bytes, &file, entry, MAX_VOXELS)
}

fn list(file: &VdbFile) -> String {
    let names: Vec<String> = file
        .grids
        .iter()
        .map(|g| format!("{:?} ({})", g.name, g.tree_type))
        .collect();
    format!(
        "the file holds {}",
        if names.is_empty() {
            "no grids".into()
        } else {
            names.join(", ")
        }
    )
}

fn choose_grid<'a>(path: &Path, file: &'a VdbFile) -> Result<&'a GridEntry, VolumeError> {
    if let Some(g) = file.grids.iter().find(|g| g.name == "density") {
        return Ok(g);
    }
    let scalar: Vec<&GridEntry> = file
        .grids
        .iter()
        .filter(|g| g.scalar_size().is_some())
        .collect();
    match scalar.as_slice() {
        [only] => Ok(only),
        [] => Err(VolumeError::format(
            path,
            format!("no float grid to use as density; {}", list(file)),
        )),
        _ => Err(VolumeError::format(
            path,
            format!(
                "no grid named \"density\" and several float grids to choose from; {}",
                list(file)
            ),
        )),
    }
}
