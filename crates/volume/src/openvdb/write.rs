//! A writer of OpenVDB `.vdb` files as OpenVDB 10 writes them (file format 224; `io/Archive.cc`
//! `writeGrid`, `tree/RootNode.h`, `tree/InternalNode.h`, `tree/LeafNode.h` `writeTopology` and
//! `writeBuffers`, `io/Compression.h` `writeCompressedValues`): one `Tree_float_5_4_3` grid
//! named `density`, class fog volume, background 0, the [`SparseGrid`]'s leaves and no tiles,
//! active-mask compression with no, zlib or Blosc (lz4, as OpenVDB) compression, values as
//! float or half (`_HalfFloat`), and a `ScaleTranslateMap` of the grid's voxel size. What
//! [`super::parse`] reads back, value for value; Blender and Houdini open it through OpenVDB.

use super::codec::{COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC, COMPRESS_ZIP};
use super::header::HALF_SUFFIX;
use crate::VoxelAxes;
use crate::sparse::{LEAF_VOXELS, Leaf, SparseGrid};
use std::collections::BTreeMap;
use std::io::{self, Seek, SeekFrom, Write};

const MAGIC: i64 = 0x5644_4220;
/// OpenVDB 10's file format (`OPENVDB_FILE_VERSION`, point index grids).
const FILE_VERSION: u32 = 224;
const LIBRARY_VERSION: (u32, u32) = (10, 0);
/// `NO_MASK_OR_INACTIVE_VALS`: every inactive value is the background; only active values follow.
const ALL_INACTIVE_ARE_BACKGROUND: u8 = 0;

/// How a `.vdb`'s value blocks are compressed (always with active-mask compression).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VdbCompression {
    /// Stored as they are.
    None,
    /// zlib (deflate), OpenVDB's `COMPRESS_ZIP`.
    Zip,
    /// Blosc with lz4 and byte shuffling, OpenVDB's default (`COMPRESS_BLOSC`).
    #[default]
    Blosc,
}

/// How to write a `.vdb`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VdbOptions {
    /// Block compression.
    pub compression: VdbCompression,
    /// Values as 16-bit floats (half the bytes; each value rounded to the nearest half).
    pub half: bool,
}

impl VdbOptions {
    fn flags(&self) -> u32 {
        COMPRESS_ACTIVE_MASK
            | match self.compression {
                VdbCompression::None => 0,
                VdbCompression::Zip => COMPRESS_ZIP,
                VdbCompression::Blosc => COMPRESS_BLOSC,
            }
    }
}

/// The leaves under one level-4 internal node (children by offset), and the level-4 nodes
/// under one level-5 node (the root's children), as the tree holds them.
type Node4<'a> = BTreeMap<usize, &'a Leaf>;
type Node5<'a> = BTreeMap<usize, Node4<'a>>;

/// Offset of the child containing index point `p` in an internal node of `log2dim` whose
/// children span `2^child_total` voxels (x slowest, as OpenVDB).
fn child_offset(p: [i32; 3], log2dim: u32, child_total: u32) -> usize {
    let n = (1 << log2dim) - 1;
    let c = p.map(|v| ((v >> child_total) & n) as usize);
    (c[0] << (2 * log2dim)) | (c[1] << log2dim) | c[2]
}

fn tree_of(grid: &SparseGrid) -> BTreeMap<[i32; 3], Node5<'_>> {
    let mut roots: BTreeMap<[i32; 3], Node5> = BTreeMap::new();
    for (origin, leaf) in grid.leaves() {
        let root = origin.map(|v| v & !4095);
        roots
            .entry(root)
            .or_default()
            .entry(child_offset(*origin, 5, 7))
            .or_default()
            .insert(child_offset(*origin, 4, 3), leaf);
    }
    roots
}

/// Writes `grid` as a `.vdb` to `out`, calling `progress(leaves written, leaves)` as the leaves'
/// values go out.
pub fn write(
    grid: &SparseGrid,
    options: VdbOptions,
    out: &mut (impl Write + Seek),
    progress: &mut dyn FnMut(usize, usize),
) -> io::Result<()> {
    let mut w = Out {
        inner: out,
        options,
    };
    w.i64(MAGIC)?;
    w.u32(FILE_VERSION)?;
    w.u32(LIBRARY_VERSION.0)?;
    w.u32(LIBRARY_VERSION.1)?;
    // Grid offsets follow (a seekable file).
    w.bytes(&[1])?;
    w.bytes(uuid(grid).as_bytes())?;
    w.metadata(&[("creator", Meta::Str("mrpnn".into()))])?;
    w.i32(1)?;
    // The grid descriptor: names, then the offsets, written again once known.
    w.string("density")?;
    let tree_type = format!(
        "Tree_float_5_4_3{}",
        if options.half { HALF_SUFFIX } else { "" }
    );
    w.string(&tree_type)?;
    w.string("")?;
    let offsets_at = w.inner.stream_position()?;
    w.bytes(&[0; 24])?;
    let grid_pos = w.inner.stream_position()?;
    w.u32(options.flags())?;
    let (lo, hi) = grid.active_bounds().unwrap_or(([0; 3], [-1; 3]));
    w.metadata(&[
        ("class", Meta::Str("fog volume".into())),
        ("file_bbox_max", Meta::Vec3i(hi)),
        ("file_bbox_min", Meta::Vec3i(lo)),
        ("file_voxel_count", Meta::I64(grid.active_voxels() as i64)),
        ("is_saved_as_half_float", Meta::Bool(options.half)),
        ("name", Meta::Str("density".into())),
    ])?;
    w.transform(&grid.axes())?;
    // The topology: one buffer, the background, no root tiles, the root's children in order.
    let roots = tree_of(grid);
    w.i32(1)?;
    w.f32(0.0)?;
    w.u32(0)?;
    w.u32(roots.len() as u32)?;
    for (origin, node5) in &roots {
        for c in origin {
            w.i32(*c)?;
        }
        w.internal_topology(5, node5.keys().copied())?;
        for node4 in node5.values() {
            w.internal_topology(4, node4.keys().copied())?;
            for leaf in node4.values() {
                w.masks(&leaf.mask)?;
            }
        }
    }
    let block_pos = w.inner.stream_position()?;
    let total = grid.leaf_count();
    let mut done = 0;
    for node5 in roots.values() {
        for node4 in node5.values() {
            for leaf in node4.values() {
                w.masks(&leaf.mask)?;
                w.bytes(&[ALL_INACTIVE_ARE_BACKGROUND])?;
                let active: Vec<f32> = (0..LEAF_VOXELS)
                    .filter(|i| leaf.mask[i >> 6] >> (i & 63) & 1 == 1)
                    .map(|i| leaf.values[i])
                    .collect();
                w.values(&active)?;
                done += 1;
                if done % 4096 == 0 || done == total {
                    progress(done, total);
                }
            }
        }
    }
    let end_pos = w.inner.stream_position()?;
    w.inner.seek(SeekFrom::Start(offsets_at))?;
    for p in [grid_pos, block_pos, end_pos] {
        w.i64(p as i64)?;
    }
    w.inner.seek(SeekFrom::Start(end_pos))?;
    w.inner.flush()
}

/// A deterministic UUID (the same grid gives the same file): a hash of its leaves' layout.
fn uuid(grid: &SparseGrid) -> String {
    use std::hash::{Hash, Hasher};
    let mut words = [0u64; 2];
    for (salt, word) in words.iter_mut().enumerate() {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        salt.hash(&mut h);
        grid.leaf_count().hash(&mut h);
        grid.active_voxels().hash(&mut h);
        grid.voxel_size().map(f64::to_bits).hash(&mut h);
        grid.leaves()
            .take(4096)
            .for_each(|(o, l)| (o, l.mask).hash(&mut h));
        *word = h.finish();
    }
    let hex = format!("{:016x}{:016x}", words[0], words[1]);
    format!(
        "{}-{}-{}-{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

enum Meta {
    Str(String),
    Vec3i([i32; 3]),
    I64(i64),
    Bool(bool),
}

struct Out<'a, W: Write + Seek> {
    inner: &'a mut W,
    options: VdbOptions,
}

impl<W: Write + Seek> Out<'_, W> {
    fn bytes(&mut self, b: &[u8]) -> io::Result<()> {
        self.inner.write_all(b)
    }
    fn u32(&mut self, v: u32) -> io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn i32(&mut self, v: i32) -> io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn i64(&mut self, v: i64) -> io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn f32(&mut self, v: f32) -> io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn f64(&mut self, v: f64) -> io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn string(&mut self, s: &str) -> io::Result<()> {
        self.u32(s.len() as u32)?;
        self.bytes(s.as_bytes())
    }

    /// A MetaMap: the count, then per entry its name, type name, byte size and value.
    fn metadata(&mut self, entries: &[(&str, Meta)]) -> io::Result<()> {
        self.u32(entries.len() as u32)?;
        for (name, value) in entries {
            self.string(name)?;
            let (type_name, bytes): (&str, Vec<u8>) = match value {
                Meta::Str(s) => ("string", s.as_bytes().to_vec()),
                Meta::Vec3i(v) => ("vec3i", v.iter().flat_map(|c| c.to_le_bytes()).collect()),
                Meta::I64(v) => ("int64", v.to_le_bytes().to_vec()),
                Meta::Bool(v) => ("bool", vec![*v as u8]),
            };
            self.string(type_name)?;
            self.u32(bytes.len() as u32)?;
            self.bytes(&bytes)?;
        }
        Ok(())
    }

    /// A `ScaleTranslateMap`: translation, scale, voxel size, 1 / scale, 1 / scale^2,
    /// 1 / (2 scale), each three doubles.
    /// A `ScaleTranslateMap` for axis-aligned voxels, else an `AffineMap` (row-major 4x4 on
    /// row vectors, index axis a stepping by row a); no translation.
    fn transform(&mut self, axes: &VoxelAxes) -> io::Result<()> {
        let Some(scale) = axes.axis_aligned_size() else {
            self.string("AffineMap")?;
            for row in axes.steps() {
                for v in row.into_iter().chain([0.0]) {
                    self.f64(v)?;
                }
            }
            for v in [0.0, 0.0, 0.0, 1.0] {
                self.f64(v)?;
            }
            return Ok(());
        };
        self.string("ScaleTranslateMap")?;
        let rows = [
            [0.0; 3],
            scale,
            scale,
            scale.map(|s| 1.0 / s),
            scale.map(|s| 1.0 / (s * s)),
            scale.map(|s| 0.5 / s),
        ];
        for v in rows.iter().flatten() {
            self.f64(*v)?;
        }
        Ok(())
    }

    fn masks(&mut self, words: &[u64]) -> io::Result<()> {
        let b: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        self.bytes(&b)
    }

    /// An internal node's topology with children at `offsets` and no active tiles: child
    /// mask, value mask (empty), and its values (all the background: none stored).
    fn internal_topology(
        &mut self,
        log2dim: u32,
        offsets: impl Iterator<Item = usize>,
    ) -> io::Result<()> {
        let mut child = vec![0u64; (1 << (3 * log2dim)) / 64];
        for o in offsets {
            child[o >> 6] |= 1 << (o & 63);
        }
        self.masks(&child)?;
        self.masks(&vec![0u64; child.len()])?;
        self.bytes(&[ALL_INACTIVE_ARE_BACKGROUND])?;
        self.values(&[])
    }

    /// `writeData` of some values: float or half, then raw or in a compressed block (its
    /// size first; a negative size for a block stored raw, as OpenVDB does when compression
    /// does not pay).
    fn values(&mut self, values: &[f32]) -> io::Result<()> {
        let (raw, size): (Vec<u8>, usize) = if self.options.half {
            if values.is_empty() {
                // OpenVDB's HalfWriter writes nothing for no values (not even a block size).
                return Ok(());
            }
            let b = values
                .iter()
                .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
                .collect();
            (b, 2)
        } else {
            (values.iter().flat_map(|v| v.to_le_bytes()).collect(), 4)
        };
        let packed = match self.options.compression {
            VdbCompression::None => return self.bytes(&raw),
            VdbCompression::Zip => zlib(&raw),
            VdbCompression::Blosc => blosc(&raw, size),
        };
        match packed {
            Some(p) if p.len() < raw.len() => {
                self.i64(p.len() as i64)?;
                self.bytes(&p)
            }
            _ => {
                self.i64(-(raw.len() as i64))?;
                self.bytes(&raw)
            }
        }
    }
}

fn zlib(raw: &[u8]) -> Option<Vec<u8>> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(raw).ok()?;
    e.finish().ok()
}

/// OpenVDB skips Blosc below 48 bytes (`BLOSC_MINIMUM_BYTES`).
fn blosc(raw: &[u8], type_size: usize) -> Option<Vec<u8>> {
    (raw.len() >= 48).then(|| super::blosc::compress(raw, type_size))
}
