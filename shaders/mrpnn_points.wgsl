#import descriptor
#import network

// The MRPNN kernel's point mode: the descriptor (and the network) at given points instead of
// at the collisions of camera rays, for tests, benchmarks and training data. `main` writes the
// descriptor and S_ms per query, `descriptors` the descriptor alone (no weights bound).
// Host side: crates/render/src/passes/descriptor.rs (`DescriptorPass`) and
// crates/render/src/passes/mrpnn.rs (`NeuralKernel::evaluate_points`).

struct PointParams {
    // Unit vector toward the light.
    light: vec3<f32>,
    g: f32,
    albedo: vec3<f32>,
    // Extinction per unit density.
    density_scale: f32,
    query_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// A query: u, omega, the frame's Y axis (Z = cross(omega, Y)).
struct PointQuery {
    u: vec3<f32>,
    _pad0: f32,
    omega: vec3<f32>,
    _pad1: f32,
    y_axis: vec3<f32>,
    _pad2: f32,
}

@group(3) @binding(0) var<uniform> params: PointParams;
@group(3) @binding(1) var<storage, read> queries: array<PointQuery>;
// Per query RECORD_STRIDE floats: the FEATURES descriptor features, then S_ms (main only).
@group(3) @binding(2) var<storage, read_write> records: array<f32>;

// The descriptor of query `i` into `feat` (past the last query, the last one again rather than
// a return: see mrpnn_render.wgsl on uniform control flow), then into its record.
fn gather_query(i: u32) -> PointQuery {
    let q = queries[min(i, params.query_count - 1u)];
    gather_descriptor(q.u, q.omega, q.y_axis, cross(q.omega, q.y_axis), params.light, params.density_scale, params.g);
    if (i < params.query_count) {
        let base = i * RECORD_STRIDE;
        for (var k = 0u; k < FEATURES; k = k + 1u) {
            records[base + k] = feat[k / 4u][k % 4u];
        }
    }
    return q;
}

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let q = gather_query(id.x);
    if (id.x >= params.query_count) {
        return;
    }
    let base = id.x * RECORD_STRIDE;
    let s_ms = network(params.g, acos_accurate(dot(q.omega, params.light)), params.albedo);
    records[base + FEATURES] = s_ms.x;
    records[base + FEATURES + 1u] = s_ms.y;
    records[base + FEATURES + 2u] = s_ms.z;
}

@compute @workgroup_size(64, 1, 1)
fn descriptors(@builtin(global_invocation_id) id: vec3<u32>) {
    gather_query(id.x);
}
