//! The file header: magic, versions, metadata and the list of grids with their offsets.

use crate::VolumeError;
use crate::bytes::ByteReader;
use std::path::Path;

const MAGIC: i64 = 0x5644_4220;
const FILE_VERSION_NODE_MASK_COMPRESSION: u32 = 222;
pub(super) const HALF_SUFFIX: &str = "_HalfFloat";

/// One grid listed in a `.vdb` file.
#[derive(Clone, Debug, PartialEq)]
pub struct GridEntry {
    /// The grid's name (without OpenVDB's uniquifying suffix).
    pub name: String,
    /// OpenVDB's tree type name, e.g. `Tree_float_5_4_3` (without `_HalfFloat`).
    pub tree_type: String,
    /// Whether the values are stored as 16-bit floats.
    pub half_float: bool,
    pub(super) unique_name: String,
    pub(super) instance_parent: String,
    pub(super) grid_pos: u64,
    pub(super) block_pos: u64,
}

impl GridEntry {
    pub(super) fn scalar_size(&self) -> Option<usize> {
        match self.tree_type.as_str() {
            "Tree_float_5_4_3" => Some(4),
            "Tree_double_5_4_3" => Some(8),
            _ => None,
        }
    }
}

/// The header and grid list of a `.vdb` file.
#[derive(Clone, Debug)]
pub struct VdbFile {
    /// File format version (222 and later are read).
    pub file_version: u32,
    /// Version of the OpenVDB library that wrote the file.
    pub library_version: (u32, u32),
    /// The grids in the file, in file order.
    pub grids: Vec<GridEntry>,
}

pub(super) fn read_string(r: &mut ByteReader, what: &str) -> Result<String, VolumeError> {
    let len = r.u32(what)? as usize;
    let b = r.take(len, what)?;
    Ok(String::from_utf8_lossy(b).into_owned())
}

/// Reads a MetaMap, returning the string-valued entries (the rest is skipped).
pub(super) fn read_metadata(
    r: &mut ByteReader,
    what: &str,
) -> Result<Vec<(String, String)>, VolumeError> {
    let count = r.u32(what)?;
    let mut strings = Vec::new();
    for _ in 0..count {
        let name = read_string(r, what)?;
        let type_name = read_string(r, what)?;
        let size = r.u32(what)? as usize;
        let value = r.take(size, what)?;
        if type_name == "string" {
            strings.push((name, String::from_utf8_lossy(value).into_owned()));
        }
    }
    Ok(strings)
}

/// Reads the header and the grid descriptors of a `.vdb` file.
pub fn read_header(path: &Path, bytes: &[u8]) -> Result<VdbFile, VolumeError> {
    let mut r = ByteReader::new(path, bytes);
    let magic = r.i64("the magic number")?;
    if magic != MAGIC {
        return Err(r.error("not an OpenVDB file (wrong magic number)"));
    }
    let file_version = r.u32("the file version")?;
    if file_version < FILE_VERSION_NODE_MASK_COMPRESSION {
        return Err(r.error(format!(
            "OpenVDB file format {file_version} is older than the supported 222 (OpenVDB 3.0); \
             re-save it with a current OpenVDB"
        )));
    }
    let library_version = (r.u32("the library version")?, r.u32("the library version")?);
    let has_grid_offsets = r.u8("the grid offsets flag")? != 0;
    r.take(36, "the file UUID")?;
    read_metadata(&mut r, "the file metadata")?;
    if !has_grid_offsets {
        return Err(r.error("files written without grid offsets (streamed) are not supported"));
    }
    let count = r.i32("the grid count")?;
    if count < 0 {
        return Err(r.error(format!("negative grid count {count}")));
    }
    let mut grids = Vec::new();
    for _ in 0..count {
        let unique_name = read_string(&mut r, "a grid name")?;
        let name = unique_name.split('\u{1e}').next().unwrap_or("").to_string();
        let mut tree_type = read_string(&mut r, "a grid type")?;
        let half_float = tree_type.ends_with(HALF_SUFFIX);
        if half_float {
            tree_type.truncate(tree_type.len() - HALF_SUFFIX.len());
        }
        // Every supported version (>= 222) stores it; instancing came with 216.
        let instance_parent = read_string(&mut r, "a grid's instance parent")?;
        let grid_pos = r.i64("a grid offset")?;
        let block_pos = r.i64("a grid offset")?;
        let end_pos = r.i64("a grid offset")?;
        // An instance stores no tree (it reads its parent's), and the library writes its block
        // offset as 0.
        let block_pos = if instance_parent.is_empty() {
            block_pos
        } else {
            grid_pos
        };
        if grid_pos < 0 || block_pos < grid_pos || end_pos < block_pos {
            return Err(r.error(format!(
                "grid {name:?} has inconsistent offsets ({grid_pos}, {block_pos}, {end_pos})"
            )));
        }
        r.seek(end_pos as u64, "a grid's end offset")?;
        grids.push(GridEntry {
            name,
            tree_type,
            half_float,
            unique_name,
            instance_parent,
            grid_pos: grid_pos as u64,
            block_pos: block_pos as u64,
        });
    }
    Ok(VdbFile {
        file_version,
        library_version,
        grids,
    })
}
