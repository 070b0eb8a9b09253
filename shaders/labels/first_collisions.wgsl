#import shared/medium

// Where gen-data puts its points: one delta-tracking walk per given ray (camera rays from
// random viewpoints); the distance to its first real collision, or -1 if it leaves the medium.
// Host side: crates/render/src/labels/label_walks.rs (`FirstCollisionsBindings`,
// `LabelWalker::first_collisions`).

struct CollisionParams {
    // Rays in this dispatch.
    count: u32,
    seed: u32,
    _pad0: u32,
    _pad1: u32,
}

struct Ray {
    origin: vec3<f32>,
    // Stable index of the ray (the random stream it owns, whatever the batching).
    id: u32,
    direction: vec3<f32>,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: CollisionParams;
@group(0) @binding(1) var<storage, read> rays: array<Ray>;
@group(0) @binding(2) var<storage, read_write> hits: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.count) {
        return;
    }
    let r = rays[i];
    rng_seed(r.id, 0u, params.seed);
    let hit = track(r.origin, r.direction, 1e30f, 0u);
    hits[i] = hit.t;
}
