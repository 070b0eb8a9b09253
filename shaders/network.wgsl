#import descriptor
#import network_layout

// The SE-MLP of algorithm.md section 5 on the descriptor in `feat` (group 2: the weights). One
// invocation evaluates the whole network over private arrays; the layers are data (tensor
// indices and the `tensors` table) so that the kernel has one dense() call site for all of
// them: lavapipe JIT-compiles every inlined call site, and a straight-line network takes
// minutes. Host side: crates/render/src/passes/network.rs (`NETWORK_GROUP`); CPU twin:
// mrpnn_nn::Network.

@group(2) @binding(0) var<storage, read> weights: array<vec4<f32>>;
// Per tensor, in the layout order of crates/nn/src/layout.rs: (offset in vec4s, rows,
// columns, 0). Rows are padded to whole vec4s with zeros.
@group(2) @binding(1) var<storage, read> tensors: array<vec4<u32>>;

// Network activations: input and output of one dense layer, a residual carry, a stream's
// running state, the albedo-independent features, the global pool (its last vec4 holds g,
// gamma, albedo^4) and the per-layer SE scales.
var<private> vin: array<vec4<f32>, MAX_WIDTH / 4u>;
var<private> vout: array<vec4<f32>, MAX_WIDTH / 4u>;
var<private> carry: array<vec4<f32>, STREAM_WIDTH / 4u>;
var<private> features: array<vec4<f32>, FEATURE_WIDTH / 4u>;
var<private> pool: array<vec4<f32>, POOL_WIDTH / 4u + 1u>;
var<private> se_scale: array<vec4<f32>, LAYERS>;
var<private> embed: array<vec4<f32>, EMBED_WIDTH / 4u>;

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
    for (var k = 0u; k < MAX_WIDTH / 4u; k = k + 1u) {
        vin[k] = vec4<f32>(0.0f);
    }
}

// Inputs of tensor `w` (its columns).
fn tensor_inputs(w: u32) -> u32 {
    return tensors[w].z;
}

// vout[0..rows) = act(W vin[0..cols) + b) for weight tensor `w` (bias tensor w + 1 if
// has_bias). act: 0 none, 1 ReLU, 2 sigmoid.
fn dense(w: u32, has_bias: bool, act: u32) {
    let shape = tensors[w];
    let w_off = shape.x;
    let n_out = shape.y;
    let n4 = (shape.z + 3u) / 4u;
    for (var o = 0u; o < n_out; o = o + 1u) {
        var acc = 0.0f;
        let row = w_off + o * n4;
        for (var k = 0u; k < n4; k = k + 1u) {
            acc = acc + dot(weights[row + k], vin[k]);
        }
        if (has_bias) {
            let b_off = tensors[w + 1u].x;
            acc = acc + weights[b_off + o / 4u][o % 4u];
        }
        if (act == 1u) {
            acc = max(acc, 0.0f);
        } else if (act == 2u) {
            acc = 1.0f / (1.0f + exp(-acc));
        }
        vout[o / 4u][o % 4u] = acc;
    }
    for (var o = n_out; o < MAX_WIDTH; o = o + 1u) {
        if (o % 4u == 0u) {
            break;
        }
        vout[o / 4u][o % 4u] = 0.0f;
    }
}

fn raw(s: u32, k: u32, i: u32) -> f32 {
    return feat_get(s, layer_start(k) + i);
}
fn scaled(s: u32, k: u32, i: u32) -> f32 {
    return se_scale[k][s] * raw(s, k, i);
}

// Per-layer SE scales and the pool slots of the layer means and maxes.
fn squeeze_excite(g: f32, gamma: f32) {
    for (var k = 0u; k < LAYERS; k = k + 1u) {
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
            pool[(3u * LAYERS + 3u * k + s) / 4u][(3u * LAYERS + 3u * k + s) % 4u] = mx;
        }
        vin_set(6u, g);
        vin_set(7u, gamma);
        var t = t_low_se(k);
        if (k >= LOW_LAYERS) {
            t = t_high_se(k - LOW_LAYERS);
        }
        dense(t, false, 1u);
        vin_clear();
        vin[0u] = vout[0u];
        vin[1u] = vout[1u];
        dense(t + 1u, false, 2u);
        se_scale[k] = vec4<f32>(vout[0u].xyz, 0.0f);
    }
}

// The blocks of one stream, as data (see the file comment). Per step: the layer whose
// features enter (LAYERS: none) and what follows: 0 carry = out + raw(layer),
// 1 carry = concat(out, raw(layer)), 2 features[at] = out; with_carry adds the carry to the
// input.
struct Block {
    layer: u32,
    post: u32,
    with_carry: bool,
}

fn block(step: u32) -> Block {
    switch (step) {
        case 0u: { return Block(0u, 0u, false); }
        case 1u: { return Block(1u, 1u, true); }
        case 2u: { return Block(2u, 0u, true); }
        case 3u: { return Block(3u, 0u, true); }
        case 4u: { return Block(4u, 1u, true); }
        case 5u: { return Block(5u, 0u, true); }
        case 6u: { return Block(6u, 0u, true); }
        case 7u: { return Block(7u, 0u, true); }
        case 8u: { return Block(LAYERS, 2u, true); }
        case 9u: { return Block(8u, 0u, false); }
        case 10u: { return Block(9u, 0u, true); }
        case 11u: { return Block(10u, 0u, true); }
        case 12u: { return Block(11u, 0u, true); }
        default: { return Block(LAYERS, 2u, true); }
    }
}

fn feature_stage(g: f32, gamma: f32) {
    squeeze_excite(g, gamma);
    for (var s = 0u; s < 3u; s = s + 1u) {
        for (var step = 0u; step < LOW_BLOCKS + HIGH_BLOCKS; step = step + 1u) {
            let b = block(step);
            var tensor = t_low_block(s, step);
            if (step >= LOW_BLOCKS) {
                tensor = t_high_block(s, step - LOW_BLOCKS);
            }
            vin_clear();
            let n = tensor_inputs(tensor);
            for (var i = 0u; i < n; i = i + 1u) {
                var v = 0.0f;
                if (b.layer < LAYERS) {
                    v = scaled(s, b.layer, i);
                }
                if (b.with_carry) {
                    v = v + carry_get(i);
                }
                vin_set(i, v);
            }
            dense(tensor, true, 1u);
            if (b.post == 0u) {
                for (var i = 0u; i < n; i = i + 1u) {
                    carry_set(i, vout_get(i) + raw(s, b.layer, i));
                }
            } else if (b.post == 1u) {
                for (var i = 0u; i < n; i = i + 1u) {
                    carry_set(i, vout_get(i));
                    carry_set(n + i, raw(s, b.layer, i));
                }
            } else {
                // Low branch: LOW_OUT features per stream; high branch: HIGH_OUT after them.
                var at = LOW_OUT * s;
                if (step >= LOW_BLOCKS) {
                    at = 3u * LOW_OUT + HIGH_OUT * s;
                }
                for (var i = 0u; i < n; i = i + 1u) {
                    features[(at + i) / 4u][(at + i) % 4u] = vout_get(i);
                }
            }
        }
    }
}

// Which of the six SE-scaled segments (low A, B, C, high A, B, C) feature i belongs to.
fn segment(i: u32) -> u32 {
    if (i < 3u * LOW_OUT) {
        return i / LOW_OUT;
    }
    return 3u + (i - 3u * LOW_OUT) / HIGH_OUT;
}

// The albedo stage's dense layers after the global SE, as data (one dense() call site):
// reduce0.., then res0.fca, res0.fcb, ..., then the output.
fn albedo_layer(step: u32) -> u32 {
    if (step < REDUCE_LAYERS) {
        return t_reduce(step);
    }
    if (step < REDUCE_LAYERS + 2u * RES_BLOCKS) {
        let b = (step - REDUCE_LAYERS) / 2u;
        if ((step - REDUCE_LAYERS) % 2u == 0u) {
            return t_res_a(b);
        }
        return t_res_b(b);
    }
    return T_OUTPUT;
}

// yhat for one albedo channel value.
fn albedo_stage(g: f32, gamma: f32, albedo: f32) -> f32 {
    let a2 = albedo * albedo;
    let a4 = a2 * a2;
    let scalars = POOL_WIDTH / 4u;
    pool[scalars] = vec4<f32>(g, gamma, a4, 0.0f);
    // Step 0: embed; 1: global SE fc1; 2: fc2.
    for (var step = 0u; step < 3u; step = step + 1u) {
        vin_clear();
        var t = T_EMBED;
        var act = 1u;
        if (step == 0u) {
            vin[0u] = pool[scalars];
        } else if (step == 1u) {
            t = T_ALBEDO_SE_FC1;
            for (var k = 0u; k <= scalars; k = k + 1u) { vin[k] = pool[k]; }
        } else {
            t = T_ALBEDO_SE_FC2;
            act = 2u;
            for (var k = 0u; k < ALBEDO_SE_HIDDEN / 4u; k = k + 1u) { vin[k] = carry[k]; }
        }
        dense(t, step == 0u, act);
        if (step == 0u) {
            for (var k = 0u; k < EMBED_WIDTH / 4u; k = k + 1u) { embed[k] = vout[k]; }
        } else {
            for (var k = 0u; k < ALBEDO_SE_HIDDEN / 4u; k = k + 1u) { carry[k] = vout[k]; }
        }
    }
    var scales = array<f32, 6u>(carry[0u].x, carry[0u].y, carry[0u].z, carry[0u].w, carry[1u].x, carry[1u].y);
    vin_clear();
    for (var i = 0u; i < FEATURE_WIDTH; i = i + 1u) {
        vin_set(i, features[i / 4u][i % 4u] * scales[segment(i)]);
    }
    for (var k = 0u; k < EMBED_WIDTH / 4u; k = k + 1u) { vin[FEATURE_WIDTH / 4u + k] = embed[k]; }
    for (var step = 0u; step < REDUCE_LAYERS + 2u * RES_BLOCKS + 1u; step = step + 1u) {
        let layer = albedo_layer(step);
        if (step >= REDUCE_LAYERS) {
            vin_clear();
            if (step > REDUCE_LAYERS && (step - REDUCE_LAYERS) % 2u == 1u) {
                for (var k = 0u; k < RES_WIDTH / 4u; k = k + 1u) { vin[k] = vout[k]; }
            } else {
                for (var k = 0u; k < RES_WIDTH / 4u; k = k + 1u) { vin[k] = carry[k]; }
            }
        }
        dense(layer, true, 1u);
        if (step < REDUCE_LAYERS - 1u) {
            vin = vout;
        } else if (step == REDUCE_LAYERS - 1u) {
            for (var k = 0u; k < RES_WIDTH / 4u; k = k + 1u) { carry[k] = vout[k]; }
        } else if (step < REDUCE_LAYERS + 2u * RES_BLOCKS && (step - REDUCE_LAYERS) % 2u == 1u) {
            // y = y + ReLU(fcb ReLU(fca y))
            for (var k = 0u; k < RES_WIDTH / 4u; k = k + 1u) { carry[k] = carry[k] + vout[k]; }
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
