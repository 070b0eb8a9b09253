#import camera

// The directional lights an MRPNN frame predicts for (algorithm.md section 6): slot 0 is the
// sun, slots 1..=sky_count are directions drawn from the sky, each with the transmittance
// fields of its own z range of the fields texture. A collision's sky term is the slot's
// `intensity` (radiance / (pi * pdf), the sun-equivalent I of that direction) times what the
// sun term would be for that direction. Host side: crates/render/src/passes/mrpnn.rs
// (`LightSlots`).

const MAX_LIGHT_SLOTS: u32 = 16u;

struct LightSlot {
    // Unit vector toward the light.
    direction: vec3<f32>,
    _pad0: u32,
    // Intensity I per channel (irradiance pi * I).
    intensity: vec3<f32>,
    _pad1: u32,
}

struct LightSlots {
    // Sky directions (0: no sky light through the network).
    sky_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    slots: array<LightSlot, MAX_LIGHT_SLOTS>,
}

// Whether the sun's light can reach the eye through the medium (a sun and a non-zero albedo):
// without it a collision queues no sun query and traces no shadow ray toward the sun.
fn sun_lights(l: Lighting) -> bool {
    return any(l.sun_intensity * l.albedo > vec3<f32>(0.0f));
}

// The same for the sky's slots (`sky_count` of the frame's LightSlots).
fn sky_lights(l: Lighting, sky_count: u32) -> bool {
    return sky_count > 0u && any(l.albedo > vec3<f32>(0.0f));
}
