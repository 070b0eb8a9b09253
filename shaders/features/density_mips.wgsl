#import shared/common
#import shared/medium
#import features/lookups_exact

// Density mips (algorithm.md section 2): level 0 is the input grid resampled to 256^3 (each level-0
// voxel averages supersample^3 point samples of the input, which equals resampling to a finer
// power-of-two grid and box-reducing it by 2 repeatedly); level k is the 2x2x2 box average of
// level k - 1. Both entry points take
// `DensityMipsBindings` (crates/render/src/features/density_mips.rs), whose CPU twin is
// `density_mips` there.

struct ResampleParams {
    // Point samples per level-0 voxel and axis.
    supersample: u32,
    // Resolution of the fine grid being sampled: 256 * supersample.
    fine_res: f32,
    _pad0: u32,
    _pad1: u32,
}

// The level read (the input's bricks, the medium's atlas, for resample_level0, which finds
// them through the medium's brick index; the finer level for reduce) and the level written.
@group(0) @binding(0) var read_level: texture_3d<f32>;
@group(0) @binding(1) var write_level: texture_storage_3d<r32float, write>;
@group(0) @binding(2) var<uniform> params: ResampleParams;
// Linear, clamped to the edge (read by features/lookups_filtered.wgsl only).
@group(0) @binding(3) var clamp_edge: sampler;

// The input's value at unit-cube point p: trilinear with clamp to the edge inside the grid's
// box (so a constant grid stays constant), zero outside it; read from the bricks, the grid
// placed by the medium's affine map (rotated or sheared grids resample as placed).
fn input_density(p: vec3<f32>) -> f32 {
    let q = grid_point(p);
    if (!in_grid(q)) {
        return 0.0f;
    }
    let a = atlas_point(q);
    if (a.x < 0.0f) {
        return 0.0f;
    }
    return sample_clamp(read_level, clamp_edge, a);
}

// The unit-cube point of fine sample `fine` (integer coordinates).
fn fine_point(fine: vec3<u32>) -> vec3<f32> {
    return (vec3<f32>(fine) + vec3<f32>(0.5f)) / params.fine_res - vec3<f32>(0.5f);
}

@compute @workgroup_size(4, 4, 4)
fn resample_level0(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= textureDimensions(write_level))) {
        return;
    }
    let s = params.supersample;
    // A voxel whose samples all lie in bricks that are not stored is zero (its sum would be
    // of zeros): the brick index says so without the samples. Large sparse grids are mostly
    // such voxels.
    // The samples' grid points lie in the box of the grid points of the samples' corners.
    var q_lo = vec3<f32>(1e30f);
    var q_hi = vec3<f32>(-1e30f);
    for (var c = 0u; c < 8u; c = c + 1u) {
        let corner = vec3<u32>(c & 1u, (c >> 1u) & 1u, c >> 2u) * (s - 1u);
        let q = grid_point(fine_point(id * s + corner));
        q_lo = min(q_lo, q);
        q_hi = max(q_hi, q);
    }
    let b0 = brick_of(q_lo);
    let b1 = brick_of(q_hi);
    var stored = 0u;
    for (var z = b0.z; z <= b1.z; z = z + 1u) {
        for (var y = b0.y; y <= b1.y; y = y + 1u) {
            for (var x = b0.x; x <= b1.x; x = x + 1u) {
                stored = stored + textureLoad(brick_index, vec3<u32>(x, y, z), 0i).x;
            }
        }
    }
    if (stored == 0u) {
        textureStore(write_level, id, vec4<f32>(0.0f));
        return;
    }
    var sum = 0.0f;
    for (var c = 0u; c < s; c = c + 1u) {
        for (var b = 0u; b < s; b = b + 1u) {
            for (var a = 0u; a < s; a = a + 1u) {
                sum = sum + input_density(fine_point(id * s + vec3<u32>(a, b, c)));
            }
        }
    }
    textureStore(write_level, id, vec4<f32>(sum / f32(s * s * s), 0.0f, 0.0f, 0.0f));
}

@compute @workgroup_size(4, 4, 4)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= textureDimensions(write_level))) {
        return;
    }
    let b = vec3<i32>(id * 2u);
    let s = textureLoad(read_level, b, 0i).x
        + textureLoad(read_level, b + vec3<i32>(1i, 0i, 0i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(0i, 1i, 0i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(1i, 1i, 0i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(0i, 0i, 1i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(1i, 0i, 1i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(0i, 1i, 1i), 0i).x
        + textureLoad(read_level, b + vec3<i32>(1i, 1i, 1i), 0i).x;
    textureStore(write_level, id, vec4<f32>(s * 0.125f, 0.0f, 0.0f, 0.0f));
}
