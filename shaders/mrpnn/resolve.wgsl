#import mrpnn/frame
#import shared/lights
#import generated/constants

// The last pass of an MRPNN frame: adds each queued collision's network term,
// S_ms * I * albedo (I of its light slot: the sun's, or a sky direction's), to its pixel's
// running mean (track.wgsl added the rest of the sample). Host side:
// crates/render/src/mrpnn/frame.rs (`ResolveBindings`).

@group(0) @binding(0) var<uniform> params: FrameParams;
@group(0) @binding(1) var<uniform> chunk: ChunkParams;
// [QUEUE_LENGTH]: how many queries there are.
@group(0) @binding(2) var<storage, read> query_count: array<u32>;
@group(0) @binding(3) var<storage, read> queries: array<Query>;
@group(0) @binding(4) var<storage, read> s_ms: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> accum: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = chunk.base + id.x;
    if (i >= query_count[QUEUE_LENGTH]) {
        return;
    }
    // Sun and sky together: the queue holds (sun, sky) pairs from even slots (track.wgsl)
    // and the even lane resolves both.
    let paired = sun_lights(params.lighting) && sky_lights(params.lighting, light_slots.sky_count);
    if (paired && (i % 2u) == 1u) {
        return;
    }
    let q = queries[i];
    let pixel = q.pixel;
    var term = s_ms[id.x].xyz * select(light_slots.slots[q.light_slot].intensity, params.lighting.sun_intensity, q.light_slot == 0u);
    if (paired) {
        term = term + s_ms[id.x + 1u].xyz * light_slots.slots[queries[i + 1u].light_slot].intensity;
    }
    term = term * params.lighting.albedo;
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + term / f32(params.frame + 1u), 0.0f);
}
