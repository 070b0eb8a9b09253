#import generated/constants

// What the descriptor of algorithm.md section 4 reads (Role::Features, group 2): the feature textures, the
// stencil (algorithm.md section 3) with its per-point constants, and two samplers. How the
// textures are read is descriptor_exact.wgsl (texel by texel, as the CPU twin does) or
// descriptor_filtered.wgsl (by the samplers); descriptor_gather.wgsl gathers the descriptor.
// Host side: crates/render/src/mrpnn/stencil.rs (`FeaturesBindings`, `StencilPoint`); CPU twin:
// crates/render/src/mrpnn/descriptor_twin.rs (`descriptor`). The lights whose fields the
// transmittance texture holds are lights.wgsl's slots.

struct StencilPoint {
    // Offset from the collision in the view frame (low-frequency layers) or (distance, 0, 0)
    // along the light, unit-cube lengths.
    offset: vec3<f32>,
    // Angular half-size of the point's footprint, radians.
    half_angle: f32,
    // Unit direction of the offset in the view frame ((1, 0, 0) along the light).
    direction: vec3<f32>,
    // 1 for the layers along the light.
    along_light: u32,
    mip: u32,
    mip_texels: u32,
    transmittance_level: u32,
    transmittance_texels: u32,
}

@group(2) @binding(0) var mips: texture_3d<f32>;
@group(2) @binding(1) var transmittance: texture_3d<f32>;
@group(2) @binding(2) var phase_lut: texture_2d<f32>;
@group(2) @binding(3) var<uniform> stencil: array<StencilPoint, POINTS>;
// Per point p, at [p / 4][p % 4]: lut(direction.x, half_angle), the LUT toward the camera
// (constant per point and g; 0 along the light and at the centre).
@group(2) @binding(4) var<uniform> camera_phase: array<vec4<f32>, POINTS / 4u>;
// Linear filtering within a level, the nearest level, zero outside (descriptor_filtered.wgsl;
// the exact lookups of descriptor_exact.wgsl read the textures texel by texel instead).
@group(2) @binding(5) var zero_border: sampler;
// As zero_border, clamped to the edge outside.
@group(2) @binding(6) var clamp_edge: sampler;
