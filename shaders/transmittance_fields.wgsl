#import common

// Transmittance fields (algorithm.md section 2): level t (resolution 128 >> t) holds, at each voxel
// centre x, exp(-(density_scale / 1.73^(t+1)) * delta * sum_{k=1..steps} mip_{t+1}(x + k*delta*l))
// with delta = (distance from x to the cube exit along l) / steps. CPU twin:
// crates/render/src/passes/transmittance_fields.rs, `transmittance_voxel`.

struct TransmittanceParams {
    // Unit vector toward the light.
    light: vec3<f32>,
    // Level t being written.
    level: u32,
    // density_scale / 1.73^(t+1), computed on the CPU.
    extinction: f32,
    // March steps (128).
    steps: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var mips: texture_3d<f32>;
@group(0) @binding(1) var out_level: texture_storage_3d<r32float, write>;
@group(0) @binding(2) var<uniform> params: TransmittanceParams;

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let res = textureDimensions(out_level);
    if (any(id >= res)) {
        return;
    }
    let x = (vec3<f32>(id) + vec3<f32>(0.5f)) / f32(res.x) - vec3<f32>(0.5f);
    let l = params.light;
    let delta = cube_exit_distance(x, l) / f32(params.steps);
    let mip = i32(params.level) + 1i;
    let mip_res = f32(textureDimensions(mips, mip).x);
    var sum = 0.0f;
    for (var k = 1u; k <= params.steps; k = k + 1u) {
        let p = x + (f32(k) * delta) * l;
        sum = sum + trilinear_zero(mips, mip, (p + vec3<f32>(0.5f)) * mip_res);
    }
    textureStore(out_level, id, vec4<f32>(exp(-params.extinction * delta * sum), 0.0f, 0.0f, 0.0f));
}
