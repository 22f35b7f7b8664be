"""Compare bucketd's decoded outputs with the generator's ground truth.

Reference time of an output. bucketd stamps each output with its tick
time; the lengths it used were sampled earlier, by up to one sensor
period. Comparing with the truth at the tick time would add that latency
(up to 0.1 s at 10 Hz, decimetres of tip travel) to every error and hide
the tracker's own error, which is what the figures are about. So each
tick is compared with the truth at the median of the three sensors'
newest sample times fed before it (the engine feeds a frame stamped t
before the first tick at or after t). The median, not the mean, so one
stale sensor does not drag the reference time away.

Loss of closure (the table's yes/no). The tracker has lost the closure
when it reports a pose far from the truth without saying so, or one of
the other assembly. A deformed reference is expected to be off by
decimetres and flags its outputs Distorted: that is the paper's Fig. 4,
reported and measured as such, not a loss. In numbers, a run lost the
closure when
  - its valid outputs NOT flagged Distorted were more than LOST_ERROR_M
    off the truth for at least LOST_HOLD_S without a break (a spike at a
    toggle is not a loss; a wrong pose that persists is), or
  - any valid output's bucket angle differs from the truth by more than
    FLIP_ANGLE_RAD (the other circle intersection of the bucket loop puts
    the bucket on the other side of the cylinder line: tenths of a radian
    at least, never reached while tracking, distorted or not).
Re-seeds (bucketd found the closure or |C| gone and solved the assembly
afresh) are counted separately: they are the daemon's recovery, which
is what keeps Algorithm 1 from staying lost.
"""

import numpy as np

LOST_ERROR_M = 0.5
LOST_HOLD_S = 0.25
FLIP_ANGLE_RAD = 0.5


def read_truth(path):
	"""The truth CSV as {column: float array} (the phase column dropped)."""
	with open(path, "r", encoding="ascii") as f:
		head = f.readline().strip().split(",")
	cols = [i for i, c in enumerate(head) if c != "phase"]
	a = np.loadtxt(path, delimiter=",", skiprows=1, usecols=cols, ndmin=2)
	return {head[c]: a[:, j] for j, c in enumerate(cols)}


def wrap(a):
	return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def reference_times(tick_t, sensor_t):
	"""Per tick, the median of the sensors' newest sample times <= tick."""
	cols = []
	for st in sensor_t:
		i = np.searchsorted(st, tick_t, side="right") - 1
		cols.append(np.where(i >= 0, st[np.clip(i, 0, None)] if len(st) else np.nan, np.nan))
	return np.median(np.vstack(cols), axis=0)


def longest_run(mask, dt):
	"""Length in s of the longest run of True in mask (samples dt apart)."""
	best = run = 0
	for m in mask:
		run = run + 1 if m else 0
		best = max(best, run)
	return best * dt


RECOVER_ERROR_M = 0.010
MOVING_SPEED = 0.01


def singular_stretches(t, sigma, sigma_t):
	"""[(start, end)] times where the true sigma is below sigma_t: the
	singular stretches of a run (the tracker deforms its reference there)."""
	below = np.asarray(sigma) < sigma_t
	if not np.any(below):
		return []
	d = np.diff(np.concatenate([[0], below.astype(int), [0]]))
	starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
	return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def recovery(t, err, stretches, limit=RECOVER_ERROR_M):
	"""Per run, the longest time after the end of a singular stretch until
	the error is back under `limit` for good (until the next stretch
	begins, or the run ends): 0 when it never was above the limit after
	the stretch."""
	worst = 0.0
	for n, (_, end) in enumerate(stretches):
		nxt = stretches[n + 1][0] if n + 1 < len(stretches) else np.inf
		after = (t > end) & (t < nxt) & (err > limit)
		if np.any(after):
			worst = max(worst, float(t[after][-1] - end))
	return worst


def compare(out, truth, sensor_t, rate_hz, sigma_t=None):
	"""Errors of one run. out: decode_outputs(); truth: read_truth();
	sensor_t: decode.sensor_times() of the input; rate_hz: the tick rate
	bucketd ran at (BucketTip is sent every tick)."""
	tip, ang, st = out["BucketTip"], out["BucketAngles"], out["TrackerStatus"]
	tt = truth["time"]
	ref = reference_times(tip["t"], sensor_t)
	inside = np.isfinite(ref) & (ref >= tt[0]) & (ref <= tt[-1])
	valid = inside & (tip["Valid"] == 1)
	r = ref[valid]
	tx = np.interp(r, tt, truth["tip_x"])
	ty = np.interp(r, tt, truth["tip_y"])
	err = np.hypot(tip["TipX"][valid] - tx, tip["TipY"][valid] - ty)
	dt = 1.0 / rate_hz
	flagged = tip["Distorted"][valid] == 1

	# The same outputs against the truth at their tick time: what a user
	# sees, sampling latency included.
	tk = tip["t"][valid]
	err_tick = np.hypot(tip["TipX"][valid] - np.interp(tk, tt, truth["tip_x"]),
			    tip["TipY"][valid] - np.interp(tk, tt, truth["tip_y"]))

	# Bucket angle against the truth, for the other-assembly test; the
	# angle frame is sent on the same ticks as the tip frame.
	flip = False
	if len(ang["t"]) == len(tip["t"]):
		aval = inside & (ang["Valid"] == 1)
		ka = np.interp(ref[aval], tt, np.unwrap(truth["bucket_angle"]))
		flip = bool(np.any(np.abs(wrap(ang["BucketAngle"][aval] - ka)) > FLIP_ANGLE_RAD))

	# Time with distorted output, from the tip frames' own flag (sent
	# every tick, so each one counts dt).
	distorted = float(np.sum((tip["Distorted"] == 1) & inside) * dt)
	hold = longest_run((err > LOST_ERROR_M) & ~flagged, dt)
	sig = np.interp(r, tt, truth["sigma"])
	over = err > 0.05
	res = {
		"n": int(len(err)),
		"n_ticks": int(np.sum(inside)),
		"rms": float(np.sqrt(np.mean(err ** 2))) if len(err) else float("nan"),
		"max": float(err.max()) if len(err) else float("nan"),
		"p99": float(np.percentile(err, 99)) if len(err) else float("nan"),
		"rms_tick": float(np.sqrt(np.mean(err_tick ** 2))) if len(err) else float("nan"),
		"max_unflagged": float(err[~flagged].max()) if np.any(~flagged) else 0.0,
		"distorted_s": distorted,
		"invalid_s": float(np.sum(inside & (tip["Valid"] != 1)) * dt),
		"over_hold_s": hold,
		"flip": flip,
		"lost": bool(hold >= LOST_HOLD_S or flip),
		"duration_s": float(tt[-1] - tt[0] + (tt[1] - tt[0] if len(tt) > 1 else 0.0)),
		"sigma_true_min": float(truth["sigma"].min()),
		# How close to the singularity the tracker got before its error
		# first passed 5 cm (None: it never did).
		"sigma_true_first_5cm": float(sig[over][0]) if np.any(over) else None,
	}
	if len(st["t"]):
		sv = st["Valid"] == 1
		res["sigma_ref_min"] = float(st["Sigma"][sv].min()) if np.any(sv) else float("nan")
		# Re-seeds after the first seed, each a recovery: Reseeded on the
		# status frames after the first valid one. Whether the first
		# seed shows at all depends on whether a status frame covers its
		# tick (bucketd's J1939 address claim holds the first frames back
		# 250 ms), so it is left out either way.
		first = int(np.argmax(sv)) if np.any(sv) else len(sv)
		res["reseeds"] = int(np.sum(st["Reseeded"][first + 1:] == 1))
		# Status goes out every tick in these runs (--status-rate = rate).
		res["singular_s"] = float(np.sum(st["Singular"] == 1) * dt)
	if sigma_t is not None:
		# The singular stretches by the truth, and how the run came out of
		# them; the RMS on the moving ticks (tip faster than 1 cm/s) is
		# the lag-sensitive measure: a smoother that lags is off while the
		# tip moves and right while it stands.
		st_ = singular_stretches(tt, truth["sigma"], sigma_t)
		res["singular_true_s"] = float(sum(b - a + 1.0 / rate_hz for a, b in st_))
		res["recovery_s"] = recovery(r, err, st_)
		vx = np.gradient(truth["tip_x"], tt)
		vy = np.gradient(truth["tip_y"], tt)
		speed = np.interp(r, tt, np.hypot(vx, vy))
		moving = speed > MOVING_SPEED
		res["rms_moving"] = float(np.sqrt(np.mean(err[moving] ** 2))) if np.any(moving) else 0.0
		# Signed error along the tip's direction of travel, mean over the
		# moving ticks: a lagging output is behind (negative).
		ex = tip["TipX"][valid] - tx
		ey = tip["TipY"][valid] - ty
		vxi, vyi = np.interp(r, tt, vx), np.interp(r, tt, vy)
		along = (ex * vxi + ey * vyi) / np.maximum(np.hypot(vxi, vyi), 1e-12)
		res["along_moving"] = float(np.mean(along[moving])) if np.any(moving) else 0.0
	res.update(honesty(err, tip, valid))
	res["t"] = r
	res["err"] = err
	return res


# TipSigma bins of the reliability table, m (upper edges; the last bin
# takes the rest, the saturated 127.5 mm included).
SIGMA_BINS = (0.001, 0.002, 0.005, 0.010, 0.020, 0.050, 0.1275)
# A judged output is honest while its error is within HONEST_K x TipSigma.
HONEST_K = 3.0


def honesty(err, tip, valid):
	"""How well the valid outputs' TipSigma describes their errors err:
	the outputs over HONEST_K x TipSigma, the largest error of an output
	without Distorted or Stale, the median TipSigma, and per bin of
	SIGMA_BINS the outputs, those over HONEST_K sigma and the sum of
	squared errors (to pool over runs). Empty when the frames carry no
	TipSigma (an older DBC)."""
	if "TipSigma" not in tip:
		return {}
	sig = tip["TipSigma"][valid]
	plain = (tip["Distorted"][valid] != 1) & (tip["Stale"][valid] != 1)
	over = err > HONEST_K * sig
	b = np.searchsorted(np.array(SIGMA_BINS), sig - 1e-9, side="left").clip(0, len(SIGMA_BINS) - 1)
	return {
		"sigma_n_over": int(np.sum(over)),
		"sigma_median": float(np.median(sig)) if len(sig) else float("nan"),
		"max_plain": float(err[plain].max()) if np.any(plain) else 0.0,
		"bin_n": [int(np.sum(b == i)) for i in range(len(SIGMA_BINS))],
		"bin_over": [int(np.sum(over & (b == i))) for i in range(len(SIGMA_BINS))],
		"bin_sse": [float(np.sum(err[b == i] ** 2)) for i in range(len(SIGMA_BINS))],
		"bin_max": [float(err[b == i].max()) if np.any(b == i) else 0.0 for i in range(len(SIGMA_BINS))],
	}
