"""Training throughput: samples per second of the trainer's own loop (shard stream, window
upload, optimizer step with its gather and labels) per batch size, the median of several timed
windows, as ratios to the first batch size.

    training/.venv/bin/python -m mrpnn_train.bench --data DATA_DIR [--batches 64 1024]

Pin it to one core (`taskset -c 0`) to compare with the per-core figures of training/EXPERIMENTS.md. The
weights are a random init and nothing is written. `--stream-only` times the batches' making
alone (stream and upload): the most the loop can reach on any accelerator, since one core
makes every batch.
"""

import argparse
import statistics
import sys
import time

import numpy as np

from . import data, model, train
from .adabound import adabound


def parse_args(argv):
    p = argparse.ArgumentParser(prog="mrpnn_train.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, help="gen-data directories (merged)")
    p.add_argument("--batches", nargs="+", type=int, default=[64, 1024],
                   help="batch sizes; the first is the baseline of the ratios")
    p.add_argument("--repeats", type=int, default=5, help="timed windows per batch size")
    p.add_argument("--seconds", type=float, default=10.0, help="length of one timed window")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--stream-only", action="store_true",
                   help="time the batches' making alone, without the optimizer step")
    return p.parse_args(argv)


def samples(stream, batch):
    """The trainer's step arguments (window descriptors, window orders, rows, albedos) batch
    by batch, endlessly; `stream()` gives the windows, on the device."""
    while True:
        made = 0
        for d, o, rows, alb in stream():
            for i in range(0, rows.shape[0] - batch + 1, batch):
                made += 1
                yield d, o, rows[i:i + batch], alb[i:i + batch]
        if not made:
            sys.exit(f"error: batch {batch} is larger than every window's samples")


def main(argv=None):
    a = parse_args(argv)
    if a.repeats < 1 or a.seconds <= 0 or any(b < 1 for b in a.batches):
        sys.exit("error: --repeats, --seconds and every --batches value must be positive")
    if len(set(a.batches)) != len(a.batches):
        sys.exit(f"error: --batches lists a size twice: {a.batches}")
    try:
        shards, configs = data.load_manifests(a.data)
    except ValueError as e:
        sys.exit(f"error: {e}")
    shards = [s for s in shards if s["split"] == "train"]
    if not shards:
        sys.exit("error: no training shards in --data")
    rng = np.random.default_rng(a.seed)

    def stream():
        # The draws of the H1/I recipes (training/EXPERIMENTS.md): ~20 samples per labelled point.
        return train.device_windows(
            data.stream(shards, rng, 16, 4, 0, 0.25, 48, 96, 4, data.ALBEDO_MIN, 0.9), 16,
            shards, configs)

    opt = adabound(lr=1e-3, final_lr=0.1)
    step = train.make_step(opt)
    rates = {}
    total = len(a.batches) * a.repeats * a.seconds
    started = time.time()
    for k, b in enumerate(a.batches):
        params = model.init_params(a.seed, output_bias=0.5)
        state = opt.init(params)
        it = samples(stream, b)
        for _ in range(3):  # compile and warm up
            params, state, loss = step(params, state, *next(it), np.float32(1.0))
        loss.block_until_ready()
        window = []
        for r in range(a.repeats):
            n, t0 = 0, time.time()
            while time.time() - t0 < a.seconds:
                if a.stream_only:
                    next(it)
                else:
                    params, state, loss = step(params, state, *next(it), np.float32(1.0))
                n += b
            loss.block_until_ready()
            window.append(n / (time.time() - t0))
            done = (k * a.repeats + r + 1) * a.seconds
            eta = (time.time() - started) / done * (total - done)
            print(f"batch {b}, window {r + 1}/{a.repeats}: {window[-1]:,.0f} samples/s "
                  f"(ETA {eta / 60:.1f} min)", flush=True)
        rates[b] = statistics.median(window)
    base = rates[a.batches[0]]
    print("batch | samples/s (median) | x batch " + str(a.batches[0]))
    for b in a.batches:
        print(f"{b} | {rates[b]:,.0f} | {rates[b] / base:.2f}")


if __name__ == "__main__":
    main()
