#import network
#import mrpnn_frame
#import network_layout

// The network (algorithm.md section 5) on each descriptor record of a chunk: S_ms per channel,
// for the render's resolve pass, point mode and the trainer's parity check alike. Host side:
// crates/render/src/passes/network.rs.

struct NetworkParams {
    albedo: vec3<f32>,
    // 1: each record's own (grey) albedo instead of `albedo`.
    record_albedo: u32,
}

@group(3) @binding(1) var<uniform> params: NetworkParams;
@group(3) @binding(2) var<uniform> chunk: ChunkParams;
// [0]: how many records there are (in all chunks).
@group(3) @binding(3) var<storage, read> query_count: array<u32>;
@group(3) @binding(4) var<storage, read_write> s_ms: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let count = query_count[0u] - chunk.base;
    // Past the last record, the last one again rather than a return: the network's `lanes`
    // shape needs every lane of a subgroup.
    let i = min(id.x, count - 1u);
    let scalars = textureLoad(descriptors, record_texel(i, FEATURES / 4u), 0i);
    var albedo = params.albedo;
    if (params.record_albedo == 1u) {
        albedo = vec3<f32>(scalars.z);
    }
    let out = network(i, scalars.x, scalars.y, albedo, local % LANES);
    if (id.x < count) {
        s_ms[id.x] = vec4<f32>(out, 0.0f);
    }
}
