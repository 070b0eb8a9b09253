//! `mrpnn info`: what a volume file holds and what it costs on the GPU.

use mrpnn_render::sizes;
use mrpnn_volume::{VolumeFormat, load_source, openvdb};
use std::path::Path;

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

/// Prints the summary of `source` (a path or `builtin:NAME`).
pub fn run(source: &str) -> Result<(), Box<dyn std::error::Error>> {
    let grid = load_source(source)?;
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
    let [nx, ny, nz] = grid.dims();
    let what = if VolumeFormat::from_path(path) == Some(VolumeFormat::OpenVdb) {
        " (active-voxel bounding box)"
    } else {
        ""
    };
    println!("dimensions: {nx} x {ny} x {nz}{what}");
    let v = grid.voxel_size();
    println!("voxel size: {} x {} x {}", v[0], v[1], v[2]);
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
    let bricks = mrpnn_render::Bricks::of_dense(&grid);
    // wgpu's default 3D texture limit, which the renderer requests.
    let medium = bricks
        .gpu_bytes(8, 2048, mrpnn_render::AtlasFormat::F32)
        .ok_or_else(|| {
            format!(
                "its {} non-empty bricks of {}^3 voxels do not fit a GPU's 2048^3 texture atlas",
                bricks.count(),
                mrpnn_render::BRICK_SIDE
            )
        })?;
    let total = sizes::gpu_memory_bytes(medium);
    let dense = (nx * ny * nz) as u64 * 4;
    println!(
        "GPU memory: {} (density {} in {} bricks of {}^3, {:.2} bytes per active voxel, against {} dense; + mips, transmittance fields and phase LUT {})",
        mib(total),
        mib(medium),
        bricks.count(),
        mrpnn_render::BRICK_SIDE,
        medium as f64 / grid.active_voxels().max(1) as f64,
        mib(dense),
        mib(total - medium)
    );
    Ok(())
}
