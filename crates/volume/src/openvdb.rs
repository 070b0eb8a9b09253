//! A reader of OpenVDB `.vdb` files (file format 222 and later: OpenVDB 3.0 onwards), written
//! from the format as the OpenVDB library reads it (`io/Archive.cc`, `tree/RootNode.h`,
//! `tree/InternalNode.h`, `tree/LeafNode.h`, `io/Compression.h`).
//!
//! What it reads: scalar `float` and `double` trees of the standard `5_4_3` layout, also saved as
//! half floats (`_HalfFloat`), with no, zlib or Blosc compression and active-mask compression;
//! tiles at every level are expanded; instanced grids share their parent's tree; scale and
//! translate transforms set the voxel aspect ratio. The dense grid covers the active-voxel
//! bounding box and holds every value there (active or not), as `copyToDense` would.
//! Anything else (vector or point grids, rotated or frustum transforms, older files) is an error
//! naming the problem.

use crate::bytes::ByteReader;
use crate::grid::check_density;
use crate::{DenseGrid, MAX_VOXELS, VolumeError};
use std::path::Path;

const MAGIC: i64 = 0x5644_4220;
const FILE_VERSION_NODE_MASK_COMPRESSION: u32 = 222;
const COMPRESS_ZIP: u32 = 0x1;
const COMPRESS_ACTIVE_MASK: u32 = 0x2;
const COMPRESS_BLOSC: u32 = 0x4;
const HALF_SUFFIX: &str = "_HalfFloat";

/// One grid listed in a `.vdb` file.
#[derive(Clone, Debug, PartialEq)]
pub struct GridEntry {
    /// The grid's name (without OpenVDB's uniquifying suffix).
    pub name: String,
    /// OpenVDB's tree type name, e.g. `Tree_float_5_4_3` (without `_HalfFloat`).
    pub tree_type: String,
    /// Whether the values are stored as 16-bit floats.
    pub half_float: bool,
    unique_name: String,
    instance_parent: String,
    grid_pos: u64,
    block_pos: u64,
}

impl GridEntry {
    fn scalar_size(&self) -> Option<usize> {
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

fn read_string(r: &mut ByteReader, what: &str) -> Result<String, VolumeError> {
    let len = r.u32(what)? as usize;
    let b = r.take(len, what)?;
    Ok(String::from_utf8_lossy(b).into_owned())
}

/// Reads a MetaMap, returning the string-valued entries (the rest is skipped).
fn read_metadata(r: &mut ByteReader, what: &str) -> Result<Vec<(String, String)>, VolumeError> {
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

/// How the values of one grid are encoded.
struct Codec {
    compression: u32,
    scalar: usize,
    half: bool,
    background: f32,
}

impl Codec {
    fn read_full(&self, r: &mut ByteReader, what: &str) -> Result<f32, VolumeError> {
        Ok(if self.scalar == 8 {
            r.f64(what)? as f32
        } else {
            r.f32(what)?
        })
    }

    /// `readData`: `count` stored values, possibly zlib or Blosc compressed, possibly half.
    fn read_data(
        &self,
        r: &mut ByteReader,
        count: usize,
        out: &mut [f32],
    ) -> Result<(), VolumeError> {
        let size = if self.half { 2 } else { self.scalar };
        if self.half && count == 0 {
            // OpenVDB's HalfReader returns before reading anything (not even a block size).
            return Ok(());
        }
        let nbytes = count * size;
        let raw: std::borrow::Cow<[u8]> = if self.compression & (COMPRESS_BLOSC | COMPRESS_ZIP) != 0
        {
            let n = r.i64("a compressed block size")?;
            if n <= 0 {
                let n = n.unsigned_abs() as usize;
                if n != nbytes {
                    return Err(r.error(format!(
                        "an uncompressed block holds {n} bytes where {nbytes} are expected"
                    )));
                }
                r.take(n, "an uncompressed block")?.into()
            } else {
                let src = r.take(n as usize, "a compressed block")?;
                if self.compression & COMPRESS_BLOSC != 0 {
                    blosc_decompress(src, nbytes)
                        .map_err(|p| r.error(p))?
                        .into()
                } else {
                    zlib_decompress(src, nbytes).map_err(|p| r.error(p))?.into()
                }
            }
        } else {
            r.take(nbytes, "a value block")?.into()
        };
        for (i, v) in out[..count].iter_mut().enumerate() {
            let b = &raw[i * size..(i + 1) * size];
            *v = match size {
                2 => half::f16::from_le_bytes([b[0], b[1]]).to_f32(),
                4 => f32::from_le_bytes(b.try_into().unwrap()),
                _ => f64::from_le_bytes(b.try_into().unwrap()) as f32,
            };
        }
        Ok(())
    }

    /// `readCompressedValues`: the values of one node (`dest.len()` of them) given its value mask.
    fn read_compressed_values(
        &self,
        r: &mut ByteReader,
        dest: &mut [f32],
        value_mask: &[u64],
    ) -> Result<(), VolumeError> {
        let metadata = r.u8("a node's compression metadata")?;
        if metadata > 6 {
            return Err(r.error(format!("invalid node compression metadata {metadata}")));
        }
        let background = self.background;
        let mut inactive1 = background;
        let mut inactive0 = if metadata == 0 {
            background
        } else {
            -background
        };
        if matches!(metadata, 2 | 4 | 5) {
            inactive0 = self.read_full(r, "an inactive value")?;
            if metadata == 5 {
                inactive1 = self.read_full(r, "an inactive value")?;
            }
        }
        let words = dest.len() / 64;
        let mut selection = vec![0u64; words];
        if matches!(metadata, 3..=5) {
            read_mask(r, &mut selection)?;
        }
        let mask_compressed = self.compression & COMPRESS_ACTIVE_MASK != 0 && metadata != 6;
        if mask_compressed {
            let active: usize = value_mask.iter().map(|w| w.count_ones() as usize).sum();
            let mut packed = vec![0f32; active];
            self.read_data(r, active, &mut packed)?;
            let mut next = 0;
            for (i, d) in dest.iter_mut().enumerate() {
                if bit(value_mask, i) {
                    *d = packed[next];
                    next += 1;
                } else {
                    *d = if bit(&selection, i) {
                        inactive1
                    } else {
                        inactive0
                    };
                }
            }
        } else {
            let n = dest.len();
            self.read_data(r, n, dest)?;
        }
        Ok(())
    }
}

fn bit(mask: &[u64], i: usize) -> bool {
    mask[i >> 6] >> (i & 63) & 1 == 1
}

fn read_mask(r: &mut ByteReader, out: &mut [u64]) -> Result<(), VolumeError> {
    let b = r.take(out.len() * 8, "a node mask")?;
    for (w, c) in out.iter_mut().zip(b.chunks_exact(8)) {
        *w = u64::from_le_bytes(c.try_into().unwrap());
    }
    Ok(())
}

fn zlib_decompress(src: &[u8], nbytes: usize) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut out = Vec::with_capacity(nbytes);
    flate2::read::ZlibDecoder::new(src)
        .take(nbytes as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("corrupt zlib block: {e}"))?;
    if out.len() != nbytes {
        return Err(format!(
            "a zlib block holds {} bytes where {nbytes} are expected",
            out.len()
        ));
    }
    Ok(out)
}

fn blosc_decompress(src: &[u8], nbytes: usize) -> Result<Vec<u8>, String> {
    let mut declared = 0usize;
    // SAFETY: validate reads at most 16 header bytes of `src` (checked by its length argument)
    // and checks that the header's compressed size equals `src.len()`, which bounds every read
    // of the decompression below.
    let ok =
        unsafe { blosc_src::blosc_cbuffer_validate(src.as_ptr().cast(), src.len(), &mut declared) };
    if ok != 0 {
        return Err("corrupt Blosc block (invalid header)".into());
    }
    if declared != nbytes {
        return Err(format!(
            "a Blosc block holds {declared} bytes where {nbytes} are expected"
        ));
    }
    let mut out = vec![0u8; nbytes];
    // SAFETY: `out` has `nbytes` bytes, the size passed as the destination capacity.
    let n = unsafe {
        blosc_src::blosc_decompress_ctx(src.as_ptr().cast(), out.as_mut_ptr().cast(), nbytes, 1)
    };
    if n < 0 || n as usize != nbytes {
        return Err(format!("corrupt Blosc block (decompression returned {n})"));
    }
    Ok(out)
}

/// A constant region of the tree: `size^3` voxels from `origin`.
struct Tile {
    origin: [i32; 3],
    size: i32,
    value: f32,
    active: bool,
}

struct Leaf {
    origin: [i32; 3],
    mask: [u64; 8],
    values: Vec<f32>,
}

#[derive(Default)]
struct Tree {
    tiles: Vec<Tile>,
    leaves: Vec<Leaf>,
}

/// Child origin of `offset` in an internal node of `log2dim` whose children span `2^child_total`.
fn child_origin(origin: [i32; 3], offset: usize, log2dim: u32, child_total: u32) -> [i32; 3] {
    let x = (offset >> (2 * log2dim)) as i32;
    let y = ((offset >> log2dim) & ((1 << log2dim) - 1)) as i32;
    let z = (offset & ((1 << log2dim) - 1)) as i32;
    [
        origin[0] + (x << child_total),
        origin[1] + (y << child_total),
        origin[2] + (z << child_total),
    ]
}

/// Reads an internal node's topology (log2dim 5 or 4), recursing into its children.
fn read_internal(
    r: &mut ByteReader,
    codec: &Codec,
    origin: [i32; 3],
    log2dim: u32,
    tree: &mut Tree,
) -> Result<(), VolumeError> {
    let child_total = if log2dim == 5 { 7 } else { 3 };
    let n = 1usize << (3 * log2dim);
    let mut child_mask = vec![0u64; n / 64];
    let mut value_mask = vec![0u64; n / 64];
    read_mask(r, &mut child_mask)?;
    read_mask(r, &mut value_mask)?;
    let mut values = vec![0f32; n];
    codec.read_compressed_values(r, &mut values, &value_mask)?;
    for (i, &value) in values.iter().enumerate() {
        if !bit(&child_mask, i) {
            let o = child_origin(origin, i, log2dim, child_total);
            tree.tiles.push(Tile {
                origin: o,
                size: 1 << child_total,
                value,
                active: bit(&value_mask, i),
            });
        }
    }
    for i in 0..n {
        if bit(&child_mask, i) {
            let o = child_origin(origin, i, log2dim, child_total);
            if log2dim == 5 {
                read_internal(r, codec, o, 4, tree)?;
            } else {
                let mut mask = [0u64; 8];
                read_mask(r, &mut mask)?;
                tree.leaves.push(Leaf {
                    origin: o,
                    mask,
                    values: Vec::new(),
                });
            }
        }
    }
    Ok(())
}

fn read_transform(r: &mut ByteReader) -> Result<[f64; 3], VolumeError> {
    let map = read_string(r, "the transform type")?;
    let vec3 = |r: &mut ByteReader| -> Result<[f64; 3], VolumeError> {
        Ok([
            r.f64("the transform")?,
            r.f64("the transform")?,
            r.f64("the transform")?,
        ])
    };
    match map.as_str() {
        "UniformScaleTranslateMap" | "ScaleTranslateMap" => {
            let _translation = vec3(r)?;
            let scale = vec3(r)?;
            for _ in 0..4 {
                vec3(r)?;
            }
            Ok(scale)
        }
        "UniformScaleMap" | "ScaleMap" => {
            let scale = vec3(r)?;
            for _ in 0..4 {
                vec3(r)?;
            }
            Ok(scale)
        }
        "TranslationMap" => {
            vec3(r)?;
            Ok([1.0; 3])
        }
        "AffineMap" | "UnitaryMap" => {
            let mut m = [0f64; 16];
            for v in m.iter_mut() {
                *v = r.f64("the transform")?;
            }
            // Row-major 4x4 with the translation in the last row (OpenVDB's convention).
            let mut scale = [0f64; 3];
            for (row, s) in scale.iter_mut().enumerate() {
                *s = (m[row * 4] * m[row * 4]
                    + m[row * 4 + 1] * m[row * 4 + 1]
                    + m[row * 4 + 2] * m[row * 4 + 2])
                    .sqrt();
            }
            let off_diagonal = [m[1], m[2], m[4], m[6], m[8], m[9]];
            let largest = scale.iter().cloned().fold(0.0, f64::max);
            if off_diagonal.iter().any(|v| v.abs() > 1e-9 * largest) {
                return Err(r.error(format!(
                    "the grid's {map} rotates or shears it; only axis-aligned transforms are supported"
                )));
            }
            Ok(scale)
        }
        other => Err(r.error(format!("unsupported transform {other:?}"))),
    }
}

fn read_tree(
    path: &Path,
    bytes: &[u8],
    entry: &GridEntry,
    compression: u32,
) -> Result<Tree, VolumeError> {
    let scalar = entry.scalar_size().ok_or_else(|| {
        VolumeError::format(
            path,
            format!(
                "grid {:?} is a {}; only scalar float or double grids can be a density",
                entry.name, entry.tree_type
            ),
        )
    })?;
    // The tree's topology follows its grid's header (compression, metadata, transform); an
    // instance's tree is its parent's, so the header is read again here from the tree's grid.
    let mut r = ByteReader::new(path, bytes);
    r.seek(entry.grid_pos, "the grid offset")?;
    r.u32("the grid compression")?;
    read_metadata(&mut r, "the grid metadata")?;
    read_transform(&mut r)?;
    let buffer_count = r.i32("the tree's buffer count")?;
    if buffer_count != 1 {
        return Err(r.error(format!(
            "{buffer_count} buffers per tree (only 1 is supported)"
        )));
    }
    let mut codec = Codec {
        compression,
        scalar,
        half: entry.half_float,
        background: 0.0,
    };
    codec.background = codec.read_full(&mut r, "the background value")?;
    let num_tiles = r.u32("the root tile count")?;
    let num_children = r.u32("the root child count")?;
    let mut tree = Tree::default();
    for _ in 0..num_tiles {
        let origin = [
            r.i32("a root tile")?,
            r.i32("a root tile")?,
            r.i32("a root tile")?,
        ];
        let value = codec.read_full(&mut r, "a root tile")?;
        let active = r.u8("a root tile")? != 0;
        tree.tiles.push(Tile {
            origin,
            size: 4096,
            value,
            active,
        });
    }
    let mut roots = Vec::new();
    for _ in 0..num_children {
        let origin = [
            r.i32("a root child")?,
            r.i32("a root child")?,
            r.i32("a root child")?,
        ];
        if origin.iter().any(|c| c & 4095 != 0) {
            return Err(r.error(format!(
                "root child origin {origin:?} is not aligned to 4096"
            )));
        }
        let first_leaf = tree.leaves.len();
        read_internal(&mut r, &codec, origin, 5, &mut tree)?;
        roots.push((origin, first_leaf, tree.leaves.len()));
    }
    if r.pos() as u64 != entry.block_pos {
        return Err(r.error(format!(
            "grid {:?}: the topology ends at byte {} but the file says its data starts at {}",
            entry.name,
            r.pos(),
            entry.block_pos
        )));
    }
    // Buffers come in the order of the root's sorted child table.
    roots.sort_by_key(|(origin, _, _)| *origin);
    for (_, first, last) in roots {
        for leaf in &mut tree.leaves[first..last] {
            let mut mask = [0u64; 8];
            read_mask(&mut r, &mut mask)?;
            if mask != leaf.mask {
                return Err(r.error(format!(
                    "the leaf at {:?} has a different value mask in its data than in the topology",
                    leaf.origin
                )));
            }
            leaf.values = vec![0f32; 512];
            codec.read_compressed_values(&mut r, &mut leaf.values, &leaf.mask)?;
        }
    }
    Ok(tree)
}

fn read_grid(
    path: &Path,
    bytes: &[u8],
    file: &VdbFile,
    entry: &GridEntry,
    max_voxels: usize,
) -> Result<DenseGrid, VolumeError> {
    let mut r = ByteReader::new(path, bytes);
    r.seek(entry.grid_pos, "the grid offset")?;
    let compression = r.u32("the grid compression")?;
    let meta = read_metadata(&mut r, "the grid metadata")?;
    if meta.iter().any(|(k, v)| k == "class" && v == "level set") {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {:?} is a level set (signed distance), not a fog volume; convert it to a fog volume first",
                entry.name
            ),
        ));
    }
    let voxel_size = read_transform(&mut r)?;
    if voxel_size.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return Err(VolumeError::format(
            path,
            format!("grid {:?} has voxel size {voxel_size:?}", entry.name),
        ));
    }
    let tree_entry = if entry.instance_parent.is_empty() {
        entry
    } else {
        file.grids
            .iter()
            .find(|g| g.unique_name == entry.instance_parent)
            .ok_or_else(|| {
                VolumeError::format(
                    path,
                    format!(
                        "instanced grid {:?}: parent {:?} not found",
                        entry.name, entry.instance_parent
                    ),
                )
            })?
    };
    let tree = read_tree(path, bytes, tree_entry, compression)?;
    densify(path, &entry.name, &tree, voxel_size, max_voxels)
}

/// Dense voxels always accepted (256^3, 64 MiB of f32), whatever the active count.
const DENSE_FLOOR: u64 = 1 << 24;
/// Above the floor, the most dense voxels accepted per non-empty voxel. Real sparse clouds
/// fill 5-50% of their bounding box; a bounding box 64 times the non-empty count means stray
/// voxels or empty active tiles far from the medium, whose dense grid would cost memory the
/// file does not justify.
const MAX_EMPTY_RATIO: u64 = 64;

/// The cube of `size` voxels at `origin`, clipped to the box `lo..=hi`, as inclusive index
/// ranges per axis relative to `lo`; `None` if they do not overlap.
fn clip_to_box(
    origin: [i32; 3],
    size: i32,
    lo: [i64; 3],
    hi: [i64; 3],
) -> Option<[(usize, usize); 3]> {
    let mut range = [(0usize, 0usize); 3];
    for a in 0..3 {
        let s = (origin[a] as i64).max(lo[a]);
        let e = (origin[a] as i64 + size as i64 - 1).min(hi[a]);
        if s > e {
            return None;
        }
        range[a] = ((s - lo[a]) as usize, (e - lo[a]) as usize);
    }
    Some(range)
}

/// Index-space position of voxel `i` (x-major: x = i >> 6, as OpenVDB) of the leaf at `origin`.
fn leaf_voxel(origin: [i32; 3], i: usize) -> [i64; 3] {
    [
        origin[0] as i64 + (i >> 6) as i64,
        origin[1] as i64 + ((i >> 3) & 7) as i64,
        origin[2] as i64 + (i & 7) as i64,
    ]
}

/// The leaf's values inside the box `lo..=hi`, each with its position relative to `lo`.
fn leaf_values_in_box(
    leaf: &Leaf,
    lo: [i64; 3],
    hi: [i64; 3],
) -> impl Iterator<Item = ([usize; 3], f32)> + '_ {
    leaf.values.iter().enumerate().filter_map(move |(i, &v)| {
        let p = leaf_voxel(leaf.origin, i);
        (0..3)
            .all(|a| p[a] >= lo[a] && p[a] <= hi[a])
            .then(|| ([0, 1, 2].map(|a| (p[a] - lo[a]) as usize), v))
    })
}

fn densify(
    path: &Path,
    name: &str,
    tree: &Tree,
    voxel_size: [f64; 3],
    max_voxels: usize,
) -> Result<DenseGrid, VolumeError> {
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    let mut active = 0u64;
    let mut grow = |p: [i64; 3], size: i64| {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a] + size - 1);
        }
    };
    for t in tree.tiles.iter().filter(|t| t.active) {
        grow(t.origin.map(i64::from), t.size as i64);
        active += (t.size as u64).pow(3);
    }
    for leaf in &tree.leaves {
        for i in 0..512 {
            if bit(&leaf.mask, i) {
                grow(leaf_voxel(leaf.origin, i), 1);
                active += 1;
            }
        }
    }
    if active == 0 {
        return Err(VolumeError::format(
            path,
            format!("grid {name:?} has no active voxels"),
        ));
    }
    let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as usize);
    crate::grid::check_dims(dims).map_err(|e| e.in_file(path))?;
    let in_grid = |e: VolumeError| match e {
        VolumeError::InvalidGrid { problem, .. } => VolumeError::InvalidGrid {
            path: Some(path.to_path_buf()),
            problem: format!("grid {name:?} (active bounding box from {lo:?}): {problem}"),
        },
        e => e,
    };
    // Bad values are refused before the dense grid exists: a fuzzed 183 KB file had one
    // negative tile spanning 2.2 GiB.
    for t in &tree.tiles {
        if let Some(r) = clip_to_box(t.origin, t.size, lo, hi) {
            check_density([r[0].0, r[1].0, r[2].0], t.value).map_err(in_grid)?;
        }
    }
    for leaf in &tree.leaves {
        for (at, v) in leaf_values_in_box(leaf, lo, hi) {
            check_density(at, v).map_err(in_grid)?;
        }
    }
    // What the file carries: voxels with a nonzero value (active tiles of value 0 are empty
    // space, however large; a fuzzed file declared 435M such voxels around 1,669 real ones).
    // Tiles count only the part inside the box (the rest is never stored).
    let inside = |origin: [i32; 3], size: i32| -> u64 {
        clip_to_box(origin, size, lo, hi)
            .map_or(0, |r| r.iter().map(|(s, e)| (e - s + 1) as u64).product())
    };
    let occupied: u64 = tree
        .tiles
        .iter()
        .filter(|t| t.value != 0.0)
        .map(|t| inside(t.origin, t.size))
        .sum::<u64>()
        + tree
            .leaves
            .iter()
            .filter(|l| inside(l.origin, 8) > 0)
            .map(|l| l.values.iter().filter(|v| **v != 0.0).count() as u64)
            .sum::<u64>();
    let dense = (dims[0] * dims[1] * dims[2]) as u64;
    let box_size = format!(
        "{} x {} x {} voxels ({:.1} GiB dense)",
        dims[0],
        dims[1],
        dims[2],
        dense as f64 * 4.0 / (1u64 << 30) as f64
    );
    if dense > max_voxels as u64 {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: its active bounding box of {box_size} exceeds the limit of \
                 {max_voxels} voxels"
            ),
        ));
    }
    if dense > DENSE_FLOOR.max(MAX_EMPTY_RATIO.saturating_mul(occupied)) {
        return Err(VolumeError::format(
            path,
            format!(
                "grid {name:?}: its {occupied} non-empty voxels span an active bounding box of \
                 {box_size}, over {MAX_EMPTY_RATIO} times their count: voxels or empty tiles \
                 far from the medium (crop the grid, e.g. with `vdb_tool`, before loading)"
            ),
        ));
    }
    let mut data = vec![0f32; dims[0] * dims[1] * dims[2]];
    let fill = |origin: [i32; 3], size: i32, value: f32, data: &mut Vec<f32>| {
        let Some(range) = clip_to_box(origin, size, lo, hi) else {
            return;
        };
        for z in range[2].0..=range[2].1 {
            for y in range[1].0..=range[1].1 {
                let row = dims[0] * (y + dims[1] * z);
                data[row + range[0].0..=row + range[0].1].fill(value);
            }
        }
    };
    for t in &tree.tiles {
        fill(t.origin, t.size, t.value, &mut data);
    }
    for leaf in &tree.leaves {
        for ([x, y, z], v) in leaf_values_in_box(leaf, lo, hi) {
            data[x + dims[0] * (y + dims[1] * z)] = v;
        }
    }
    let mut grid = DenseGrid::with_voxel_size(dims, voxel_size, data).map_err(in_grid)?;
    grid.set_active_voxels(active);
    Ok(grid)
}
