"""A lower bound on the tip error any estimator makes as the bucket leaves
the toggle, per member of the randomized family (issue 16).

    python -m figures.toggle_bound [--config INI] [--place PLACE]
                                   [--seed0 N] [--members N] [--work DIR] [--dprime D]

(run with tools/ on PYTHONPATH; prints one JSON line per member, then the
distribution of the bounds.)

Two hypotheses that every estimator must tell apart from the lengths
alone: the truth, and the same motion except that the bucket stayed at
the toggle when it left it (the other joints as in the truth; a hold at
the toggle is as plausible as a departure, the family draws both). Their
lengths differ, sample by sample, only by what the departure has moved
the bucket cylinder by, 1/2 L'' (theta - theta_s)^2 near the toggle. As
long as the two are closer than d' noise standard deviations over all
samples since the departure (d'^2 = sum of the squared length
differences / sigma^2), no test tells them apart with both errors below
Phi(-d'/2) (31 % at d' = 1), so an estimator is off by at least half
their tip separation with that chance under one of them (Le Cam's two
point bound). The bound of a member is the largest such half separation
over its departures. The truth is the generator's (the truth CSV), the
geometry bucketsim's, sigma the member's own stroke noise.
"""

import argparse
import json
import os
import sys

import numpy as np

from bucketsim import geometry

from . import runner

# How close to the toggle length a true sample must be to count as at
# the toggle (the family's end pose is the toggle to rounding), m.
AT_TOGGLE_M = 1e-7


def member_bound(g, truth, noise, dprime):
	"""(bound m, seconds after the departure it is reached) of one member."""
	bo, st, bu = truth["boom_angle"], truth["stick_angle"], truth["bucket_angle"]
	i0 = int(np.argmin(truth["sigma"]))
	rel = bu[i0] - st[i0]                # the bucket's toggle angle against the stick
	ls = truth["bucket_stroke"][i0]
	at = np.abs(truth["bucket_stroke"] - ls) < AT_TOGGLE_M
	dt = float(truth["time"][1] - truth["time"][0])
	best, when = 0.0, None
	for i in np.nonzero(at[:-1] & ~at[1:])[0] + 1:
		js = np.arange(i, len(bu))
		stay = rel + st[js]
		lt, _ = g.lengths(bo[js], st[js], bu[js])
		ls_, _ = g.lengths(bo[js], st[js], stay)
		d2 = np.cumsum(np.sum((lt - ls_) ** 2, axis=1)) / noise ** 2
		pt, _ = g.pose(bo[js], st[js], bu[js])
		ps, _ = g.pose(bo[js], st[js], stay)
		half = np.hypot(*(pt["t"] - ps["t"]).T) / 2.0
		ok = d2 <= dprime ** 2
		if np.any(ok):
			k = int(np.argmax(np.where(ok, half, -1.0)))
			if half[k] > best:
				best, when = float(half[k]), k * dt
	return best, when


def main(argv=None):
	ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
	ap.add_argument("--config", default=runner.DEFAULT_CONFIG)
	ap.add_argument("--machine", default="reference", help="name in the trace file names")
	ap.add_argument("--place", default="bucket-toggle-curled")
	ap.add_argument("--seed0", type=int, default=930000)
	ap.add_argument("--members", type=int, default=50)
	ap.add_argument("--work", default=os.path.join(runner.ROOT, "build", "toggle-bound"))
	ap.add_argument("--dprime", type=float, default=1.0)
	a = ap.parse_args(argv)
	env = runner.Env(a.work, config=a.config)
	g = geometry.geometry_of(geometry.load_machine(a.config))
	bounds = []
	for seed in range(a.seed0, a.seed0 + a.members):
		tr = runner.make_family_trace(env, a.machine, a.config, a.place, seed)
		truth = runner.trace_truth(tr)
		noise = runner.trace_meta(tr)["family"]["noise"]
		b, when = member_bound(g, truth, noise, a.dprime)
		bounds.append(b)
		print(json.dumps({"seed": seed, "bound_m": b, "after_departure_s": when, "noise_m": noise}))
	x = np.array(bounds) * 1000.0
	print(f"d' = {a.dprime:g}: {len(x)} members, bound median {np.median(x):.1f} mm, "
	      f"95 % {np.percentile(x, 95):.1f} mm, largest {x.max():.1f} mm", file=sys.stderr)
	return 0


if __name__ == "__main__":
	sys.exit(main())
