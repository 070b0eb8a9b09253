// The MRPNN render kernel (spec sections 3-6), with the whole network fused in: per pixel and
// frame, a camera ray, delta tracking to one collision u, the 192-point stencil gathered into
// private memory (descriptor, spec section 4), the SE-MLP evaluated from the weights buffer
// (spec section 5; the albedo stage once per distinct albedo channel), the direct light with one
// stochastic transmittance estimate, and a running mean. Escaped rays return the sky and skip
// the network. Two more entry points evaluate the same code at given points (descriptor and
// output) and on given descriptors, for tests and training data.
// Prepended: common.wgsl, medium.wgsl (group 0, bindings 0-3).

struct Params {
    cam_origin: vec3<f32>,
    width: u32,
    cam_forward: vec3<f32>,
    height: u32,
    cam_right: vec3<f32>,
    // Frames accumulated before this one.
    frame: u32,
    cam_up: vec3<f32>,
    seed: u32,
    sun_dir: vec3<f32>,
    g: f32,
    sun_intensity: vec3<f32>,
    // 0: force the network output to 0 (single scattering only), 1: evaluate it.
    network_enabled: u32,
    sky: vec3<f32>,
    // 1: jitter the sample position inside the pixel.
    jitter: u32,
    albedo: vec3<f32>,
    // Queries in point mode.
    query_count: u32,
    // The band of rows this dispatch renders (a frame may take several dispatches).
    row_offset: u32,
    row_count: u32,
    _pad0: u32,
    _pad1: u32,
}

struct StencilPoint {
    // Unit-frame point (layers 0-7) or (1, 0, 0) (layers 8-11: along the light).
    point: vec3<f32>,
    // Layer radius (0-7) or distance along the light (8-11), unit-cube lengths.
    radius: f32,
    mip: u32,
    // 1 for layers 8-11.
    along_light: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(4) var mips: texture_3d<f32>;
@group(0) @binding(5) var transmittance: texture_3d<f32>;
@group(0) @binding(6) var phase_lut: texture_2d<f32>;
@group(0) @binding(7) var<storage, read> weights: array<vec4<f32>>;
// Offset (in vec4s) of each tensor, in the layout order of crates/nn/src/layout.rs.
@group(0) @binding(8) var<storage, read> tensor_offsets: array<u32>;
@group(0) @binding(9) var<storage, read> stencil: array<StencilPoint, 192u>;
@group(0) @binding(10) var<uniform> params: Params;
@group(0) @binding(11) var<storage, read_write> accum: array<vec4<f32>>;
// Network evaluations made by the render entry point (a counter the host reads on demand).
@group(0) @binding(16) var<storage, read_write> evaluations: atomic<u32>;

// Point mode: query u, omega, frame axis Y (Z = cross(omega, Y)); output 576 features + S_ms.
struct PointQuery {
    u: vec3<f32>,
    _pad0: f32,
    omega: vec3<f32>,
    _pad1: f32,
    y_axis: vec3<f32>,
    _pad2: f32,
}
const QUERY_STRIDE: u32 = 580u;
@group(0) @binding(12) var<storage, read> queries: array<PointQuery>;
@group(0) @binding(13) var<storage, read_write> query_out: array<f32>;
// Network mode: 576 features, g, gamma, albedo, pad per descriptor; output S_ms.
@group(0) @binding(14) var<storage, read> descriptors_in: array<f32>;
@group(0) @binding(15) var<storage, read_write> network_out: array<f32>;

const POINTS: u32 = 192u;
const FEATURES: u32 = 576u;

// The descriptor: stream s (0 density, 1 transmittance, 2 phase), point p at s * 192 + p.
var<private> feat: array<vec4<f32>, 144u>;
// Network activations: input and output of one dense layer, a residual carry, a stream's
// running state, the 120 features, the pool (72 + g, gamma, albedo^4, pad) and SE scales.
var<private> vin: array<vec4<f32>, 32u>;
var<private> vout: array<vec4<f32>, 32u>;
var<private> carry: array<vec4<f32>, 8u>;
var<private> features: array<vec4<f32>, 30u>;
var<private> pool: array<vec4<f32>, 19u>;
var<private> se_scale: array<vec4<f32>, 12u>;
var<private> embed: array<vec4<f32>, 2u>;

fn feat_get(s: u32, p: u32) -> f32 {
    let i = s * POINTS + p;
    return feat[i / 4u][i % 4u];
}
fn feat_set(s: u32, p: u32, v: f32) {
    let i = s * POINTS + p;
    feat[i / 4u][i % 4u] = v;
}
fn vin_set(i: u32, v: f32) {
    vin[i / 4u][i % 4u] = v;
}
fn vout_get(i: u32) -> f32 {
    return vout[i / 4u][i % 4u];
}
fn carry_get(i: u32) -> f32 {
    return carry[i / 4u][i % 4u];
}
fn carry_set(i: u32, v: f32) {
    carry[i / 4u][i % 4u] = v;
}
fn vin_clear() {
    for (var k = 0u; k < 32u; k = k + 1u) {
        vin[k] = vec4<f32>(0.0f);
    }
}

// vout[0..n_out) = act(W vin[0..n_in) + b) for tensor `w` (bias tensor w + 1 if has_bias);
// rows are padded to multiples of 4 with zeros. act: 0 none, 1 ReLU, 2 sigmoid.
fn dense(w: u32, n_in: u32, n_out: u32, has_bias: bool, act: u32) {
    let w_off = tensor_offsets[w];
    let n4 = (n_in + 3u) / 4u;
    for (var o = 0u; o < n_out; o = o + 1u) {
        var acc = 0.0f;
        let row = w_off + o * n4;
        for (var k = 0u; k < n4; k = k + 1u) {
            acc = acc + dot(weights[row + k], vin[k]);
        }
        if (has_bias) {
            let b_off = tensor_offsets[w + 1u];
            acc = acc + weights[b_off + o / 4u][o % 4u];
        }
        if (act == 1u) {
            acc = max(acc, 0.0f);
        } else if (act == 2u) {
            acc = 1.0f / (1.0f + exp(-acc));
        }
        vout[o / 4u][o % 4u] = acc;
    }
    for (var o = n_out; o < 128u; o = o + 1u) {
        if (o % 4u == 0u) {
            break;
        }
        vout[o / 4u][o % 4u] = 0.0f;
    }
}

// Tensor indices in the layout (crates/nn/src/layout.rs).
fn t_low_se(k: u32) -> u32 { return 2u * k; }
fn t_high_se(k: u32) -> u32 { return 16u + 2u * k; }
fn t_low_block(s: u32, k: u32) -> u32 { return 24u + 2u * (s * 9u + k); }
fn t_high_block(s: u32, k: u32) -> u32 { return 78u + 2u * (s * 5u + k); }
const T_EMBED: u32 = 108u;
const T_ALBEDO_SE_FC1: u32 = 110u;
const T_ALBEDO_SE_FC2: u32 = 111u;
fn t_reduce(k: u32) -> u32 { return 112u + 2u * k; }
fn t_res_a(b: u32) -> u32 { return 120u + 4u * b; }
fn t_res_b(b: u32) -> u32 { return 122u + 4u * b; }
const T_OUTPUT: u32 = 144u;

// First point and size of each stencil layer.
fn layer_start(k: u32) -> u32 {
    switch (k) {
        case 0u: { return 0u; }
        case 1u: { return 8u; }
        case 2u: { return 16u; }
        case 3u: { return 32u; }
        case 4u: { return 48u; }
        case 5u: { return 64u; }
        case 6u: { return 96u; }
        case 7u: { return 128u; }
        default: { return 160u + 8u * (k - 8u); }
    }
}
fn layer_size(k: u32) -> u32 {
    return layer_start(k + 1u) - layer_start(k);
}

// ---- Descriptor (spec section 4) ----

// T_t at unit-cube point v; outside the cube, at the point where the ray toward the light
// enters it, or 1 if it never does.
fn transmittance_at(v: vec3<f32>, t: i32) -> f32 {
    let l = params.sun_dir;
    let inv = vec3<f32>(1.0f) / l;
    let a = (vec3<f32>(-0.5f) - v) * inv;
    let b = (vec3<f32>(0.5f) - v) * inv;
    let lo = min(a, b);
    let hi = max(a, b);
    let t_in = max(max(lo.x, lo.y), lo.z);
    let t_out = min(min(hi.x, hi.y), hi.z);
    let outside = any(abs(v) > vec3<f32>(0.5f));
    // Branch-free (see `render` on uniform control flow): always one texture read.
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

// Fills `feat` for the collision u, view direction omega and frame (omega, y_axis, z_axis).
fn gather_descriptor(u: vec3<f32>, omega: vec3<f32>, y_axis: vec3<f32>, z_axis: vec3<f32>) {
    let l = params.sun_dir;
    let eps = medium.density_scale;
    let cos_ol = dot(omega, l);
    for (var p = 0u; p < POINTS; p = p + 1u) {
        let sp = stencil[p];
        var v = u + sp.radius * l;
        if (sp.along_light == 0u) {
            v = u + sp.radius * (omega * sp.point.x + y_axis * sp.point.y + z_axis * sp.point.z);
        }
        let m = i32(sp.mip);
        let mip_res = f32(textureDimensions(mips, m).x);
        let rho = trilinear_zero(mips, m, (v + vec3<f32>(0.5f)) * mip_res);
        feat_set(0u, p, log(1.0f + eps * rho / 64.0f));
        feat_set(1u, p, transmittance_at(v, max(m - 1i, 0i)));
        if (p == 0u) {
            feat_set(2u, p, log(1.0f + hg_pi(cos_ol, params.g)));
        } else {
            var dhat = l;
            if (sp.along_light == 0u) {
                dhat = normalize(v - u);
            }
            let a = atan2_accurate(0.5f * exp2(f32(m)) / 256.0f, sp.radius);
            feat_set(2u, p, log(1.0f + lut(dot(omega, dhat), a) * lut(dot(l, dhat), a)));
        }
    }
}

// ---- Network (spec section 5) ----

fn raw(s: u32, k: u32, i: u32) -> f32 {
    return feat_get(s, layer_start(k) + i);
}
fn scaled(s: u32, k: u32, i: u32) -> f32 {
    return se_scale[k][s] * raw(s, k, i);
}

// Per-layer SE scales and the 72 pool slots.
fn squeeze_excite(g: f32, gamma: f32) {
    for (var k = 0u; k < 12u; k = k + 1u) {
        vin_clear();
        for (var s = 0u; s < 3u; s = s + 1u) {
            var sum = 0.0f;
            var mx = -1e30f;
            for (var i = 0u; i < layer_size(k); i = i + 1u) {
                let v = raw(s, k, i);
                sum = sum + v;
                mx = max(mx, v);
            }
            let mean = sum / f32(layer_size(k));
            vin_set(s, mean);
            vin_set(3u + s, mx);
            pool[(3u * k + s) / 4u][(3u * k + s) % 4u] = mean;
            pool[(36u + 3u * k + s) / 4u][(36u + 3u * k + s) % 4u] = mx;
        }
        vin_set(6u, g);
        vin_set(7u, gamma);
        var t = t_low_se(k);
        if (k >= 8u) {
            t = t_high_se(k - 8u);
        }
        dense(t, 8u, 8u, false, 1u);
        vin_clear();
        vin[0u] = vout[0u];
        vin[1u] = vout[1u];
        dense(t + 1u, 8u, 3u, false, 2u);
        se_scale[k] = vec4<f32>(vout[0u].xyz, 0.0f);
    }
}

// The blocks of one stream, as data so that the kernel has one dense() call site for all of
// them (lavapipe JIT-compiles every inlined call site; a straight-line network takes minutes).
// Per step: x = layer whose features enter (12: none), n_in, n_out, and what follows:
// 0 carry = out + raw(x), 1 carry = concat(out, raw(x)), 2 features[at] = out.
struct Block {
    layer: u32,
    n_in: u32,
    n_out: u32,
    post: u32,
    with_carry: bool,
}

fn block(step: u32) -> Block {
    switch (step) {
        case 0u: { return Block(0u, 8u, 8u, 0u, false); }
        case 1u: { return Block(1u, 8u, 8u, 1u, true); }
        case 2u: { return Block(2u, 16u, 16u, 0u, true); }
        case 3u: { return Block(3u, 16u, 16u, 0u, true); }
        case 4u: { return Block(4u, 16u, 16u, 1u, true); }
        case 5u: { return Block(5u, 32u, 32u, 0u, true); }
        case 6u: { return Block(6u, 32u, 32u, 0u, true); }
        case 7u: { return Block(7u, 32u, 32u, 0u, true); }
        case 8u: { return Block(12u, 32u, 32u, 2u, true); }
        case 9u: { return Block(8u, 8u, 8u, 0u, false); }
        case 10u: { return Block(9u, 8u, 8u, 0u, true); }
        case 11u: { return Block(10u, 8u, 8u, 0u, true); }
        case 12u: { return Block(11u, 8u, 8u, 0u, true); }
        default: { return Block(12u, 8u, 8u, 2u, true); }
    }
}

fn feature_stage(g: f32, gamma: f32) {
    squeeze_excite(g, gamma);
    for (var s = 0u; s < 3u; s = s + 1u) {
        for (var step = 0u; step < 14u; step = step + 1u) {
            let b = block(step);
            var tensor = t_low_block(s, step);
            if (step >= 9u) {
                tensor = t_high_block(s, step - 9u);
            }
            vin_clear();
            for (var i = 0u; i < b.n_in; i = i + 1u) {
                var v = 0.0f;
                if (b.layer < 12u) {
                    v = scaled(s, b.layer, i);
                }
                if (b.with_carry) {
                    v = v + carry_get(i);
                }
                vin_set(i, v);
            }
            dense(tensor, b.n_in, b.n_out, true, 1u);
            if (b.post == 0u) {
                for (var i = 0u; i < b.n_out; i = i + 1u) {
                    carry_set(i, vout_get(i) + raw(s, b.layer, i));
                }
            } else if (b.post == 1u) {
                for (var i = 0u; i < b.n_out; i = i + 1u) {
                    carry_set(i, vout_get(i));
                    carry_set(b.n_out + i, raw(s, b.layer, i));
                }
            } else {
                // Low branch: 32 features at 32 s; high branch: 8 at 96 + 8 s.
                var at = 32u * s;
                if (step >= 9u) {
                    at = 96u + 8u * s;
                }
                for (var i = 0u; i < b.n_out; i = i + 1u) {
                    features[(at + i) / 4u][(at + i) % 4u] = vout_get(i);
                }
            }
        }
    }
}

fn segment(i: u32) -> u32 {
    if (i < 96u) {
        return i / 32u;
    }
    return 3u + (i - 96u) / 8u;
}

// The albedo stage's dense layers after the global SE, as data (one dense() call site):
// reduce0..3, then res0.fca, res0.fcb, ..., res5.fcb, then the output.
fn albedo_layer(step: u32) -> vec3<u32> {
    if (step < 4u) {
        let sizes = array<u32, 5u>(128u, 128u, 64u, 32u, 16u);
        return vec3<u32>(t_reduce(step), sizes[step], sizes[step + 1u]);
    }
    if (step < 16u) {
        let b = (step - 4u) / 2u;
        if ((step - 4u) % 2u == 0u) {
            return vec3<u32>(t_res_a(b), 16u, 16u);
        }
        return vec3<u32>(t_res_b(b), 16u, 16u);
    }
    return vec3<u32>(T_OUTPUT, 16u, 1u);
}

// yhat for one albedo channel value.
fn albedo_stage(g: f32, gamma: f32, albedo: f32) -> f32 {
    let a2 = albedo * albedo;
    let a4 = a2 * a2;
    pool[18u] = vec4<f32>(g, gamma, a4, 0.0f);
    // Step 0: embed; 1: global SE fc1; 2: fc2.
    for (var step = 0u; step < 3u; step = step + 1u) {
        vin_clear();
        var t = T_EMBED;
        var n_in = 3u;
        var n_out = 8u;
        var act = 1u;
        if (step == 0u) {
            vin[0u] = pool[18u];
        } else if (step == 1u) {
            t = T_ALBEDO_SE_FC1;
            n_in = 75u;
            n_out = 16u;
            for (var k = 0u; k < 19u; k = k + 1u) { vin[k] = pool[k]; }
        } else {
            t = T_ALBEDO_SE_FC2;
            n_in = 16u;
            n_out = 6u;
            act = 2u;
            for (var k = 0u; k < 4u; k = k + 1u) { vin[k] = carry[k]; }
        }
        dense(t, n_in, n_out, step == 0u, act);
        if (step == 0u) {
            embed[0u] = vout[0u];
            embed[1u] = vout[1u];
        } else {
            for (var k = 0u; k < 4u; k = k + 1u) { carry[k] = vout[k]; }
        }
    }
    var scales = array<f32, 6u>(carry[0u].x, carry[0u].y, carry[0u].z, carry[0u].w, carry[1u].x, carry[1u].y);
    vin_clear();
    for (var i = 0u; i < 120u; i = i + 1u) {
        vin_set(i, features[i / 4u][i % 4u] * scales[segment(i)]);
    }
    vin[30u] = embed[0u];
    vin[31u] = embed[1u];
    for (var step = 0u; step < 17u; step = step + 1u) {
        let layer = albedo_layer(step);
        if (step >= 4u) {
            vin_clear();
            if (step >= 5u && (step - 4u) % 2u == 1u) {
                for (var k = 0u; k < 4u; k = k + 1u) { vin[k] = vout[k]; }
            } else {
                for (var k = 0u; k < 4u; k = k + 1u) { vin[k] = carry[k]; }
            }
        }
        dense(layer.x, layer.y, layer.z, true, 1u);
        if (step < 3u) {
            vin = vout;
        } else if (step == 3u) {
            for (var k = 0u; k < 4u; k = k + 1u) { carry[k] = vout[k]; }
        } else if (step < 16u && (step - 4u) % 2u == 1u) {
            // y = y + ReLU(fcb ReLU(fca y))
            for (var k = 0u; k < 4u; k = k + 1u) { carry[k] = carry[k] + vout[k]; }
        }
    }
    return vout[0u].x;
}

fn decode(yhat: f32, albedo: f32) -> f32 {
    let a2 = albedo * albedo;
    return max(exp(yhat) - 1.0f, 0.0f) * a2 * a2;
}

// Decoded S_ms per channel from `feat`; the albedo stage runs once per distinct channel value.
fn network(g: f32, gamma: f32, albedo: vec3<f32>) -> vec3<f32> {
    feature_stage(g, gamma);
    var out = vec3<f32>(0.0f);
    for (var c = 0u; c < 3u; c = c + 1u) {
        var same = 3u;
        for (var p = 0u; p < c; p = p + 1u) {
            if (albedo[p] == albedo[c] && same == 3u) {
                same = p;
            }
        }
        if (same < 3u) {
            out[c] = out[same];
        } else {
            out[c] = decode(albedo_stage(g, gamma, albedo[c]), albedo[c]);
        }
    }
    return out;
}

// A random orthonormal pair about omega (a random roll of the view frame).
fn random_frame(omega: vec3<f32>) -> mat2x3<f32> {
    let b = basis(omega);
    let phi = 2.0f * PI * rand();
    let c = cos(phi);
    let s = sin(phi);
    let y = c * b[0u] + s * b[1u];
    return mat2x3<f32>(y, cross(omega, y));
}

fn camera_ray(px: u32, py: u32) -> vec3<f32> {
    let size = vec2<u32>(params.width, params.height);
    return camera_direction(px, py, size, params.cam_forward, params.cam_right, params.cam_up, params.jitter == 1u);
}

// Whether any invocation of this workgroup evaluates the network this frame.
var<workgroup> workgroup_needs_network: atomic<u32>;

// The descriptor is gathered in workgroup-uniform control flow: on lavapipe (Mesa 22.3
// llvmpipe) a textureLoad at a mip level > 0 inside a branch that some SIMD lanes skip (sky
// pixels, pixels past the image edge) read zeros in the others, which made dim pixels next to
// the sky up to 1000x too bright. A workgroup with no collision skips the descriptor and the
// network together.
@compute @workgroup_size(8, 8, 1)
fn render(@builtin(global_invocation_id) id: vec3<u32>) {
    let py = id.y + params.row_offset;
    let inside = id.x < params.width && id.y < params.row_count && py < params.height;
    let pixel = id.x + params.width * py;
    rng_seed(pixel, params.frame, params.seed);
    let omega = camera_ray(min(id.x, params.width - 1u), min(py, params.height - 1u));
    var hit = Track(-1.0f, 1.0f, 0u, false);
    if (inside) {
        hit = track(params.cam_origin, omega, 1e30f, 0u);
    }
    // Without sun light reaching the medium (no sun, or albedo 0) a collision contributes
    // nothing (sky in-scattering is not modelled): skip the network and the shadow ray.
    let lit = any(params.sun_intensity * params.albedo > vec3<f32>(0.0f));
    let collided = hit.t >= 0.0f;
    let evaluate = collided && lit && params.network_enabled == 1u;
    if (evaluate) {
        atomicOr(&workgroup_needs_network, 1u);
    }
    workgroupBarrier();
    let u = params.cam_origin + max(hit.t, 0.0f) * omega;
    let l = params.sun_dir;
    let cos_ol = dot(omega, l);
    var s_ms = vec3<f32>(0.0f);
    // Drawn whether or not it is used, so that renders with and without the network share
    // every later random number (their difference is exactly the network's term).
    let frame = random_frame(omega);
    if (atomicLoad(&workgroup_needs_network) == 1u) {
        gather_descriptor(u, omega, frame[0u], frame[1u]);
        if (evaluate) {
            s_ms = network(params.g, acos_accurate(cos_ol), params.albedo);
            atomicAdd(&evaluations, 1u);
        }
    }
    if (!inside) {
        return;
    }
    var sample = params.sky;
    if (collided && !lit) {
        sample = vec3<f32>(0.0f);
    } else if (collided) {
        let t_hat = track(u, l, 1e30f, 2u).transmittance;
        sample = (s_ms + t_hat * hg_pi(cos_ol, params.g)) * params.sun_intensity * params.albedo;
    }
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + (sample - previous) / f32(params.frame + 1u), 0.0f);
}

@compute @workgroup_size(64, 1, 1)
fn evaluate_points(@builtin(global_invocation_id) id: vec3<u32>) {
    // Past the last query, repeat it rather than return: see `render` on uniform control flow.
    let q = queries[min(id.x, params.query_count - 1u)];
    gather_descriptor(q.u, q.omega, q.y_axis, cross(q.omega, q.y_axis));
    if (id.x >= params.query_count) {
        return;
    }
    let base = id.x * QUERY_STRIDE;
    for (var i = 0u; i < FEATURES; i = i + 1u) {
        query_out[base + i] = feat[i / 4u][i % 4u];
    }
    let s_ms = network(params.g, acos_accurate(dot(q.omega, params.sun_dir)), params.albedo);
    query_out[base + FEATURES] = s_ms.x;
    query_out[base + FEATURES + 1u] = s_ms.y;
    query_out[base + FEATURES + 2u] = s_ms.z;
}

@compute @workgroup_size(64, 1, 1)
fn evaluate_network(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.query_count) {
        return;
    }
    let base = id.x * QUERY_STRIDE;
    for (var i = 0u; i < FEATURES; i = i + 1u) {
        feat[i / 4u][i % 4u] = descriptors_in[base + i];
    }
    let a = descriptors_in[base + FEATURES + 2u];
    let s_ms = network(descriptors_in[base + FEATURES], descriptors_in[base + FEATURES + 1u], vec3<f32>(a));
    network_out[id.x] = s_ms.x;
}
