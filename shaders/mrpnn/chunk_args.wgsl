#import generated/constants

// Indirect dispatch arguments for the chunks of a queue whose length only the GPU knows: chunk c
// covers queries [c * chunk_size, (c + 1) * chunk_size) and gets enough workgroups for those that
// exist (none for an empty chunk). Host side: crates/render/src/mrpnn/queue.rs (`ChunkArgs`).

struct ArgsParams {
    chunks: u32,
    chunk_size: u32,
    // Invocations per workgroup of the passes dispatched.
    workgroup: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ArgsParams;
@group(0) @binding(1) var<storage, read> query_count: array<u32>;
@group(0) @binding(2) var<storage, read_write> args: array<u32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if (c >= params.chunks) {
        return;
    }
    let start = c * params.chunk_size;
    let count = query_count[QUEUE_LENGTH];
    var n = 0u;
    if (count > start) {
        n = min(count - start, params.chunk_size);
    }
    args[3u * c] = (n + params.workgroup - 1u) / params.workgroup;
    args[3u * c + 1u] = 1u;
    args[3u * c + 2u] = 1u;
}
