//! Turning a scene argument into a scene and its volume.

use mrpnn_scene::Scene;
use mrpnn_volume::DenseGrid;
use std::path::Path;

/// The scene at `path` (a scene file, or a volume in the default scene; none: the embedded
/// default scene) and its loaded volume.
pub fn load(path: Option<&Path>) -> Result<(Scene, DenseGrid), Box<dyn std::error::Error>> {
    let scene = match path {
        Some(p) => Scene::load_or_volume(p)?,
        None => Scene::default_scene(),
    };
    let grid = mrpnn_volume::load_source(&scene.volume.path)?;
    Ok((scene, grid))
}
