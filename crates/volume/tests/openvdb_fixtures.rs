//! The OpenVDB reader against files written by the real OpenVDB library
//! (`tests/fixtures/vdb/make_fixtures.py` and `write_cpp_fixtures.cpp` there), compared with what
//! that library reads back; and files our own writer wrote, against the library's reading of them.

use mrpnn_volume::{DenseGrid, load, openvdb};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/vdb")
        .join(name)
}

fn expected(name: &str) -> Value {
    let text = std::fs::read_to_string(fixture("expected.json")).unwrap();
    let all: Value = serde_json::from_str(&text).unwrap();
    all[name].clone()
}

/// Checks dims, active count, every sample and the sum against the library's own reading.
/// `tolerance` is 0 for f32 files: our values must be bit-identical to OpenVDB's.
fn check(name: &str, grid: &DenseGrid) {
    let e = expected(name);
    let dims: Vec<usize> = e["dims"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(grid.dims().to_vec(), dims, "{name}: dims");
    assert_eq!(
        grid.active_voxels(),
        e["active_voxels"].as_u64().unwrap(),
        "{name}: active voxels"
    );
    let samples = e["samples"].as_array().unwrap();
    assert!(!samples.is_empty());
    for s in samples {
        let s = s.as_array().unwrap();
        let (x, y, z) = (
            s[0].as_u64().unwrap() as usize,
            s[1].as_u64().unwrap() as usize,
            s[2].as_u64().unwrap() as usize,
        );
        let want = s[3].as_f64().unwrap() as f32;
        assert_eq!(grid.get(x, y, z), want, "{name}: voxel ({x}, {y}, {z})");
    }
    let sum: f64 = grid.data().iter().map(|v| *v as f64).sum();
    let want = e["sum"].as_f64().unwrap();
    assert!(
        (sum - want).abs() <= 1e-9 * want.abs().max(1.0),
        "{name}: sum {sum} vs {want}"
    );
}

#[test]
fn reads_blosc_compressed_fog_volume() {
    let g = load(&fixture("fog_blosc.vdb")).unwrap();
    check("fog_blosc.vdb", &g);
    let header = openvdb::read_header(
        &fixture("fog_blosc.vdb"),
        &std::fs::read(fixture("fog_blosc.vdb")).unwrap(),
    )
    .unwrap();
    assert!(header.file_version >= 222);
}

#[test]
fn reads_zlib_uncompressed_and_mask_only_files() {
    for name in ["fog_zip.vdb", "fog_uncompressed.vdb", "fog_mask_only.vdb"] {
        check(name, &load(&fixture(name)).unwrap());
    }
}

/// Files of `write_cpp_fixtures.cpp` for reader paths that the fuzz corpus never reached.
#[test]
fn reads_blocks_that_zlib_compressed() {
    let path = fixture("zip_compressible.vdb");
    let bytes = std::fs::read(&path).unwrap();
    // Six full leaves, each a zlib stream (header 78 9c): the file is smaller than its values.
    let zlib_streams = bytes.windows(2).filter(|w| *w == [0x78, 0x9c]).count();
    assert!(zlib_streams >= 6, "{zlib_streams} zlib streams");
    assert!(bytes.len() < 24 * 16 * 8 * 4);
    let g = load(&path).unwrap();
    assert_eq!(g.dims(), [24, 16, 8]);
    for (i, j, k) in (0..24).flat_map(|i| (0..16).flat_map(move |j| (0..8).map(move |k| (i, j, k))))
    {
        let want = 0.25 * (1 + (i + 2 * j + 3 * k) % 4) as f32;
        assert_eq!(g.get(i, j, k), want, "voxel ({i}, {j}, {k})");
    }
}

#[test]
fn double_instanced_and_translated_grids_read_as_the_float_original() {
    let original = load(&fixture("fog_uncompressed.vdb")).unwrap();
    for name in [
        "double_precision.vdb",
        "instanced.vdb",
        "translation_map.vdb",
    ] {
        let g = load(&fixture(name)).unwrap();
        assert_eq!(g.dims(), original.dims(), "{name}: dims");
        assert_eq!(g.voxel_size(), original.voxel_size(), "{name}: voxel size");
        // f64 -> f32 rounds to nearest as the library's float(x) did: bit-identical.
        assert!(g.data() == original.data(), "{name}: values differ");
    }
    let path = fixture("double_precision.vdb");
    let header = openvdb::read_header(&path, &std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(header.grids[0].tree_type, "Tree_double_5_4_3");
    // The instance holds no tree of its own: one tree's worth of bytes for two grids.
    let path = fixture("instanced.vdb");
    let header = openvdb::read_header(&path, &std::fs::read(&path).unwrap()).unwrap();
    let names: Vec<&str> = header.grids.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["source", "density"]);
    let single = std::fs::metadata(fixture("translation_map.vdb"))
        .unwrap()
        .len();
    assert!(std::fs::metadata(&path).unwrap().len() < single + single / 4);
}

#[test]
fn reads_half_float_grid() {
    let path = fixture("fog_half.vdb");
    let header = openvdb::read_header(&path, &std::fs::read(&path).unwrap()).unwrap();
    assert!(header.grids[0].half_float, "the fixture is saved as half");
    check("fog_half.vdb", &load(&path).unwrap());
}

#[test]
fn expands_tiles_at_every_level() {
    let g = load(&fixture("tiles.vdb")).unwrap();
    check("tiles.vdb", &g);
    // The 128^3 InternalNode<5> tile, the 8^3 InternalNode<4> tile, the inactive tile's value.
    assert_eq!(g.get(0, 0, 0), 0.25);
    assert_eq!(g.get(127, 127, 127), 0.25);
    assert_eq!(g.get(130, 4, 4), 0.75);
    assert_eq!(g.get(138, 4, 4), 0.5);
    assert_eq!(g.get(140, 3, 2), 0.125);
}

#[test]
fn picks_the_density_grid_among_several() {
    check("multi_grid.vdb", &load(&fixture("multi_grid.vdb")).unwrap());
    let path = fixture("multi_grid.vdb");
    let t = openvdb::parse_named(&path, &std::fs::read(&path).unwrap(), "temperature").unwrap();
    assert_eq!(t.dims(), [17, 11, 15]);
}

#[test]
fn anisotropic_voxels_set_the_aspect_ratio() {
    let g = load(&fixture("anisotropic.vdb")).unwrap();
    check("anisotropic.vdb", &g);
    let vs: Vec<f64> = expected("anisotropic.vdb")["voxel_size"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(g.voxel_size().to_vec(), vs);
    let size = g.placement().size();
    let ext: Vec<f64> = (0..3).map(|a| g.dims()[a] as f64 * vs[a]).collect();
    let longest = ext.iter().cloned().fold(0.0, f64::max);
    for a in 0..3 {
        assert!(
            (size[a] as f64 - ext[a] / longest).abs() < 1e-6,
            "axis {a}: {size:?}"
        );
    }
}

/// Rotated and sheared grids (the library's own, and one our writer wrote as an `AffineMap`):
/// the values as the library reads them, and the voxel steps its transform gives.
#[test]
fn rotated_and_sheared_grids_keep_their_transform() {
    for name in ["rotated.vdb", "sheared.vdb", "written_sheared.vdb"] {
        let g = load(&fixture(name)).unwrap();
        check(name, &g);
        let want: Vec<Vec<f64>> =
            serde_json::from_value(expected(name)["index_steps"].clone()).unwrap();
        for (a, step) in g.axes().steps().iter().enumerate() {
            for w in 0..3 {
                assert!(
                    (step[w] - want[a][w]).abs() < 1e-12,
                    "{name}: index axis {a} steps {step:?}, the library says {:?}",
                    want[a]
                );
            }
        }
        assert_eq!(g.axes().axis_aligned_size(), None, "{name}");
    }
}

#[test]
fn refuses_what_is_not_a_fog_volume_with_a_clear_error() {
    let cases = [
        ("level_set.vdb", "level set"),
        ("vector_only.vdb", "no float grid"),
    ];
    for (file, needle) in cases {
        let e = load(&fixture(file)).unwrap_err().to_string();
        assert!(e.contains(needle) && e.contains(file), "{file}: {e}");
    }
}

#[test]
fn truncated_and_corrupt_files_give_errors_not_panics() {
    let bytes = std::fs::read(fixture("fog_blosc.vdb")).unwrap();
    let path = Path::new("cut.vdb");
    for cut in (0..bytes.len()).step_by(97) {
        assert!(openvdb::parse(path, &bytes[..cut]).is_err(), "cut at {cut}");
    }
    let mut bad = bytes.clone();
    bad[0] ^= 0xff;
    assert!(
        openvdb::parse(path, &bad)
            .unwrap_err()
            .to_string()
            .contains("magic")
    );
    // Flip bytes throughout: any outcome but a panic is acceptable.
    for i in (0..bytes.len()).step_by(13) {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        let _ = openvdb::parse(path, &b);
    }
}

/// Files our writer wrote (openvdb_write.rs checks it still writes these bytes, and that our
/// reader reads back exactly what was written): OpenVDB's library read the same active voxels,
/// values and sum in each, so the library reads what we wrote.
#[test]
fn reads_our_written_files_as_openvdb_does() {
    for name in [
        "written_blosc.vdb",
        "written_zip.vdb",
        "written_uncompressed.vdb",
        "written_half.vdb",
        "written_sheared.vdb",
    ] {
        check(name, &load(&fixture(name)).unwrap());
    }
}

/// The sparse reading of every readable fixture holds the dense reading's values at their
/// places (the dense box starts at the library's active-box minimum), and nothing elsewhere.
#[test]
fn sparse_reading_holds_the_dense_values() {
    for name in [
        "fog_blosc.vdb",
        "fog_half.vdb",
        "tiles.vdb",
        "multi_grid.vdb",
        "anisotropic.vdb",
        "fog_zip.vdb",
        "written_blosc.vdb",
        "written_half.vdb",
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        let dense = openvdb::parse(&fixture(name), &bytes).unwrap();
        let sparse = openvdb::parse_sparse(&fixture(name), &bytes, 1 << 30).unwrap();
        let lo: Vec<i32> = expected(name)["bbox_min"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_i64().unwrap() as i32)
            .collect();
        let [nx, ny, nz] = dense.dims();
        let mut sum = 0.0f64;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let p = [x as i32 + lo[0], y as i32 + lo[1], z as i32 + lo[2]];
                    assert_eq!(sparse.get(p), dense.get(x, y, z), "{name}: voxel {p:?}");
                    sum += dense.get(x, y, z) as f64;
                }
            }
        }
        let held: f64 = sparse
            .leaves()
            .flat_map(|(_, l)| l.values.iter())
            .map(|v| *v as f64)
            .sum();
        assert!(
            (held - sum).abs() <= 1e-6 * sum.max(1.0),
            "{name}: {held} vs {sum}"
        );
        assert_eq!(sparse.voxel_size(), dense.voxel_size(), "{name}");
    }
}

/// One read decides: a box within the dense budget comes back as `parse` reads it, a bigger
/// one as `parse_sparse` does.
#[test]
fn a_volume_is_read_dense_within_the_budget_and_sparse_beyond() {
    let path = fixture("fog_blosc.vdb");
    let bytes = std::fs::read(&path).unwrap();
    let dense = openvdb::parse(&path, &bytes).unwrap();
    let voxels: usize = dense.dims().iter().product();
    match openvdb::parse_volume(&path, &bytes, voxels).unwrap() {
        mrpnn_volume::Volume::Dense(g) => assert_eq!(g, dense),
        other => panic!("within the budget: {other:?}"),
    }
    match openvdb::parse_volume(&path, &bytes, voxels - 1).unwrap() {
        mrpnn_volume::Volume::Sparse(g) => {
            assert_eq!(g, openvdb::parse_sparse(&path, &bytes, 1 << 30).unwrap())
        }
        other => panic!("beyond the budget: {other:?}"),
    }
}
