# SPDX-License-Identifier: MIT
"""The per-tick lengths trace that the step benches share.

File format (text, one tick per line, '#' comments):
    t_us boom stick bucket tip_x tip_y
lengths are pin-to-pin cylinder lengths in metres, tip_* the true tooth tip
(NaN where unknown). tests/bench/bench_replay_steps.c reads the same file, so
the C tracker and the Python alternatives step through identical samples.

`python3 lengths_trace.py OUT` writes the bench trace: dig cycles at the
configured rate whose top curls the bucket back into the bucket toggle
(sigma below sigma_t), with 0.1 mm quantisation and 0.2 mm noise so that it
exercises Algorithm 3 the way a real sensor does.
"""
import argparse
import sys

import numpy as np

import linkage_np


def write(path, t_us, lengths, tips):
    with open(path, "w") as f:
        f.write("# t_us boom stick bucket tip_x tip_y\n")
        for t, L, p in zip(t_us, lengths, tips):
            f.write(f"{int(t)} {L[0]:.6f} {L[1]:.6f} {L[2]:.6f} {p[0]:.6f} {p[1]:.6f}\n")


def read(path):
    rows = np.loadtxt(path, comments="#", ndmin=2)
    return rows[:, 0].astype(np.int64), rows[:, 1:4], rows[:, 4:6]


def dig_cycles(model, rate_hz, seconds, period_s=20.0, seed=1,
               noise_m=0.2e-3, quantum_m=0.1e-3, toggle_rot=1.16):
    """Boom, stick and bucket rotations (rad, from the pin pose) of a dig
    cycle: crowd and hoist, then curl the bucket back near the toggle at the
    top, then dump. toggle_rot puts sigma near 0.05 on the reference machine
    (the toggle itself is at about 1.2 rad)."""
    n = int(round(seconds * rate_hz))
    t = np.arange(n) / rate_hz
    ph = 2 * np.pi * t / period_s
    boom = -0.25 + 0.30 * (0.5 - 0.5 * np.cos(ph))
    stick = 0.40 * np.sin(ph)
    # The bucket dwells near the toggle at the top of the cycle.
    bucket = -0.3 + (toggle_rot + 0.3) * (0.5 - 0.5 * np.cos(ph)) ** 2
    rng = np.random.default_rng(seed)
    lengths = np.empty((n, 3))
    tips = np.empty((n, 2))
    for i in range(n):
        lengths[i], tips[i] = model.pose_lengths(boom[i], stick[i], bucket[i])
    lengths += rng.normal(0.0, noise_m, lengths.shape)
    lengths = np.round(lengths / quantum_m) * quantum_m
    t_us = np.floor(np.arange(n) * 1e6 / rate_hz).astype(np.int64)
    return t_us, lengths, tips


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--config", default="etc/reference-machine.ini")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    pins, _, tracker = linkage_np.load_config(a.config)
    model = linkage_np.Model(pins)
    t_us, lengths, tips = dig_cycles(model, tracker["rate_hz"], a.seconds, seed=a.seed)
    write(a.out, t_us, lengths, tips)
    return 0


if __name__ == "__main__":
    sys.exit(main())
