#import shared/common
#import mrpnn/descriptor

// The descriptor's texture lookups, exact: texel loads interpolated in f32, as the CPU twin
// (crates/render/src/mrpnn/descriptor_twin.rs) computes them. The default; descriptor_filtered.wgsl
// has the same functions through the samplers. Coordinates are normalised ([0, 1] across the
// texture), `texels` the level's side.

// Density mip `level` at uvw, trilinear, zero outside the grid.
fn density_lookup(level: u32, texels: u32, uvw: vec3<f32>) -> f32 {
    return trilinear_zero_sized(mips, i32(level), uvw * f32(texels), vec3<i32>(i32(texels)));
}

// Transmittance field `level` of light slot `slot` at uvw, trilinear, clamped to the edge of
// the slot's cube.
fn transmittance_lookup(level: u32, texels: u32, slot: u32, uvw: vec3<f32>) -> f32 {
    let n = i32(texels);
    return trilinear_clamp_box(transmittance, i32(level), uvw * f32(texels), vec3<i32>(n), vec3<i32>(0i, 0i, i32(slot) * n));
}

// Bilinear phase LUT lookup, clamped: x = cosine, y = half-angle / PHASE_LUT_MAX_HALF_ANGLE.
fn lut(c: f32, a: f32) -> f32 {
    let res = f32(PHASE_LUT_TEXELS);
    let q = vec2<f32>(c * 0.5f + 0.5f, a / PHASE_LUT_MAX_HALF_ANGLE) * res - vec2<f32>(0.5f);
    let fl = floor(q);
    let w = q - fl;
    let hi = vec2<i32>(i32(PHASE_LUT_TEXELS) - 1i);
    let i0 = clamp(vec2<i32>(fl), vec2<i32>(0i), hi);
    let i1 = clamp(vec2<i32>(fl) + vec2<i32>(1i), vec2<i32>(0i), hi);
    let c00 = textureLoad(phase_lut, vec2<i32>(i0.x, i0.y), 0i).x;
    let c10 = textureLoad(phase_lut, vec2<i32>(i1.x, i0.y), 0i).x;
    let c01 = textureLoad(phase_lut, vec2<i32>(i0.x, i1.y), 0i).x;
    let c11 = textureLoad(phase_lut, vec2<i32>(i1.x, i1.y), 0i).x;
    let x0 = c00 + w.x * (c10 - c00);
    let x1 = c01 + w.x * (c11 - c01);
    return x0 + w.y * (x1 - x0);
}
