#import shared/medium
#import shared/directions
#import generated/constants

// Training labels (algorithm.md section 7).
//
// `walks`: for each query (point u, view direction omega, g), random walks that start at u with
// a direction drawn from the normalized HG about omega, delta-track to the next collision x_k,
// add next-event estimation toward the sun there, hg_pi(omega_k . l, g) * T(x_k, l) (ratio
// tracking, I = 1), and scatter again, up to max_orders collisions. The sum of each
// collision order k over the walks is kept separately: with walk albedo 1 the label for any
// albedo a is sum a^k c_k. The single scatter at u is not included (the renderer adds it).
// Escaped walks add nothing (sun-only labels, as the authors').
//
// Each invocation runs `walks_per_thread` walks of one query and owns one slice of `orders`
// (max_orders floats) and one entry of `moments`, so no atomics on floats are needed; the host
// sums the slices of a query. The host runs one walk per invocation: on lavapipe, later walks of
// a loop in one invocation came out wrong in dense media (`WALKS_PER_THREAD` in
// crates/render/src/labels/label_walks.rs, which binds `LabelWalksBindings`).

struct LabelParams {
    sun_dir: vec3<f32>,
    // Queries in this dispatch.
    count: u32,
    // Invocations per query.
    threads_per_query: u32,
    walks_per_thread: u32,
    // Collision orders kept per walk (the bounce cap).
    max_orders: u32,
    seed: u32,
    // Throughput factor per collision: 1 for per-order labels.
    walk_albedo: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct WalkQuery {
    u: vec3<f32>,
    g: f32,
    omega: vec3<f32>,
    // Stable index of the query (the random stream it owns, whatever the batching).
    id: u32,
}

@group(0) @binding(0) var<uniform> params: LabelParams;
@group(0) @binding(1) var<storage, read> queries: array<WalkQuery>;
@group(0) @binding(2) var<storage, read_write> orders: array<f32>;
// Per invocation: sum and sum of squares of its walks' totals (at walk_albedo).
@group(0) @binding(3) var<storage, read_write> moments: array<vec2<f32>>;
// The work counters (COUNT_PATHS: walks, COUNT_VERTICES: collisions, ...).
@group(0) @binding(4) var<storage, read_write> stats: array<atomic<u32>, WORK_COUNTERS>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let slot = gid.x;
    if (slot >= params.count * params.threads_per_query) {
        return;
    }
    let q = queries[slot / params.threads_per_query];
    let thread = slot % params.threads_per_query;
    let base = slot * params.max_orders;
    var sum = 0.0f;
    var sum_sq = 0.0f;
    var collisions = 0u;
    var lookups = 0u;
    var bounce_capped = 0u;
    var step_capped = 0u;
    for (var w = 0u; w < params.walks_per_thread; w = w + 1u) {
        rng_seed(q.id, thread * params.walks_per_thread + w, params.seed);
        var x = q.u;
        var d = sample_hg(q.omega, q.g);
        var weight = 1.0f;
        var total = 0.0f;
        var k = 0u;
        loop {
            let hit = track(x, d, 1e30f, 0u);
            lookups = lookups + hit.lookups;
            step_capped = step_capped + select(0u, 1u, hit.capped);
            if (hit.t < 0.0f) {
                break;
            }
            if (k >= params.max_orders) {
                bounce_capped = bounce_capped + 1u;
                break;
            }
            x = x + hit.t * d;
            weight = weight * params.walk_albedo;
            let tr = track(x, params.sun_dir, 1e30f, 1u);
            lookups = lookups + tr.lookups;
            step_capped = step_capped + select(0u, 1u, tr.capped);
            let c = weight * hg_pi(dot(d, params.sun_dir), q.g) * tr.transmittance;
            orders[base + k] = orders[base + k] + c;
            total = total + c;
            k = k + 1u;
            d = sample_hg(d, q.g);
        }
        collisions = collisions + k;
        sum = sum + total;
        sum_sq = sum_sq + total * total;
    }
    moments[slot] = vec2<f32>(sum, sum_sq);
    atomicAdd(&stats[COUNT_PATHS], params.walks_per_thread);
    atomicAdd(&stats[COUNT_VERTICES], collisions);
    atomicAdd(&stats[COUNT_LOOKUPS], lookups);
    atomicAdd(&stats[COUNT_BOUNCE_CAPPED], bounce_capped);
    atomicAdd(&stats[COUNT_STEP_CAPPED], step_capped);
}
