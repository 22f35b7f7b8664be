"""bucketd on the reference backhoe, against the generator's truth.

Traces of etc/reference-backhoe.ini from tools/tracegen (the backhoe's
own kinematics in tools/bucketsim/backhoe.py, which share no code with
bucketd's), replayed by build/bucketd (or $BUCKETD) with that
configuration; every number comes from bucketd's output frames against
the truth CSV, by the figures harness's metrics (tools/figures/metrics.py).

- normal dig cycles at the shovel's sensor noise (0.2 mm), both
  algorithms (they agree: sigma stays far above sigma_t). Issue 24's goal
  is 3 mm RMS and 10 mm max; measured on these seeds: 1.84 to 2.93 mm RMS,
  7.4 to 12.4 mm max. The largest errors come while the boom runs at
  0.3 m/s: the three sensors sample at different phases, and a
  few milliseconds between the boom's sample and the others' are several
  millimetres at the tip of a 16 m reach (Algorithm 1 has them alike;
  without noise the same trace gives 2.3 mm RMS and 7.6 mm max);
- the dump into the bucket four-bar's dead point (true sigma 0) and
  members of the randomized family that approach it, with the
  undistorted output: no loss of closure, no re-seed; measured
  2.9 to 5.2 mm RMS and 21 to 40 mm max (Algorithm 1: up to 637 mm
  between its re-seeds; the deformed output about 420 mm, flagged).

The limits are the measured worst plus 30 %.
The seeds (970001...) are in none of the ranges of the figures, the
family's evaluation and tuning, or the other tests.
"""

import os
import sys

import pytest

from bucketsim import ini
from figures import runner

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUCKETD = os.environ.get("BUCKETD", os.path.join(REPO, "build", "bucketd"))
CONFIG = os.path.join(REPO, "etc", "reference-backhoe.ini")
NORMAL_SEEDS = (970001, 970002, 970003)
TOGGLE_SEEDS = (970011, 970012)
FAMILY_SEEDS = (970021, 970022, 970023, 970024)
METHODS = {"newton": {"algorithm": "newton"},
	   "undistorted": {"algorithm": "robust", "output": "undistorted"}}
MARGIN = 1.3
# The measured worst runs, m (module doc).
NORMAL = {"rms": 0.00293 * MARGIN, "max": 0.01243 * MARGIN}
SINGULAR = {"rms": 0.00524 * MARGIN, "max": 0.04042 * MARGIN}


def _say(what, r):
	print(f"{what}: max {r['max'] * 1000:.2f} mm, RMS {r['rms'] * 1000:.3f} mm, "
	      f"min true sigma {r['sigma_true_min']:.4f}, lost {r['lost']}, "
	      f"recovery {r['recovery_s']:.2f} s", file=sys.__stderr__)


def _singular_ok(r):
	assert not r["lost"] and not r["flip"] and r["reseeds"] == 0
	assert r["rms"] <= SINGULAR["rms"] and r["max"] <= SINGULAR["max"]


@pytest.fixture(scope="module")
def env(tmp_path_factory):
	assert os.access(BUCKETD, os.X_OK), f"{BUCKETD} missing: make test-py builds it first"
	return runner.Env(str(tmp_path_factory.mktemp("backhoe")), BUCKETD, CONFIG)


@pytest.fixture(scope="module")
def sigma_t():
	return ini.read(CONFIG).number("tracker", "sigma_threshold", 0.15)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("seed", NORMAL_SEEDS)
def test_normal_dig_cycles(env, sigma_t, seed, method):
	tr = runner.make_trace(env, "normal", seed, 60, CONFIG, "backhoe")
	r = runner.run(env, tr, METHODS[method], 200.0, CONFIG, False, sigma_t)
	_say(f"normal s{seed} {method}", r)
	assert r["sigma_true_min"] > sigma_t, "a normal cycle must stay clear of the dead point"
	assert not r["lost"] and not r["flip"]
	assert r["rms"] <= NORMAL["rms"] and r["max"] <= NORMAL["max"]


@pytest.mark.parametrize("seed", TOGGLE_SEEDS)
def test_dump_into_the_dead_point(env, sigma_t, seed):
	tr = runner.make_trace(env, "toggle", seed, 35, CONFIG, "backhoe")
	r = runner.run(env, tr, METHODS["undistorted"], 200.0, CONFIG, False, sigma_t)
	_say(f"toggle s{seed}", r)
	assert r["sigma_true_min"] < 1e-3, "the trace must reach the dead point"
	_singular_ok(r)


@pytest.mark.parametrize("seed", FAMILY_SEEDS)
def test_family_approaches_to_the_dead_point(env, sigma_t, seed):
	tr = runner.make_family_trace(env, "backhoe", CONFIG, "bucket-toggle-forward", seed)
	r = runner.run(env, tr, METHODS["undistorted"], 200.0, CONFIG, False, sigma_t)
	_say(f"family s{seed}", r)
	assert r["sigma_true_min"] < 1e-3
	_singular_ok(r)
