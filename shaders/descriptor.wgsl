#import common
#import network_layout

// What the descriptor of algorithm.md section 4 reads (group 1): the feature textures and the
// stencil (algorithm.md section 3), and the two lookups it is made of besides the density
// (transmittance toward the light, the phase LUT). descriptor_gather.wgsl gathers it. Host
// side: crates/render/src/passes/descriptor.rs (`DESCRIPTOR_GROUP`); CPU twin: the same file's
// `descriptor`.

struct StencilPoint {
    // Unit-frame point (low-frequency layers) or (1, 0, 0) (layers along the light).
    point: vec3<f32>,
    // Layer radius (low-frequency layers) or distance along the light, unit-cube lengths.
    radius: f32,
    mip: u32,
    // 1 for the layers along the light.
    along_light: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(1) @binding(0) var mips: texture_3d<f32>;
@group(1) @binding(1) var transmittance: texture_3d<f32>;
@group(1) @binding(2) var phase_lut: texture_2d<f32>;
@group(1) @binding(3) var<uniform> stencil: array<StencilPoint, POINTS>;

// T_t at unit-cube point v for unit light direction l; outside the cube, at the point where the
// ray toward the light enters it, or 1 if it never does.
fn transmittance_at(v: vec3<f32>, t: i32, l: vec3<f32>) -> f32 {
    let inv = vec3<f32>(1.0f) / l;
    let a = (vec3<f32>(-0.5f) - v) * inv;
    let b = (vec3<f32>(0.5f) - v) * inv;
    let lo = min(a, b);
    let hi = max(a, b);
    let t_in = max(max(lo.x, lo.y), lo.z);
    let t_out = min(min(hi.x, hi.y), hi.z);
    let outside = any(abs(v) > vec3<f32>(0.5f));
    // Branch-free (see mrpnn_render.wgsl on uniform control flow): always one texture read.
    let p = select(v, v + max(t_in, 0.0f) * l, outside);
    let res = f32(textureDimensions(transmittance, t).x);
    let tr = trilinear_clamp(transmittance, t, (p + vec3<f32>(0.5f)) * res);
    return select(tr, 1.0f, outside && t_out < max(t_in, 0.0f));
}

// Bilinear phase LUT lookup, clamped: x = cosine, y = half-angle / 60 degrees.
fn lut(c: f32, a: f32) -> f32 {
    let res = vec2<f32>(textureDimensions(phase_lut));
    let q = vec2<f32>(c * 0.5f + 0.5f, a / (PI / 3.0f)) * res - vec2<f32>(0.5f);
    let fl = floor(q);
    let w = q - fl;
    let hi = vec2<i32>(res) - vec2<i32>(1i);
    let i0 = clamp(vec2<i32>(fl), vec2<i32>(0i), hi);
    let i1 = clamp(vec2<i32>(fl) + vec2<i32>(1i), vec2<i32>(0i), hi);
    let c00 = textureLoad(phase_lut, vec2<i32>(i0.x, i0.y), 0i).x;
    let c10 = textureLoad(phase_lut, vec2<i32>(i1.x, i0.y), 0i).x;
    let c01 = textureLoad(phase_lut, vec2<i32>(i0.x, i1.y), 0i).x;
    let c11 = textureLoad(phase_lut, vec2<i32>(i1.x, i1.y), 0i).x;
    let x0 = c00 + w.x * (c10 - c00);
    let x1 = c01 + w.x * (c11 - c01);
    return x0 + w.y * (x1 - x0);
}
