//! The tree of the standard `5_4_3` layout: root tiles, internal nodes, leaves, and the
//! transform; reads one grid's tree and hands it to the densifier (or the sparsifier).

use crate::bytes::ByteReader;
use crate::{DenseGrid, MAX_VOXELS, SparseGrid, VolumeError, VoxelAxes};
use std::path::Path;

use super::codec::{Codec, bit, read_mask};
use super::densify::{active_box, densify, sparsify};
use super::header::{GridEntry, VdbFile, read_metadata, read_string};

/// A constant region of the tree: `size^3` voxels from `origin`.
pub(super) struct Tile {
    pub(super) origin: [i32; 3],
    pub(super) size: i32,
    pub(super) value: f32,
    pub(super) active: bool,
}

pub(super) struct Leaf {
    pub(super) origin: [i32; 3],
    pub(super) mask: [u64; 8],
    pub(super) values: Vec<f32>,
}

#[derive(Default)]
pub(super) struct Tree {
    pub(super) tiles: Vec<Tile>,
    pub(super) leaves: Vec<Leaf>,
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

/// The linear part of the grid's index-to-world map (its translation is dropped: the
/// renderer centres every grid).
fn read_transform(r: &mut ByteReader) -> Result<VoxelAxes, VolumeError> {
    let map = read_string(r, "the transform type")?;
    let vec3 = |r: &mut ByteReader| -> Result<[f64; 3], VolumeError> {
        Ok([
            r.f64("the transform")?,
            r.f64("the transform")?,
            r.f64("the transform")?,
        ])
    };
    let axes = match map.as_str() {
        "UniformScaleTranslateMap" | "ScaleTranslateMap" => {
            let _translation = vec3(r)?;
            let scale = vec3(r)?;
            for _ in 0..4 {
                vec3(r)?;
            }
            diagonal(scale)
        }
        "UniformScaleMap" | "ScaleMap" => {
            let scale = vec3(r)?;
            for _ in 0..4 {
                vec3(r)?;
            }
            diagonal(scale)
        }
        "TranslationMap" => {
            vec3(r)?;
            diagonal([1.0; 3])
        }
        "AffineMap" | "UnitaryMap" => {
            let mut m = [0f64; 16];
            for v in m.iter_mut() {
                *v = r.f64("the transform")?;
            }
            // Row-major 4x4 acting on row vectors (OpenVDB's convention): index axis a steps
            // by row a, the translation is the last row.
            [0, 1, 2].map(|row| [m[row * 4], m[row * 4 + 1], m[row * 4 + 2]])
        }
        other => return Err(r.error(format!("unsupported transform {other:?}"))),
    };
    VoxelAxes::new(axes).map_err(|e| r.error(format!("the grid's {map}: {e}")))
}

fn diagonal(scale: [f64; 3]) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|a| {
        let mut row = [0.0; 3];
        row[a] = scale[a];
        row
    })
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

pub(super) fn read_grid(
    path: &Path,
    bytes: &[u8],
    file: &VdbFile,
    entry: &GridEntry,
    max_voxels: usize,
) -> Result<DenseGrid, VolumeError> {
    let (tree, axes) = read_grid_tree(path, bytes, file, entry)?;
    densify(path, &entry.name, &tree, axes, max_voxels)
}

/// [`read_grid`] as a sparse grid of its active box, within `max_voxels` voxels of leaves.
pub(super) fn read_sparse_grid(
    path: &Path,
    bytes: &[u8],
    file: &VdbFile,
    entry: &GridEntry,
    max_voxels: usize,
) -> Result<SparseGrid, VolumeError> {
    let (tree, axes) = read_grid_tree(path, bytes, file, entry)?;
    sparsify(path, &entry.name, &tree, axes, max_voxels)
}

/// The grid, read once: dense where its active box holds at most `dense_voxels` voxels
/// within a dense grid's limits, else sparse.
pub(super) fn read_volume(
    path: &Path,
    bytes: &[u8],
    file: &VdbFile,
    entry: &GridEntry,
    dense_voxels: usize,
) -> Result<crate::Volume, VolumeError> {
    let (tree, axes) = read_grid_tree(path, bytes, file, entry)?;
    let (lo, hi, _) = active_box(path, &entry.name, &tree)?;
    let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
    let dense = dims.iter().product::<u64>() <= dense_voxels as u64
        && dims.iter().all(|d| *d <= crate::MAX_AXIS as u64);
    Ok(if dense {
        crate::Volume::Dense(densify(path, &entry.name, &tree, axes, MAX_VOXELS)?)
    } else {
        crate::Volume::Sparse(sparsify(path, &entry.name, &tree, axes, MAX_VOXELS)?)
    })
}

fn read_grid_tree(
    path: &Path,
    bytes: &[u8],
    file: &VdbFile,
    entry: &GridEntry,
) -> Result<(Tree, VoxelAxes), VolumeError> {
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
    let axes = read_transform(&mut r)?;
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
    Ok((tree, axes))
}
