//! `mrpnn info`: what a volume file holds and what it costs on the GPU.

use mrpnn_render::sizes;
use mrpnn_render::{Bricks, CPU_ADAPTER_TEXTURE_BYTES, atlas_for};
use mrpnn_volume::{Volume, VolumeFormat, load_volume, openvdb};
use std::path::Path;

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

/// Prints the summary of `source` (a path or `builtin:NAME`).
pub fn run(source: &str) -> Result<(), Box<dyn std::error::Error>> {
    let volume = load_volume(source)?;
    println!("volume: {source}");
    let path = Path::new(source);
    if VolumeFormat::from_path(path) == Some(VolumeFormat::OpenVdb) {
        let header = openvdb::read_header(path, &std::fs::read(path)?)?;
        let names: Vec<String> = header
            .grids
            .iter()
            .map(|g| {
                format!(
                    "{:?} ({}{})",
                    g.name,
                    g.tree_type,
                    if g.half_float { ", half" } else { "" }
                )
            })
            .collect();
        println!(
            "format: OpenVDB file format {}, written by OpenVDB {}.{}; grids: {}",
            header.file_version,
            header.library_version.0,
            header.library_version.1,
            names.join(", ")
        );
    }
    let grid = match volume {
        Volume::Dense(grid) => grid,
        Volume::Sparse(sparse) => {
            let [nx, ny, nz] = sparse.dims();
            println!("dimensions: {nx} x {ny} x {nz} (active-voxel bounding box, held sparse)");
            print_voxels(&sparse.axes());
            println!(
                "voxels above zero: {} in {} leaves of 8^3",
                sparse.active_voxels(),
                sparse.leaf_count()
            );
            let bricks = mrpnn_render::MediumSource::bricks(&sparse);
            return print_gpu_memory(&bricks, sparse.active_voxels(), (nx * ny * nz) as u64);
        }
    };
    let [nx, ny, nz] = grid.dims();
    let what = if VolumeFormat::from_path(path) == Some(VolumeFormat::OpenVdb) {
        " (active-voxel bounding box)"
    } else {
        ""
    };
    println!("dimensions: {nx} x {ny} x {nz}{what}");
    print_voxels(&grid.axes());
    println!("active voxels: {}", grid.active_voxels());
    let s = grid.stats();
    println!(
        "values: min {}, max {}, mean {:.6}, {} voxels above zero",
        s.min, s.max, s.mean, s.nonzero
    );
    let p = grid.placement();
    println!(
        "placement in the unit cube: [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}]",
        p.min[0], p.min[1], p.min[2], p.max[0], p.max[1], p.max[2]
    );
    print_gpu_memory(
        &Bricks::of_dense(&grid),
        grid.active_voxels(),
        (nx * ny * nz) as u64,
    )
}

/// The GPU memory line: the medium's bricks (f32, or f16 where f32 would not fit a 1 GiB
/// texture as on lavapipe) beside the dense box, and the features.
fn print_gpu_memory(
    bricks: &Bricks,
    active: u64,
    dense_voxels: u64,
) -> Result<(), Box<dyn std::error::Error>> {
    // wgpu's default 3D texture limit, which the renderer requests, and lavapipe's texture
    // size: the atlas the renderer would make there.
    let side = 2048;
    let (_, format) = atlas_for(bricks, side, CPU_ADAPTER_TEXTURE_BYTES)?;
    let medium = bricks
        .gpu_bytes(8, side, format)
        .expect("atlas_for found a layout");
    let total = sizes::gpu_memory_bytes(medium);
    println!(
        "GPU memory: {} (density {} in {} bricks of {}^3 as {format:?}, {:.2} bytes per active voxel, against {} dense f32; + mips, transmittance fields and phase LUT {})",
        mib(total),
        mib(medium),
        bricks.count(),
        mrpnn_render::BRICK_SIDE,
        medium as f64 / active.max(1) as f64,
        mib(dense_voxels * 4),
        mib(total - medium)
    );
    Ok(())
}

/// The voxel size, or the voxel steps of a rotated or sheared grid.
fn print_voxels(axes: &mrpnn_volume::VoxelAxes) {
    match axes.axis_aligned_size() {
        Some(v) => println!("voxel size: {} x {} x {}", v[0], v[1], v[2]),
        None => {
            let [x, y, z] = axes
                .steps()
                .map(|s| s.map(|v| format!("{v:.4}")).join(", "));
            println!(
                "voxel steps (rotated or sheared; tracked through the affine map, the mips resampled as placed): x ({x}), y ({y}), z ({z})"
            );
        }
    }
}
