"""Where a network fits its data and where it does not: mean prediction / mean label by g,
view-to-light angle and albedo, on the shards of gen-data directories.

    .venv/bin/python -m mrpnn_train.diagnose --data ../data/v1 --weights W.safetensors [--split validation]

A subgroup the network could tell apart (g, gamma and albedo are its inputs) but whose ratio
stays far from 1 after training is underfit, not noise: this is how the shipped weights'
deficit at high g near albedo 1 was found (model card, "Where it stands").
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np
from safetensors.numpy import load_file

from . import data, model


def main(argv=None):
    p = argparse.ArgumentParser(prog="mrpnn_train.diagnose", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, help="gen-data directories")
    p.add_argument("--weights", nargs="+", required=True, help="safetensors weights")
    p.add_argument("--split", default="train", choices=["train", "validation"])
    a = p.parse_args(argv)
    shards, _ = data.load_manifests(a.data)
    shards = [s for s in shards if s["split"] == a.split]
    ds, os_ = [], []
    for s in shards:
        d, o = data.read_shard(s["path"])
        ds.append(d)
        os_.append(o)
    k = max(o.shape[1] for o in os_)
    d = np.concatenate(ds)
    o = np.concatenate([np.pad(o, ((0, 0), (0, k - o.shape[1]))) for o in os_])
    g, gamma = d[:, 576], d[:, 577]
    predict = jax.jit(model.predict)
    print(f"{a.split}: {len(shards)} shards, {d.shape[0]} points")
    for w in a.weights:
        params = {n: jnp.asarray(v) for n, v in load_file(w).items()}
        print(f"\n{w}: mean prediction / mean label (linear S_ms)")
        print("g range      | gamma [0,1) [1,2) [2,pi] | albedo 0.8  0.95  0.99  1.0")
        for lo, hi in [(-1, 0), (0, 0.3), (0.3, 0.6), (0.6, 0.8), (0.8, 0.9), (0.9, 1)]:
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


def _ratio(predict, params, d, o, albedo):
    if d.shape[0] < 20:
        return float("nan")
    a = np.full(d.shape[0], albedo, np.float32)
    s = data.s_ms_at(o, a)
    y = np.concatenate([np.asarray(predict(params, jnp.asarray(d[i:i + 4096]),
                                           jnp.asarray(a[i:i + 4096])))
                        for i in range(0, d.shape[0], 4096)])
    return float(np.asarray(model.decode(y, a)).mean() / max(s.mean(), 1e-12))


if __name__ == "__main__":
    main()
