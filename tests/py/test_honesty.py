"""TipSigma says how sure the tip is (issue 25), on a reduced evaluation
family: one member per singular place of every machine variant, and the
presets (normal cycles, the bucket and stick toggles, the fast dump, the
dropouts, a normal cycle with rejected frames between good ones) on one
evaluation seed, replayed by the real bucketd (python -m figures.honesty,
which `make figures` runs in full).

The promises measured (issue 25): at most 2 % of the judged outputs more
than 3 x TipSigma off, on the whole and on the run with rejected frames
(where a sample holds while its sensor's frames are refused); no output
without Distorted or Stale more than 3 x [tracker] tip_sigma_limit off;
TipSigma sharp on normal cycles (median at most 2 mm: the preset's
0.2 mm sensors, measured, through the pose, and the sensors' phases,
rounded up to the frame's 0.5 mm); the reliability table has the outputs
of every run. Any of these fails if TipSigma, Distorted or the tracker
regresses (with length_noise's 0.3 mm alone the median is 2.5 mm).
"""

import json
import os
import subprocess
import sys

import pytest

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUCKETD = os.path.join(REPO, "build", "bucketd")


@pytest.fixture(scope="module")
def pooled(tmp_path_factory):
	assert os.access(BUCKETD, os.X_OK), "build/bucketd missing: make test-py builds it first"
	d = tmp_path_factory.mktemp("honesty")
	env = dict(os.environ, PYTHONPATH=os.path.join(REPO, "tools"))
	r = subprocess.run([sys.executable, "-m", "figures.honesty", "--work", str(d / "work"), "--members", "1",
			    "--preset-seeds", "1", "--jobs", "2", "--json", str(d / "h.json"),
			    "--out", str(d / "table.txt")], env=env, cwd=REPO, capture_output=True, text=True,
			   timeout=1500)
	assert r.returncode == 0, r.stderr[-4000:]
	with open(d / "h.json") as f:
		return json.load(f), (d / "table.txt").read_text()


def test_tip_sigma_is_honest(pooled):
	p, _ = pooled
	assert p["outputs"] > 50000
	assert p["over_share"] <= 0.02, p["over_share"]


def test_tip_sigma_is_honest_with_rejected_frames(pooled):
	p, _ = pooled
	assert p["rejects_over_share"] <= 0.02, p["rejects_over_share"]


def test_unflagged_outputs_within_three_limits(pooled):
	p, _ = pooled
	assert p["max_plain_m"] <= 3 * p["limit_m"], (p["max_plain_m"], p["max_plain_run"])
	assert not p["plain_over_runs"]


def test_tip_sigma_is_sharp_on_normal_cycles(pooled):
	p, _ = pooled
	assert 0.0005 <= p["normal_median_m"] <= 0.002, p["normal_median_m"]


def test_reliability_table_counts_every_output(pooled):
	p, md = pooled
	assert sum(b["n"] for b in p["bins"]) == p["outputs"]
	assert len([ln for ln in md.splitlines() if ln.startswith("| ") and " mm | " in ln]) == len(p["bins"])
	# the error grows with TipSigma: the bins above the limit hold the
	# toggle's large errors, those below it the normal cycles' small ones
	rms = [b["rms_m"] for b in p["bins"] if b["n"] > 1000]
	assert rms[-1] > rms[0]
