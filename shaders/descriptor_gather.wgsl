#import descriptor
#import mrpnn_frame
#import network_layout

// The descriptor (algorithm.md section 4) of each query of a chunk, into the chunk's records:
// the FEATURES features, then g, gamma and the albedo's first channel. The render's collisions,
// point mode's queries and gen-data's points all go through it. Host side:
// crates/render/src/passes/descriptor.rs.

struct GatherParams {
    // Unit vector toward the light.
    light: vec3<f32>,
    g: f32,
    albedo: vec3<f32>,
    // Extinction per unit density.
    density_scale: f32,
}

@group(3) @binding(0) var<uniform> params: GatherParams;
@group(3) @binding(1) var<uniform> chunk: ChunkParams;
@group(3) @binding(2) var<storage, read> queries: array<Query>;
// [0]: how many queries there are.
@group(3) @binding(3) var<storage, read> query_count: array<u32>;
@group(3) @binding(4) var<storage, read_write> records: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let count = query_count[0u];
    let i = chunk.base + id.x;
    // Past the last query, the last one again rather than a return: the gather must run in
    // workgroup-uniform control flow (on lavapipe a textureLoad at a mip level > 0 in a branch
    // that some lanes skip read zeros in the others).
    let q = queries[min(i, count - 1u)];
    gather_descriptor(q.u, q.omega, q.y_axis, cross(q.omega, q.y_axis), params.light, params.density_scale, params.g);
    if (i >= count) {
        return;
    }
    let base = id.x * RECORD_STRIDE;
    for (var k = 0u; k < FEATURES; k = k + 1u) {
        records[base + k] = feat[k / 4u][k % 4u];
    }
    records[base + FEATURES] = params.g;
    records[base + FEATURES + 1u] = acos_accurate(dot(q.omega, params.light));
    records[base + FEATURES + 2u] = params.albedo.x;
}
