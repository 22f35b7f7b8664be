"""How close to the two-point bound a near-optimal causal estimator of the
bucket angle gets through the bucket toggle (issue 25, item 4).

    python -m figures.toggle_oracle [--seed0 N] [--members N] [--places M/P,...]
                                    [--prior segments|length] [--order 2|3]
                                    [--q Q,...] [--hold-rate R] [--particles N]
                                    [--hold LO,HI] [--chain C] [--shipped] [--work DIR]

(run with tools/ on PYTHONPATH; prints one JSON line per member and
setting, then per place the median / 95 % / worst of the ratio of the
member's maximum tip error to its own two-point bound, toggle_bound.py's
at d' = 1.)

The estimator is an offline Bayesian particle filter, not a tracker: it
reads the bucket cylinder's samples of a family member's trace, and is
causal (its output at a sample uses the samples up to it). It is given
what a tracker is not, so what it reaches is about what is possible at
all:

  - the arm pose (boom, stick) from the truth at each bucket sample time
    (the family's arm stands still from the end of its reach on, where
    the filter starts: arm_still_from());
  - the exact likelihood of each sample: Gaussian stroke noise of the
    member's own sigma, quantised to the sensor's step, around the stroke
    the state gives at that arm pose (bucketsim's geometry, Tables);
  - with --prior segments (the default), the family's own motion as the
    prior (SegmentFilter): minimum-jerk segments from rest to rest in the
    fraction of the bucket's range, holds of 0.5 to 3 s, the generator's
    speed, depth and duration ranges. --prior length (Filter) is a
    generic one: integrated white noise of order 2 or 3 of intensity q
    in the cylinder's distance from its toggle length, with the toggle an
    inelastic wall where a state is held until it leaves at the rate
    hold_rate per second.

Outputs per sample: the posterior mean of the tip (the least-squares
estimate), the tips of the posterior mean and median of the angle, and
of the mean angle kept at least FLOORS x the angle one sample resolves
at the toggle away from it (a bias that trades the hold's error for the
departure's: the maximum over a run is not what the mean minimises).
The error is the tip's against the truth's at the sample time, with the
same (true) arm, so it is the bucket angle's error alone; the maximum is
taken from the filter's start on, and per part of the run: the
approach, the hold and the departure (phase_maxima()). Tune on the tuning members only (seed0
940000, the default). --shipped also replays bucketd (the undistorted
output, as make figures runs it) on each member and reports its maximum
over the same stretch and over the whole run.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
from scipy.special import ndtr

from bucketsim import candump, family, geometry

from . import approaches, decode, experiments, runner, toggle_bound

# Table points over the bucket's range from the toggle end, denser near it.
TABLE_N = 3001
TABLE_SPAN = 0.6


class Tables:
	"""Per arm pose: the stroke's distance from its toggle value D, the
	angle's distance from the toggle phi and the tip, over fractions of
	the bucket's range from the toggle end (monotone in D and phi)."""

	def __init__(self, g, end, retracted):
		self.g, self.end, self.ret = g, end, retracted
		w = np.linspace(0.0, 1.0, TABLE_N)
		u_end = 1.0 if end > 0 else 0.0
		self.u = u_end - np.sign(end) * TABLE_SPAN * w ** 2
		self.u = np.clip(self.u, 0.0, 1.0)
		self.cache = {}

	def at(self, boom, stick):
		key = (round(float(boom), 12), round(float(stick), 12))
		tab = self.cache.get(key)
		if tab is None:
			if len(self.cache) > 4096:
				self.cache.clear()
			th = self.g.bucket_from_fraction(boom, stick, self.u)
			pins, _ = self.g.pose(np.full_like(th, boom), np.full_like(th, stick), th)
			s = self.g.lengths_of(pins)[:, 2] - self.ret
			sgn = np.sign(s[-1] - s[0]) if s[-1] != s[0] else 1.0
			D = np.maximum.accumulate(np.abs(s - s[0]))
			phi = np.maximum.accumulate(np.abs(th - th[0]))
			tab = {"s0": float(s[0]), "sgn": float(sgn), "D": D, "phi": phi,
			       "tip": pins["t"], "th": th}
			self.cache[key] = tab
		return tab


def member_data(env, machine, cfg, place, seed):
	"""Trace, truth, the bucket samples (times, strokes) and the draw."""
	tr = runner.make_family_trace(env, machine, cfg, place, seed)
	truth = runner.trace_truth(tr)
	meta = runner.trace_meta(tr)
	lay = runner._layout(env.dbc)
	t, ids, pl = candump.read_arrays(tr)
	sig, sel = decode.extract(lay, "BucketCylinder", ids, pl)
	return tr, truth, t[sel], sig["Stroke"], meta


class Filter:
	"""The generic prior ("length"): integrated white noise of order 2 or
	3 and intensity q in the cylinder's distance x from its toggle
	length, the toggle an inelastic wall where a state is held (exactly at the
	toggle) until it leaves at the rate hold_rate. Resampled at every
	sample."""

	def __init__(self, prior, order, q, hold_rate, n, sigma, quant, rng):
		self.prior, self.order, self.q, self.rate = prior, order, q, hold_rate
		self.n, self.sigma, self.quant, self.rng = n, sigma, quant, rng
		self.x = None

	def start(self, d0):
		self.x = np.abs(d0 + 3.0 * self.sigma * self.rng.standard_normal(self.n))
		self.v = np.zeros(self.n)
		self.a = np.zeros(self.n)
		self.held = np.zeros(self.n, bool)

	def predict(self, dt):
		r, n = self.rng, self.n
		mv = ~self.held
		if self.order == 2:
			dv = np.sqrt(self.q * dt) * r.standard_normal(n)
			self.x = self.x + (self.v + 0.5 * dv) * dt * mv
			self.v = (self.v + dv) * mv
		else:
			da = np.sqrt(self.q * dt) * r.standard_normal(n)
			self.x = self.x + (self.v * dt + self.a * dt * dt / 2 + da * dt * dt / 6) * mv
			self.v = (self.v + self.a * dt + da * dt / 2) * mv
			self.a = (self.a + da) * mv
		hit = self.x <= 0.0
		self.held = self.held | hit
		leave = self.held & (r.random(n) < 1.0 - np.exp(-self.rate * dt))
		self.held &= ~leave
		z = self.held | hit
		self.x = np.where(z, 0.0, self.x)
		self.v = np.where(z, 0.0, self.v)
		self.a = np.where(z, 0.0, self.a)

	def update(self, y, tab):
		w, est = weigh(self.x, y, tab, self.sigma, self.quant)
		idx = resample(w, self.rng)
		self.x, self.v, self.a, self.held = self.x[idx], self.v[idx], self.a[idx], self.held[idx]
		return est


def weigh(D, y, tab, sigma, quant, w0=None):
	"""Normalised weights of particles at stroke distances D from the
	toggle (prior weights w0) for the sample y, and the estimates (tips)
	they give."""
	pred = tab["s0"] + tab["sgn"] * D
	h = quant / 2.0
	lik = ndtr((y + h - pred) / sigma) - ndtr((y - h - pred) / sigma)
	lik = np.maximum(lik, 1e-300)
	if w0 is not None:
		lik = lik * w0
	w = lik / lik.sum()
	tipx = np.interp(D, tab["D"], tab["tip"][:, 0])
	tipy = np.interp(D, tab["D"], tab["tip"][:, 1])
	phi = np.interp(D, tab["D"], tab["phi"])
	est = {"tip_mean": (float(w @ tipx), float(w @ tipy))}
	pm = float(w @ phi)
	o = np.argsort(phi)
	cw = np.cumsum(w[o])
	pmed = float(phi[o][min(np.searchsorted(cw, 0.5), len(w) - 1)])
	# Kept FLOOR x the angle one sample resolves at the toggle (where the
	# stroke is one sigma short of the toggle length) away from it: a hold
	# is then off by that much, a departure by that much less.
	res = float(np.interp(sigma, tab["D"], tab["phi"]))
	floors = [(f"floor{c:g}", max(pm, c * res)) for c in FLOORS]
	for k, p in [("angle_mean", pm), ("angle_median", pmed)] + floors:
		est[k] = (float(np.interp(p, tab["phi"], tab["tip"][:, 0])),
			  float(np.interp(p, tab["phi"], tab["tip"][:, 1])))
	return w, est


def resample(w, rng):
	"""Systematic resampling: the indices of the new particles."""
	n = len(w)
	idx = np.searchsorted(np.cumsum(w), (rng.random() + np.arange(n)) / n)
	return np.minimum(idx, n - 1)


def min_jerk(r):
	r = np.clip(r, 0.0, 1.0)
	return r * r * r * (10.0 + r * (-15.0 + 6.0 * r))


class SegmentFilter:
	"""The family's own motion as the prior ("segments"): the distance x
	of the bucket from the toggle, as a fraction of its range (linear in
	the cylinder's length at the arm pose, as the generator's keyframes
	are), moves in minimum-jerk segments from rest to rest; a segment
	ends at rest, is followed at once by another with chance chain
	(default CHAIN) or rests for hold[0] to hold[1] s (uniform; default
	HOLD). A new segment from the toggle goes away by a depth
	log-uniform over DEPTH of the bucket's range; from elsewhere it goes
	to the toggle (half), short of it (a quarter, uniform) or away (a
	quarter); its peak speed is log-uniform over SPEED (m/s), its
	duration at least MIN_SEGMENT s (the generator's floor). Resampled
	when the effective number of particles falls below half; then the
	particles are jittered by ROUGH (relative) so that the segments'
	parameters do not collapse; RESCUE of them are put back near each
	new sample before it is weighed."""

	CHAIN = 0.5
	DEPTH = (0.003, 0.08)
	SPEED = (0.02, 0.45)
	HOLD = (0.5, 3.0)
	MIN_SEGMENT = 0.5
	ROUGH = 0.01
	RESCUE = 1e-3
	RESCUE_WEIGHT = 1e-12

	def __init__(self, n, sigma, quant, rng, hold=None, chain=None):
		self.n, self.sigma, self.quant, self.rng = n, sigma, quant, rng
		self.hold = self.HOLD if hold is None else hold
		self.chain = self.CHAIN if chain is None else chain

	def start(self, d0, span):
		n = self.n
		self.span = span
		self.x0 = np.abs(d0 + 3.0 * self.sigma * self.rng.standard_normal(n)) / span
		self.D = np.zeros(n)
		self.T = np.ones(n)
		self.tau = np.zeros(n)
		self.age = np.zeros(n)
		self.moving = np.zeros(n, bool)
		self.w = np.full(n, 1.0 / n)
		# The start is a stop (the end of the reach): chained or resting.
		self._new(self.rng.random(n) < self.chain)

	def pos(self):
		return np.maximum(self.x0 + self.D * np.where(self.moving, min_jerk(self.tau / self.T), 0.0), 0.0)

	def _new(self, sel):
		r, m = self.rng, int(sel.sum())
		if not m:
			return
		x0 = self.x0[sel]
		lo, hi = np.log(self.DEPTH[0]), np.log(self.DEPTH[1])
		depth = np.exp(r.uniform(lo, hi, m))
		c = r.random(m)
		at = x0 <= 1e-12
		D = np.where(at | (c >= 0.75), depth, np.where(c < 0.5, -x0, -x0 * r.random(m)))
		v = np.exp(r.uniform(np.log(self.SPEED[0]), np.log(self.SPEED[1]), m))
		self.D[sel] = D
		self.T[sel] = np.maximum(1.875 * np.abs(D) * self.span / v, self.MIN_SEGMENT)
		self.tau[sel] = 0.0
		self.moving[sel] = True

	def predict(self, dt, y=None):
		r = self.rng
		self.tau = self.tau + dt * self.moving
		self.age = self.age + dt * ~self.moving
		done = self.moving & (self.tau >= self.T)
		self.x0 = np.where(done, np.maximum(self.x0 + self.D, 0.0), self.x0)
		self.moving &= ~done
		self.age = np.where(done, 0.0, self.age)
		# A rest lasts hold[0] to hold[1] s, uniform: its hazard.
		rest = ~self.moving & ~done
		haz = np.where(self.age >= self.hold[0], dt / np.maximum(self.hold[1] - self.age, dt), 0.0)
		go = (done & (r.random(self.n) < self.chain)) | (rest & (r.random(self.n) < haz))
		self._new(go)
		# A few particles put back near the sample, so that a motion the
		# prior does not hold cannot lose the track for good.
		if y is not None:
			back = r.random(self.n) < self.RESCUE
			m = int(back.sum())
			self.x0[back] = np.abs(y + self.sigma * r.standard_normal(m)) / self.span
			self.moving[back] = False
			self.age[back] = 0.0
			self._new(back & (r.random(self.n) < 0.5))
			# Their prior weight: a jump of the bucket is all but
			# impossible, they only count once every other particle
			# has lost the samples.
			self.w = np.where(back, self.w * self.RESCUE_WEIGHT, self.w)
			self.w /= self.w.sum()

	def update(self, y, tab):
		w, est = weigh(self.pos() * self.span, y, tab, self.sigma, self.quant, self.w)
		self.w = w
		if 1.0 / np.sum(w * w) > self.n / 2:
			return est
		idx = resample(w, self.rng)
		self.w = np.full(self.n, 1.0 / self.n)
		r, n = self.rng, self.n
		self.x0, self.D, self.T, self.tau, self.age, self.moving = (
			a[idx] for a in (self.x0, self.D, self.T, self.tau, self.age, self.moving))
		j = self.ROUGH * r.standard_normal((3, n))
		wall = self.moving & (np.abs(self.x0 + self.D) < 1e-12)
		free = ~self.moving & (self.x0 > 1e-12)
		self.x0 = np.where(free, np.abs(self.x0 + self.sigma / self.span * j[0]), self.x0)
		self.D = np.where(self.moving & ~wall, self.D * (1.0 + j[1]), self.D)
		self.T = np.where(self.moving, np.maximum(self.T * (1.0 + j[2]), self.tau + 1e-3), self.T)
		return est


# The floors (in the angle one sample resolves at the toggle) of the
# floored estimates, see weigh().
FLOORS = (0.3, 0.5, 0.7)
ESTIMATES = ("tip_mean", "angle_mean", "angle_median") + tuple(f"floor{c:g}" for c in FLOORS)
# The estimates whose maxima are also given per part of the run.
PHASED = ("tip_mean",) + tuple(f"floor{c:g}" for c in FLOORS)


def run_member(g, machine_cfg, data, setting, seed):
	"""Per estimate: (max error m, time of the max from the first sample)."""
	tr, truth, ts, ys, meta = data
	d = meta["family"]
	sigma, quant = float(d["noise"]), float(meta["quant_m"])
	mach = geometry.load_machine(machine_cfg)
	tabs = Tables(g, d["end"], float(mach.retracted[2]))
	tt = truth["time"]
	boom = np.interp(ts, tt, truth["boom_angle"])
	stick = np.interp(ts, tt, truth["stick_angle"])
	s_true = np.interp(ts, tt, truth["bucket_stroke"])
	k0 = int(np.searchsorted(ts, arm_still_from(truth)))
	rng = np.random.default_rng([seed, 25])
	if setting["prior"] == "segments":
		f = SegmentFilter(setting["particles"], sigma, quant, rng, setting["hold"], setting["chain"])
	else:
		f = Filter(setting["prior"], setting["order"], setting["q"], setting["hold_rate"],
			   setting["particles"], sigma, quant, rng)
	errs = {k: np.zeros(len(ts)) for k in ESTIMATES}
	for k in range(k0, len(ts)):
		tab = tabs.at(boom[k], stick[k])
		if k == k0:
			d0 = tab["sgn"] * (ys[k] - tab["s0"])
			if isinstance(f, SegmentFilter):
				f.start(d0, tab["D"][-1] / TABLE_SPAN)
			else:
				f.start(d0)
		elif isinstance(f, SegmentFilter):
			f.span = tab["D"][-1] / TABLE_SPAN
			f.predict(ts[k] - ts[k - 1], tab["sgn"] * (ys[k] - tab["s0"]))
		else:
			f.predict(ts[k] - ts[k - 1])
		est = f.update(ys[k], tab)
		dt_ = max(0.0, tab["sgn"] * (s_true[k] - tab["s0"]))
		tx = np.interp(dt_, tab["D"], tab["tip"][:, 0])
		ty = np.interp(dt_, tab["D"], tab["tip"][:, 1])
		for e in ESTIMATES:
			errs[e][k] = np.hypot(est[e][0] - tx, est[e][1] - ty)
	keep = np.arange(len(ts)) >= k0
	out = {}
	for e in ESTIMATES:
		i = int(np.argmax(np.where(keep, errs[e], -1.0)))
		out[e] = (float(errs[e][i]), float(ts[i] - ts[0]))
	out["phases"] = {e: phase_maxima(ts[keep], errs[e][keep], truth) for e in PHASED}
	return out


# How long before an arrival at the toggle, and after a departure, a
# tick counts as the approach or the departure, s.
PHASE_S = 1.0
PHASES = ("approach", "hold", "departure")


def phase_maxima(t, err, truth):
	"""The largest error on the approach (PHASE_S before an arrival at
	the toggle), at the hold (the truth at the toggle) and on the
	departure (PHASE_S after it), by the truth at times t."""
	tt = truth["time"]
	ls = truth["bucket_stroke"][int(np.argmin(truth["sigma"]))]
	at = np.abs(truth["bucket_stroke"] - ls) < toggle_bound.AT_TOGGLE_M
	edge = np.diff(at.astype(int))
	arrive, leave = tt[1:][edge == 1], tt[:-1][edge == -1]
	held = at[np.clip(np.searchsorted(tt, t), 0, len(tt) - 1)]
	since = np.full(len(t), np.inf)
	until = np.full(len(t), np.inf)
	for x in leave:
		since = np.where(t >= x, np.minimum(since, t - x), since)
	for x in arrive:
		until = np.where(t <= x, np.minimum(until, x - t), until)
	dep = ~held & (since <= PHASE_S) & (since <= until)
	app = ~held & ~dep & (until <= PHASE_S)
	return {k: float(err[m].max()) if np.any(m) else 0.0 for k, m in zip(PHASES, (app, held, dep))}


def arm_still_from(truth):
	"""The time from which the arm stands still up to the bucket's first
	arrival at the toggle: the end of the family's reach, where the
	filter starts (the bucket is then 1.5 to 8 % of its range away)."""
	ls = truth["bucket_stroke"][int(np.argmin(truth["sigma"]))]
	i_tog = int(np.argmax(np.abs(truth["bucket_stroke"] - ls) < toggle_bound.AT_TOGGLE_M))
	arm = np.stack([truth["boom_angle"][:i_tog + 1], truth["stick_angle"][:i_tog + 1]])
	moved = np.any(np.abs(np.diff(arm, axis=1)) > 1e-12, axis=0)
	i = int(np.nonzero(moved)[0][-1]) + 1 if np.any(moved) else 0
	return float(truth["time"][i])


def toggle_members(env, seed0, n, places=None):
	"""[(machine, config, place, seed)] of every bucket-toggle place of the
	figures' machines (approaches.machines())."""
	out = []
	for name, cfg in approaches.machines(env, False):
		g = geometry.geometry_of(geometry.load_machine(cfg))
		for key, kind, _, _ in family.singular_places(g):
			tag = f"{name}/{key}"
			if kind == "bucket-toggle" and (not places or tag in places):
				out += [(name, cfg, key, s) for s in range(seed0, seed0 + n)]
	return out


def shipped_max(env, tr, cfg, truth):
	"""The shipped filter's maximum on the member (make figures' run of
	the undistorted output): over the whole run, and from the time the
	oracle starts (arm_still_from())."""
	opts = [o for k, _, o in experiments.METHODS if k == "undistorted"][0]
	r = runner.run(env, tr, opts, 200.0, cfg, series=True)
	late = r["t"] >= arm_still_from(truth)
	return r["max"], float(r["err"][late].max()), phase_maxima(r["t"][late], r["err"][late], truth)


def summarise(rows, key):
	by = {}
	for r in rows:
		by.setdefault(r["place"], []).append(r[key] / r["bound_m"])
	out = {}
	for p, x in by.items():
		x = np.array(x)
		out[p] = (float(np.median(x)), float(np.percentile(x, 95)), float(x.max()))
	return out


def main(argv=None):
	ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
	ap.add_argument("--seed0", type=int, default=approaches.FAMILY_TUNE_SEED0)
	ap.add_argument("--members", type=int, default=10)
	ap.add_argument("--places", default="", help="machine/place,... (default: every bucket toggle)")
	ap.add_argument("--prior", default="segments", choices=("segments", "length"))
	ap.add_argument("--order", type=int, default=3, choices=(2, 3))
	ap.add_argument("--q", default="10", help="length: intensities to try (m^2/s^3 or m^2/s^5), comma-separated")
	ap.add_argument("--hold-rate", type=float, default=1.0, help="length: leaving rate of the wall, 1/s")
	ap.add_argument("--hold", default="0.5,3", help="segments: shortest and longest rest, s")
	ap.add_argument("--chain", type=float, default=SegmentFilter.CHAIN,
			help="segments: chance that a segment follows another at once")
	ap.add_argument("--particles", type=int, default=2000)
	ap.add_argument("--shipped", action="store_true", help="also replay the shipped filter")
	ap.add_argument("--work", default=os.path.join(runner.ROOT, "build", "toggle-oracle"))
	a = ap.parse_args(argv)
	env = runner.Env(a.work)
	hold = tuple(float(x) for x in a.hold.split(","))
	places = [p for p in a.places.split(",") if p]
	rows = []
	t0 = time.time()
	for machine, cfg, place, seed in toggle_members(env, a.seed0, a.members, places):
		g = geometry.geometry_of(geometry.load_machine(cfg))
		data = member_data(env, machine, cfg, place, seed)
		bound, _ = toggle_bound.member_bound(g, data[1], data[4]["family"]["noise"], 1.0)
		base = {"place": f"{machine}/{place}", "seed": seed, "bound_m": bound}
		if a.shipped:
			base["shipped_run_m"], base["shipped_m"], ph = shipped_max(env, data[0], cfg, data[1])
			base.update({"shipped_" + k: v for k, v in ph.items()})
		for q in (float(x) for x in a.q.split(",")):
			setting = {"prior": a.prior, "order": a.order, "q": q, "hold_rate": a.hold_rate,
				   "hold": hold, "chain": a.chain,
				   "particles": a.particles}
			res = run_member(g, cfg, data, setting, seed)
			row = dict(base, prior=a.prior, q=q, hold=hold, chain=a.chain,
				   **{e: res[e][0] for e in ESTIMATES},
				   **{e + "_at_s": res[e][1] for e in ESTIMATES},
				   **{f"{e}_{k}": v for e, ph in res["phases"].items() for k, v in ph.items()})
			rows.append(row)
			print(json.dumps(row), flush=True)
	print(f"{len(rows)} runs in {time.time() - t0:.0f} s", file=sys.stderr)
	for q in sorted({r["q"] for r in rows}):
		sub = [r for r in rows if r["q"] == q]
		keys = ESTIMATES + tuple(f"{e}_{k}" for e in PHASED for k in PHASES)
		if a.shipped:
			keys += ("shipped_m", "shipped_run_m") + tuple("shipped_" + k for k in PHASES)
		for key in keys:
			s = summarise(sub, key)
			cells = " | ".join(f"{p} {m:.2f}/{p95:.2f}/{w:.2f}" for p, (m, p95, w) in s.items())
			what = f"hold {a.hold} chain {a.chain:g}" if a.prior == "segments" else f"order {a.order} q {q:g}"
			print(f"{a.prior} {what} {key}: {cells}", file=sys.stderr)
	return 0


if __name__ == "__main__":
	sys.exit(main())
