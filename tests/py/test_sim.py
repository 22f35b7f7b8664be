"""Tests of the trace generator (tools/bucketsim, tools/tracegen).

The generator is the yardstick for bucketd, so these check it against
first principles rather than against itself: rigid bodies keep their
lengths, an independent solve recovers the angles from the lengths, the
Jacobian agrees with finite differences of the loop equations, the
sensor faults are really in the bytes (decoded with cantools), and the
same seed gives the same bytes.
"""

import json
import os
import subprocess

import can
import numpy as np
import pytest
from scipy.optimize import brentq

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))

from bucketsim import candump, cycle, scenarios, trace
from bucketsim.geometry import PINS, Geometry, load_machine
from bucketsim.sensors import SENSORS, Fault, SensorModel

CONFIG = os.path.join(REPO, "etc", "reference-machine.ini")
TRACEGEN = os.path.join(REPO, "tools", "tracegen")


@pytest.fixture(scope="module")
def machine():
	return load_machine(CONFIG)


@pytest.fixture(scope="module")
def geo(machine):
	return Geometry(machine)


def scaled_config(tmp_path, k):
	"""Another machine: the reference scaled by k (pins and cylinders),
	so nothing can lean on the reference machine's numbers."""
	m = load_machine(CONFIG)
	lines = ["[machine]", "name = scaled", "boom_foot_height = 3.0", "boom_foot_ahead_of_swing = 2.0",
		 "[pins]"]
	for p in PINS:
		x, y = m.pins[p] * k
		lines.append(f"{p} = {x:.6f}, {y:.6f}")
	lines.append("[cylinders]")
	for i, c in enumerate(("boom", "stick", "bucket")):
		lines.append(f"{c}_retracted = {m.retracted[i] * k:.6f}")
		lines.append(f"{c}_stroke = {m.stroke[i] * k:.6f}")
	lines += ["[tracker]", "rate_hz = 100"]
	path = tmp_path / f"scaled{k}.ini"
	path.write_text("\n".join(lines) + "\n")
	return str(path)


def rand_fractions(n, seed=7, lo=0.02, hi=0.98):
	r = np.random.default_rng(seed)
	return r.uniform(lo, hi, n), r.uniform(lo, hi, n), r.uniform(lo, hi, n)


# ------------------------------------------------------------------ geometry
def test_pin_pose_is_reproduced(geo, machine):
	pins, ok = geo.pose(geo.boom0, geo.stick0, geo.bucket0)
	assert ok
	for p in PINS:
		np.testing.assert_allclose(pins[p], machine.pins[p], atol=1e-12)


def test_rigid_bodies_keep_their_lengths(geo, machine):
	P = machine.pins
	pins, ok = geo.pose(*geo.angles_from_fractions(*rand_fractions(500)))
	assert ok.all()
	bodies = ["abcd"[:0] + "ag", "ad", "ai", "gd", "gi", "di",  # boom
		  "ef", "eg", "eh", "fg", "fh", "gh",              # rocker
		  "bf", "ij", "ik", "jk", "kl", "kt", "lt"]         # link, stick, bucket
	for pq in bodies:
		p, q = pq
		d0 = np.linalg.norm(P[p] - P[q])
		d = np.linalg.norm(pins[p] - pins[q], axis=-1)
		np.testing.assert_allclose(d, d0, atol=1e-9, err_msg=f"|{p}{q}| changed")
	for p in "abc":
		np.testing.assert_allclose(pins[p], np.broadcast_to(P[p], pins[p].shape), atol=1e-12)
	assert geo.closure_ok(pins).all()


def _solve_angles(geo, L):
	"""An independent inverse: angles from the three lengths by 1-D root
	finding on each joint in turn (boom: c-e over the boom range; stick:
	d-j over its range; bucket: h-l over its range at that arm pose)."""
	blo, bhi = geo.boom_range()

	def fb(a):
		p, _ = geo.boom_pins(np.array(a))
		return float(np.linalg.norm(p["e"] - p["c"])) - L[0]
	boom = brentq(fb, blo, bhi, xtol=1e-14)
	slo, shi = geo.stick_rel_range()

	def fs(r):
		l, _ = geo.lengths(boom, boom + r, 0.0)
		return float(l[1]) - L[1]
	stick = boom + brentq(fs, slo, shi, xtol=1e-14)
	klo, khi, _, _ = geo.bucket_range(boom, stick)

	def fk(a):
		l, _ = geo.lengths(boom, stick, a)
		return float(l[2]) - L[2]
	bucket = brentq(fk, float(klo), float(khi), xtol=1e-14)
	return boom, stick, bucket


def test_ik_round_trip(geo):
	ub, us, uk = rand_fractions(60, seed=3, lo=0.05, hi=0.95)
	b, s, k = geo.angles_from_fractions(ub, us, uk)
	L, ok = geo.lengths(b, s, k)
	assert ok.all()
	assert np.all(L >= geo.lmin - 1e-9) and np.all(L <= geo.lmax + 1e-9)
	for i in range(len(ub)):
		rb, rs, rk = _solve_angles(geo, L[i])
		assert abs(rb - b[i]) < 1e-9
		assert abs(rs - s[i]) < 1e-9
		assert abs(np.angle(np.exp(1j * (rk - k[i])))) < 1e-8


def test_exact_solve(geo):
	b, s, k = geo.angles_from_fractions(*rand_fractions(300, seed=9))
	L, _ = geo.lengths(b, s, k)
	rb, rs, rk = geo.solve(L)
	assert np.max(np.abs(rb - b)) < 1e-9 and np.max(np.abs(rs - s)) < 1e-9
	assert np.max(np.abs(np.angle(np.exp(1j * (rk - k))))) < 1e-7


def test_fraction_ends_are_stroke_ends_or_toggles(geo):
	lo, hi = geo.boom_range()
	L, _ = geo.lengths(np.array([lo, hi]), geo.stick0 - geo.boom0 + np.array([lo, hi]), 0.0)
	np.testing.assert_allclose(sorted(L[:, 0]), [geo.lmin[0], geo.lmax[0]], atol=1e-9)
	b = geo.boom_from_fraction(0.5)
	s = geo.stick_from_fraction(b, np.array([0.0, 1.0]))
	L, _ = geo.lengths(b, s, 0.0)
	np.testing.assert_allclose(sorted(L[:, 1]), [geo.lmin[1], geo.lmax[1]], atol=1e-9)


def _constraints(pins):
	"""C of docs/model.md ("Sixteen vectors, four loops") from the pins, for finite differences."""
	z = lambda p, q: pins[q] - pins[p]  # noqa: E731
	c12 = z("a", "g") + z("g", "f") + z("f", "b") + z("b", "a")
	c34 = z("c", "e") + z("e", "f") + z("f", "b") + z("b", "c")
	c56 = z("a", "i") + z("i", "j") + z("j", "d") + z("d", "a")
	c78 = z("a", "i") - z("a", "g") - z("g", "h") + z("i", "k") + z("k", "l") + z("l", "h")
	return np.concatenate([c12, c34, c56, c78])


def test_jacobian_matches_finite_differences(geo):
	"""Rotate each body's vectors by a small angle (the tracked angles of
	docs/model.md, one at a time) and compare dC with J's column."""
	pins, _ = geo.pose(*geo.angles_from_fractions(0.4, 0.5, 0.6))
	J = Geometry.jacobian(pins)
	vec = {1: "ag", 2: "gf", 3: "fb", 5: "ce", 6: "ef", 8: "ai", 9: "ij", 10: "jd", 11: "da",
	       13: "ik", 14: "kl", 15: "lh", 16: "gh", 4: "ba", 7: "bc"}
	col = [[1, 8, 11], [2, 6, 16], [3], [5], [9, 13], [10], [14], [15]]
	loops = [[(1, 1), (2, 1), (3, 1), (4, 1)], [(5, 1), (6, 1), (3, 1), (7, 1)],
		 [(8, 1), (9, 1), (10, 1), (11, 1)], [(8, 1), (1, -1), (16, -1), (13, 1), (14, 1), (15, 1)]]
	zv = {k: pins[q] - pins[p] for k, (p, q) in vec.items()}

	def C(rot):
		out = []
		for loop in loops:
			acc = np.zeros(2)
			for k, sg in loop:
				a = rot.get(k, 0.0)
				v = zv[k]
				acc = acc + sg * np.array([np.cos(a) * v[0] - np.sin(a) * v[1],
							   np.sin(a) * v[0] + np.cos(a) * v[1]])
			out.append(acc)
		return np.concatenate(out)
	np.testing.assert_allclose(C({}), 0.0, atol=1e-9)
	np.testing.assert_allclose(_constraints(pins), 0.0, atol=1e-9)
	h = 1e-7
	for n, ks in enumerate(col):
		num = (C({k: h for k in ks}) - C({k: -h for k in ks})) / (2 * h)
		np.testing.assert_allclose(J[:, n], num, atol=1e-6, err_msg=f"column {n}")


def test_sigma_at_the_pin_pose(geo, machine):
	# docs/model.md, "What the paper and a prototype found": about 0.60.
	pins, _ = geo.pose(geo.boom0, geo.stick0, geo.bucket0)
	assert abs(float(Geometry.sigma_of(pins)) - 0.60) < 0.01


def test_bucket_toggle_finder(geo):
	ub, us = geo.find_bucket_toggle_arm(0.85, 0.7, end=+1)
	b = geo.boom_from_fraction(ub)
	s = geo.stick_from_fraction(b, us)
	k = geo.bucket_from_fraction(b, s, 1.0)
	pins, _ = geo.pose(b, s, k)
	z14 = pins["l"] - pins["k"]
	z15 = pins["h"] - pins["l"]
	cross = z14[0] * z15[1] - z14[1] * z15[0]
	assert abs(cross) / (np.linalg.norm(z14) * np.linalg.norm(z15)) < 1e-6
	assert float(Geometry.sigma_of(pins)) < 1e-6
	# Just inside the range the linkage is regular again.
	k2 = geo.bucket_from_fraction(b, s, 0.8)
	p2, _ = geo.pose(b, s, k2)
	assert float(Geometry.sigma_of(p2)) > 0.1


def test_stick_toggles_lie_past_the_stroke(geo):
	# docs/model.md, "Singular poses": about 19 mm past full retraction and 46 mm
	# past full extension on the reference machine.
	folded, stretched = geo.stick_toggle_lengths()
	assert abs((geo.lmin[1] - folded) - 0.019) < 0.002
	assert abs((stretched - geo.lmax[1]) - 0.046) < 0.002


# --------------------------------------------------------------------- cycles
@pytest.mark.parametrize("kind", sorted(cycle.CYCLES))
def test_cycles_stay_in_stroke_and_under_speed(geo, kind):
	check_cycle(geo, kind)


def check_cycle(geo, kind):
	"""Three cycles of a kind on a machine (either front): assembled on
	its closure, in the strokes, under the speed limits, 25 to 35 s per
	cycle, with the sigma the kind is about. Returns (path, pins)."""
	rng = np.random.default_rng(5)
	c = cycle.CYCLES[kind](geo)
	path = cycle.build_path(geo, [c, c, c], rng)
	t = np.arange(0.0, path.duration, 0.005)
	b, s, k, _ = path.angles(t)
	pins, ok = geo.pose(b, s, k)
	assert ok.all() and geo.closure_ok(pins).all()
	L = geo.lengths_of(pins)
	assert np.all(L >= geo.lmin - 1e-9) and np.all(L <= geo.lmax + 1e-9)
	v = np.abs(np.diff(L, axis=0)) / 0.005
	if kind == "fast-dump":
		# the dump's own limit, and above bucketd's default max_speed of
		# 1 m/s plus its allowance of 1 mm per 5 ms frame
		assert 1.2 < v.max() <= cycle.FAST_DUMP_SPEED, f"cylinder speed {v.max():.3f} m/s"
		v = np.delete(v, np.flatnonzero(v[:, 2] > 0.5), axis=0)
	assert v.max() < 0.5, f"cylinder speed {v.max():.3f} m/s"
	# A cycle takes 25 to 35 s (the stick-toggle one waits at the stroke
	# end, up to 40 s).
	per = path.duration / 3
	assert 25.0 <= per <= (40.0 if kind == "stick-toggle" else 35.0), per
	sig = geo.sigma_of(pins)
	if kind in ("normal", "fast-dump"):
		assert sig.min() > 0.3
	elif kind == "toggle":
		assert sig.min() < 1e-3
	else:
		assert sig.min() < 0.25
	return path, pins


def test_other_machine(tmp_path):
	for k in (0.8, 1.25):
		m = load_machine(scaled_config(tmp_path, k))
		g = Geometry(m)
		rng = np.random.default_rng(1)
		for kind in sorted(cycle.CYCLES):
			path = cycle.build_path(g, [cycle.CYCLES[kind](g)], rng)
			t = np.arange(0.0, path.duration, 0.01)
			L, ok = g.lengths(*path.angles(t)[:3])
			assert ok.all()
			assert np.all(L >= g.lmin - 1e-9) and np.all(L <= g.lmax + 1e-9)


def test_pin_error_model(machine):
	m2 = machine.perturbed(0.005, seed=3)
	d = [np.linalg.norm(m2.pins[p] - machine.pins[p]) for p in PINS if p != "a"]
	assert max(d) <= 0.005 + 1e-12 and min(d) >= 0.0025 - 1e-12
	assert np.all(m2.pins["a"] == machine.pins["a"])
	m3 = machine.perturbed(0.005, seed=3)
	assert all(np.all(m2.pins[p] == m3.pins[p]) for p in PINS)


# ------------------------------------------------------------------- traces
def run_tracegen(*args):
	r = subprocess.run([TRACEGEN, *args], capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	return r


def decode(path):
	db = trace.load_dbc()
	ids = {db.get_message_by_name(n).frame_id: n for n in trace.MESSAGES.values()}
	out = {n: {"t": [], "stroke": [], "status": [], "dlc": []} for n in trace.MESSAGES}
	foreign = []
	for m in can.LogReader(path):
		name = ids.get(m.arbitration_id) if m.is_extended_id else None
		if name is None:
			foreign.append(m)
			continue
		key = SENSORS[list(trace.MESSAGES.values()).index(name)]
		d = out[key]
		d["t"].append(m.timestamp)
		d["dlc"].append(m.dlc)
		if m.dlc == 8:
			sig = db.decode_message(m.arbitration_id, bytes(m.data), decode_choices=False)
			d["stroke"].append(sig["Stroke"])
			d["status"].append(sig["SensorStatus"])
		else:
			d["stroke"].append(np.nan)
			d["status"].append(-1)
	for d in out.values():
		for k in d:
			d[k] = np.array(d[k], float)
	return out, foreign


@pytest.fixture(scope="module")
def faults_trace(tmp_path_factory):
	d = tmp_path_factory.mktemp("faults")
	out = str(d / "faults.log")
	run_tracegen("--config", CONFIG, "--scenario", "faults", "--duration", "40", "--seed", "11", "-o", out)
	meta = json.load(open(trace.sidecar(out, ".meta.json")))
	return out, meta, decode(out), trace.read_truth(trace.sidecar(out, ".truth.csv"))


def _faults(meta, kind):
	f = [x for x in meta["faults"] if x["kind"] == kind]
	assert f, f"no {kind} fault in the preset"
	return f


def _truth_stroke_at(truth, sensor, t):
	return np.interp(t, truth["time"], truth[f"{sensor}_stroke"])


def test_fault_dropout_present(faults_trace):
	_, meta, (dec, _), _ = faults_trace
	for f in _faults(meta, "dropout"):
		t = dec[f["sensor"]]["t"]
		assert not np.any((t >= f["start"]) & (t < f["end"]))
		assert np.any(t < f["start"]) and np.any(t >= f["end"])
		gap = np.diff(t).max()
		assert gap >= f["end"] - f["start"]


def test_fault_stuck_present(faults_trace):
	_, meta, (dec, _), truth = faults_trace
	for f in _faults(meta, "stuck"):
		d = dec[f["sensor"]]
		sel = (d["t"] >= f["start"]) & (d["t"] < f["end"]) & (d["dlc"] == 8)
		v = d["stroke"][sel]
		assert sel.sum() > 100 and np.ptp(v) == 0.0
		tr = _truth_stroke_at(truth, f["sensor"], d["t"][sel])
		assert np.ptp(tr) > 0.01  # the cylinder did move meanwhile


def test_fault_glitch_present(faults_trace):
	_, meta, (dec, _), truth = faults_trace
	for f in _faults(meta, "glitch"):
		d = dec[f["sensor"]]
		ok = d["dlc"] == 8
		err = d["stroke"][ok] - _truth_stroke_at(truth, f["sensor"], d["t"][ok])
		i = int(np.nonzero(d["t"][ok] >= f["start"])[0][0])
		assert abs(abs(err[i]) - abs(f["value"])) < 0.002
		# Only that sample: its neighbours are at noise level.
		assert abs(err[i - 1]) < 0.002 and abs(err[i + 1]) < 0.002


def test_fault_out_of_range_present(faults_trace, machine):
	_, meta, (dec, _), _ = faults_trace
	for f in _faults(meta, "out-of-range"):
		s = SENSORS.index(f["sensor"])
		d = dec[f["sensor"]]
		sel = (d["t"] >= f["start"]) & (d["t"] < f["end"]) & (d["dlc"] == 8)
		assert sel.sum() >= 19
		assert np.all(d["stroke"][sel] > machine.stroke[s])
		assert np.all(d["stroke"][~sel & (d["dlc"] == 8)] <= machine.stroke[s])


def test_fault_bad_dlc_present(faults_trace):
	_, meta, (dec, _), _ = faults_trace
	total = 0
	for f in _faults(meta, "bad-dlc"):
		d = dec[f["sensor"]]
		sel = (d["t"] >= f["start"]) & (d["t"] < f["end"])
		assert sel.sum() >= 9
		assert np.all(d["dlc"][sel] == f["value"])
		total += sel.sum()
	n_bad = sum(int(np.sum(d["dlc"] != 8)) for d in dec.values())
	assert n_bad == total == sum(f["frames"] for f in _faults(meta, "bad-dlc"))


def test_fault_sensor_status_present(faults_trace):
	_, meta, (dec, _), _ = faults_trace
	for f in _faults(meta, "sensor-fault"):
		d = dec[f["sensor"]]
		sel = (d["t"] >= f["start"]) & (d["t"] < f["end"]) & (d["dlc"] == 8)
		assert sel.sum() >= 39 and np.all(d["status"][sel] == f["value"])


def test_foreign_traffic_load(tmp_path):
	out = str(tmp_path / "foreign.log")
	run_tracegen("--scenario", "foreign", "--duration", "10", "--seed", "2", "-o", out)
	dec, foreign = decode(out)
	db = trace.load_dbc()
	ours = {m.frame_id for m in db.messages}
	assert foreign and not any(m.is_extended_id and m.arbitration_id in ours for m in foreign)
	bits = sum(1.2 * ((67 if m.is_extended_id else 47) + 8 * m.dlc) for m in foreign)
	load = bits / 10.0 / 500000
	assert 0.5 < load < 0.7, load
	assert any(m.is_extended_id for m in foreign) and any(not m.is_extended_id for m in foreign)


def test_noise_and_truth_consistent(faults_trace, machine):
	"""Healthy frames equal the truth within noise and quantisation, and
	the truth's tip is where the truth's angles put it."""
	out, meta, (dec, _), truth = faults_trace
	fault_t = [(f["start"] - 0.01, f["end"] + 0.01, f["sensor"]) for f in meta["faults"]]
	for s in SENSORS:
		d = dec[s]
		ok = (d["dlc"] == 8) & (d["status"] == 0)
		for a, b, fs in fault_t:
			if fs == s:
				ok &= ~((d["t"] >= a) & (d["t"] < b))
		err = d["stroke"][ok] - _truth_stroke_at(truth, s, d["t"][ok])
		assert 0.00012 < np.std(err) < 0.0003  # 0.2 mm noise, 0.1 mm steps
		assert np.max(np.abs(err)) < 0.0015
		assert np.all(np.abs(np.round(d["stroke"][ok] / 1e-4) * 1e-4 - d["stroke"][ok]) < 1e-8)
	# Tip from the truth pins and angles, by the chain a -> i -> k -> t.
	P = {p: np.array(v) for p, v in meta["pins_truth"].items()}
	ai = np.linalg.norm(P["i"] - P["a"])
	ik = np.linalg.norm(P["k"] - P["i"])
	kt = np.linalg.norm(P["t"] - P["k"])
	x = ai * np.cos(truth["boom_angle"]) + ik * np.cos(truth["stick_angle"]) + kt * np.cos(truth["bucket_angle"])
	y = ai * np.sin(truth["boom_angle"]) + ik * np.sin(truth["stick_angle"]) + kt * np.sin(truth["bucket_angle"])
	np.testing.assert_allclose(x, truth["tip_x"], atol=1e-6)
	np.testing.assert_allclose(y, truth["tip_y"], atol=1e-6)
	dt = np.diff(truth["time"])
	np.testing.assert_allclose(dt, 1.0 / machine.rate_hz, atol=2e-6)
	assert np.all(truth["sigma"] > 0.3)


def test_deterministic(tmp_path):
	a, b, c = (str(tmp_path / n) for n in ("a.log", "b.log", "c.log"))
	args = ["--scenario", "faults", "--duration", "8", "-o"]
	run_tracegen(*args, a, "--seed", "4")
	run_tracegen(*args, b, "--seed", "4")
	run_tracegen(*args, c, "--seed", "5")
	for suffix in ("", ):
		assert open(a, "rb").read() == open(b, "rb").read()
	assert open(trace.sidecar(a, ".truth.csv")).read() == open(trace.sidecar(b, ".truth.csv")).read()
	assert open(a, "rb").read() != open(c, "rb").read()


def test_candump_lines_are_plain(tmp_path):
	out = str(tmp_path / "n.log")
	run_tracegen("--scenario", "normal", "--duration", "2", "-o", out)
	lines = open(out).read().splitlines()
	assert len(lines) == 3 * 2 * 200

	def plain(x):
		fr = candump.parse_line(x)
		return fr is not None and fr.line() == x and fr.iface == "vcan0" and len(fr.data) <= 8 \
			and fr.comment is None and not fr.remote
	assert all(plain(x) for x in lines), [x for x in lines if not plain(x)][:3]
	t = [fr.t_us for fr in candump.parse_lines(lines)]
	assert t == sorted(t)


@pytest.mark.parametrize("fmt", ["asc", "blf"])
def test_other_formats_hold_the_same_frames(tmp_path, fmt):
	a = str(tmp_path / "x.log")
	b = str(tmp_path / f"x.{fmt}")
	run_tracegen("--scenario", "bad-dlc", "--duration", "6", "--seed", "3", "-o", a)
	run_tracegen("--scenario", "bad-dlc", "--duration", "6", "--seed", "3", "-o", b)
	ma, mb = list(can.LogReader(a)), list(can.LogReader(b))
	assert len(ma) == len(mb) > 0
	# ASC keeps times relative to the start of the measurement.
	ta, tb = ma[0].timestamp, mb[0].timestamp
	for x, y in zip(ma, mb):
		assert (x.arbitration_id, x.is_extended_id, x.dlc, bytes(x.data)) == \
			(y.arbitration_id, y.is_extended_id, y.dlc, bytes(y.data))
		assert abs((x.timestamp - ta) - (y.timestamp - tb)) < 2e-6


def test_subsample(tmp_path):
	a = str(tmp_path / "full.log")
	b = str(tmp_path / "sub50.log")
	run_tracegen("--scenario", "normal", "--duration", "10", "--seed", "1", "-o", a)
	run_tracegen("--subsample", a, "--rate", "50", "-o", b)
	dec, _ = decode(b)
	for s in SENSORS:
		t = dec[s]["t"]
		assert abs(len(t) - 500) <= 2
		np.testing.assert_allclose(np.diff(t), 0.02, atol=0.001)
	assert os.path.exists(trace.sidecar(b, ".truth.csv"))
	assert json.load(open(trace.sidecar(b, ".meta.json")))["sensor_rate_hz"] == 50
	c = str(tmp_path / "sub30.log")
	run_tracegen("--subsample", a, "--rate", "30", "-o", c)
	dec, _ = decode(c)
	for s in SENSORS:
		assert abs(len(dec[s]["t"]) - 300) <= 2
		assert np.diff(dec[s]["t"]).max() < 0.04


def test_rate_option_and_swing(tmp_path):
	a = str(tmp_path / "r.log")
	run_tracegen("--scenario", "swing", "--duration", "20", "--rate", "40", "--seed", "1", "-o", a)
	db = trace.load_dbc()
	sid = db.get_message_by_name("Swing").frame_id
	msgs = list(can.LogReader(a))
	sw = [db.decode_message(m.arbitration_id, bytes(m.data))["SwingAngle"] for m in msgs if m.arbitration_id == sid]
	assert abs(len(sw) - 800) <= 2 and max(sw) > 1.0  # swings about 90 degrees
	assert abs(len(msgs) - 4 * 800) <= 8


def test_scenarios_all_build(machine):
	for name in scenarios.PRESETS:
		sc, tm, path, faults, dur = scenarios.build(name, machine, duration=min(40.0, scenarios.PRESETS[name].duration), seed=1)
		assert path.duration >= dur
		for f in faults:
			assert f.start < dur


def test_cli_errors(tmp_path):
	bad = tmp_path / "bad.ini"
	bad.write_text("[machine]\nname = x\n[pins]\na = 0, 0\n[cylinders]\n")
	r = subprocess.run([TRACEGEN, "--config", str(bad), "-o", str(tmp_path / "x.log")],
			   capture_output=True, text=True)
	assert r.returncode == 1 and "[pins] b: missing" in r.stderr
	r = subprocess.run([TRACEGEN, "--scenario", "nope", "-o", str(tmp_path / "x.log")],
			   capture_output=True, text=True)
	assert r.returncode == 1 and "unknown scenario" in r.stderr
	r = subprocess.run([TRACEGEN, "--dropout", "boom:1", "-o", str(tmp_path / "x.log")],
			   capture_output=True, text=True)
	assert r.returncode == 1 and "SENSOR:START:DURATION" in r.stderr
	with pytest.raises(ValueError):
		Fault("dropout", "arm", 0, 1)
	with pytest.raises(ValueError):
		SensorModel(rate_hz=0)
