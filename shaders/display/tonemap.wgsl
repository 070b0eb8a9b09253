// Display pass: linear radiance (a running-mean buffer, vec4 per pixel) times 2^exposure,
// tone-mapped (0: ACES fitted, 1: clamp) and sRGB-encoded into an rgba8unorm texture. CPU twin:
// crates/imaging/src/lib.rs, `Image::to_srgb8`. Host side: crates/render/src/display/tonemap.rs
// (`TonemapBindings`).

#import shared/common

struct TonemapParams {
    width: u32,
    height: u32,
    // 2^exposure.
    scale: f32,
    mode: u32,
    // 0: the image; 1: split, left half the image, right half `other`; 2: |image - other|
    // relative to other's tone-mapped luminance, as a heat map.
    view: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<storage, read> radiance: array<vec4<f32>>;
@group(0) @binding(1) var<uniform> params: TonemapParams;
@group(0) @binding(2) var target_tex: texture_storage_2d<rgba8unorm, write>;
// A second image of the same size (the last reference), for the split and difference views.
@group(0) @binding(3) var<storage, read> other: array<vec4<f32>>;

fn srgb_encode(v: f32) -> f32 {
    let c = clamp(v, 0.0f, 1.0f);
    if (c <= 0.0031308f) {
        return 12.92f * c;
    }
    return 1.055f * pow(c, 1.0f / 2.4f) - 0.055f;
}

fn aces_fitted(c: vec3<f32>) -> vec3<f32> {
    // Row-major matrices of the CPU twin, applied as m * c.
    let i0 = vec3<f32>(0.59719f, 0.35458f, 0.04823f);
    let i1 = vec3<f32>(0.07600f, 0.90834f, 0.01566f);
    let i2 = vec3<f32>(0.02840f, 0.13383f, 0.83777f);
    let v = vec3<f32>(dot(i0, c), dot(i1, c), dot(i2, c));
    let f = (v * (v + vec3<f32>(0.0245786f)) - vec3<f32>(0.000090537f)) / (v * (0.983729f * v + vec3<f32>(0.432951f)) + vec3<f32>(0.238081f));
    let o0 = vec3<f32>(1.60475f, -0.53108f, -0.07367f);
    let o1 = vec3<f32>(-0.10208f, 1.10813f, -0.00605f);
    let o2 = vec3<f32>(-0.00327f, -0.07276f, 1.07602f);
    return clamp(vec3<f32>(dot(o0, f), dot(o1, f), dot(o2, f)), vec3<f32>(0.0f), vec3<f32>(1.0f));
}

// Exposure, tone map and sRGB encoding of linear radiance.
fn display(radiance_in: vec3<f32>) -> vec3<f32> {
    var c = radiance_in * params.scale;
    // A non-finite channel shows as 0 (the CPU twin does the same). Tested on the exponent
    // (2139095040 = 0x7f800000, all exponent bits set = inf or NaN)
    // bits: shader compilers may assume floats are never NaN and drop `c != c`.
    let exponent = bitcast<vec3<u32>>(c) & vec3<u32>(2139095040u);
    c = select(c, vec3<f32>(0.0f), exponent == vec3<u32>(2139095040u));
    if (params.mode == 0u) {
        c = aces_fitted(c);
    }
    return vec3<f32>(srgb_encode(c.x), srgb_encode(c.y), srgb_encode(c.z));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.width || id.y >= params.height) {
        return;
    }
    let pixel = id.x + params.width * id.y;
    var c = radiance[pixel].xyz;
    if (params.view == 1u && id.x >= params.width / 2u) {
        c = other[pixel].xyz;
    }
    c = display(c);
    if (params.view == 2u) {
        // Difference of the displayed values, amplified 4x: black = equal, red = brighter
        // than the reference, blue = darker.
        let d = (display(radiance[pixel].xyz) - display(other[pixel].xyz)) * 4.0f;
        let l = luminance(d);
        c = clamp(vec3<f32>(max(l, 0.0f), 0.0f, max(-l, 0.0f)), vec3<f32>(0.0f), vec3<f32>(1.0f));
    }
    if (params.view == 1u && id.x == params.width / 2u) {
        c = vec3<f32>(1.0f, 1.0f, 0.0f);
    }
    textureStore(target_tex, id.xy, vec4<f32>(c, 1.0f));
}
