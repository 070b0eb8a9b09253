"""Train the network on gen-data shards and export safetensors weights.

    training/.venv/bin/python -m mrpnn_train.train --data DATA_DIR --out weights.safetensors

Training shards are the manifest's 'train' split, validation the 'validation' split (split by
volume). Loss: MSE on ln(S / albedo^4 + 1) (algorithm.md section 7), taken before the output ReLU;
AdaBound, lr 1e-3, final lr 0.1, batch 64 (the paper's settings). The weights with the best validation loss are exported.
"""

import argparse
import glob
import json
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax
from safetensors.numpy import load_file, save_file

from . import data, model
from .adabound import adabound


def parse_args(argv):
    p = argparse.ArgumentParser(prog="mrpnn_train.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, help="gen-data directories (merged)")
    p.add_argument("--out", required=True, help="exported weights (.safetensors)")
    p.add_argument("--force", action="store_true", help="overwrite --out and --report")
    p.add_argument("--steps", type=int, default=200_000, help="optimizer steps (upper bound)")
    p.add_argument("--minutes", type=float, default=None, help="stop after this wall time")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--final-lr", type=float, default=0.1)
    p.add_argument("--decay-start", type=float, default=1.0,
                   help="fraction of the run (steps or minutes, whichever ends it first) after "
                        "which both learning rates follow a cosine down to 1%% at its end; "
                        "1 = constant")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--val-every", type=int, default=2000, help="steps between validations")
    p.add_argument("--val-limit", type=int, default=20_000, help="validation points used")
    p.add_argument("--albedos-per-point", type=int, default=4,
                   help="albedo draws per labelled point per pass over the data")
    p.add_argument("--high-g-draws", type=int, default=0,
                   help=f"extra albedo draws per pass for points with g >= {data.HIGH_G} (the "
                        "clouds' regime, where the network fits worst)")
    p.add_argument("--high-order-draws", type=int, default=0,
                   help="extra albedo draws per pass for points whose label S(0.9) / S(1) is "
                        f"below {data.HIGH_ORDER} (light carried by high collision orders: "
                        "their targets are small, so the loss barely sees their relative error); "
                        "the validation set draws them as often")
    p.add_argument("--steepest-draws", type=int, default=0,
                   help="extra albedo draws per pass, on top of --high-order-draws, for points "
                        f"whose S(0.9) / S(1) is below {data.STEEPEST} (mean collision order "
                        "~100-160: what deep-shadow pixels see); the validation set draws them "
                        "as often")
    p.add_argument("--dense-draws", type=int, default=0,
                   help="extra albedo draws per pass for every point of a shard whose density "
                        f"scale is at least {data.DENSE:g} (dense media, where quality tables and "
                        "the viewer render and networks fit 2-11%% dark at albedo 1); the "
                        "validation set draws them as often")
    p.add_argument("--steep-albedo-max", type=float, default=1.0,
                   help="highest albedo of the --high-order-draws and --steepest-draws (law "
                        "a = max - (max - min) u^2, none at exactly 1 when below 1): they then "
                        "weigh how steeply those labels fall with albedo, not their level at 1, "
                        "which the other draws carry; the validation set draws them alike")
    p.add_argument("--albedo-one", type=float, default=0.25,
                   help="fraction of training samples drawn at albedo exactly 1 (the rest: "
                        "a = 1 - 0.95 u^2); validation always uses the plain law")
    p.add_argument("--albedo-min", type=float, default=data.ALBEDO_MIN,
                   help="lowest albedo of the law a = 1 - (1 - min) u^2, in training and "
                        "validation alike (below ~0.3 multiple scattering is a few %% of a "
                        "pixel, yet those samples carry most of the loss)")
    p.add_argument("--window", type=int, default=16, help="shards held in memory at once")
    p.add_argument("--init", default=None,
                   help="start from these weights (.safetensors) instead of a random init; "
                        "the export is then the best checkpoint after step 0")
    p.add_argument("--checkpoint-every", type=int, default=0,
                   help="also save the weights every N steps beside --out, as "
                        "OUT-stepN.safetensors (to choose among them by rendering: training/EXPERIMENTS.md, "
                        "\"View points of the validation volumes\"); 0 = none")
    p.add_argument("--report", default=None, help="write a JSON training report here")
    p.add_argument("--parity", default=None,
                   help="write validation descriptors with the exported model's outputs here "
                        "(safetensors), for the Rust parity test")
    return p.parse_args(argv)


def refuse_overwrite(path, force):
    if path and os.path.exists(path) and not force:
        sys.exit(f"error: {path} exists; pass --force to overwrite it")


# The `format` metadata of every file this trainer writes.
FORMAT = "mrpnn weights, layout of algorithm.md section 5"


def checkpoint_path(out, step):
    """Where --checkpoint-every saves step `step`: beside `out`, OUT-stepN.safetensors."""
    stem, ext = os.path.splitext(out)
    return f"{stem}-step{step}{ext or '.safetensors'}"


def export(params, path, meta):
    tensors = {k: np.asarray(v, dtype=np.float32) for k, v in params.items()}
    tmp = path + ".partial"
    save_file(tensors, tmp, metadata={k: str(v) for k, v in meta.items()})
    os.replace(tmp, path)


def make_step(opt):
    """The jitted optimizer step (params, state, window descriptors, window orders, rows,
    albedos, lr scale) -> (params, state, batch loss) of optax optimizer `opt`: the batch is
    rows `rows` of the window (`device_windows`) at albedos `albedos`, its labels computed in
    the step (`model.s_ms`), so that each step moves only 8 bytes a sample to the device."""

    # The loss sees the output layer before its ReLU (inference keeps it). Through the ReLU, a
    # point whose pre-activation went negative gets no gradient and stays predicted at 0: the
    # network shipped on 2026-12-14 output exactly 0 at 27% of its dense training points.
    # Without it the loss pulls them back; since targets are >= 0, ReLU(y) is never farther
    # from a target than y, so the inference error is at most the training error.
    def loss_fn(p, d, alb, s):
        y = model.predict(p, d, alb, output_relu=False)
        return jnp.mean((y - model.target(s, alb)) ** 2)

    @jax.jit
    def step(p, st, d_window, o_window, rows, alb, lr_scale):
        d = d_window[rows]
        s = model.s_ms(o_window[rows], alb)
        loss, g = jax.value_and_grad(loss_fn)(p, d, alb, s)
        upd, st = opt.update(g, st, p)
        # Scaling AdaBound's update scales lr and final lr (and so its bounds) together.
        upd = jax.tree_util.tree_map(lambda u: u * lr_scale, upd)
        return optax.apply_updates(p, upd), st, loss

    return step


def device_windows(windows, window, shards, configs):
    """The `data.stream` windows `windows` (of `window` shards of `shards` each) with their
    descriptors and orders on the device, zero-padded to one shape for all of them (so the
    step compiles once): yields (descriptors, orders, rows, albedo), the last two on the
    host. `configs` are the manifests' settings (their `max_orders`)."""
    capacity = window * max(s["points"] for s in shards)
    width = max(int(c["max_orders"]) for c in configs)
    for d, o, rows, alb in windows:
        if d.shape[0] > capacity or o.shape[1] > width:
            raise ValueError(f"a window of {d.shape[0]} points and {o.shape[1]} orders exceeds "
                             f"the manifests' {capacity} and {width}")
        d_pad = np.zeros((capacity, d.shape[1]), np.float32)
        d_pad[: d.shape[0]] = d
        o_pad = np.zeros((capacity, width), np.float32)
        o_pad[: o.shape[0], : o.shape[1]] = o
        yield jax.device_put(d_pad), jax.device_put(o_pad), rows, alb


def main(argv=None):
    a = parse_args(argv)
    refuse_overwrite(a.out, a.force)
    refuse_overwrite(a.report, a.force)
    refuse_overwrite(a.parity, a.force)
    if a.batch < 1 or a.steps < 1:
        sys.exit("error: --batch and --steps must be >= 1")
    if a.checkpoint_every < 0:
        sys.exit(f"error: --checkpoint-every must be >= 0, got {a.checkpoint_every}")
    if a.checkpoint_every:
        # Checked before training: a run must not stop on an old checkpoint an hour in.
        old = glob.glob(checkpoint_path(glob.escape(a.out), "*"))
        if old and not a.force:
            sys.exit(f"error: {sorted(old)[0]} exists (a checkpoint of an earlier run); pass "
                     "--force to overwrite such files")
    for flag in ("high_g_draws", "high_order_draws", "steepest_draws", "dense_draws"):
        if getattr(a, flag) < 0:
            sys.exit(f"error: --{flag.replace('_', '-')} must be >= 0, got {getattr(a, flag)}")
    if a.albedos_per_point < 1:
        sys.exit("error: --albedos-per-point must be >= 1")
    if not 0.0 < a.albedo_min <= 1.0:
        sys.exit(f"error: --albedo-min must be in (0, 1], got {a.albedo_min}")
    if not a.albedo_min <= a.steep_albedo_max <= 1.0:
        sys.exit(f"error: --steep-albedo-max must be in [--albedo-min, 1], got "
                 f"{a.steep_albedo_max}")
    if not 0.0 <= a.decay_start <= 1.0:
        sys.exit(f"error: --decay-start must be in [0, 1], got {a.decay_start}")
    try:
        shards, configs = data.load_manifests(a.data)
    except ValueError as e:
        sys.exit(f"error: {e}")
    train = [s for s in shards if s["split"] == "train"]
    val = [s for s in shards if s["split"] == "validation"]
    if not train or not val:
        sys.exit(f"error: need both train and validation shards; found {len(train)} train, "
                 f"{len(val)} validation (validation volumes are listed in "
                 "crates/datagen/src/volumes.rs)")
    n_train = sum(s["points"] for s in train)
    val_d, val_a, val_s = data.fixed_set(val, a.seed + 1000, a.val_limit,
                                         high_order_draws=a.high_order_draws,
                                         steepest_draws=a.steepest_draws,
                                         dense_draws=a.dense_draws,
                                         albedo_min=a.albedo_min,
                                         steep_albedo_max=a.steep_albedo_max)
    val_t = np.asarray(model.target(val_s, val_a))
    # The paper's loss (algorithm.md section 7) is dominated by albedos below 0.3; the clouds live at albedo ~1, so the
    # log prints that fit too (it does not choose the exported weights).
    one_d, one_a, one_s = data.fixed_set(val, a.seed + 1000, a.val_limit, albedo=1.0)
    params = model.init_params(a.seed, output_bias=float(np.mean(val_t)))
    if a.init:
        loaded = load_file(a.init)
        if set(loaded) != set(params) or any(loaded[k].shape != params[k].shape for k in params):
            sys.exit(f"error: {a.init} does not hold the network of algorithm.md section 5")
        params = {k: jnp.asarray(loaded[k]) for k in params}
    count = model.parameter_count(params)
    print(f"parameters: {count:,}", flush=True)
    if count != model.PARAMETER_COUNT:
        sys.exit(f"error: {count} parameters, crates/nn says {model.PARAMETER_COUNT}")
    print(f"devices: {jax.devices()}; train: {len(train)} shards, {n_train} points "
          f"(x{a.albedos_per_point} albedos per pass); validation: {len(val)} shards, "
          f"{val_d.shape[0]} points", flush=True)

    opt = adabound(lr=a.lr, final_lr=a.final_lr)
    opt_state = opt.init(params)

    step = make_step(opt)

    def lr_scale(progress):
        if progress <= a.decay_start:
            return 1.0
        x = (progress - a.decay_start) / max(1.0 - a.decay_start, 1e-9)
        return 0.01 + 0.99 * 0.5 * (1.0 + np.cos(np.pi * min(x, 1.0)))

    @jax.jit
    def val_loss_batch(p, d, alb, s):
        return jnp.sum((model.predict(p, d, alb) - model.target(s, alb)) ** 2)

    def validate(p, d=val_d, alb=val_a, s=val_s):
        total, vb = 0.0, 4096
        for i in range(0, d.shape[0], vb):
            total += float(val_loss_batch(p, d[i:i + vb], alb[i:i + vb], s[i:i + vb]))
        return total / d.shape[0]

    rng = np.random.default_rng(a.seed)
    v0 = validate(params)
    # A fine-tune (--init) exports the best weights it made, never the init itself: with other
    # draws than the init was trained on, the init can score best on validation for a long
    # while and the run would export nothing new.
    best = (float("inf") if a.init else v0, 0, params)
    print(f"step 0: validation loss {v0:.5f}", flush=True)
    started = time.time()
    steps, passes, running, history = 0, 0, [], []
    deadline = started + 60 * a.minutes if a.minutes else None
    done = False
    while not done:
        passes += 1
        steps_before = steps
        windows = data.stream(train, rng, a.window, a.albedos_per_point, a.high_g_draws,
                              a.albedo_one, a.high_order_draws, a.steepest_draws, a.dense_draws,
                              a.albedo_min, a.steep_albedo_max)
        for d, o, rows, alb in device_windows(windows, a.window, train, configs):
            for i in range(0, rows.shape[0] - a.batch + 1, a.batch):
                progress = steps / a.steps
                if deadline:
                    progress = max(progress, (time.time() - started) / (deadline - started))
                scale = lr_scale(progress)
                params, opt_state, loss = step(params, opt_state, d, o, rows[i:i + a.batch],
                                               alb[i:i + a.batch], np.float32(scale))
                running.append(loss)
                steps += 1
                if a.checkpoint_every and steps % a.checkpoint_every == 0:
                    export(params, checkpoint_path(a.out, steps),
                           dict(format=FORMAT, step=steps, init=a.init or "random", seed=a.seed))
                if steps % a.val_every == 0 or steps == a.steps:
                    v = validate(params)
                    v1 = validate(params, one_d, one_a, one_s)
                    tl = float(np.mean(np.asarray(running)))
                    running = []
                    el = time.time() - started
                    rate = steps * a.batch / el
                    left = (a.steps - steps) * a.batch / rate
                    if deadline:
                        left = min(left, deadline - time.time())
                    mark = ""
                    if v < best[0]:
                        best = (v, steps, params)
                        mark = " (best)"
                    history.append(dict(step=steps, train_loss=tl, val_loss=v,
                                        val_loss_albedo_one=v1, lr_scale=scale, seconds=el))
                    print(f"step {steps}/{a.steps} pass {passes}: train {tl:.5f} "
                          f"validation {v:.5f}{mark} (albedo 1: {v1:.5f}); lr x{scale:.3f}; "
                          f"{rate:,.0f} samples/s, "
                          f"ETA {max(left, 0) / 60:.1f} min", flush=True)
                if steps >= a.steps or (deadline and time.time() > deadline):
                    done = True
                    break
            if done:
                break
        if steps == steps_before:
            sys.exit(f"error: --batch {a.batch} is larger than every window's samples (fewer "
                     "shards in --data, or a smaller --batch)")
    if not history or history[-1]["step"] != steps:
        v = validate(params)
        if v < best[0]:
            best = (v, steps, params)
        history.append(dict(step=steps, val_loss=v, seconds=time.time() - started))
    val_loss, best_step, params = best
    seconds = time.time() - started
    meta = dict(format=FORMAT, steps=steps,
                init=a.init or "random", best_step=best_step, validation_loss=f"{val_loss:.6f}",
                train_points=n_train, batch=a.batch, seed=a.seed)
    export(params, a.out, meta)
    print(f"exported {a.out}: step {best_step} of {steps}, validation loss {val_loss:.5f}, "
          f"{seconds / 60:.1f} min", flush=True)
    if a.parity:
        n = min(256, val_d.shape[0])
        y = np.asarray(model.predict(params, val_d[:n], val_a[:n]))
        s = np.asarray(model.decode(y, val_a[:n]))
        save_file({"descriptor": val_d[:n], "albedo": val_a[:n], "yhat": y.astype(np.float32),
                   "s_ms": s.astype(np.float32)}, a.parity)
    if a.report:
        with open(a.report, "w") as f:
            json.dump(dict(meta, seconds=seconds, passes=passes, history=history,
                           train_shards=len(train), validation_shards=len(val),
                           validation_points=int(val_d.shape[0]),
                           devices=str(jax.devices())), f, indent=1)


if __name__ == "__main__":
    main()
