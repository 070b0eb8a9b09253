//! Everything a render needs besides the volume, derived from a scene.

use crate::shared::camera::Camera;
use mrpnn_scene::{DAYLIGHT_MAP, Scene};
use mrpnn_sky::{Sky, SkySource};

/// Default cap on scattering vertices per path: enough for albedo-1 clouds to converge.
pub const DEFAULT_MAX_BOUNCES: u32 = 1024;

/// The per-render parameters, in the units of algorithm.md section 1.
#[derive(Clone, Debug, PartialEq)]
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
    /// The environment light (a constant, the daylight sky or a map).
    pub sky: Sky,
    /// Most scattering vertices per path (reference path tracer).
    pub max_bounces: u32,
    /// Sky directions the MRPNN renderer predicts for (each with its own transmittance
    /// fields, 0..=15; see [`crate::shared::sky_directions`]).
    pub sky_directions: u32,
    /// Which stratified set of sky directions (a different seed, a different set: averaging
    /// renders over seeds removes the K-point estimate's error; one direction redrawn per
    /// frame is the paper's Algorithm 1).
    pub sky_seed: u32,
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
            sky: sky_of(&scene.sky),
            max_bounces: DEFAULT_MAX_BOUNCES,
            sky_directions: crate::shared::sky_directions::DEFAULT_SKY_DIRECTIONS,
            sky_seed: 0,
        }
    }
}

/// The sky a scene's `[sky]` section describes (a map file is read when the sky is resolved).
pub fn sky_of(section: &mrpnn_scene::SkySection) -> Sky {
    let source = match section.map.as_deref() {
        None => SkySource::Constant(section.radiance),
        Some(DAYLIGHT_MAP) => SkySource::Daylight {
            turbidity: section.turbidity,
        },
        Some(path) => SkySource::File(path.into()),
    };
    Sky {
        source,
        intensity: section.intensity,
        rotation_degrees: section.rotation_degrees,
    }
}
