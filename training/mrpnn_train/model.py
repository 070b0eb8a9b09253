"""The network of algorithm.md section 5 in JAX, batched; the twin of crates/nn/src/forward.rs.

Parameters are a flat dict keyed by the canonical tensor names ("low.se0.fc1.weight", ...),
weights [out, in] (y = W x + b), so the export is the dict itself.
"""

import jax
import jax.numpy as jnp
import numpy as np

STREAMS = ("density", "transmittance", "phase")
LAYER_SIZES = (8, 8, 16, 16, 16, 32, 32, 32, 8, 8, 8, 8)
LAYER_STARTS = tuple(int(v) for v in np.cumsum((0,) + LAYER_SIZES[:-1]))
POINTS = 192
DESCRIPTOR_WIDTH = 3 * POINTS + 2  # 192 density, 192 transmittance, 192 phase, g, gamma
PARAMETER_COUNT = 49_673
ALPHA = 4.0  # albedo exponent of the target and the scalar input


def layout():
    """(name, shape) of every tensor, in the order of crates/nn/src/layout.rs."""
    t = []

    def dense(name, rows, cols, bias):
        t.append((f"{name}.weight", (rows, cols)))
        if bias:
            t.append((f"{name}.bias", (rows,)))

    for k in range(8):
        dense(f"low.se{k}.fc1", 8, 8, False)
        dense(f"low.se{k}.fc2", 3, 8, False)
    for k in range(4):
        dense(f"high.se{k}.fc1", 8, 8, False)
        dense(f"high.se{k}.fc2", 3, 8, False)
    low_widths = (8, 8, 16, 16, 16, 32, 32, 32, 32)
    for s in STREAMS:
        for k, w in enumerate(low_widths):
            dense(f"low.{s}.block{k}", w, w, True)
    for s in STREAMS:
        for k in range(5):
            dense(f"high.{s}.block{k}", 8, 8, True)
    dense("albedo.embed", 8, 3, True)
    dense("albedo.se.fc1", 16, 75, False)
    dense("albedo.se.fc2", 6, 16, False)
    for k, (o, i) in enumerate(((128, 128), (64, 128), (32, 64), (16, 32))):
        dense(f"albedo.reduce{k}", o, i, True)
    for b in range(6):
        dense(f"albedo.res{b}.fca", 16, 16, True)
        dense(f"albedo.res{b}.fcb", 16, 16, True)
    dense("albedo.output", 1, 16, True)
    return t


def init_params(seed, output_bias=1.0):
    """PyTorch-style uniform(+-1/sqrt(fan_in)) initialisation; the output bias starts at
    `output_bias` (about the mean target) so the final ReLU is not dead at the start."""
    rng = np.random.default_rng(seed)
    params = {}
    fan_in = {}
    for name, shape in layout():
        if name.endswith(".weight"):
            fan_in[name[: -len(".weight")]] = shape[1]
    for name, shape in layout():
        base = name.rsplit(".", 1)[0]
        bound = 1.0 / np.sqrt(fan_in[base])
        params[name] = rng.uniform(-bound, bound, size=shape).astype(np.float32)
    params["albedo.output.bias"] = np.full((1,), output_bias, np.float32)
    return {k: jnp.asarray(v) for k, v in params.items()}


def parameter_count(params):
    return int(sum(np.prod(v.shape) for v in params.values()))


def _dense(p, name, x, bias=True):
    y = x @ p[f"{name}.weight"].T
    if bias:
        y = y + p[f"{name}.bias"]
    return y


def _se(p, name, x):
    h = jax.nn.relu(_dense(p, f"{name}.fc1", x, False))
    return jax.nn.sigmoid(_dense(p, f"{name}.fc2", h, False))


def _layer(stream, k):
    s = LAYER_STARTS[k]
    return stream[:, s : s + LAYER_SIZES[k]]


def features(p, d):
    """Feature stage: d [B, 578] -> (features [B, 120], pool [B, 72])."""
    streams = (d[:, 0:POINTS], d[:, POINTS : 2 * POINTS], d[:, 2 * POINTS : 3 * POINTS])
    g, gamma = d[:, 576:577], d[:, 577:578]
    means, maxes, scales = [], [], []
    for k in range(12):
        m = [jnp.mean(_layer(s, k), axis=1, keepdims=True) for s in streams]
        x = [jnp.max(_layer(s, k), axis=1, keepdims=True) for s in streams]
        means += m
        maxes += x
        name = f"low.se{k}" if k < 8 else f"high.se{k - 8}"
        scales.append(_se(p, name, jnp.concatenate(m + x + [g, gamma], axis=1)))
    pool = jnp.concatenate(means + maxes, axis=1)
    low, high = [], []
    for si, sname in enumerate(STREAMS):

        def raw(k):
            return _layer(streams[si], k)

        def scaled(k):
            return raw(k) * scales[k][:, si : si + 1]

        def block(k, x):
            return jax.nn.relu(_dense(p, f"low.{sname}.block{k}", x))

        def hblock(k, x):
            return jax.nn.relu(_dense(p, f"high.{sname}.block{k}", x))

        h = block(0, scaled(0)) + raw(0)
        h = jnp.concatenate([block(1, scaled(1) + h), raw(1)], axis=1)
        for k in (2, 3):
            h = block(k, scaled(k) + h) + raw(k)
        h = jnp.concatenate([block(4, scaled(4) + h), raw(4)], axis=1)
        for k in (5, 6, 7):
            h = block(k, scaled(k) + h) + raw(k)
        low.append(block(8, h))
        gk = hblock(0, scaled(8)) + raw(8)
        for k in (1, 2, 3):
            gk = hblock(k, scaled(8 + k) + gk) + raw(8 + k)
        high.append(hblock(4, gk))
    return jnp.concatenate(low + high, axis=1), pool


SEGMENTS = ((0, 32), (32, 64), (64, 96), (96, 104), (104, 112), (112, 120))


def albedo_stage(p, feats, pool, d, albedo, output_relu=True):
    """yhat [B] (the log-space prediction) for one albedo per row. `output_relu=False` leaves
    out the output layer's ReLU (the training loss, see `train.loss_fn`)."""
    a4 = (albedo**ALPHA)[:, None]
    scalars = jnp.concatenate([d[:, 576:577], d[:, 577:578], a4], axis=1)
    e = jax.nn.relu(_dense(p, "albedo.embed", scalars))
    s = _se(p, "albedo.se", jnp.concatenate([pool, scalars], axis=1))
    z = jnp.concatenate([feats[:, a:b] * s[:, i : i + 1] for i, (a, b) in enumerate(SEGMENTS)], axis=1)
    y = jnp.concatenate([z, e], axis=1)
    for k in range(4):
        y = jax.nn.relu(_dense(p, f"albedo.reduce{k}", y))
    for b in range(6):
        r = jax.nn.relu(_dense(p, f"albedo.res{b}.fca", y))
        y = y + jax.nn.relu(_dense(p, f"albedo.res{b}.fcb", r))
    out = _dense(p, "albedo.output", y)[:, 0]
    return jax.nn.relu(out) if output_relu else out


def predict(p, d, albedo, output_relu=True):
    """yhat [B] for descriptors d [B, 578] and grey albedos [B]."""
    f, pool = features(p, d)
    return albedo_stage(p, f, pool, d, albedo, output_relu)


def decode(yhat, albedo):
    """S_ms from yhat (algorithm.md section 5)."""
    return jnp.maximum(jnp.exp(yhat) - 1.0, 0.0) * albedo**ALPHA


def s_ms(orders, albedo):
    """S_ms = sum_k a^k c_k (algorithm.md section 7) for per-order sums orders [B, K] (order 1
    first) and grey albedos [B], in float32: the labels the trainer's step computes on its
    device. `data.s_ms_at` is its float64 twin on the host."""
    k = jnp.arange(1, orders.shape[1] + 1, dtype=jnp.float32)
    return jnp.sum(orders * albedo[:, None] ** k[None, :], axis=1)


def target(s_ms, albedo):
    """The loss target ln(S / albedo^4 + 1) (algorithm.md section 7)."""
    return jnp.log(s_ms / albedo**ALPHA + 1.0)
