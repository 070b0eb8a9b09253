"""Reads a gen-data directory: its manifest(s) and safetensors shards, streamed a few shards
at a time so the data set may exceed memory.

A shard holds, per point, the 578 descriptor values, the per-order label sums c_k (walks at
albedo 1) and the label's standard error. The trainer draws an albedo per sample and uses the
label S_ms(a) = sum_k a^k c_k (algorithm.md section 7), so one walk set serves every albedo.
"""

import json
import os

import numpy as np
from safetensors.numpy import load_file


def load_manifests(paths):
    """Shard entries (with absolute 'path') from gen-data directories or manifest files;
    several directories merge. Raises ValueError naming the problem."""
    shards, configs = [], []
    for p in paths:
        mf = os.path.join(p, "manifest.json") if os.path.isdir(p) else p
        if not os.path.exists(mf):
            raise ValueError(f"{mf}: no manifest (run `mrpnn gen-data --out {p}` first)")
        with open(mf) as f:
            m = json.load(f)
        if m.get("version") != 1:
            raise ValueError(f"{mf}: manifest version {m.get('version')!r}, expected 1")
        configs.append(m["config"])
        base = os.path.dirname(os.path.abspath(mf))
        for s in m["shards"]:
            shards.append(dict(s, path=os.path.join(base, s["file"])))
    if not shards:
        raise ValueError(f"{paths}: the manifests list no shards")
    return shards, configs


ALBEDO_MIN = 0.05


def draw_albedo(rng, n, at_one=0.0, albedo_min=ALBEDO_MIN, albedo_max=1.0):
    """Grey albedos in [albedo_min, albedo_max], concentrated toward the top where multiple
    scattering matters: a = max - (max - min) u^2, and a fraction `at_one` of the samples at
    exactly 1 if max is 1 (the default scene and clouds: at high g the target still grows ~40%
    from a = 0.95 to 1, which the network underfit with the plain law). The model card
    (assets/weights/README.md) documents this range."""
    u = rng.random(n, dtype=np.float32)
    a = (albedo_max - (albedo_max - albedo_min) * u * u).astype(np.float32)
    # Drawn even when capped: the random numbers stay those E1-E4's runs (training/EXPERIMENTS.md) used.
    one = rng.random(n) < at_one
    if albedo_max >= 1.0:
        a[one] = 1.0
    return a


def s_ms_at(orders, albedo):
    """sum_k a^k c_k for orders [n, K] (order 1 first) and albedo [n]."""
    k = np.arange(1, orders.shape[1] + 1, dtype=np.float64)
    w = albedo.astype(np.float64)[:, None] ** k[None, :]
    return (orders.astype(np.float64) * w).sum(axis=1).astype(np.float32)


def read_shard(path):
    t = load_file(path)
    d = t["descriptor"]
    if d.ndim != 2 or d.shape[1] != 578:
        raise ValueError(f"{path}: descriptor shape {d.shape}, expected [n, 578]")
    return d, t["orders"]


HIGH_G = 0.6
HIGH_ORDER = 0.3
STEEPEST = 0.05
# Density scale from which a shard counts as dense (--dense-draws): the quality table renders at
# 128, and from 64 up every network measured is 2-11% dark at albedo 1 on v7's training split
# (training/EXPERIMENTS.md, "Dense media"; three times the draws did not remove it).
DENSE = 32.0


def steepness(orders):
    """S(0.9) / S(1) per point from its per-order sums: how steeply the label falls with
    albedo. Small (below HIGH_ORDER) where high collision orders carry the light, as deep inside
    a back-lit cloud; 1 where the label is 0."""
    n = orders.shape[0]
    s1 = s_ms_at(orders, np.ones(n, np.float32))
    s09 = s_ms_at(orders, np.full(n, 0.9, np.float32))
    return np.where(s1 > 0, s09 / np.maximum(s1, 1e-30), 1.0)


def _draw_sets(shard, d_all, o_all, albedos_per_point, high_g_draws=0, high_order_draws=0,
               steepest_draws=0, dense_draws=0, steep_albedo_max=1.0):
    """The (rows, albedo_max) pairs of one shard, one per albedo draw, `rows` indexing the
    shard's descriptors `d_all` and per-order sums `o_all`: all its points `albedos_per_point` times (plus
    `dense_draws` times if the shard's density scale is at least DENSE), then those with
    g >= HIGH_G `high_g_draws` times, all up to albedo 1; then those whose `steepness` is below
    HIGH_ORDER `high_order_draws` times and those below STEEPEST `steepest_draws` times more,
    with albedos up to `steep_albedo_max`."""
    dense = dense_draws if shard["density_scale"] >= DENSE else 0
    sets = [(np.arange(d_all.shape[0]), 1.0)] * (albedos_per_point + dense)
    if high_g_draws:
        m = d_all[:, 576] >= HIGH_G
        sets += [(np.flatnonzero(m), 1.0)] * high_g_draws
    if high_order_draws or steepest_draws:
        st = steepness(o_all)
        for edge, draws in ((HIGH_ORDER, high_order_draws), (STEEPEST, steepest_draws)):
            m = st < edge
            sets += [(np.flatnonzero(m), steep_albedo_max)] * draws
    return sets


def _samples(shards, draw_sets, albedos):
    """(descriptors, orders, rows, albedo) of `shards`: their descriptors and per-order sums
    once, concatenated (the sums zero-padded to the widest shard's orders), and for every draw
    set `draw_sets(shard, d_all, o_all)` gives, its rows into them and albedos
    `albedos(n, albedo_max)`. Sample i's label is `s_ms_at(orders[rows[i]], albedo[i])`."""
    descriptors, orders, rows, ars, base = [], [], [], [], 0
    for shard in shards:
        d_all, o_all = read_shard(shard["path"])
        for r, top in draw_sets(shard, d_all, o_all):
            rows.append(r + base)
            ars.append(albedos(r.shape[0], top))
        descriptors.append(d_all)
        orders.append(o_all)
        base += d_all.shape[0]
    width = max(o.shape[1] for o in orders)
    orders = [np.pad(o, ((0, 0), (0, width - o.shape[1]))) for o in orders]
    return (np.concatenate(descriptors), np.concatenate(orders),
            np.concatenate(rows).astype(np.int32), np.concatenate(ars))


def stream(shards, rng, window=8, albedos_per_point=1, high_g_draws=0, at_one=0.0,
           high_order_draws=0, steepest_draws=0, dense_draws=0, albedo_min=ALBEDO_MIN,
           steep_albedo_max=1.0):
    """Yields (descriptors, orders, rows, albedo) of shuffled samples, `window` shards in
    memory at a time: sample i is descriptor `descriptors[rows[i]]` at albedo `albedo[i]`, its
    label `s_ms_at(orders[rows[i]], albedo[i])`, which the trainer's step computes on its
    device (`model.s_ms`): on the host that sum over up to 512 orders held the stream, and so
    a GPU's training, to ~290k samples/s on v23's shards, a fifth of its rate now. Each point
    is used `albedos_per_point` times with independent albedos, points of shards with density
    scale >= DENSE `dense_draws` times more, points with g >= HIGH_G `high_g_draws` times more,
    points whose `steepness` is below HIGH_ORDER `high_order_draws` times more and those below
    STEEPEST `steepest_draws` times more again, these two with albedos at most
    `steep_albedo_max` (see `draw_albedo` for `at_one`). The rows stand in for copies of the
    descriptors (2.3 KB each, ~20 draws per point): shuffling those copies took over twice as
    long as the optimizer steps at batch 1024."""
    order = rng.permutation(len(shards))
    for w in range(0, len(order), window):
        d, o, r, a = _samples(
            [shards[i] for i in order[w : w + window]],
            lambda sh, d_all, o_all: _draw_sets(sh, d_all, o_all, albedos_per_point,
                                                high_g_draws, high_order_draws, steepest_draws,
                                                dense_draws, steep_albedo_max),
            lambda n, top: draw_albedo(rng, n, at_one, albedo_min, top))
        perm = rng.permutation(r.shape[0])
        yield d, o, r[perm], a[perm]


def fixed_set(shards, seed, limit=None, albedo=None, high_order_draws=0, steepest_draws=0,
              dense_draws=0, albedo_min=ALBEDO_MIN, steep_albedo_max=1.0):
    """All points of `shards` with seeded albedos (or all at `albedo`): a fixed validation set.
    Points whose `steepness` is below HIGH_ORDER come `high_order_draws` more times, those
    below STEEPEST `steepest_draws` more again, and those of shards with density scale >= DENSE
    `dense_draws` more, each with its own albedo (the steep ones up to `steep_albedo_max`), so
    that the checkpoint chosen on this set weighs them as training does. Only the chosen
    samples' descriptors are copied (all of them, with the draws, took 12 GB for v8+v9+v10)."""
    rng = np.random.default_rng(seed)
    d, o, r, a = _samples(
        shards,
        lambda sh, d_all, o_all: _draw_sets(sh, d_all, o_all, 1,
                                            high_order_draws=high_order_draws,
                                            steepest_draws=steepest_draws,
                                            dense_draws=dense_draws,
                                            steep_albedo_max=steep_albedo_max),
        lambda n, top: (draw_albedo(rng, n, albedo_min=albedo_min, albedo_max=top)
                        if albedo is None else np.full(n, albedo, np.float32)))
    if limit is not None and r.shape[0] > limit:
        idx = rng.choice(r.shape[0], limit, replace=False)
        r, a = r[idx], a[idx]
    return d[r], a, s_ms_at(o[r], a)
