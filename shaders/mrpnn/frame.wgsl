#import shared/camera

// What one MRPNN frame (or band of rows) is: shared by its passes (track.wgsl, gather.wgsl,
// network_pass.wgsl, resolve.wgsl). Host side: crates/render/src/mrpnn/frame.rs (`FrameParams`)
// and crates/render/src/mrpnn/queue.rs (`PointQuery`, `ChunkParams`).

struct FrameParams {
    view: View,
    lighting: Lighting,
    // Frames accumulated before this one.
    frame: u32,
    // 0: no network (single scattering only), 1: queue the collisions for it.
    network_enabled: u32,
    // The band of rows this frame's passes render (a frame may take several bands).
    row_offset: u32,
    row_count: u32,
}

// A point the descriptor and the network are evaluated at: the collision u, the view direction
// omega, the stencil frame's Y axis (Z = cross(omega, Y)) and, for the render, the pixel.
struct Query {
    u: vec3<f32>,
    pixel: u32,
    omega: vec3<f32>,
    // The light it is lit by (lights.wgsl; 0 = the sun, or the single light of point mode
    // and gen-data).
    light_slot: u32,
    y_axis: vec3<f32>,
    _pad1: u32,
}

// Which queries one chunk of the gather, network and resolve passes covers.
struct ChunkParams {
    // The first query of the chunk.
    base: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}
