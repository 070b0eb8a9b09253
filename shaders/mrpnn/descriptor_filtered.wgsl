#import shared/common
#import mrpnn/descriptor

// The descriptor's texture lookups through the samplers: one filtered read each, the texture
// unit's interpolation (a GPU's is fixed point, a few bits of weight precision) instead of
// descriptor_exact.wgsl's f32 arithmetic. Same functions and arguments as there; `texels` is
// unused (the sampler knows the level's size).

// Density mip `level` at uvw, trilinear, zero outside the grid.
fn density_lookup(level: u32, texels: u32, uvw: vec3<f32>) -> f32 {
    return textureSampleLevel(mips, zero_border, uvw, f32(level)).x;
}

// Transmittance field `level` at uvw, trilinear, clamped to the edge.
fn transmittance_lookup(level: u32, texels: u32, slot: u32, uvw: vec3<f32>) -> f32 {
    // The slot's z range of the stacked level, clamped half a texel inside it.
    let slots = f32(textureDimensions(transmittance, level).z / texels);
    let half = 0.5f / f32(texels);
    let z = (f32(slot) + clamp(uvw.z, half, 1.0f - half)) / slots;
    return textureSampleLevel(transmittance, clamp_edge, vec3<f32>(uvw.xy, z), f32(level)).x;
}

// Bilinear phase LUT lookup, clamped: x = cosine, y = half-angle / PHASE_LUT_MAX_HALF_ANGLE.
fn lut(c: f32, a: f32) -> f32 {
    return textureSampleLevel(phase_lut, clamp_edge, vec2<f32>(c * 0.5f + 0.5f, a / PHASE_LUT_MAX_HALF_ANGLE), 0.0f).x;
}
