//! Turning a scene argument into a scene and its volume.

use mrpnn_scene::Scene;
use mrpnn_volume::Volume;
use std::path::Path;

/// The scene at `path` (a scene file, or a volume in the default scene; none: the embedded
/// default scene) and its loaded volume (sparse for a `.vdb` too big to hold dense,
/// `mrpnn_volume::load_volume`).
pub fn load(path: Option<&Path>) -> Result<(Scene, Volume), Box<dyn std::error::Error>> {
    let scene = scene(path)?;
    let volume = &scene.volume.path;
    if mrpnn_volume::sequence::has_pattern(volume) {
        let frames = mrpnn_volume::sequence::frames_on_disk(volume);
        let on_disk = match (frames.first(), frames.last()) {
            (Some(a), Some(b)) => format!("frames {a} to {b} on disk"),
            _ => "no frame on disk".to_string(),
        };
        return Err(format!(
            "{volume} is a sequence ({on_disk}): render it with `mrpnn render --frames FIRST-LAST --out out.####.exr`"
        )
        .into());
    }
    let grid = mrpnn_volume::load_volume(volume)?;
    Ok((scene, grid))
}

/// The scene at `path` (as [`load`]) without loading its volume; a volume path naming a
/// folder of numbered files becomes their frame pattern.
pub fn scene(path: Option<&Path>) -> Result<Scene, Box<dyn std::error::Error>> {
    let mut scene = match path {
        Some(p) => Scene::load_or_volume(p)?,
        None => Scene::default_scene(),
    };
    scene.volume.path = mrpnn_volume::sequence::volume_path(&scene.volume.path)?;
    Ok(scene)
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
