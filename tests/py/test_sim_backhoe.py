"""Tests of the trace generator's backhoe front (tools/bucketsim/backhoe.py).

As test_sim.py does for the face shovel, these check the backhoe's
kinematics against first principles: the four loops close with rigid
bodies at every pose, an independent root finder recovers the angles
from the lengths, the Jacobian agrees with finite differences of the
loop equations, and the bucket's singular place found from the length
parametrisation is where the length really stops changing with the
bucket angle. A configuration without [machine] front still means the
face shovel, byte for byte.
"""

import json
import os
import subprocess

import numpy as np
import pytest
from scipy.optimize import brentq

from bucketsim import cycle, family, scenarios, trace
from bucketsim.backhoe import LOOPS, PINS, BackhoeGeometry
from bucketsim.geometry import Geometry, geometry_of, load_machine
from test_sim import check_cycle

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
CONFIG = os.path.join(REPO, "etc", "reference-backhoe.ini")
SHOVEL = os.path.join(REPO, "etc", "reference-machine.ini")
TRACEGEN = os.path.join(REPO, "tools", "tracegen")
# Body of each tracked angle (LOOPS' columns) and the pins whose
# direction measures its rotation; the cylinders turn with their own pins.
BODY = {0: "af", 1: "fi", 2: "hj", 3: "jk", 4: "it", 5: "bc", 6: "de", 7: "gj"}


@pytest.fixture(scope="module")
def machine():
	return load_machine(CONFIG)


@pytest.fixture(scope="module")
def geo(machine):
	return geometry_of(machine)


def rand_fractions(n, seed=7, lo=0.0, hi=1.0):
	r = np.random.default_rng(seed)
	return r.uniform(lo, hi, n), r.uniform(lo, hi, n), r.uniform(lo, hi, n)


def _ang(v):
	return np.arctan2(v[..., 1], v[..., 0])


def _rot(v, a):
	c, s = np.cos(a), np.sin(a)
	return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def loop_residuals(P0, pins, L, rot=None):
	"""C of the four loops the way the tracker's model builds it: each
	rigid vector is its pin-pose vector turned by its body's rotation
	(measured at the pose from the body's reference pins), each cylinder
	vector has the cylinder's length along its own direction; rot adds
	small extra rotations {column: angle}. Shape [..., 8]."""
	rot = rot or {}
	turn = {c: _ang(pins[q] - pins[p]) - _ang(P0[q] - P0[p]) for c, (p, q) in BODY.items()}
	cyl = {5: 0, 6: 1, 7: 2}
	out = []
	for vecs in LOOPS:
		acc = 0.0
		for p, q, col in vecs:
			if col is None:
				v = np.broadcast_to(P0[q] - P0[p], pins["a"].shape)
			elif col in cyl:
				d = pins[q] - pins[p]
				v = d / np.linalg.norm(d, axis=-1)[..., None] * L[..., cyl[col]][..., None]
			else:
				v = _rot(np.broadcast_to(P0[q] - P0[p], pins["a"].shape), turn[col])
			acc = acc + _rot(v, np.full(v.shape[:-1], rot.get(col, 0.0)))
		out += [acc[..., 0], acc[..., 1]]
	return np.stack(out, axis=-1)


# ------------------------------------------------------------------ geometry
def test_front_selects_the_backhoe(machine, geo):
	assert machine.front == "backhoe" and isinstance(geo, BackhoeGeometry)
	assert set(machine.pins) == set(PINS)
	assert isinstance(geometry_of(load_machine(SHOVEL)), Geometry)


def test_pin_pose_is_reproduced(geo, machine):
	pins, ok = geo.pose(geo.boom0, geo.stick0, geo.bucket0)
	assert ok
	for p in PINS:
		np.testing.assert_allclose(pins[p], machine.pins[p], atol=1e-12)


def test_loops_close_across_the_stroke_box(geo, machine):
	"""Random poses over the whole reachable box, bucket range ends included."""
	ub, us, uk = rand_fractions(2000, seed=11)
	uk[:20], uk[20:40] = 0.0, 1.0
	pins, ok = geo.pose(*geo.angles_from_fractions(ub, us, uk))
	assert ok.all() and geo.closure_ok(pins).all()
	L = geo.lengths_of(pins)
	assert np.all(L >= geo.lmin - 1e-9) and np.all(L <= geo.lmax + 1e-9)
	C = loop_residuals(machine.pins, pins, L)
	assert np.abs(C).max() < 1e-9
	# A wrong length is seen: the check can fail.
	assert np.abs(loop_residuals(machine.pins, pins, L + [0.0, 0.0, 1e-3])).max() > 1e-4


def _solve_angles(geo, L):
	"""An independent inverse by 1-D root finding on each joint in turn,
	through pose() (which places the bucket by its angle, not by the
	cylinder length as the fractions do)."""
	blo, bhi = geo.boom_range()
	boom = brentq(lambda a: float(geo.lengths(a, a + geo.stick0 - geo.boom0, geo.bucket0)[0][0]) - L[0],
		      blo, bhi, xtol=1e-14)
	slo, shi = geo.stick_rel_range()
	stick = boom + brentq(lambda r: float(geo.lengths(boom, boom + r, geo.bucket0)[0][1]) - L[1],
			      slo, shi, xtol=1e-14)
	k0 = geo.bucket_from_fraction(boom, stick, 0.0)
	k1 = geo.bucket_from_fraction(boom, stick, 1.0)
	bucket = brentq(lambda a: float(geo.lengths(boom, stick, a)[0][2]) - L[2],
			float(k0), float(k1), xtol=1e-14)
	return boom, stick, bucket


def test_ik_round_trip_and_exact_solve(geo):
	ub, us, uk = rand_fractions(40, seed=3, lo=0.02, hi=0.98)
	b, s, k = geo.angles_from_fractions(ub, us, uk)
	L, ok = geo.lengths(b, s, k)
	assert ok.all()
	rb, rs, rk = geo.solve(L)
	for i in range(len(ub)):
		ib, is_, ik = _solve_angles(geo, L[i])
		for x, y in ((ib, b[i]), (is_, s[i]), (ik, k[i]), (rb[i], b[i]), (rs[i], s[i]), (rk[i], k[i])):
			assert abs(np.angle(np.exp(1j * (x - y)))) < 1e-8


def test_jacobian_matches_finite_differences(geo, machine):
	pins, _ = geo.pose(*geo.angles_from_fractions(0.4, 0.5, 0.6))
	L = geo.lengths_of(pins)
	J = BackhoeGeometry.jacobian(pins)
	h = 1e-7
	for n in range(8):
		num = (loop_residuals(machine.pins, pins, L, {n: h})
		       - loop_residuals(machine.pins, pins, L, {n: -h})) / (2 * h)
		np.testing.assert_allclose(J[:, n], num, atol=1e-6, err_msg=f"column {n}")


def test_fraction_ends_are_stroke_ends_or_the_dead_point(geo):
	lo, hi = geo.boom_range()
	L, _ = geo.lengths(np.array([lo, hi]), geo.stick0 - geo.boom0 + np.array([lo, hi]), geo.bucket0)
	np.testing.assert_allclose(sorted(L[:, 0]), [geo.lmin[0], geo.lmax[0]], atol=1e-9)
	b = geo.boom_from_fraction(0.5)
	L, _ = geo.lengths(b, geo.stick_from_fraction(b, np.array([0.0, 1.0])), geo.bucket0)
	np.testing.assert_allclose(sorted(L[:, 1]), [geo.lmin[1], geo.lmax[1]], atol=1e-9)
	# Each bucket end is a stroke end unless it is the toggle.
	s = geo.stick_from_fraction(b, 0.5)
	for u in (0.0, 1.0):
		pins, _ = geo.pose(b, s, geo.bucket_from_fraction(b, s, u))
		Lb = float(geo.lengths_of(pins)[2])
		at_stroke = min(abs(Lb - geo.lmin[2]), abs(Lb - geo.lmax[2])) < 1e-9
		assert at_stroke != bool(geo.bucket_toggle_end(b, s) == (1 if u else -1))


def _dead_point_by_angle(geo, b, s):
	"""The bucket angle where the bucket cylinder's length is extreme,
	found through pose() alone: a scan of the bucket angle over a full
	turn where the linkage assembles and stays on the pin pose's closure
	of the rocker-link dyad, then a golden-section refinement."""
	ks = s + np.linspace(-np.pi, np.pi, 7201)
	pins, ok = geo.pose(b, s, ks)
	L = np.where(ok, geo.lengths_of(pins)[:, 2], np.nan)
	dL = np.diff(L)
	flips = np.flatnonzero(np.sign(dL[1:]) * np.sign(dL[:-1]) < 0)
	return ks, L, flips


def test_sigma_vanishes_at_the_dead_point(geo):
	b = geo.boom_from_fraction(0.5)
	s = geo.stick_from_fraction(b, 0.5)
	end = int(geo.bucket_toggle_end(b, s))
	assert end != 0, "the reference backhoe's dead point must lie in the bucket stroke"
	u = 1.0 if end > 0 else 0.0
	k = geo.bucket_from_fraction(b, s, u)
	pins, _ = geo.pose(b, s, k)
	jk = pins["k"] - pins["j"]
	ik = pins["k"] - pins["i"]
	assert abs(jk[0] * ik[1] - jk[1] * ik[0]) / (np.linalg.norm(jk) * np.linalg.norm(ik)) < 1e-6
	assert float(BackhoeGeometry.sigma_of(pins)) < 1e-6
	# Found independently: the cylinder length over the bucket angle has
	# an extremum there, inside the stroke.
	ks, L, flips = _dead_point_by_angle(geo, b, s)
	Ld = float(geo.lengths_of(pins)[2])
	assert geo.lmin[2] < Ld < geo.lmax[2]
	near = [i for i in flips if abs(np.angle(np.exp(1j * (ks[i + 1] - k)))) < 2e-3]
	assert near, "no extremum of the bucket cylinder length at the dead point"
	assert abs(L[near[0] + 1] - Ld) < 1e-5
	# Just inside the range the linkage is regular again.
	p2, _ = geo.pose(b, s, geo.bucket_from_fraction(b, s, abs(u - 0.2)))
	assert float(BackhoeGeometry.sigma_of(p2)) > 0.1


def test_no_other_singularity_inside_the_strokes(geo):
	"""Away from the dead point sigma stays clear of 0: the cylinders never
	come into line with their triangles' arms, nor the rocker with the link."""
	ub, us, uk = rand_fractions(5000, seed=13)
	end = int(geo.bucket_toggle_end(0.0, 0.0))
	uk = 0.1 + 0.9 * uk if end < 0 else 0.9 * uk
	pins, _ = geo.pose(*geo.angles_from_fractions(ub, us, uk))
	assert BackhoeGeometry.sigma_of(pins).min() > 0.1


def test_family_finds_the_singular_places(geo, machine):
	keys = {k: end for k, fam, end, _ in family.singular_places(geo)}
	end = int(geo.bucket_toggle_end(0.0, 0.0))
	want = "bucket-toggle-curled" if end > 0 else "bucket-toggle-forward"
	assert want in keys and keys[want] == end
	for key in keys:
		d, path, dur = family.build(machine, key, 3)
		t = np.arange(0.0, dur, 0.01)
		pins, ok = geo.pose(*path.angles(t)[:3])
		assert ok.all() and geo.closure_ok(pins).all()
		L = geo.lengths_of(pins)
		assert np.all(L >= geo.lmin - 1e-9) and np.all(L <= geo.lmax + 1e-9)
		if key == want:
			assert BackhoeGeometry.sigma_of(pins).min() < 1e-6


# --------------------------------------------------------------------- cycles
@pytest.mark.parametrize("kind", sorted(cycle.CYCLES))
def test_cycles_stay_in_stroke_and_under_speed(geo, kind):
	path, pins = check_cycle(geo, kind)
	if kind == "toggle":
		assert BackhoeGeometry.sigma_of(pins).min() < 1e-6
	# A backhoe digs toward the machine: the crowd pulls the tip in.
	if kind == "normal":
		kf = {f.phase: f for f in path.kf[:8]}
		tip = lambda f: geo.pose(*geo.angles_from_fractions(*f.u[:3]))[0]["t"][0]  # noqa: E731
		assert tip(kf["crowd"]) < tip(kf["start"]) - 1.0


def test_scenarios_stay_in_stroke(machine, geo):
	for name in scenarios.PRESETS:
		sc, tm, path, faults, dur = scenarios.build(name, machine, duration=40.0, seed=1)
		g = geometry_of(tm)
		t = np.arange(0.0, dur, 0.02)
		pins, ok = g.pose(*path.angles(t)[:3])
		assert ok.all() and g.closure_ok(pins).all(), name
		L = g.lengths_of(pins)
		assert np.all(L >= g.lmin - 1e-9) and np.all(L <= g.lmax + 1e-9), name


# ---------------------------------------------------------------- tracegen
def test_tracegen_truth_on_the_backhoe(tmp_path, geo):
	out = tmp_path / "bh.log"
	r = subprocess.run([TRACEGEN, "--config", CONFIG, "--scenario", "normal", "--duration", "30",
			    "--seed", "2", "-o", str(out)], capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	tr = trace.read_truth(str(tmp_path / "bh.truth.csv"))
	meta = json.load(open(tmp_path / "bh.meta.json"))
	assert set(meta["pins_config"]) == set(PINS)
	for c in ("boom_angle", "stick_angle", "bucket_angle"):
		assert np.all(tr[c] > -np.pi) and np.all(tr[c] <= np.pi)
	# The bucket angle (i -> t) passes pi on the way to the curl and back.
	assert np.sum(np.abs(np.diff(tr["bucket_angle"])) > np.pi) >= 2
	# The truth's tip is t of the pose its stroke columns give.
	L = np.stack([tr[f"{c}_stroke"] for c in ("boom", "stick", "bucket")], axis=-1) + geo.lmin
	pins, _ = geo.pose(*geo.solve(L))
	np.testing.assert_allclose(pins["t"][:, 0], tr["tip_x"], atol=1e-6)
	np.testing.assert_allclose(pins["t"][:, 1], tr["tip_y"], atol=1e-6)
	assert tr["sigma"].min() > 0.3


def test_face_shovel_is_the_default(tmp_path):
	"""front = face_shovel written out gives the same bytes as no key."""
	text = open(SHOVEL).read().replace("[machine]\n", "[machine]\nfront = face_shovel\n", 1)
	cfg = tmp_path / "explicit.ini"
	cfg.write_text(text)
	outs = []
	for c, name in ((SHOVEL, "a.log"), (str(cfg), "b.log")):
		r = subprocess.run([TRACEGEN, "--config", c, "--scenario", "toggle", "--duration", "8",
				    "--seed", "4", "-o", str(tmp_path / name)], capture_output=True, text=True)
		assert r.returncode == 0, r.stderr
		outs.append((tmp_path / name).read_bytes() + (tmp_path / name).with_suffix(".truth.csv").read_bytes())
	assert outs[0] == outs[1]


def test_unknown_front_is_refused(tmp_path):
	cfg = tmp_path / "bad.ini"
	cfg.write_text(open(CONFIG).read().replace("front = backhoe", "front = dragline"))
	r = subprocess.run([TRACEGEN, "--config", str(cfg), "-o", str(tmp_path / "x.log")],
			   capture_output=True, text=True)
	assert r.returncode == 1 and "[machine] front" in r.stderr and "dragline" in r.stderr


@pytest.mark.parametrize("name", ["normal", "toggle"])
def test_face_shovel_traces_unchanged(tmp_path, name):
	"""The face shovel's regression traces come out of the generator byte
	for byte as they were made (tests/traces/make-traces.sh)."""
	path = os.path.join(REPO, "tests", "traces", f"{name}.log")
	lines = open(path, encoding="utf-8").read().splitlines(True)
	made = next(l for l in lines if l.startswith("# made with: "))
	args = made.split("tools/tracegen ", 1)[1].split(" -o ")[0].split()
	r = subprocess.run([TRACEGEN, *args, "-o", str(tmp_path / f"{name}.log")], cwd=REPO,
			   capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	assert (tmp_path / f"{name}.log").read_text(encoding="utf-8").splitlines(True) == \
		[l for l in lines if not l.startswith("#")]


def test_surveygen_on_the_backhoe(tmp_path, geo):
	"""A survey session of the backhoe: the surveyed points are its pins at
	the poses its cylinder lengths give; a shovel-only pin is refused."""
	gen = os.path.join(REPO, "tools", "surveygen")
	out = tmp_path / "s"
	r = subprocess.run([gen, "--config", CONFIG, "--seed", "5", "--poses", "4", "--points", "tk",
			    "--pin-error", "0", "--zero-error", "0", "--survey-sd", "0", "-o", str(out)],
			   capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	rows = open(str(out) + ".survey.csv").read().splitlines()[1:]
	pts = {}
	for row in rows:
		pose, _, _, p, x, y = row.split(",")
		pts.setdefault(pose, {})[p] = np.array([float(x), float(y)])
	assert len(pts) == 4
	for d in pts.values():
		# t and k ride on the bucket: their distance is the bucket's.
		assert abs(np.linalg.norm(d["t"] - d["k"]) - np.linalg.norm(geo.P0["t"] - geo.P0["k"])) < 1e-5
	r = subprocess.run([gen, "--config", CONFIG, "--points", "tl", "-o", str(out)],
			   capture_output=True, text=True)
	assert r.returncode == 1 and "b..k only" in r.stderr
