//! Turning a scene argument into a scene and its volume.

use mrpnn_scene::Scene;
use mrpnn_volume::Volume;
use std::path::Path;

/// The scene at `path` (a scene file, or a volume in the default scene; none: the embedded
/// default scene) and its loaded volume (sparse for a `.vdb` too big to hold dense,
/// `mrpnn_volume::load_volume`).
pub fn load(path: Option<&Path>) -> Result<(Scene, Volume), Box<dyn std::error::Error>> {
    let scene = match path {
        Some(p) => Scene::load_or_volume(p)?,
        None => Scene::default_scene(),
    };
    let grid = mrpnn_volume::load_volume(&scene.volume.path)?;
    Ok((scene, grid))
}
