#import shared/common
#import shared/camera
#import generated/constants

// The lights of the image-making kernels (Role::Lights, group 3).
//
// The environment (crates/sky: `Environment`): an equirectangular radiance map turned about
// +y, looked up bilinearly as Mitsuba's envmap (`env_lookup`), with the piecewise-constant
// distribution (luminance x sin theta) of pbrt's image infinite light for importance sampling.
// Direction d is at u = atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi in map space, row 0 at the
// top.
//
// The light slots: the directional lights an MRPNN frame predicts for (algorithm.md section 6):
// slot 0 is the sun, slots 1..=sky_count are directions drawn from the sky, each with the
// transmittance fields of its own z range of the fields texture. A collision's sky term is the
// slot's `intensity` (radiance / (pi * pdf), the sun-equivalent I of that direction) times what
// the sun term would be for that direction.
//
// Host side: crates/render/src/shared/lights.rs (`LightsBindings`, `EnvParams`, `LightSlots`).

struct EnvParams {
    width: u32,
    height: u32,
    // Integral of the sampled function over [0, 1]^2; 0: nothing to sample (a black map).
    integral: f32,
    // The map-to-world turn about +y.
    rotation_cos: f32,
    rotation_sin: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct LightSlot {
    // Unit vector toward the light.
    direction: vec3<f32>,
    _pad0: u32,
    // Intensity I per channel (irradiance pi * I).
    intensity: vec3<f32>,
    _pad1: u32,
}

struct LightSlots {
    // Sky directions (0: no sky light through the network).
    sky_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    slots: array<LightSlot, MAX_LIGHT_SLOTS>,
}

@group(3) @binding(0) var<uniform> env: EnvParams;
// Radiance per texel (rgb; w = its luminance x sin theta of its row).
@group(3) @binding(1) var<storage, read> env_texels: array<vec4<f32>>;
// The CDFs: over rows (height + 1 values), then per row over its columns (width + 1 values
// each).
@group(3) @binding(2) var<storage, read> env_cdf: array<f32>;

// The directional lights MRPNN predicts for: slot 0 the sun, slots 1..=sky_count the sky's
// directions (see above).
@group(3) @binding(3) var<storage, read> light_slots: LightSlots;

fn env_to_map(d: vec3<f32>) -> vec3<f32> {
    let c = env.rotation_cos;
    let s = -env.rotation_sin;
    return vec3<f32>(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
}

fn env_to_world(m: vec3<f32>) -> vec3<f32> {
    let c = env.rotation_cos;
    let s = env.rotation_sin;
    return vec3<f32>(c * m.x + s * m.z, m.y, -s * m.x + c * m.z);
}

// (u, v) of map-space direction m (accurate inverse trigonometry: lavapipe's acos and atan2
// are good to only 4e-4, enough to put a sample in the neighbouring row).
fn env_uv(m: vec3<f32>) -> vec2<f32> {
    let a = atan2_accurate(abs(m.x), -m.z);
    let u = select(a, 2.0f * PI - a, m.x < 0.0f) / (2.0f * PI);
    return vec2<f32>(u, acos_accurate(clamp(m.y, -1.0f, 1.0f)) / PI);
}

// Index of the texel map-space direction m falls in (the sampling distribution's cell).
fn env_texel(m: vec3<f32>) -> u32 {
    let uv = env_uv(m);
    let x = min(u32(uv.x * f32(env.width)), env.width - 1u);
    let y = min(u32(uv.y * f32(env.height)), env.height - 1u);
    return x + env.width * y;
}

// Radiance toward map-space direction m, bilinear as Mitsuba's envmap: column x at
// u = (x + 0.5) / width, wrapping around; row y at v = y / (height - 1). CPU twin:
// crates/sky/src/lib.rs, `EnvMap::lookup`.
fn env_lookup(m: vec3<f32>) -> vec3<f32> {
    let uv = env_uv(m);
    let w = f32(env.width);
    var x = uv.x * w - 0.5f;
    x = x - w * floor(x / w);
    let x0 = min(u32(x), env.width - 1u);
    let x1 = (x0 + 1u) % env.width;
    let fx = x - f32(x0);
    let last_row = env.height - 1u;
    let y = uv.y * f32(last_row);
    let y0 = min(u32(y), max(last_row, 1u) - 1u);
    let y1 = min(y0 + 1u, last_row);
    let fy = clamp(y - f32(y0), 0.0f, 1.0f);
    let c00 = env_texels[x0 + env.width * y0].xyz;
    let c10 = env_texels[x1 + env.width * y0].xyz;
    let c01 = env_texels[x0 + env.width * y1].xyz;
    let c11 = env_texels[x1 + env.width * y1].xyz;
    let top = c00 + fx * (c10 - c00);
    let bottom = c01 + fx * (c11 - c01);
    return top + fy * (bottom - top);
}

// Radiance arriving from world direction d (unit).
fn env_radiance(d: vec3<f32>) -> vec3<f32> {
    return env_lookup(env_to_map(d));
}

// The sampling pdf of world direction d per steradian (0 for a black map).
fn env_pdf(d: vec3<f32>) -> f32 {
    if (env.integral <= 0.0f) {
        return 0.0f;
    }
    let m = env_to_map(d);
    let sin_theta = sqrt(max(1.0f - m.y * m.y, 0.0f));
    let f = env_texels[env_texel(m)].w;
    return select(f / env.integral / (2.0f * PI * PI * sin_theta), 0.0f, sin_theta <= 0.0f);
}

// Inverts the piecewise-constant CDF env_cdf[base .. base + n] (n intervals): the last
// interval i with cdf[i] <= u, and the fraction of u within it (intervals of zero width are
// never chosen for u in [0, 1)).
fn env_invert(base: u32, n: u32, u: f32) -> vec2<f32> {
    var lo = 0u;
    var hi = n;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (env_cdf[base + mid] <= u) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let c = env_cdf[base + lo];
    let width = env_cdf[base + lo + 1u] - c;
    let f = select(0.5f, clamp((u - c) / width, 0.0f, 0.99999994f), width > 0.0f);
    return vec2<f32>(f32(lo), f);
}

// A direction drawn from the environment: world direction, its pdf per steradian (0: none, for
// a black map; that of the texel it was drawn in) and the radiance from it.
struct EnvSample {
    direction: vec3<f32>,
    pdf: f32,
    radiance: vec3<f32>,
}

// Draws from the distribution with two uniform numbers in [0, 1).
fn env_sample(r: vec2<f32>) -> EnvSample {
    if (env.integral <= 0.0f) {
        return EnvSample(vec3<f32>(0.0f, 1.0f, 0.0f), 0.0f, vec3<f32>(0.0f));
    }
    let row = env_invert(0u, env.height, r.y);
    let col = env_invert(env.height + 1u + u32(row.x) * (env.width + 1u), env.width, r.x);
    let u = (col.x + col.y) / f32(env.width);
    let v = (row.x + row.y) / f32(env.height);
    let phi = 2.0f * PI * u;
    let theta = PI * v;
    // sin(theta) to full precision near the poles, where the pdf divides by it.
    let s = sin_accurate(min(theta, PI - theta));
    let d = env_to_world(vec3<f32>(s * sin(phi), cos(theta), -s * cos(phi)));
    let texel = env_texels[u32(col.x) + env.width * u32(row.x)];
    let pdf = select(texel.w / env.integral / (2.0f * PI * PI * s), 0.0f, s <= 0.0f);
    return EnvSample(d, pdf, env_radiance(d));
}

// Whether the sun's light can reach the eye through the medium (a sun and a non-zero albedo):
// without it a collision queues no sun query and traces no shadow ray toward the sun.
fn sun_lights(l: Lighting) -> bool {
    return any(l.sun_intensity * l.albedo > vec3<f32>(0.0f));
}

// The same for the sky's slots (`sky_count` of the frame's LightSlots).
fn sky_lights(l: Lighting, sky_count: u32) -> bool {
    return sky_count > 0u && any(l.albedo > vec3<f32>(0.0f));
}
