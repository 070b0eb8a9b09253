#import shared/random

// What the camera sees and how the scene is lit, shared by the MRPNN render kernel and the path
// tracer. Host side: crates/render/src/shared/camera.rs (`ViewUniform`, `LightingUniform`).

// A pinhole camera and the image it fills.
struct View {
    origin: vec3<f32>,
    width: u32,
    // Unit view direction.
    forward: vec3<f32>,
    height: u32,
    // Right and up vectors scaled to the image plane's half extents at unit distance.
    right: vec3<f32>,
    // 1: a random sample position inside each pixel; 0: the pixel centre.
    jitter: u32,
    up: vec3<f32>,
    // Seed of the random streams.
    seed: u32,
}

// The sun and the medium's optical properties (the sky: lights.wgsl).
struct Lighting {
    // Unit vector toward the sun.
    sun_dir: vec3<f32>,
    // Henyey-Greenstein asymmetry.
    g: f32,
    // Sun intensity I per channel (irradiance pi * I).
    sun_intensity: vec3<f32>,
    _pad0: u32,
    // Single-scattering albedo per channel.
    albedo: vec3<f32>,
    _pad2: u32,
}

// Unit direction of a camera ray through pixel (px, py) (y down), at a random position inside
// the pixel when the view jitters, else at its centre.
fn camera_ray(view: View, px: u32, py: u32) -> vec3<f32> {
    var jx = 0.5f;
    var jy = 0.5f;
    if (view.jitter == 1u) {
        jx = rand();
        jy = rand();
    }
    let sx = 2.0f * (f32(px) + jx) / f32(view.width) - 1.0f;
    let sy = 1.0f - 2.0f * (f32(py) + jy) / f32(view.height);
    return normalize(view.forward + sx * view.right + sy * view.up);
}
