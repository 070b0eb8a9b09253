//! Every volume reader on truncated and bit-flipped versions of every fixture: an error or a
//! grid, never a panic (the fuzz targets of issue 7 go further).

use mrpnn_volume::{authors_bin, mitsuba_vol, openvdb};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, recording the largest single allocation (bytes) since the last reset,
/// so that a test can show a file was refused *before* its dense grid was allocated.
struct LargestAllocation;
static LARGEST: AtomicUsize = AtomicUsize::new(0);
unsafe impl GlobalAlloc for LargestAllocation {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static ALLOCATOR: LargestAllocation = LargestAllocation;

/// Parses a hostile OpenVDB fixture, which must be refused; returns the error and the largest
/// allocation made meanwhile. (Other tests of this binary run in parallel but only read small
/// fixtures, so the 64 MiB bound below cannot be reached by them.)
fn refuse_hostile_vdb(name: &str) -> (String, usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/hostile")
        .join(name);
    let bytes = std::fs::read(&path).unwrap();
    LARGEST.store(0, Ordering::Relaxed);
    let e = match openvdb::parse(&path, &bytes) {
        Ok(g) => panic!("{name} accepted: {:?} voxels", g.dims()),
        Err(e) => e.to_string(),
    };
    let largest = LARGEST.load(Ordering::Relaxed);
    eprintln!("{name}: {e} (largest allocation {largest} bytes)");
    (e, largest)
}

const ALLOCATION_BOUND: usize = 64 << 20;

fn fixtures() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures");
    let mut files = Vec::new();
    for dir in ["vdb", "dense"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("vdb" | "vol" | "bin" | "raw")
            ) {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Runs every reader that takes bytes on `bytes`; returns how many accepted them.
fn read_all(bytes: &[u8]) -> usize {
    let p = Path::new("hostile");
    [
        openvdb::parse(p, bytes).is_ok(),
        openvdb::parse_sparse(p, bytes, 1 << 26).is_ok(),
        mitsuba_vol::parse(p, bytes).is_ok(),
        authors_bin::parse(p, bytes).is_ok(),
    ]
    .iter()
    .filter(|ok| **ok)
    .count()
}

/// A deterministic generator for positions and bit masks.
use mrpnn_testkit::Lcg;

#[test]
fn truncated_and_bit_flipped_fixtures_never_panic() {
    let mut rng = Lcg(42);
    let mut cases = 0;
    for file in fixtures() {
        let bytes = std::fs::read(&file).unwrap();
        // Truncations: every byte of the first 256, then 200 spread over the rest.
        let cuts: Vec<usize> = (0..bytes.len().min(256))
            .chain((0..200).map(|k| k * bytes.len() / 200))
            .collect();
        for cut in cuts {
            read_all(&bytes[..cut]);
            cases += 1;
        }
        // Bit flips: 1-3 random bits, 300 times per file, denser in the first 512 bytes.
        for k in 0..300 {
            let mut b = bytes.clone();
            let range = if k % 2 == 0 {
                b.len().min(512)
            } else {
                b.len()
            };
            for _ in 0..1 + rng.bits() % 3 {
                let i = (rng.bits() as usize) % range;
                b[i] ^= 1 << (rng.bits() % 8);
            }
            read_all(&b);
            cases += 1;
        }
    }
    eprintln!("{cases} hostile inputs, no panic");
    assert!(cases > 5000);
}

/// Regressions (fuzz target `openvdb`, 2026-12-16): 183 KB files whose few non-empty voxels lie
/// far apart asked for 2.2 and 1.7 GB dense grids. Now refused before allocating, naming the
/// problem.
#[test]
fn sparse_vdb_with_a_huge_bounding_box_is_refused_before_allocating() {
    // The second file: 1,669 non-empty voxels amid active tiles of value 0 spanning
    // 128 x 1663 x 2047 (1.7 GB dense).
    for name in [
        "openvdb-sparse-far-apart.vdb",
        "openvdb-empty-active-tiles.vdb",
    ] {
        let (e, largest) = refuse_hostile_vdb(name);
        assert!(e.contains("bounding box"), "{e}");
        assert!(
            largest < ALLOCATION_BOUND,
            "{name}: {largest} bytes allocated"
        );
    }
}

/// Regression (fuzz target `openvdb`, 2026-12-16, third find): a 183 KB file whose tiles span a
/// 2.2 GiB dense grid, one of them negative. The grid was allocated and filled before the value
/// check refused it; now tile and leaf values are checked first.
#[test]
fn vdb_with_a_negative_tile_is_refused_before_allocating() {
    let (e, largest) = refuse_hostile_vdb("openvdb-negative-tile.vdb");
    // The file holds NaN leaf values as well as the negative tile; either may be named first.
    assert!(e.contains("densities must be finite and >= 0"), "{e}");
    assert!(largest < ALLOCATION_BOUND, "{largest} bytes allocated");
}

/// A memory budget: the same kind of file with valid tiles is a legitimate (if large) grid,
/// which `parse_within` refuses (at the check before the dense allocation) when it exceeds the
/// caller's budget.
#[test]
fn vdb_over_the_callers_voxel_budget_is_refused() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/vdb");
    let file = std::fs::read_dir(&path)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "vdb"))
        .min()
        .unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let dims = openvdb::parse(&file, &bytes).unwrap().dims();
    let voxels = dims[0] * dims[1] * dims[2];
    assert!(openvdb::parse_within(&file, &bytes, voxels).is_ok());
    let e = openvdb::parse_within(&file, &bytes, voxels - 1)
        .unwrap_err()
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains(&format!("exceeds the limit of {} voxels", voxels - 1)),
        "{e}"
    );
}

/// The same hostile files through the sparse reader: whatever it makes of them (a sparse grid
/// of their few voxels, or an error naming the problem), it allocates within the bound, since
/// it never makes the dense box.
#[test]
fn the_sparse_reader_stays_within_memory_on_hostile_files() {
    for name in [
        "openvdb-sparse-far-apart.vdb",
        "openvdb-empty-active-tiles.vdb",
        "openvdb-negative-tile.vdb",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/fixtures/hostile")
            .join(name);
        let bytes = std::fs::read(&path).unwrap();
        LARGEST.store(0, Ordering::Relaxed);
        let what = match openvdb::parse_sparse(&path, &bytes, 1 << 26) {
            Ok(g) => format!("{} leaves, box {:?}", g.leaf_count(), g.dims()),
            Err(e) => e.to_string(),
        };
        let largest = LARGEST.load(Ordering::Relaxed);
        eprintln!("{name}: {what} (largest allocation {largest} bytes)");
        assert!(
            largest < ALLOCATION_BOUND,
            "{name}: {largest} bytes allocated"
        );
    }
    let bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/fixtures/hostile/openvdb-negative-tile.vdb"),
    )
    .unwrap();
    let e = openvdb::parse_sparse(Path::new("n.vdb"), &bytes, 1 << 26).unwrap_err();
    assert!(
        e.to_string().contains("densities must be finite and >= 0"),
        "{e}"
    );
}
