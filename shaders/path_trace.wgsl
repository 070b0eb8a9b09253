// The reference volumetric path tracer (ground truth). Per pixel and sample: a camera ray, delta
// tracking through the majorant grid, at every scattering vertex next-event estimation toward
// the sun with ratio tracking, then a new direction from the normalized HG phase; escaped rays
// see the constant sky. Radiance in the pi-scaled phase convention of spec section 1 (NEE uses
// hg_pi * I). Russian roulette only on throughput below 1 (never with albedo 1), so the estimate
// is unbiased up to the bounce cap. Each pixel keeps a running mean and M2 (Welford) of its
// samples, for the image and its standard error.
// Prepended: common.wgsl, medium.wgsl (group 0, bindings 0-3).

struct Params {
    cam_origin: vec3<f32>,
    width: u32,
    // Camera basis: forward, and right/up scaled by the image-plane half extents.
    cam_forward: vec3<f32>,
    height: u32,
    cam_right: vec3<f32>,
    // Index of the first sample of this dispatch (samples already accumulated).
    sample_index: u32,
    cam_up: vec3<f32>,
    samples_per_dispatch: u32,
    sun_dir: vec3<f32>,
    g: f32,
    sun_intensity: vec3<f32>,
    // Largest number of scattering vertices per path.
    max_bounces: u32,
    sky: vec3<f32>,
    seed: u32,
    albedo: vec3<f32>,
    // 1: jitter the sample position inside the pixel.
    jitter: u32,
}

@group(0) @binding(4) var<uniform> params: Params;
@group(0) @binding(5) var<storage, read_write> accum_mean: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> accum_m2: array<vec4<f32>>;
// 0: paths, 1: scattering vertices, 2: density lookups, 3: paths stopped by the bounce cap,
// 4: walks stopped by the step cap.
@group(0) @binding(7) var<storage, read_write> stats: array<atomic<u32>, 8u>;

fn camera_ray(px: u32, py: u32) -> vec3<f32> {
    let size = vec2<u32>(params.width, params.height);
    return camera_direction(px, py, size, params.cam_forward, params.cam_right, params.cam_up, params.jitter == 1u);
}

fn trace_path(px: u32, py: u32) -> vec3<f32> {
    var o = params.cam_origin;
    var d = camera_ray(px, py);
    var radiance = vec3<f32>(0.0f);
    var throughput = vec3<f32>(1.0f);
    let sun_on = any(params.sun_intensity > vec3<f32>(0.0f));
    var vertices = 0u;
    var lookups = 0u;
    var capped = 0u;
    var step_capped = 0u;
    loop {
        let hit = track(o, d, 1e30f, 0u);
        lookups = lookups + hit.lookups;
        step_capped = step_capped + select(0u, 1u, hit.capped);
        if (hit.t < 0.0f) {
            radiance = radiance + throughput * params.sky;
            break;
        }
        if (vertices >= params.max_bounces) {
            capped = 1u;
            break;
        }
        vertices = vertices + 1u;
        let x = o + hit.t * d;
        throughput = throughput * params.albedo;
        if (sun_on) {
            let tr = track(x, params.sun_dir, 1e30f, 1u);
            lookups = lookups + tr.lookups;
            step_capped = step_capped + select(0u, 1u, tr.capped);
            radiance = radiance + throughput * hg_pi(dot(d, params.sun_dir), params.g) * params.sun_intensity * tr.transmittance;
        }
        let survive = min(max(max(throughput.x, throughput.y), throughput.z), 1.0f);
        if (survive <= 0.0f) {
            break;
        }
        if (survive < 1.0f) {
            if (rand() >= survive) {
                break;
            }
            throughput = throughput / survive;
        }
        o = x;
        d = sample_hg(d, params.g);
    }
    atomicAdd(&stats[1u], vertices);
    atomicAdd(&stats[2u], lookups);
    atomicAdd(&stats[3u], capped);
    atomicAdd(&stats[4u], step_capped);
    return radiance;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.width || id.y >= params.height) {
        return;
    }
    let pixel = id.x + params.width * id.y;
    var mean = accum_mean[pixel].xyz;
    var m2 = accum_m2[pixel].xyz;
    for (var s = 0u; s < params.samples_per_dispatch; s = s + 1u) {
        let n = params.sample_index + s;
        rng_seed(pixel, n, params.seed);
        let x = trace_path(id.x, id.y);
        let delta = x - mean;
        mean = mean + delta / f32(n + 1u);
        m2 = m2 + delta * (x - mean);
    }
    atomicAdd(&stats[0u], params.samples_per_dispatch);
    accum_mean[pixel] = vec4<f32>(mean, 0.0f);
    accum_m2[pixel] = vec4<f32>(m2, 0.0f);
}
