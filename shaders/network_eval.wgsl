#import network

// The network alone on given descriptors (tests, the trainer's parity check): per record, the
// FEATURES descriptor features, g, gamma and one grey albedo; out: S_ms.
// Host side: crates/render/src/passes/network.rs (`NetworkEval`).

struct NetworkParams {
    query_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(3) @binding(0) var<uniform> params: NetworkParams;
@group(3) @binding(1) var<storage, read> descriptors_in: array<f32>;
@group(3) @binding(2) var<storage, read_write> network_out: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.query_count) {
        return;
    }
    let base = id.x * RECORD_STRIDE;
    for (var i = 0u; i < FEATURES; i = i + 1u) {
        feat[i / 4u][i % 4u] = descriptors_in[base + i];
    }
    let a = descriptors_in[base + FEATURES + 2u];
    let s_ms = network(descriptors_in[base + FEATURES], descriptors_in[base + FEATURES + 1u], vec3<f32>(a));
    network_out[id.x] = s_ms.x;
}
