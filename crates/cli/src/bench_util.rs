//! Small helpers shared by the benchmark commands.

use mrpnn_render::RenderSettings;
use mrpnn_scene::Scene;

/// The median of a non-empty list.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The scene's settings for a square `size` x `size` image (camera rebuilt for that aspect).
pub fn square_settings(scene: &Scene, size: u32) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    let mut cam = scene.camera.clone();
    cam.width = size;
    cam.height = size;
    s.camera = mrpnn_render::params::Camera::from_scene(&cam);
    s.width = size;
    s.height = size;
    s
}
