"""The undistorted output stage against the generator's truth, on members
of the randomized evaluation family (bucketsim.family) through the bucket
toggle.

Each member is generated (tools/tracegen --family) and replayed by
build/bucketd (or $BUCKETD) with the undistorted output; every number is
taken from bucketd's output frames against the truth CSV, by the figures
harness's own metrics (tools/figures/metrics.py). Besides the maximum
and the RMS, two measures that tell a smoother that lags from one that
does not, since a lag costs little at the maximum (the error peaks where
the bucket sits at the toggle) but shows wherever the tip moves:

  - the RMS on the moving ticks (true tip faster than 1 cm/s);
  - the lag: the mean error along the tip's direction of travel on the
    moving ticks, negative when the output is behind the truth.

The limits are 1.5 times the worst these members measure (MEASURED);
the members use seeds of neither the evaluation nor the tuning range of
the family. A plain mean over smoothing_window in place of the stage's
line fit (src/undistort.c, hist_smooth) lags by half the window: on these
members it gave 8 to 22 mm RMS on the moving ticks and 4 to 11 mm of lag.
"""

import os
import sys

import pytest

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))

from bucketsim import ini  # noqa: E402
from figures import runner  # noqa: E402

BUCKETD = os.environ.get("BUCKETD", os.path.join(REPO, "build", "bucketd"))
CONFIG = os.path.join(REPO, "etc", "reference-machine.ini")
PLACE = "bucket-toggle-curled"
# Fast and slow approaches, reversals short of the toggle and at it,
# holds from 0.25 to 2.4 s (their draws: tracegen --family writes them to
# the .meta.json).
SEEDS = (950001, 950003, 950004, 950009, 950012, 950014)

# The worst of SEEDS (undistorted output, the stage's filter), m, as
# what the limits are made of (docs/testing.md).
MEASURED = {"max": 0.0719, "rms": 0.0063, "rms_moving": 0.0061, "lag": 0.0021}
MARGIN = 1.5
LIMITS = {k: v * MARGIN for k, v in MEASURED.items()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
	assert os.access(BUCKETD, os.X_OK), f"{BUCKETD} missing: make test-py builds it first"
	env = runner.Env(str(tmp_path_factory.mktemp("output-stage")), BUCKETD, CONFIG)
	sigma_t = ini.read(CONFIG).number("tracker", "sigma_threshold", 0.15)
	out = {}
	for s in SEEDS:
		tr = runner.make_family_trace(env, "reference", CONFIG, PLACE, s)
		out[s] = runner.run(env, tr, {"algorithm": "robust", "output": "undistorted"}, 200.0, None,
				    False, sigma_t)
		r = out[s]
		print(f"member {s}: max {r['max'] * 1000:.1f} mm, RMS {r['rms'] * 1000:.2f} mm, "
		      f"RMS moving {r['rms_moving'] * 1000:.2f} mm, lag {-r['along_moving'] * 1000:.2f} mm, "
		      f"recovery {r['recovery_s']:.2f} s", file=sys.__stderr__)
	return out


def test_members_reach_the_toggle(runs):
	for s, r in runs.items():
		assert r["sigma_true_min"] < 1e-3, f"member {s} does not reach the toggle"
		assert r["singular_true_s"] > 0, s


@pytest.mark.parametrize("seed", SEEDS)
def test_accuracy_against_truth(runs, seed):
	r = runs[seed]
	assert not r["lost"], f"member {seed} lost the closure"
	assert r["max"] <= LIMITS["max"], f"member {seed}: max {r['max'] * 1000:.1f} mm"
	assert r["rms"] <= LIMITS["rms"], f"member {seed}: RMS {r['rms'] * 1000:.2f} mm"


@pytest.mark.parametrize("seed", SEEDS)
def test_no_lag_while_moving(runs, seed):
	"""The lag-sensitive measures: a smoother that trails the truth is
	off wherever the tip moves, and off in one direction."""
	r = runs[seed]
	assert r["rms_moving"] <= LIMITS["rms_moving"], \
		f"member {seed}: RMS on the moving ticks {r['rms_moving'] * 1000:.2f} mm " \
		f"(limit {LIMITS['rms_moving'] * 1000:.2f})"
	assert -r["along_moving"] <= LIMITS["lag"], \
		f"member {seed}: output {-r['along_moving'] * 1000:.2f} mm behind the tip on average " \
		f"while moving (limit {LIMITS['lag'] * 1000:.2f})"
