// Whether the adapter's linear filtering is exact in f32: linear samples of a two-texel ramp
// (0, then 1) at fractions the host chooses, which exact weights return unchanged and the
// texture units of most GPUs (8 sub-texel bits) round to multiples of 1/256. Host side:
// crates/render/src/shared/filter_probe.rs (`FilterProbeBindings`, `filtering_is_exact`).

@group(0) @binding(0) var ramp: texture_2d<f32>;
@group(0) @binding(1) var ramp_sampler: sampler;
// Texture-space u of each sample.
@group(0) @binding(2) var<storage, read> coords: array<f32>;
@group(0) @binding(3) var<storage, read_write> samples: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= arrayLength(&coords)) {
        return;
    }
    samples[id.x] = textureSampleLevel(ramp, ramp_sampler, vec2<f32>(coords[id.x], 0.5f), 0.0f).x;
}
