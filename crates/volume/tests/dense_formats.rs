//! Dense formats: fixtures written by an independent encoder (`tests/fixtures/dense`), round
//! trips through our writers, and bad files.

use mrpnn_volume::{DenseGrid, load, procedural, save};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/dense")
        .join(name)
}

fn value(x: usize, y: usize, z: usize) -> f32 {
    ((x + 10 * y + 100 * z) as f64 / 1000.0) as f32
}

fn check_values(g: &DenseGrid) {
    let [nx, ny, nz] = g.dims();
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                assert_eq!(g.get(x, y, z), value(x, y, z), "voxel ({x}, {y}, {z})");
            }
        }
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mrpnn-volume-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn reads_each_dense_fixture() {
    let vol = load(&fixture("tiny.vol")).unwrap();
    assert_eq!(vol.dims(), [4, 3, 2]);
    check_values(&vol);
    // Its bounding box is 2 x 3 x 2: the y axis is the longest.
    assert_eq!(vol.placement().size(), [2.0 / 3.0, 1.0, 2.0 / 3.0]);

    let bin = load(&fixture("tiny.bin")).unwrap();
    assert_eq!(bin.dims(), [3, 3, 3]);
    check_values(&bin);

    for name in ["tiny_zfast.raw", "tiny_zfast.json"] {
        let raw = load(&fixture(name)).unwrap();
        assert_eq!(raw.dims(), [4, 3, 2]);
        assert_eq!(raw.voxel_size(), [1.0, 2.0, 1.0]);
        check_values(&raw);
    }
}

#[test]
fn writers_round_trip() {
    let dir = temp_dir("roundtrip");
    let cloud = procedural::cumulus(24, 3);
    for ext in ["vol", "bin", "raw"] {
        let path = dir.join(format!("cloud.{ext}"));
        save(&cloud, &path).unwrap();
        let back = load(&path).unwrap();
        assert_eq!(back.dims(), cloud.dims(), "{ext}");
        assert_eq!(back.data(), cloud.data(), "{ext}: values");
        assert_eq!(back.placement(), cloud.placement(), "{ext}: placement");
    }
    // .vol keeps a non-cubic grid's aspect ratio.
    let slab = DenseGrid::new([8, 4, 2], (0..64).map(|i| i as f32 / 64.0).collect()).unwrap();
    let path = dir.join("slab.vol");
    save(&slab, &path).unwrap();
    let back = load(&path).unwrap();
    assert_eq!(back.data(), slab.data());
    assert_eq!(back.placement(), slab.placement());
    // .bin refuses it, naming the reason.
    let e = save(&slab, &dir.join("slab.bin")).unwrap_err().to_string();
    assert!(e.contains("only cubic"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_files_name_the_file_and_the_problem() {
    let dir = temp_dir("bad");
    let vol = std::fs::read(fixture("tiny.vol")).unwrap();
    let bin = std::fs::read(fixture("tiny.bin")).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let mut cases: Vec<(PathBuf, &str)> = vec![
        (write("truncated.vol", &vol[..vol.len() - 3]), "truncated"),
        (write("magic.vol", b"XYZ\x03rest"), "magic"),
        (write("truncated.bin", &bin[..50]), "truncated"),
        (write("zero.bin", &0i32.to_le_bytes()), "must be positive"),
        (write("huge.bin", &100_000i32.to_le_bytes()), "exceeds"),
        (dir.join("missing.vol"), "No such file"),
        (write("unknown.xyz", b""), "unknown volume format"),
    ];
    for (bad_value, what) in [
        (f32::NAN, "NaN"),
        (f32::INFINITY, "infinite"),
        (-0.5f32, "negative"),
    ] {
        let mut b = bin.clone();
        b[4 + 4 * 5..4 + 4 * 6].copy_from_slice(&bad_value.to_le_bytes());
        cases.push((write(&format!("{what}.bin"), &b), what));
    }
    let mut zero_dims = vol.clone();
    zero_dims[8..12].copy_from_slice(&0i32.to_le_bytes());
    cases.push((write("zero.vol", &zero_dims), "must be positive"));
    for (path, needle) in cases {
        let e = load(&path).unwrap_err().to_string();
        let file = path.file_name().unwrap().to_str().unwrap();
        assert!(
            e.contains(needle) && e.contains(file),
            "{file}: expected {needle:?} in {e:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
