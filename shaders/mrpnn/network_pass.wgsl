#import generated/network
#import mrpnn/frame
#import generated/constants

// The network (algorithm.md section 5) on each descriptor record of a chunk: S_ms per channel,
// for the render's resolve pass, point mode and the trainer's parity check alike. Host side:
// crates/render/src/mrpnn/network/mod.rs (`NetworkPassBindings`; the records texture
// `descriptors` is declared by the generated network module).

struct NetworkParams {
    albedo: vec3<f32>,
    // 1: each record's own (grey) albedo instead of `albedo`.
    record_albedo: u32,
}

@group(0) @binding(1) var<uniform> params: NetworkParams;
@group(0) @binding(2) var<uniform> chunk: ChunkParams;
// [QUEUE_LENGTH]: how many records there are (in all chunks).
@group(0) @binding(3) var<storage, read> query_count: array<u32>;
@group(0) @binding(4) var<storage, read_write> s_ms: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let count = query_count[QUEUE_LENGTH] - chunk.base;
    // Past the last record, the last one again rather than a return: the network's `lanes`
    // shape needs every lane of a subgroup.
    let i = min(id.x, count - 1u);
    let scalars = texel_scalars(textureLoad(descriptors, record_texel(i, RECORD_SCALARS), 0i));
    var albedo = params.albedo;
    if (params.record_albedo == 1u) {
        albedo = vec3<f32>(scalars.albedo);
    }
    let out = network(i, scalars.g, scalars.gamma, albedo, local % LANES);
    if (id.x < count) {
        s_ms[id.x] = vec4<f32>(out, 0.0f);
    }
}
