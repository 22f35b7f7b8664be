"""The backhoe end to end: a trace of the reference backhoe from the
simulator (tools/tracegen, which computes the true pose and sigma from the
same four loops in Python), replayed by bucketd with [machine] front =
backhoe. The C core's sigma must be the simulator's, and its outputs the
truth to within what the sensors' noise allows.
"""

import os
import subprocess

import numpy as np
import pytest

from bucketsim import compare, trace

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUCKETD = os.environ.get("BUCKETD", os.path.join(REPO, "build", "bucketd"))
CONFIG = os.path.join(REPO, "etc", "reference-backhoe.ini")
TRACEGEN = os.path.join(REPO, "tools", "tracegen")


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
	d = tmp_path_factory.mktemp("backhoe")
	log, out = str(d / "normal.log"), str(d / "out.log")
	subprocess.run([TRACEGEN, "--config", CONFIG, "--scenario", "normal", "--duration", "10",
			"--seed", "3", "-o", log], check=True, capture_output=True)
	with open(out, "w") as f:
		r = subprocess.run([BUCKETD, "-c", CONFIG, "--replay", log], stdout=f,
				   stderr=subprocess.PIPE, text=True)
	assert r.returncode == 0, r.stderr
	return compare.Outputs.from_log(out), trace.read_truth(log[:-4] + ".truth.csv")


def test_sigma_is_the_simulators(replayed):
	# TrackerStatus's sigma is J's at the tracker's reference, which is the
	# true geometry away from singular poses: the simulator's sigma of the
	# same loops at the true lengths, to within the lengths' noise.
	outputs, truth = replayed
	st = outputs.table("TrackerStatus")
	sel = (st["Singular"] == 0) & (st["t"] >= truth["time"][0]) & (st["t"] <= truth["time"][-1])
	assert sel.sum() > 100
	diff = np.abs(st["Sigma"][sel] - np.interp(st["t"][sel], truth["time"], truth["sigma"]))
	print(f"sigma: {sel.sum()} status frames, worst difference {diff.max():.4f}")
	assert diff.max() < 0.0006


def test_tip_follows_the_truth(replayed):
	outputs, truth = replayed
	s = compare.summary(outputs, truth)
	print(f"tip: {s['tip_valid']} of {s['tip_frames']} valid, RMS {1e3 * s['tip_rms']:.1f} mm, "
	      f"max {1e3 * s['tip_max']:.1f} mm")
	assert s["tip_valid"] > 0.95 * s["tip_frames"]
	assert s["tip_rms"] < 0.0065
	assert s["tip_max"] < 0.019
