//! Everything a render needs besides the volume, derived from a scene: the camera and the
//! per-render parameters.

use mrpnn_scene::{DAYLIGHT_MAP, Scene};
use mrpnn_sky::{Sky, SkySource};

/// A pinhole camera: origin, forward, and right/up scaled to the image plane's half extents
/// at unit distance, so pixel (sx, sy) in [-1, 1]^2 looks along `forward + sx*right + sy*up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub origin: [f32; 3],
    /// Unit view direction.
    pub forward: [f32; 3],
    /// Right vector times `tan(fov_y / 2) * aspect`.
    pub right: [f32; 3],
    /// Up vector times `tan(fov_y / 2)`.
    pub up: [f32; 3],
}

impl Camera {
    /// The camera of a (validated) scene's `[camera]` section.
    pub fn from_scene(c: &mrpnn_scene::CameraSection) -> Camera {
        let origin = glam::Vec3::from(c.position);
        let forward = (glam::Vec3::from(c.look_at) - origin).normalize_or_zero();
        let right = forward.cross(glam::Vec3::from(c.up)).normalize_or_zero();
        let up = right.cross(forward);
        let half = (c.fov_y_degrees.to_radians() * 0.5).tan();
        let aspect = c.width as f32 / c.height as f32;
        Camera {
            origin: origin.into(),
            forward: forward.into(),
            right: (right * half * aspect).into(),
            up: (up * half).into(),
        }
    }

    /// Unit direction through image position (x, y) in pixels (y down), as the shaders do.
    pub fn ray(&self, width: u32, height: u32, x: f32, y: f32) -> [f32; 3] {
        let sx = 2.0 * x / width as f32 - 1.0;
        let sy = 1.0 - 2.0 * y / height as f32;
        let d = glam::Vec3::from(self.forward)
            + sx * glam::Vec3::from(self.right)
            + sy * glam::Vec3::from(self.up);
        d.normalize().into()
    }
}

/// Sky directions the network predicts for by default.
pub const DEFAULT_SKY_DIRECTIONS: u32 = 8;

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
            sky_directions: DEFAULT_SKY_DIRECTIONS,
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
