#import mrpnn_frame

// The last pass of an MRPNN frame: adds each queued collision's network term,
// S_ms * I * albedo, to its pixel's running mean (mrpnn_track.wgsl added the rest of the
// sample). Host side: crates/render/src/passes/mrpnn.rs.

@group(0) @binding(0) var<uniform> params: FrameParams;
@group(0) @binding(1) var<uniform> chunk: ChunkParams;
@group(0) @binding(2) var<storage, read> query_count: array<u32>;
@group(0) @binding(3) var<storage, read> queries: array<Query>;
@group(0) @binding(4) var<storage, read> s_ms: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> accum: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = chunk.base + id.x;
    if (i >= query_count[0u]) {
        return;
    }
    let pixel = queries[i].pixel;
    let term = s_ms[id.x].xyz * params.lighting.sun_intensity * params.lighting.albedo;
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + term / f32(params.frame + 1u), 0.0f);
}
