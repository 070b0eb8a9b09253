#import shared/common
#import features/lookups_exact

// Optical depths of the transmittance fields (algorithm.md section 2): level t (resolution
// R = 128 >> t) holds, at each voxel centre x, D(x), the integral of density mip t + 1 (also R
// per side) from x to the cube exit along the light l; `features/transmittance_extinction.wgsl`
// turns them into the fields, exp(-extinction * D), so that a density change redoes only that.
// Two passes per level over a grid aligned with the light (axes
// e1, e2, l; spacing 1 / 128 on levels 0..=3, 1 / 64 below; N points per axis centred on the
// cube):
// - `columns`: one lane per column (i, j) integrates the mip along l from the far end, two
//   midpoint samples per grid step, counting only samples inside the cube, and stores D at
//   every grid point: each sample is taken once for all the voxels along that line;
// - `resample`: each voxel reads D trilinearly at its own position in that grid.
// Host side: crates/render/src/features/transmittance_fields.rs (`FieldBindings`); CPU twin: the
// same file's `optical_depth_level`.

struct FieldParams {
    // Unit vector toward the light, and the light frame's other two axes.
    light: vec3<f32>,
    // Level t being written.
    level: u32,
    e1: vec3<f32>,
    _pad0: u32,
    e2: vec3<f32>,
    // Grid points per axis of the light-aligned grid.
    points: u32,
    // First z texel of this light's fields in the output (slot * R).
    z_offset: u32,
    // Grid points per unit length (R, or more on the coarse levels).
    grid_resolution: f32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var mips: texture_3d<f32>;
// The level's optical depths, all light slots stacked along z.
@group(0) @binding(1) var depth_level: texture_storage_3d<r32float, write>;
@group(0) @binding(2) var<uniform> params: FieldParams;
// D at the light-aligned grid's points (i fastest, then j, then k along l).
@group(0) @binding(3) var<storage, read_write> depth: array<f32>;
// Linear within a level, the nearest level, zero outside (read by features/lookups_filtered.wgsl
// only).
@group(0) @binding(4) var zero_border: sampler;

// The grid step k's span of the workgroup's columns, reduced over its lanes.
var<workgroup> k_first: atomic<i32>;
var<workgroup> k_last: atomic<i32>;

// World position of light-grid point (i, j, k) (fractional indices allowed).
fn grid_point(q: vec3<f32>) -> vec3<f32> {
    let c = q - vec3<f32>(0.5f * f32(params.points - 1u));
    return (c.x * params.e1 + c.y * params.e2 + c.z * params.light) / params.grid_resolution;
}

@compute @workgroup_size(8, 8, 1)
fn columns(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let mip = i32(params.level) + 1i;
    let res = f32(textureDimensions(mips, mip).x);
    let n = i32(params.points);
    let write = i32(id.x) < n && i32(id.y) < n;
    let i = min(i32(id.x), n - 1i);
    let j = min(i32(id.y), n - 1i);
    // Where the column's line crosses the cube, in grid steps along l.
    let o = grid_point(vec3<f32>(f32(i), f32(j), 0.0f));
    // Axis-parallel lights: a tiny component instead of 0 keeps the slab test free of 0 / 0.
    let l = select(params.light, vec3<f32>(1e-30f), abs(params.light) < vec3<f32>(1e-30f));
    let g = params.grid_resolution;
    let a = (vec3<f32>(-0.5f) - o) / l * g;
    let b = (vec3<f32>(0.5f) - o) / l * g;
    let t_in = max(max(min(a.x, b.x), min(a.y, b.y)), min(a.z, b.z));
    let t_out = min(min(max(a.x, b.x), max(a.y, b.y)), max(a.z, b.z));
    if (lane == 0u) {
        atomicStore(&k_first, n);
        atomicStore(&k_last, -1i);
    }
    workgroupBarrier();
    if (t_in < t_out) {
        atomicMin(&k_first, max(i32(floor(t_in)), 0i));
        atomicMax(&k_last, min(i32(ceil(t_out)), n - 1i));
    }
    workgroupBarrier();
    // The same steps for every lane of the workgroup: lavapipe reads zeros from textureLoad at
    // mip levels > 0 in control flow that only some lanes take.
    let first = atomicLoad(&k_first);
    let last = atomicLoad(&k_last);
    let column = u32(i + n * j);
    let plane = u32(n * n);
    var d = 0.0f;
    for (var k = n - 1i; k > last; k = k - 1i) {
        if (write) {
            depth[column + plane * u32(k)] = 0.0f;
        }
    }
    for (var k = last; k >= first; k = k - 1i) {
        // The step from point k to point k + 1, two midpoint samples.
        var sum = 0.0f;
        for (var s = 0u; s < 2u; s = s + 1u) {
            let p = grid_point(vec3<f32>(f32(i), f32(j), f32(k) + 0.25f + 0.5f * f32(s)));
            let rho = sample_zero(mips, zero_border, mip, (p + vec3<f32>(0.5f)) * res);
            sum = sum + select(0.0f, rho, all(abs(p) <= vec3<f32>(0.5f)));
        }
        if (k < n - 1i) {
            d = d + 0.5f * sum / g;
        }
        if (write) {
            depth[column + plane * u32(k)] = d;
        }
    }
    for (var k = min(first, last + 1i) - 1i; k >= 0i; k = k - 1i) {
        if (write) {
            depth[column + plane * u32(k)] = d;
        }
    }
}

fn depth_at(i: vec3<i32>) -> f32 {
    let n = i32(params.points);
    let c = clamp(i, vec3<i32>(0i), vec3<i32>(n - 1i));
    return depth[u32(c.x + n * (c.y + n * c.z))];
}

@compute @workgroup_size(4, 4, 4)
fn resample(@builtin(global_invocation_id) id: vec3<u32>) {
    let res = textureDimensions(depth_level).x;
    if (any(id >= vec3<u32>(res))) {
        return;
    }
    let x = (vec3<f32>(id) + vec3<f32>(0.5f)) / f32(res) - vec3<f32>(0.5f);
    let half_span = vec3<f32>(0.5f * f32(params.points - 1u));
    let q = vec3<f32>(dot(x, params.e1), dot(x, params.e2), dot(x, params.light)) * params.grid_resolution + half_span;
    let fl = floor(q);
    let w = q - fl;
    let i = vec3<i32>(fl);
    let d = trilerp(
        depth_at(i),
        depth_at(i + vec3<i32>(1i, 0i, 0i)),
        depth_at(i + vec3<i32>(0i, 1i, 0i)),
        depth_at(i + vec3<i32>(1i, 1i, 0i)),
        depth_at(i + vec3<i32>(0i, 0i, 1i)),
        depth_at(i + vec3<i32>(1i, 0i, 1i)),
        depth_at(i + vec3<i32>(0i, 1i, 1i)),
        depth_at(i + vec3<i32>(1i, 1i, 1i)),
        w,
    );
    let texel = vec3<u32>(id.x, id.y, id.z + params.z_offset);
    textureStore(depth_level, texel, vec4<f32>(d, 0.0f, 0.0f, 0.0f));
}
