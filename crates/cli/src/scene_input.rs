//! Turning a scene argument into a scene and its volume.

use mrpnn_scene::Scene;
use mrpnn_volume::DenseGrid;
use std::path::Path;

/// The scene at `path` (or the embedded default scene) and its loaded volume.
pub fn load(path: Option<&Path>) -> Result<(Scene, DenseGrid), Box<dyn std::error::Error>> {
    let scene = match path {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
    };
    let grid = mrpnn_volume::load_source(&scene.volume.path)?;
    Ok((scene, grid))
}

/// Refuses to replace an existing file unless `force`.
pub fn check_overwrite(path: &Path, force: bool) -> Result<(), Box<dyn std::error::Error>> {
    if path.exists() && !force {
        return Err(format!("{} exists; pass --force to overwrite it", path.display()).into());
    }
    Ok(())
}
