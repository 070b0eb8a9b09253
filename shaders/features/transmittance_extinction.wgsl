// Transmittance fields from their optical depths (algorithm.md section 2): texel x of level t
// of a light slot becomes exp(-extinction * D(x)), extinction = density_scale / 1.73^(t+1);
// D is written by `features/transmittance_fields.wgsl`. The only part of the fields a density
// scale change redoes.
// Host side: crates/render/src/features/transmittance_fields.rs (`ExtinctionBindings`).

struct ExtinctionParams {
    // density_scale / 1.73^(t+1), computed on the CPU.
    extinction: f32,
    // First z texel of this light's fields in the level (slot * R).
    z_offset: u32,
    _pad0: u32,
    _pad1: u32,
}

// The level's optical depths and fields, all light slots stacked along z.
@group(0) @binding(0) var depth_level: texture_3d<f32>;
@group(0) @binding(1) var out_level: texture_storage_3d<r32float, write>;
@group(0) @binding(2) var<uniform> params: ExtinctionParams;

@compute @workgroup_size(4, 4, 4)
fn extinguish(@builtin(global_invocation_id) id: vec3<u32>) {
    let res = textureDimensions(out_level).x;
    if (any(id >= vec3<u32>(res))) {
        return;
    }
    let texel = vec3<u32>(id.x, id.y, id.z + params.z_offset);
    let d = textureLoad(depth_level, texel, 0i).x;
    textureStore(out_level, texel, vec4<f32>(exp(-params.extinction * d), 0.0f, 0.0f, 0.0f));
}
