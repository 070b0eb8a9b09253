//! The OpenVDB writer: what it writes the reader reads back value for value (float exactly,
//! half as each value rounded to the nearest half) under every compression, across root and
//! internal-node boundaries and at negative coordinates; a grid always gives the same bytes
//! (the committed `tests/fixtures/vdb/written_*.vdb`, which OpenVDB's own library read for
//! `expected.json`: `reads_our_written_files_as_openvdb_does` in openvdb_fixtures.rs); and
//! `save` writes `.vdb` through a partial file.
//!
//! `MRPNN_WRITE_FIXTURES=1` rewrites the committed files (then run make_fixtures.py there).

use mrpnn_volume::openvdb::{self, VdbCompression, VdbOptions};
use mrpnn_volume::sparse::{LEAF_VOXELS, Leaf};
use mrpnn_volume::{DenseGrid, SparseGrid, VoxelAxes, procedural};
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// A small cloud at the origin and three leaves beyond it: one at negative x (another root
/// child), two across y = 128 (another level-5 child).
fn test_grid() -> SparseGrid {
    let mut grid = SparseGrid::from_dense(&procedural::cumulus(24, 3));
    for (origin, value) in [
        ([-16, 0, 0], 0.25f32),
        ([0, 120, 8], 0.5),
        ([8, 128, 16], 2.0),
    ] {
        let mut values = Box::new([0f32; LEAF_VOXELS]);
        for (i, v) in values.iter_mut().enumerate() {
            if i % 3 != 0 {
                *v = value * (1.0 + (i as f32) / 512.0);
            }
        }
        grid.insert(origin, Leaf::from_values(values).unwrap())
            .unwrap();
    }
    grid
}

/// [`test_grid`]'s leaves on sheared, non-uniformly scaled voxels (written as an `AffineMap`).
fn sheared_grid() -> SparseGrid {
    let axes = VoxelAxes::new([[1.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.0, 0.25, 0.8]]).unwrap();
    let mut grid = SparseGrid::with_axes(axes);
    for (origin, leaf) in test_grid().leaves() {
        grid.insert(*origin, leaf.clone()).unwrap();
    }
    grid
}

fn write(grid: &SparseGrid, options: VdbOptions) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    openvdb::write(grid, options, &mut out, &mut |_, _| {}).unwrap();
    out.into_inner()
}

/// The dense box of `grid`'s active voxels, as the reader returns it.
fn dense_of(grid: &SparseGrid, round: impl Fn(f32) -> f32) -> DenseGrid {
    let d = grid.to_dense().unwrap();
    let data = d.data().iter().map(|v| round(*v)).collect();
    DenseGrid::with_axes(d.dims(), d.axes(), data).unwrap()
}

const ALL: [VdbCompression; 3] = [
    VdbCompression::None,
    VdbCompression::Zip,
    VdbCompression::Blosc,
];

#[test]
fn the_reader_reads_back_what_the_writer_wrote() {
    let grid = test_grid();
    let exact = dense_of(&grid, |v| v);
    let halved = dense_of(&grid, |v| half::f16::from_f32(v).to_f32());
    let mut sizes = Vec::new();
    for compression in ALL {
        for half in [false, true] {
            let options = VdbOptions { compression, half };
            let bytes = write(&grid, options);
            let read = openvdb::parse(Path::new("written.vdb"), &bytes)
                .unwrap_or_else(|e| panic!("{options:?}: {e}"));
            let want = if half { &halved } else { &exact };
            assert_eq!(read.dims(), want.dims(), "{options:?}");
            let differ = read
                .data()
                .iter()
                .zip(want.data())
                .filter(|(a, b)| a.to_bits() != b.to_bits())
                .count();
            assert_eq!(differ, 0, "{options:?}: {differ} voxels differ");
            assert_eq!(read.active_voxels(), grid.active_voxels(), "{options:?}");
            let file = openvdb::read_header(Path::new("written.vdb"), &bytes).unwrap();
            assert_eq!(file.grids[0].name, "density");
            assert_eq!(file.grids[0].half_float, half);
            sizes.push((options, bytes.len()));
        }
    }
    eprintln!("{sizes:?}");
    let size = |c, h| {
        sizes
            .iter()
            .find(|(o, _)| o.compression == c && o.half == h)
            .unwrap()
            .1
    };
    // Compression and half precision make the file smaller (the test can tell them apart).
    assert!(size(VdbCompression::Zip, false) < size(VdbCompression::None, false));
    assert!(size(VdbCompression::Blosc, false) < size(VdbCompression::None, false));
    assert!(size(VdbCompression::None, true) < size(VdbCompression::None, false));
}

#[test]
fn anisotropic_voxels_survive_the_round_trip() {
    let dense = DenseGrid::with_voxel_size([9, 10, 11], [1.0, 2.0, 0.5], vec![0.5; 990]).unwrap();
    let bytes = write(&SparseGrid::from_dense(&dense), VdbOptions::default());
    let read = openvdb::parse(Path::new("a.vdb"), &bytes).unwrap();
    assert_eq!(read.voxel_size(), [1.0, 2.0, 0.5]);
    assert_eq!(read.data(), dense.data());
}

#[test]
fn sheared_voxels_survive_the_round_trip() {
    let grid = sheared_grid();
    let read = openvdb::parse(Path::new("s.vdb"), &write(&grid, VdbOptions::default())).unwrap();
    assert_eq!(read.axes(), grid.axes());
    assert_eq!(read.data(), dense_of(&grid, |v| v).data());
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/vdb")
        .join(name)
}

/// The committed fixtures of [`test_grid`], by name and options.
const FIXTURES: [(&str, VdbOptions); 4] = [
    (
        "written_blosc.vdb",
        VdbOptions {
            compression: VdbCompression::Blosc,
            half: false,
        },
    ),
    (
        "written_zip.vdb",
        VdbOptions {
            compression: VdbCompression::Zip,
            half: false,
        },
    ),
    (
        "written_uncompressed.vdb",
        VdbOptions {
            compression: VdbCompression::None,
            half: false,
        },
    ),
    (
        "written_half.vdb",
        VdbOptions {
            compression: VdbCompression::Blosc,
            half: true,
        },
    ),
];

#[test]
fn a_grid_is_always_written_as_the_same_bytes() {
    let (grid, sheared) = (test_grid(), sheared_grid());
    let fixtures = FIXTURES
        .iter()
        .map(|(name, options)| (*name, *options, &grid))
        .chain([("written_sheared.vdb", VdbOptions::default(), &sheared)]);
    for (name, options, grid) in fixtures {
        let bytes = write(grid, options);
        assert_eq!(bytes, write(grid, options), "{name}: two writes differ");
        if std::env::var_os("MRPNN_WRITE_FIXTURES").is_some() {
            std::fs::write(fixture(name), &bytes).unwrap();
            continue;
        }
        let committed = std::fs::read(fixture(name)).unwrap();
        assert!(
            committed == bytes,
            "{name}: the writer's bytes changed; if meant, rewrite the fixtures \
             (MRPNN_WRITE_FIXTURES=1) and run make_fixtures.py for OpenVDB's reading of them"
        );
    }
}

#[test]
fn save_writes_vdb_by_its_extension() {
    let dir = std::env::temp_dir().join(format!("mrpnn-vdb-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cloud.vdb");
    let dense = procedural::cumulus(16, 1);
    mrpnn_volume::save(&dense, &path).unwrap();
    assert!(!dir.join("cloud.vdb.partial").exists());
    let read = mrpnn_volume::load(&path).unwrap();
    let sparse = SparseGrid::from_dense(&dense);
    assert_eq!(read.data(), dense_of(&sparse, |v| v).data());
    std::fs::remove_dir_all(&dir).unwrap();
}
