#import medium
#import directions
#import mrpnn_frame
#import environment

// The first pass of an MRPNN frame (algorithm.md section 6, steps 1, 3 and 4 without the
// network's term): per pixel, a camera ray, delta tracking to one collision u, the direct light
// with one stochastic transmittance estimate, and the running mean; each collision the network
// must see is queued (u, omega, a random stencil roll, the pixel), so that the gather and
// network passes run over whole workgroups of collisions and no lane idles beside a sky pixel.
// mrpnn_resolve.wgsl adds the network's term. Host side: crates/render/src/passes/mrpnn.rs.

@group(1) @binding(0) var<uniform> params: FrameParams;
@group(1) @binding(1) var<storage, read_write> accum: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read_write> queries: array<Query>;
// 0: collisions queued in this band; 1: network evaluations so far (read on demand).
@group(1) @binding(3) var<storage, read_write> counters: array<atomic<u32>, 2u>;

// A random orthonormal pair about omega (a random roll of the view frame).
fn random_frame(omega: vec3<f32>) -> mat2x3<f32> {
    let b = basis(omega);
    let phi = 2.0f * PI * rand();
    let c = cos(phi);
    let s = sin(phi);
    let y = c * b[0u] + s * b[1u];
    return mat2x3<f32>(y, cross(omega, y));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let view = params.view;
    let light = params.lighting;
    let py = id.y + params.row_offset;
    if (id.x >= view.width || id.y >= params.row_count || py >= view.height) {
        return;
    }
    let pixel = id.x + view.width * py;
    rng_seed(pixel, params.frame, view.seed);
    let omega = camera_ray(view, id.x, py);
    let hit = track(view.origin, omega, 1e30f, 0u);
    // Without sun light reaching the medium (no sun, or albedo 0) a collision contributes
    // nothing (sky in-scattering is not modelled yet: the sky is seen only by rays that miss
    // the medium): no network, no shadow ray.
    let lit = any(light.sun_intensity * light.albedo > vec3<f32>(0.0f));
    let collided = hit.t >= 0.0f;
    let u = view.origin + max(hit.t, 0.0f) * omega;
    let l = light.sun_dir;
    // Drawn whether or not it is used, so that renders with and without the network share
    // every later random number (their difference is exactly the network's term).
    let frame = random_frame(omega);
    if (collided && lit && params.network_enabled == 1u) {
        let slot = atomicAdd(&counters[0u], 1u);
        queries[slot] = Query(u, pixel, omega, 0u, frame[0u], 0u);
        atomicAdd(&counters[1u], 1u);
    }
    var sample = env_radiance(omega);
    if (collided && !lit) {
        sample = vec3<f32>(0.0f);
    } else if (collided) {
        let t_hat = track(u, l, 1e30f, 2u).transmittance;
        sample = t_hat * hg_pi(dot(omega, l), light.g) * light.sun_intensity * light.albedo;
    }
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + (sample - previous) / f32(params.frame + 1u), 0.0f);
}
