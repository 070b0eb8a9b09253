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
