"""The figures' decoder and error measures on hand-made inputs.

The decoder is checked against cantools' own encoder; the error
measures against outputs whose errors are known by construction.
"""

import os

import cantools
import numpy as np
import pytest

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))

from bucketsim import candump
from figures import decode, metrics

DBC = os.path.join(REPO, "dbc", "bucketd.dbc")


@pytest.fixture(scope="module")
def layout():
	return decode.Layout(DBC)


def test_decoder_agrees_with_cantools(layout, tmp_path):
	db = cantools.database.load_file(DBC)
	rng = np.random.default_rng(5)
	lines, want = [], []
	for name in ("BucketTip", "BucketAngles", "TrackerStatus"):
		m = db.get_message_by_name(name)
		for k in range(20):
			sig = {}
			for s in m.signals:
				lo, hi = s.minimum, s.maximum
				sig[s.name] = round(float(rng.uniform(lo, hi)) / s.scale) * s.scale if s.scale != 1 \
					else int(rng.integers(int(lo), int(hi) + 1))
			data = m.encode(sig, scaling=True, strict=False)
			# bucketd may run with another source address: only the PGN counts.
			ident = (m.frame_id & ~0xFF) | 0x42
			lines.append(candump.format_line(1000 + k, "vcan0", ident, data, True) + "\n")
			want.append((name, m.decode(data, decode_choices=False)))
	p = tmp_path / "o.log"
	p.write_text("".join(lines) + "\n(1.0) vcan0 garbage\n")
	out = decode.decode_outputs(layout, str(p))
	seen = {n: 0 for n in out}
	for name, sig in want:
		i = seen[name]
		seen[name] += 1
		for s, v in sig.items():
			assert out[name][s][i] == pytest.approx(v, abs=1e-9), (name, s)
	assert all(len(out[n]["t"]) == 20 for n in out)
	# The all-at-once reader (clean logs) and the line reader agree.
	text = "".join(lines)
	fast, slow = candump._read_uniform(text), candump._read_lines(text)
	assert fast is not None and candump._read_uniform(text + "(1.0) vcan0 garbage\n") is None
	for a, b in zip(fast, slow):
		assert np.array_equal(a, b)


def _fake(truth_t, tip_x, tip_y, rate, bucket_angle=None, distorted=None):
	n = len(truth_t)
	z = np.zeros(n)
	one = np.ones(n)
	tip = {"t": truth_t.copy(), "TipX": tip_x, "TipY": tip_y, "Valid": one,
	       "Distorted": z if distorted is None else distorted}
	ang = {"t": truth_t.copy(), "BucketAngle": z if bucket_angle is None else bucket_angle, "Valid": one}
	st = {"t": truth_t.copy(), "Sigma": one * 0.5, "Reseeded": z, "Singular": z, "Valid": one}
	return {"BucketTip": tip, "BucketAngles": ang, "TrackerStatus": st}


def _truth(n, rate):
	t = 100.0 + np.arange(n) / rate
	return {"time": t, "tip_x": np.linspace(8, 10, n), "tip_y": np.zeros(n), "bucket_angle": np.zeros(n),
		"sigma": np.full(n, 0.5)}


def test_errors_rms_max_and_reference_time():
	rate = 200.0
	tr = _truth(2000, rate)
	# Sensors sampled exactly on the truth grid: the reference time of a
	# tick is the tick itself, so an output equal to the truth has no error.
	sensors = [tr["time"]] * 3
	y = np.zeros(2000)
	y[1000:1100] = 0.1  # 100 ticks 0.1 m off
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), y, rate), tr, sensors, rate)
	assert r["max"] == pytest.approx(0.1)
	assert r["rms"] == pytest.approx(np.sqrt(100 * 0.01 / 2000))
	assert not r["lost"]
	# Sensors sampled 2 ms before each tick: the truth is taken there, not
	# at the tick, so an output of the truth 2 ms earlier has no error.
	early = [tr["time"] - 0.002] * 3
	x = np.interp(tr["time"] - 0.002, tr["time"], tr["tip_x"])
	r = metrics.compare(_fake(tr["time"], x, np.zeros(2000), rate), tr, early, rate)
	assert r["max"] < 1e-9


def test_loss_of_closure_needs_a_sustained_error_or_a_flip():
	rate = 200.0
	tr = _truth(2000, rate)
	sensors = [tr["time"]] * 3
	short = np.zeros(2000)
	short[500:500 + int(0.2 * rate)] = 1.0  # 0.2 s at 1 m: a spike, not a loss
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), short, rate), tr, sensors, rate)
	assert not r["lost"] and r["over_hold_s"] == pytest.approx(0.2)
	long = np.zeros(2000)
	long[500:500 + int(0.3 * rate)] = 1.0
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), long, rate), tr, sensors, rate)
	assert r["lost"]
	flip = np.zeros(2000)
	flip[700] = 1.0  # a bucket angle a radian off: the other assembly
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), np.zeros(2000), rate, bucket_angle=flip),
			    tr, sensors, rate)
	assert r["flip"] and r["lost"]
	# The same sustained error on outputs flagged Distorted is the
	# deformed reference of the paper's Fig. 4, reported as such: no loss.
	d = np.where(long > 0, 1.0, 0.0)
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), long, rate, distorted=d), tr, sensors, rate)
	assert not r["lost"] and r["max"] == pytest.approx(1.0) and r["max_unflagged"] < 1e-9


def test_distorted_time_counts_flagged_ticks():
	rate = 50.0
	tr = _truth(500, rate)
	d = np.zeros(500)
	d[100:150] = 1
	r = metrics.compare(_fake(tr["time"], tr["tip_x"].copy(), np.zeros(500), rate, distorted=d), tr,
			    [tr["time"]] * 3, rate)
	assert r["distorted_s"] == pytest.approx(1.0)


def test_reseeds_count_only_recoveries():
	"""The first seed is no recovery, whether its Reseeded shows on the
	first valid status frame (no address-claim hold) or on none (the
	claim held the first frames back): two later re-seeds count 2 both
	ways, as does a status series that starts invalid."""
	rate = 200.0
	tr = _truth(2000, rate)
	sensors = [tr["time"]] * 3
	for first_shown in (True, False):
		for invalid_before in (0, 50):
			o = _fake(tr["time"], tr["tip_x"].copy(), np.zeros(2000), rate)
			st = o["TrackerStatus"]
			st["Valid"][:invalid_before] = 0
			st["Reseeded"][invalid_before] = 1 if first_shown else 0
			st["Reseeded"][[700, 1500]] = 1
			r = metrics.compare(o, tr, sensors, rate)
			assert r["reseeds"] == 2, (first_shown, invalid_before)
