//! Turning a scene argument into a scene and its volume.

use mrpnn_scene::Scene;
use mrpnn_volume::Volume;
use std::path::Path;

/// The scene at `path` (a scene file, or a volume in the default scene; none: the embedded
/// default scene) and its loaded volume (sparse for a `.vdb` too big to hold dense,
/// `mrpnn_volume::load_volume`).
pub fn load(path: Option<&Path>) -> Result<(Scene, Volume), Box<dyn std::error::Error>> {
    let scene = scene(path)?;
    let grid = mrpnn_volume::load_volume(&scene.volume.path)?;
    Ok((scene, grid))
}

/// The scene at `path` (as [`load`]) without loading its volume.
pub fn scene(path: Option<&Path>) -> Result<Scene, Box<dyn std::error::Error>> {
    Ok(match path {
        Some(p) => Scene::load_or_volume(p)?,
        None => Scene::default_scene(),
    })
}

/// Says on stderr how the volume was loaded and how long it took (big volumes take a while
/// before the first frame's progress shows).
pub fn say_loaded(volume: &Volume, since: std::time::Instant) {
    let [x, y, z] = volume.dims();
    let how = match volume {
        Volume::Dense(_) => "dense".to_string(),
        Volume::Sparse(s) => format!("sparse, {} voxels above zero", s.active_voxels()),
    };
    eprintln!(
        "volume loaded ({x} x {y} x {z}, {how}) in {:.1} s",
        since.elapsed().as_secs_f64()
    );
}
