"""A fast screen of networks on view points: the points `mrpnn quality --label-points DIR`
labels (the first collisions of the camera rays of each quality-table view: one shard per
volume, light and g), in ~30 s for a dozen networks (`diagnose --by-shard` takes minutes each).

    .venv/bin/python -m mrpnn_train.views --data ../data/views-val --weights A.safetensors B.safetensors

Per view and albedo (0.8, 0.9, 1: the table's grey and RGB albedos), r = mean prediction /
mean label of multiple scattering (diagnose --by-shard's ratio). The score is the root mean
square of ln r over every view and albedo: 0 when each view is as bright as its labels, 0.1
when views are off by ~10%; label noise barely moves it (a view averages ~1,000-2,000 labels
of 256 walks). With it: the (view, albedo) pairs outside [0.9, 1.1], and the point error, the
RMS error of the points over the mean label per view and albedo, averaged. Label noise puts a
floor under the point error, the same for every network, so only differences between
networks count. Neither figure ranks networks as the quality tables do (training/EXPERIMENTS.md, "View
points of the validation volumes"): a screen, not a way to choose a checkpoint.

--by-thickness splits each view's points into quintiles of their descriptor's summed density
features (thin to thick) and prints r at albedo 1 per quintile, with each quintile's share of
the view's label: a network that is right on average can still be too bright where the medium
is thin and too dark where it is thick (training/EXPERIMENTS.md, "Thin too bright, thick too dark").
"""

import argparse
import os

import jax
import jax.numpy as jnp
import numpy as np
from safetensors.numpy import load_file

from . import data, model

ALBEDOS = (0.8, 0.9, 1.0)


class ViewSet:
    """The points of a --label-points directory with their labels at ALBEDOS, grouped by view
    (shard and g): `descriptor` [n, 578], `label` [len(ALBEDOS), n], `view` [n] (the group
    index of each point) and `names` (the shard's file and the g, per group)."""

    def __init__(self, paths, every=1):
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        shards, _ = data.load_manifests(paths)
        ds, labels, views, self.names = [], [], [], []
        for s in shards:
            d, o = data.read_shard(s["path"])
            d, o = d[::every], o[::every]
            for g in np.unique(d[:, 576]):
                m = d[:, 576] == g
                ds.append(d[m])
                n = int(m.sum())
                labels.append([data.s_ms_at(o[m], np.full(n, a, np.float32)) for a in ALBEDOS])
                views.append(np.full(n, len(self.names)))
                self.names.append(f"{os.path.splitext(s['file'])[0]} (g {g:.3f})")
        if not ds:
            raise ValueError(f"{paths}: no view points")
        self.descriptor = np.concatenate(ds)
        self.label = np.concatenate([np.asarray(x) for x in labels], axis=1)
        self.view = np.concatenate(views)
        sums = np.stack([np.bincount(self.view, weights=lab, minlength=len(self.names))
                         for lab in self.label])
        if (sums <= 0).any():
            bad = self.names[int(np.argwhere(sums <= 0)[0][1])]
            raise ValueError(f"{paths}: view {bad} has no light to compare with (labels sum to 0)")
        self.label_sums = sums

    @property
    def points(self):
        return self.descriptor.shape[0]


@jax.jit
def _predict_albedos(p, d):
    f, pool = model.features(p, d)
    return jnp.stack([model.decode(model.albedo_stage(p, f, pool, d, jnp.full(d.shape[0], a)),
                                   a) for a in ALBEDOS])


def predict(params, views, batch=4096):
    """The network's multiple scattering at every point of `views`, per albedo of ALBEDOS:
    [len(ALBEDOS), points]."""
    return np.concatenate([np.asarray(_predict_albedos(params, jnp.asarray(
        views.descriptor[i:i + batch]))) for i in range(0, views.points, batch)], axis=1)


def ratios(pred, views):
    """From `predict`'s array: per albedo (rows, ALBEDOS) and view (columns), mean prediction /
    mean label, and the points' RMS error over the mean label (label noise adds a floor to it,
    the same for every network)."""
    n = np.bincount(views.view, minlength=len(views.names))
    sums = np.stack([np.bincount(views.view, weights=p, minlength=len(views.names))
                     for p in pred])
    sq = np.stack([np.bincount(views.view, weights=(p - lab) ** 2, minlength=len(views.names))
                   for p, lab in zip(pred, views.label)])
    return sums / views.label_sums, np.sqrt(sq / n) / (views.label_sums / n)


def thickness_ratios(pred, views, bins=5):
    """From `predict`'s array: per view (rows) and quintile (columns, `bins` of them) of the
    points' summed density features, thin to thick, mean prediction / mean label at albedo 1,
    and the quintile's share of the view's label (the shares weight the ratios back to the
    view's own)."""
    one = ALBEDOS.index(1.0)
    pred, label = pred[one], views.label[one]
    thickness = views.descriptor[:, :model.POINTS].sum(axis=1)
    r = np.zeros((len(views.names), bins))
    share = np.zeros_like(r)
    for v in range(len(views.names)):
        m = views.view == v
        edges = np.quantile(thickness[m], np.linspace(0, 1, bins + 1)[1:-1])
        b = np.searchsorted(edges, thickness[m])
        lab = np.bincount(b, weights=label[m], minlength=bins)
        r[v] = np.bincount(b, weights=pred[m], minlength=bins) / np.maximum(lab, 1e-30)
        share[v] = lab / lab.sum()
    return r, share


def score(r, e):
    """From `ratios`' two arrays: (RMS of ln(mean prediction / mean label) over views and
    ALBEDOS, the number of pairs outside [0.9, 1.1], the number of pairs, the mean relative
    point error)."""
    return (float(np.sqrt(np.mean(np.log(r) ** 2))), int(((r < 0.9) | (r > 1.1)).sum()), r.size,
            float(e.mean()))


def main(argv=None):
    p = argparse.ArgumentParser(prog="mrpnn_train.views", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, help="--label-points directories")
    p.add_argument("--weights", nargs="+", required=True, help="safetensors weights")
    p.add_argument("--every", type=int, default=1, help="use every N-th point of each shard")
    p.add_argument("--worst", type=int, default=5, help="also list the N worst views")
    p.add_argument("--by-thickness", action="store_true",
                   help="also print each view's ratio at albedo 1 per quintile of thickness")
    a = p.parse_args(argv)
    try:
        views = ViewSet(a.data, a.every)
    except ValueError as e:
        raise SystemExit(f"error: {e}")
    print(f"{len(views.names)} views, {views.points} points; score = RMS of ln(prediction / "
          f"label) over views x albedos {ALBEDOS}")
    for w in a.weights:
        params = {n: jnp.asarray(v) for n, v in load_file(w).items()}
        pred = predict(params, views)
        r, e = ratios(pred, views)
        r = np.maximum(r, 1e-6)
        rms, out, pairs, err = score(r, e)
        print(f"{w}: score {rms:.4f}; {out} of {pairs} outside [0.9, 1.1]; point error {err:.4f}")
        worst = np.argsort(-np.abs(np.log(r)).max(axis=0))[:a.worst]
        for v in worst:
            print(f"  {views.names[v]}: " + ", ".join(f"{x:.3f}" for x in r[:, v]))
        if a.by_thickness:
            tr, share = thickness_ratios(pred, views)
            for v, name in enumerate(views.names):
                print(f"  {name} at albedo 1, thin to thick: "
                      + " ".join(f"{x:.3f}" for x in tr[v]) + " (label share "
                      + " ".join(f"{x:.3f}" for x in share[v]) + ")")


if __name__ == "__main__":
    main()
