"""Issue 15, the input side, in replay on randomized traces.

Each test runs the fixed seeds SEEDS (outside the other suites' ranges),
makes traces with the harness's
generator (tools/tracegen, tools/bucketsim), replays them through
build/bucketd --replay and judges every BucketTip frame against the
truth at the samples its tick could know of: for each cylinder the true
(noise-free) length at the time of its newest sample delivered by the
tick, assembled exactly on the generator's geometry. That is what an exact
tracker with no lag of its own would report, so a held sample (a frame
withheld by the speed rule, a silent sensor) shows as error.

- fast-dump: the bucket cylinder moves faster than [sensors] max_speed
  during each dump. Every Valid output, flagged or not, stays within
  FAST_DUMP_TIP_MAX_M (measured 18.6-21.1 mm on SEEDS; 200-240 mm before the speed
  rule held and confirmed fast frames),
  the motion is counted as real (fast_motion in --stats) and nothing of
  it is rejected as too fast.
- silent: each sensor in turn falls silent for 0.2 s while the arm moves.
  Every output without a flag (Valid=1, Stale=0, Distorted=0) is within
  the accuracy of normal tracking: the worst error on the normal scenario
  with the same seed plus UNFLAGGED_MARGIN_M, both judged against the
  truth at the tick time (an output whose inputs are late must say so, so
  here the age of the inputs is charged; on SEEDS normal tracking
  measures 9.7-12.6 mm this way and the silent runs' unflagged outputs
  9.3-12.1 mm; a silent sensor unflagged gave 50-75 mm before the overdue
  rule).
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BUCKETD = ROOT / os.environ.get("BUILD", "build") / "bucketd"
TRACEGEN = ROOT / "tools" / "tracegen"
CONFIG = ROOT / "etc" / "reference-machine.ini"
sys.path.insert(0, str(ROOT / "tools"))

from bucketsim import compare, trace  # noqa: E402
from bucketsim.geometry import Geometry, Machine, load_machine  # noqa: E402

# Through a fast dump, the goal for the tip error (m).
FAST_DUMP_TIP_MAX_M = 0.030
# What an unflagged output may add to normal tracking's worst error (m):
# the two runs draw the noise alike but not the same path, and the
# unflagged outputs of the silent runs measure 0.4-0.6 mm below the normal
# runs' worst.
UNFLAGGED_MARGIN_M = 0.002
TRUTH_RATE_HZ = 2000  # fine enough to interpolate the truth at sample times
# Fixed seeds, so that the limits above are judged on the draws they were
# measured on (docs/testing.md); a failure is reproduced with
# tools/tracegen --seed.
SEEDS = (150101, 150102, 150103)


def _seeds():
    return SEEDS


def _trace(tmp, scenario, seed):
    log = tmp / f"{scenario}-{seed}.log"
    subprocess.run([str(TRACEGEN), "--config", str(CONFIG), "--scenario", scenario,
                    "--seed", str(seed), "--truth-rate", str(TRUTH_RATE_HZ), "-o", str(log)],
                   check=True, capture_output=True)
    return log


def _replay(log):
    r = subprocess.run([str(BUCKETD), "-c", str(CONFIG), "--replay", str(log), "--stats"],
                       capture_output=True, text=True, check=True)
    out = log.with_suffix(".out")
    out.write_text(r.stdout)
    return compare.Outputs.from_log(out), r.stderr


def _reference(log, ticks):
    """Tip (x, y) an exact tracker would report at each tick time, from the
    newest sample of each cylinder delivered by then (NaN before the
    first)."""
    truth = trace.read_truth(trace.sidecar(str(log), ".truth.csv"))
    db = trace.load_dbc()
    ids = {db.get_message_by_name(n).frame_id: c for c, n in enumerate(trace.MESSAGES.values())}
    times = {c: [] for c in range(3)}
    for m in compare.read_log(log):
        c = ids.get(m.arbitration_id)
        if c is not None and m.dlc == 8:
            times[c].append(m.timestamp)
    m = load_machine(str(CONFIG))
    g = Geometry(Machine(m.name, m.pins, m.retracted, m.stroke, m.rate_hz,
                         m.boom_foot_height, m.boom_foot_ahead_of_swing))
    cols = ("boom_stroke", "stick_stroke", "bucket_stroke")
    L = np.zeros((len(ticks), 3))
    known = np.ones(len(ticks), bool)
    for c in range(3):
        st = np.array(times[c])
        j = np.searchsorted(st, ticks + 1e-7, side="right") - 1
        known &= j >= 0
        when = st[np.maximum(j, 0)]
        L[:, c] = np.interp(when, truth["time"], truth[cols[c]]) + m.retracted[c]
    boom, stick, bucket = g.solve(L)
    p, _ = g.pose(boom, stick, bucket)
    x = np.where(known, p["t"][:, 0], np.nan)
    y = np.where(known, p["t"][:, 1], np.nan)
    return x, y


def _tip_errors(log, outputs, at="samples"):
    """Tip errors of every BucketTip frame, against the truth at the
    samples its tick could know of (at="samples") or at its tick time
    (at="tick", which charges the output for the age of its inputs)."""
    tip = outputs.table("BucketTip")
    if at == "samples":
        rx, ry = _reference(log, tip["t"])
    else:
        truth = trace.read_truth(trace.sidecar(str(log), ".truth.csv"))
        rx = np.interp(tip["t"], truth["time"], truth["tip_x"])
        ry = np.interp(tip["t"], truth["time"], truth["tip_y"])
    err = np.hypot(tip["TipX"] - rx, tip["TipY"] - ry)
    ok = np.isfinite(err)
    return {k: v[ok] for k, v in tip.items()} | {"err": err[ok]}


def _stat(stderr, name):
    m = re.search(rf"\b{name}\s+(\d+)", stderr)
    assert m, f"--stats has no {name}:\n{stderr}"
    return int(m.group(1))


def test_fast_dump_tracked(tmp_path):
    for seed in _seeds():
        log = _trace(tmp_path, "fast-dump", seed)
        out, stats = _replay(log)
        e = _tip_errors(log, out)
        valid = e["Valid"] == 1
        worst = float(e["err"][valid].max())
        flagged = float(np.mean(e["Stale"][valid] == 1))
        print(f"fast-dump seed {seed}: {int(valid.sum())} valid tips, worst {worst * 1e3:.1f} mm, "
              f"{flagged:.1%} flagged Stale, fast_motion {_stat(stats, 'fast_motion')}, "
              f"too_fast {_stat(stats, 'too_fast')}")
        assert valid.mean() > 0.99
        assert worst <= FAST_DUMP_TIP_MAX_M, f"seed {seed}: {worst * 1e3:.1f} mm"
        # one event per dump at least, and no real motion refused
        assert _stat(stats, "fast_motion") >= 1
        assert _stat(stats, "too_fast") == 0


def test_silent_sensor_unflagged_as_good_as_normal(tmp_path):
    for seed in _seeds():
        blog = _trace(tmp_path, "normal", seed)
        base = _tip_errors(blog, _replay(blog)[0], at="tick")
        clean = (base["Valid"] == 1) & (base["Stale"] == 0)
        limit = float(base["err"][clean].max()) + UNFLAGGED_MARGIN_M
        log = _trace(tmp_path, "silent", seed)
        e = _tip_errors(log, _replay(log)[0], at="tick")
        unflagged = (e["Valid"] == 1) & (e["Stale"] == 0) & (e["Distorted"] == 0)
        worst = float(e["err"][unflagged].max())
        stale = int(np.sum(e["Stale"] == 1))
        print(f"silent seed {seed}: normal worst {limit * 1e3 - UNFLAGGED_MARGIN_M * 1e3:.1f} mm, "
              f"limit {limit * 1e3:.1f} mm, unflagged worst {worst * 1e3:.1f} mm, {stale} Stale tips")
        assert stale > 0
        assert worst <= limit, f"seed {seed}: {worst * 1e3:.1f} mm > {limit * 1e3:.1f} mm"
