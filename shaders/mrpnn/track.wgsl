#import shared/medium
#import shared/directions
#import shared/lights
#import mrpnn/frame
#import generated/constants

// The first pass of an MRPNN frame (algorithm.md section 6, steps 1, 3 and 4 without the
// network's term): per pixel, a camera ray, delta tracking to one collision u, the direct light
// with one stochastic transmittance estimate per light, and the running mean; each collision the
// network must see is queued (u, omega, a random stencil roll, the pixel, the light slot), so
// that the gather and network passes run over whole workgroups of collisions and no lane idles
// beside a sky pixel. The lights are the sun (slot 0) and, with sky light, one of the sky's
// slots drawn uniformly per pixel and frame (lights.wgsl): every frame carries the noise of
// that choice, never a frame-wide bias. Rays that miss the medium see the environment.
// resolve.wgsl adds the network's terms. Host side: crates/render/src/mrpnn/frame.rs
// (`TrackBindings`).

@group(0) @binding(0) var<uniform> params: FrameParams;
@group(0) @binding(1) var<storage, read_write> accum: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> queries: array<Query>;
// QUEUE_LENGTH: collisions queued in this band; QUEUE_EVALUATIONS: network evaluations so far
// (read on demand).
@group(0) @binding(3) var<storage, read_write> counters: array<atomic<u32>, QUEUE_COUNTERS>;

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
    let sun_lit = sun_lights(light);
    let sky_lit = sky_lights(light, light_slots.sky_count);
    let collided = hit.t >= 0.0f;
    let u = view.origin + max(hit.t, 0.0f) * omega;
    // Drawn whether or not it is used, so that renders with and without the network share
    // every later random number (their difference is exactly the network's term).
    let frame = random_frame(omega);
    var sky_slot = 0u;
    if (sky_lit) {
        sky_slot = 1u + min(u32(rand() * f32(light_slots.sky_count)), light_slots.sky_count - 1u);
    }
    // With both lights each collision queues a pair (sun, sky) at an even slot, so that one
    // resolve lane adds both terms to the pixel (two lanes updating one pixel would race).
    let network = collided && params.network_enabled == 1u;
    let lights = select(0u, 1u, sun_lit) + select(0u, 1u, sky_lit);
    if (network && lights > 0u) {
        let first = atomicAdd(&counters[QUEUE_LENGTH], lights);
        if (sun_lit) {
            queries[first] = Query(u, pixel, omega, 0u, frame[0u], 0u);
        }
        if (sky_lit) {
            queries[first + lights - 1u] = Query(u, pixel, omega, sky_slot, frame[0u], 0u);
        }
        atomicAdd(&counters[QUEUE_EVALUATIONS], lights);
    }
    var sample = env_radiance(omega);
    if (collided) {
        sample = vec3<f32>(0.0f);
        if (sun_lit) {
            let l = light.sun_dir;
            let t_hat = track(u, l, 1e30f, 2u).transmittance;
            sample = t_hat * hg_pi(dot(omega, l), light.g) * light.sun_intensity * light.albedo;
        }
        if (sky_lit) {
            let s = light_slots.slots[sky_slot];
            let t_hat = track(u, s.direction, 1e30f, 2u).transmittance;
            sample = sample + t_hat * hg_pi(dot(omega, s.direction), light.g) * s.intensity * light.albedo;
        }
    }
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + (sample - previous) / f32(params.frame + 1u), 0.0f);
}
