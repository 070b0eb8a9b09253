//! The high-spp path-traced reference the error benchmarks measure against, cached on disk by
//! everything that determines it (scene, volume, sample count, size, bounce cap).

use super::Result;
use mrpnn_imaging::Image;
use mrpnn_render::{GpuContext, RenderSettings, Renderer, Sampling};
use mrpnn_scene::Scene;
use mrpnn_volume::DenseGrid;
use std::hash::{Hash, Hasher};
use std::path::PathBuf;

/// The cache directory: `explicit`, else `$XDG_CACHE_HOME/mrpnn`, else `~/.cache/mrpnn`.
pub fn cache_dir(explicit: &Option<PathBuf>) -> PathBuf {
    if let Some(p) = explicit {
        return p.clone();
    }
    if let Some(x) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(x).join("mrpnn");
    }
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| ".".into());
    home.join(".cache").join("mrpnn")
}

/// The reference of `scene` (its volume `grid` set on `renderer`) at `spp` samples per pixel:
/// from the cache, or rendered (with progress) and cached.
#[allow(clippy::too_many_arguments)]
pub fn cached(
    cache: &Option<PathBuf>,
    ctx: &GpuContext,
    renderer: &mut Renderer,
    scene: &Scene,
    grid: &DenseGrid,
    settings: &RenderSettings,
    spp: u32,
    name: &str,
) -> Result<Image> {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    scene.to_toml().hash(&mut h);
    mrpnn_render::shared::medium::grid_key(grid).hash(&mut h);
    (spp, settings.width, settings.height, settings.max_bounces).hash(&mut h);
    let path = cache_dir(cache).join(format!("reference-{:016x}.exr", h.finish()));
    if path.exists() {
        eprintln!("{name}: reference from {}", path.display());
        return Ok(Image::read_exr(&path)?);
    }
    let bar = crate::progress::bar(spp as u64, &format!("{name}: reference spp"));
    let est = renderer.reference(
        ctx,
        settings,
        Sampling {
            spp,
            seed: 0x5EED_0001,
            jitter: true,
        },
        |done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    std::fs::create_dir_all(path.parent().expect("has a parent"))?;
    est.image.write_exr(&path)?;
    Ok(est.image)
}
