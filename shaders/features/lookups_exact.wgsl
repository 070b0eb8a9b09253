#import shared/common

// The feature passes' trilinear reads, by hand in f32 from textureLoad (as their CPU twins,
// and on GPUs whose filtering has 8-bit weights); lookups_filtered.wgsl has the same functions
// through the sampler, for adapters whose filtering is exact (the probe of
// crates/render/src/shared/filter_probe.rs). `q` is in texel units of the level read (texel i
// spans [i, i + 1]).

// Level 0 of `t` at q, clamped to the edge texels.
fn sample_clamp(t: texture_3d<f32>, s: sampler, q: vec3<f32>) -> f32 {
    return trilinear_clamp(t, 0i, q);
}

// Level `level` of `t` at q, zero outside the texture.
fn sample_zero(t: texture_3d<f32>, s: sampler, level: i32, q: vec3<f32>) -> f32 {
    return trilinear_zero(t, level, q);
}
