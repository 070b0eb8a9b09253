#import shared/medium
#import shared/directions
#import shared/camera
#import shared/lights
#import generated/constants

// The reference volumetric path tracer (ground truth). Per pixel and sample: a camera ray, delta
// tracking through the majorant grid, at every scattering vertex next-event estimation toward
// the sun with ratio tracking and toward the environment (a direction drawn from its map's
// distribution), then a new direction from the normalized HG phase; escaped rays see the
// environment. The environment's two estimates are combined by multiple importance sampling
// (power heuristic) with the phase sampling that lets a path escape toward the same direction.
// Radiance in the pi-scaled phase convention of algorithm.md section 1 (NEE uses hg_pi * I). Russian roulette only on throughput below 1 (never with albedo 1), so the estimate
// is unbiased up to the bounce cap. Each pixel keeps a running mean and M2 (Welford) of its
// samples, for the image and its standard error. Host side:
// crates/render/src/reference/path_trace.rs (`PathTraceBindings`, `PathTraceParams`).

struct Params {
    view: View,
    lighting: Lighting,
    // Index of this batch's first sample (samples already accumulated).
    sample_index: u32,
    // 1: next-event estimation toward the environment, combined with escapes by MIS; 0: only
    // escaped paths see it (the plain estimator, for tests).
    environment_nee: u32,
    // Largest number of scattering vertices per path.
    max_bounces: u32,
    // Samples in this batch (the dispatch's z extent).
    batch_size: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> accum_mean: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> accum_m2: array<vec4<f32>>;
// The work counters (crates/render/src/shared/counters.rs).
@group(0) @binding(3) var<storage, read_write> stats: array<atomic<u32>, WORK_COUNTERS>;
// One batch's paths: pixel + pixels * (sample - sample_index).
@group(0) @binding(4) var<storage, read_write> batch: array<vec4<f32>>;

fn trace_path(px: u32, py: u32) -> vec3<f32> {
    var o = params.view.origin;
    var d = camera_ray(params.view, px, py);
    var radiance = vec3<f32>(0.0f);
    var throughput = vec3<f32>(1.0f);
    let sun_on = any(params.lighting.sun_intensity > vec3<f32>(0.0f));
    let env_on = env.integral > 0.0f && params.environment_nee == 1u;
    // pdf (per steradian) with which phase sampling chose d; 0 for the camera ray.
    var phase_pdf = 0.0f;
    var vertices = 0u;
    var lookups = 0u;
    var capped = 0u;
    var step_capped = 0u;
    loop {
        let hit = track(o, d, 1e30f, 0u);
        lookups = lookups + hit.lookups;
        step_capped = step_capped + select(0u, 1u, hit.capped);
        if (hit.t < 0.0f) {
            var w = 1.0f;
            if (phase_pdf > 0.0f && env_on) {
                let e = env_pdf(d);
                w = phase_pdf * phase_pdf / (phase_pdf * phase_pdf + e * e);
            }
            radiance = radiance + w * throughput * env_radiance(d);
            break;
        }
        if (vertices >= params.max_bounces) {
            capped = 1u;
            break;
        }
        vertices = vertices + 1u;
        let x = o + hit.t * d;
        throughput = throughput * params.lighting.albedo;
        if (sun_on) {
            let tr = track(x, params.lighting.sun_dir, 1e30f, 1u);
            lookups = lookups + tr.lookups;
            step_capped = step_capped + select(0u, 1u, tr.capped);
            radiance = radiance + throughput * hg_pi(dot(d, params.lighting.sun_dir), params.lighting.g) * params.lighting.sun_intensity * tr.transmittance;
        }
        if (env_on) {
            let s = env_sample(vec2<f32>(rand(), rand()));
            if (s.pdf > 0.0f) {
                let tr = track(x, s.direction, 1e30f, 1u);
                lookups = lookups + tr.lookups;
                step_capped = step_capped + select(0u, 1u, tr.capped);
                let phase = hg_pi(dot(d, s.direction), params.lighting.g) / PI;
                let w = s.pdf * s.pdf / (s.pdf * s.pdf + phase * phase);
                radiance = radiance + (w * phase * tr.transmittance / s.pdf) * throughput * s.radiance;
            }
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
        let next = sample_hg(d, params.lighting.g);
        phase_pdf = hg_pi(dot(d, next), params.lighting.g) / PI;
        d = next;
    }
    atomicAdd(&stats[COUNT_VERTICES], vertices);
    atomicAdd(&stats[COUNT_LOOKUPS], lookups);
    atomicAdd(&stats[COUNT_BOUNCE_CAPPED], capped);
    atomicAdd(&stats[COUNT_STEP_CAPPED], step_capped);
    return radiance;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.view.width || id.y >= params.view.height) {
        return;
    }
    let pixel = id.x + params.view.width * id.y;
    // One path per invocation (z: the sample within the batch), not a loop over samples: on
    // lavapipe (Mesa 22.3) the paths after the first in such a loop came out wrong once the
    // path loop also sampled the environment (the 64th path of each invocation averaged 0.18
    // scattering vertices against 2.9 for the first, on a furnace scene at a bounce cap of 64).
    rng_seed(pixel, params.sample_index + id.z, params.view.seed);
    let x = trace_path(id.x, id.y);
    batch[pixel + params.view.width * params.view.height * id.z] = vec4<f32>(x, 0.0f);
    atomicAdd(&stats[COUNT_PATHS], 1u);
}

// Adds a batch's paths to each pixel's running mean and M2, in sample order.
@compute @workgroup_size(64, 1, 1)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    let pixels = params.view.width * params.view.height;
    let pixel = id.x;
    if (pixel >= pixels) {
        return;
    }
    var mean = accum_mean[pixel].xyz;
    var m2 = accum_m2[pixel].xyz;
    for (var b = 0u; b < params.batch_size; b = b + 1u) {
        let n = params.sample_index + b;
        let x = batch[pixel + pixels * b].xyz;
        let delta = x - mean;
        mean = mean + delta / f32(n + 1u);
        m2 = m2 + delta * (x - mean);
    }
    accum_mean[pixel] = vec4<f32>(mean, 0.0f);
    accum_m2[pixel] = vec4<f32>(m2, 0.0f);
}
