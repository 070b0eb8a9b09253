"""Where a network fits its data and where it does not: mean prediction / mean label by g,
view-to-light angle and albedo, on the shards of gen-data directories.

    .venv/bin/python -m mrpnn_train.diagnose --data ../data/v1 --weights W.safetensors [--split validation]

A subgroup the network could tell apart (g, gamma and albedo are its inputs) but whose ratio
stays far from 1 after training is underfit, not noise: this is how the shipped weights'
deficit at high g near albedo 1 was found (training/EXPERIMENTS.md, "Where it stands").

A second table compares, at albedo 1, the loss (MSE of ln(S + 1)) with the part of it that label
noise alone explains, (standard error / (1 + S))^2 per point: a network far above that floor on
its own training points underfits; near it, the labels' noise is the limit. A third table splits
the loss by albedo under the trainer's plain albedo law: which samples the optimizer works for.
A fourth groups points by how steeply their label falls with albedo, S(0.9) / S(1) (small where
high collision orders carry the light, as deep inside a back-lit cloud): a network whose
predicted ratio is above the label's there has too flat an albedo response, which renders such
regions too bright at albedo < 1 and too dark at albedo 1; the points below
data.HIGH_ORDER (the ones --high-order-draws repeats) are split by g too. A fifth splits the
ratio by the shard's density scale and g at albedo 1 and 0.9 (the quality table renders at 128;
the points of shards at data.DENSE and above are the ones --dense-draws repeats). With
--by-shard, a last table gives the ratio per shard (one volume, light, density scale and g
each, at albedo 0.8, 0.9 and 1), with the share of the label the first 8 collision orders carry:
whether a configuration a quality table renders is fit. `mrpnn quality --label-points DIR` labels
exactly the points the table's cells render (one shard per volume, light and g); on them the
ratio tracks the table's brightness of multiple scattering.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np
from safetensors.numpy import load_file

from . import data, model


GROUPS = [(-1, 0), (0, 0.3), (0.3, 0.6), (0.6, 0.8), (0.8, 0.9), (0.9, 1)]


def main(argv=None):
    p = argparse.ArgumentParser(prog="mrpnn_train.diagnose", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, help="gen-data directories")
    p.add_argument("--weights", nargs="+", required=True, help="safetensors weights")
    p.add_argument("--split", default="train", choices=["train", "validation", "test"],
                   help="test: shards gen-data made on test volumes (--volumes cumulus-1), which "
                        "the trainer never reads")
    p.add_argument("--every", type=int, default=1,
                   help="use every N-th point of each shard (faster on big data sets)")
    p.add_argument("--by-shard", action="store_true",
                   help="also print mean prediction / mean label per shard and g")
    a = p.parse_args(argv)
    shards, _ = data.load_manifests(a.data)
    shards = [s for s in shards if s["split"] == a.split]
    if a.every < 1:
        raise SystemExit(f"error: --every must be >= 1, got {a.every}")
    if not shards:
        raise SystemExit(f"error: {a.data}: no {a.split} shards")
    ds, os_, ses = [], [], []
    for s in shards:
        d, o = data.read_shard(s["path"])
        ds.append(d[::a.every])
        os_.append(o[::a.every])
        ses.append(load_file(s["path"])["label_std_error"][::a.every])
    k = max(o.shape[1] for o in os_)
    d = np.concatenate(ds)
    o = np.concatenate([np.pad(o, ((0, 0), (0, k - o.shape[1]))) for o in os_])
    g, gamma = d[:, 576], d[:, 577]
    density = np.repeat([s["density_scale"] for s in shards], [x.shape[0] for x in ds])
    predict = jax.jit(model.predict, static_argnames="output_relu")
    print(f"{a.split}: {len(shards)} shards, {d.shape[0]} points")
    for w in a.weights:
        params = {n: jnp.asarray(v) for n, v in load_file(w).items()}
        print(f"\n{w}: mean prediction / mean label (linear S_ms)")
        print("g range      | gamma [0,1) [1,2) [2,pi] | albedo 0.8  0.95  0.99  1.0")
        for lo, hi in GROUPS:
            row = []
            sel = (g >= lo) & (g < hi)
            for glo, ghi in [(0, 1), (1, 2), (2, 4)]:
                m = sel & (gamma >= glo) & (gamma < ghi)
                row.append(_ratio(predict, params, d[m], o[m], 1.0))
            row.append(None)
            for al in (0.8, 0.95, 0.99, 1.0):
                row.append(_ratio(predict, params, d[sel], o[sel], al))
            text = " ".join("  |  " if r is None else ("  -  " if np.isnan(r) else f"{r:5.2f}")
                            for r in row)
            print(f"[{lo:4.1f}, {hi:3.1f})  | {text}")
        se = np.concatenate(ses)
        ones = np.ones(d.shape[0], np.float32)
        s1 = data.s_ms_at(o, ones)
        sq = (_predict(predict, params, d, ones) - np.log1p(s1)) ** 2
        floor = (se / (1.0 + s1)) ** 2
        print("g range      | albedo 1: MSE of ln(S+1)  label-noise floor")
        for lo, hi in GROUPS:
            m = (g >= lo) & (g < hi)
            if m.sum() >= 20:
                print(f"[{lo:4.1f}, {hi:3.1f})  | {sq[m].mean():10.5f} {floor[m].mean():17.5f}")
        al = data.draw_albedo(np.random.default_rng(0), d.shape[0])
        y = _predict(predict, params, d, al, output_relu=False)
        sq = (y - np.asarray(model.target(data.s_ms_at(o, al), al))) ** 2
        print("albedo       | share of samples  share of the loss  MSE")
        for lo, hi in [(0, 0.3), (0.3, 0.5), (0.5, 0.8), (0.8, 0.95), (0.95, 1.01)]:
            m = (al >= lo) & (al < hi)
            print(f"[{lo:4.2f}, {min(hi, 1):4.2f}) | {m.mean():16.2f} {sq[m].sum() / sq.sum():18.2f}"
                  f" {sq[m].mean():8.5f}")
        _steepness_table(predict, params, d, o)
        _density_table(predict, params, d, o, density)
        if a.by_shard:
            _shard_table(predict, params, shards, [x.shape[0] for x in ds], d, o)


# The lowest bins split the steep row: deep-shadow pixels see points far steeper than 0.3. The
# trainer's draw edges are bin edges, so each row is either drawn more often or not.
STEEPNESS = [(0, data.STEEPEST), (data.STEEPEST, 0.15), (0.15, data.HIGH_ORDER),
             (data.HIGH_ORDER, 0.45), (0.45, 0.6), (0.6, 0.75), (0.75, 1.01)]


def _steepness_table(predict, params, d, o):
    """Mean prediction / mean label at albedo 0.8, 0.9 and 1, by the label's S(0.9) / S(1)."""
    n = d.shape[0]
    alb = {a: np.full(n, a, np.float32) for a in (0.8, 0.9, 1.0)}
    s = {a: data.s_ms_at(o, v) for a, v in alb.items()}
    p = {a: np.asarray(model.decode(_predict(predict, params, d, v), v)) for a, v in alb.items()}
    steep = data.steepness(o)
    order = (o * np.arange(1, o.shape[1] + 1)).sum(1) / np.maximum(o.sum(1), 1e-12)
    print("S(0.9)/S(1) | points  mean order | pred/label at 0.8  0.9   1.0 | "
          "predicted S(0.9)/S(1) over the label's (median)")
    for lo, hi in STEEPNESS:
        m = (steep >= lo) & (steep < hi) & (s[1.0] > 1e-6)
        if m.sum() < 20:
            continue
        r = [p[a][m].sum() / s[a][m].sum() for a in (0.8, 0.9, 1.0)]
        flat = np.median(p[0.9][m] / np.maximum(p[1.0][m], 1e-12) / steep[m])
        print(f"[{lo:4.2f}, {min(hi, 1):4.2f}) | {m.sum():6d} {np.median(order[m]):11.1f} |"
              f" {r[0]:17.2f} {r[1]:5.2f} {r[2]:5.2f} | {flat:6.2f}")
    # The steep points split by g: a flat albedo response can hide in one g band.
    g = d[:, 576]
    print(f"steepness < {data.HIGH_ORDER}, by g | points | pred/label at 0.8  0.9   1.0")
    for lo, hi in GROUPS:
        m = (steep < data.HIGH_ORDER) & (s[1.0] > 1e-6) & (g >= lo) & (g < hi)
        if m.sum() < 20:
            continue
        r = [p[a][m].sum() / s[a][m].sum() for a in (0.8, 0.9, 1.0)]
        print(f"[{lo:4.1f}, {hi:3.1f})          | {m.sum():6d} | {r[0]:17.2f} {r[1]:5.2f} {r[2]:5.2f}")


DENSITY_BANDS = [(0, 4), (4, 16), (16, data.DENSE), (data.DENSE, 64), (64, 200), (200, 1e9)]
DENSITY_G = [(-1, 0), (0, 0.6), (0.6, 0.8), (0.8, 1)]


def _density_table(predict, params, d, o, density):
    """Mean prediction / mean label at albedo 1 and 0.9 by density scale band and g band, with
    the points in each cell (a cell holds few shards: each shard has one density scale)."""
    g = d[:, 576]
    heads = "  ".join(f"g [{lo:4.1f}, {hi:3.1f})     " for lo, hi in DENSITY_G)
    print(f"density scale  | {heads}| points, pred/label at albedo 1, 0.9")
    for lo, hi in DENSITY_BANDS:
        cells = []
        for glo, ghi in DENSITY_G:
            m = (density >= lo) & (density < hi) & (g >= glo) & (g < ghi)
            if m.sum() < 20:
                cells.append(f"{m.sum():6d}    -     -  ")
                continue
            r = [_ratio(predict, params, d[m], o[m], al) for al in (1.0, 0.9)]
            cells.append(f"{m.sum():6d} {r[0]:5.2f} {r[1]:5.2f} ")
        top = "inf" if hi > 1e8 else f"{hi:g}"
        print(f"[{lo:4g}, {top:>3s})    | " + " ".join(cells))


def _shard_table(predict, params, shards, sizes, d, o):
    """Mean prediction / mean label at albedo 0.8, 0.9 and 1 per shard and g value, in the
    order listed."""
    print("volume        light                density      g | points  orders 1-8 share |"
          " pred/label at 0.8   0.9   1.0")
    start = 0
    for s, n in zip(shards, sizes):
        light = ", ".join(f"{float(c):5.2f}" for c in s["light"].strip("[]").split(","))
        rows = np.arange(start, start + n)
        start += n
        for g in np.unique(d[rows, 576]):
            m = rows[d[rows, 576] == g]
            low = o[m, :8].sum() / max(o[m].sum(), 1e-12)  # S at albedo 1 is the orders' sum
            r = [_ratio(predict, params, d[m], o[m], al) for al in (0.8, 0.9, 1.0)]
            print(f"{s['volume']:13s} [{light}] {s['density_scale']:8.2f} {g:6.3f} |"
                  f" {len(m):6d} {low:17.2f} | {r[0]:17.2f} {r[1]:5.2f} {r[2]:5.2f}")


def _predict(predict, params, d, albedo, output_relu=True):
    """yhat for all rows, in batches of 4096."""
    return np.concatenate([np.asarray(predict(params, jnp.asarray(d[i:i + 4096]),
                                              jnp.asarray(albedo[i:i + 4096]),
                                              output_relu=output_relu))
                           for i in range(0, d.shape[0], 4096)])


def _ratio(predict, params, d, o, albedo):
    if d.shape[0] < 20:
        return float("nan")
    a = np.full(d.shape[0], albedo, np.float32)
    s = data.s_ms_at(o, a)
    y = _predict(predict, params, d, a)
    return float(np.asarray(model.decode(y, a)).mean() / max(s.mean(), 1e-12))


if __name__ == "__main__":
    main()
