// The functions of lookups_exact.wgsl through the sampler `s`: one filtered read each, for
// adapters whose filtering is exact in f32 (lavapipe's, by the probe of
// crates/render/src/shared/filter_probe.rs), where they return the same values for fewer
// instructions. `s` clamps to the edge for `sample_clamp`, to a zero border for `sample_zero`.

fn sample_clamp(t: texture_3d<f32>, s: sampler, q: vec3<f32>) -> f32 {
    return textureSampleLevel(t, s, q / vec3<f32>(textureDimensions(t, 0i)), 0.0f).x;
}

fn sample_zero(t: texture_3d<f32>, s: sampler, level: i32, q: vec3<f32>) -> f32 {
    return textureSampleLevel(t, s, q / vec3<f32>(textureDimensions(t, level)), f32(level)).x;
}
