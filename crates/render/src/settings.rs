//! Everything a render needs besides the volume, derived from a scene.

use crate::camera::Camera;
use mrpnn_scene::Scene;

/// Default cap on scattering vertices per path: enough for albedo-1 clouds to converge.
pub const DEFAULT_MAX_BOUNCES: u32 = 1024;

/// The per-render parameters, in the units of algorithm.md section 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// The pinhole camera.
    pub camera: Camera,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Extinction per unit density, per unit-cube length.
    pub density_scale: f32,
    /// Single-scattering albedo per channel.
    pub albedo: [f32; 3],
    /// HG asymmetry.
    pub g: f32,
    /// Unit direction toward the sun.
    pub sun_direction: [f32; 3],
    /// Sun intensity `I` per channel (irradiance `pi * I`).
    pub sun_intensity: [f32; 3],
    /// Constant sky radiance.
    pub sky: [f32; 3],
    /// Most scattering vertices per path (reference path tracer).
    pub max_bounces: u32,
}

impl RenderSettings {
    /// The settings of a validated scene, with the default bounce cap.
    pub fn from_scene(scene: &Scene) -> RenderSettings {
        RenderSettings {
            camera: Camera::from_scene(&scene.camera),
            width: scene.camera.width,
            height: scene.camera.height,
            density_scale: scene.volume.density_scale,
            albedo: scene.medium.albedo,
            g: scene.medium.g,
            sun_direction: scene.sun.direction,
            sun_intensity: scene.sun.intensity,
            sky: scene.sky.radiance,
            max_bounces: DEFAULT_MAX_BOUNCES,
        }
    }
}
