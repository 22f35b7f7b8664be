"""Machine geometry and inverse kinematics of the shovel front.

Independent of the C code on purpose: the tracker solves the linkage from
the three cylinder lengths; this module goes the other way, from the three
joint angles to the pins and the pin-to-pin cylinder lengths, so that each
implementation checks the other.

Conventions (docs/model.md, The linkage): machine frame, x forward, y up,
origin at the boom foot pin a, radians counter-clockwise from +x.
boom angle = direction a->i, stick angle = direction i->k, bucket angle =
direction k->t.

Bodies and pins (docs/model.md): house a b c, boom a g d i,
rocker e f g h (pivot g), rigid link b-f, stick i j k, bucket k l t;
cylinders c-e (boom), d-j (stick), h-l (bucket).

Every pose function is vectorised: angles may be arrays of any shape.
"""

import math

import numpy as np

from . import ini, linkage

PINS = "abcdefghijklt"
CYLINDERS = ("boom", "stick", "bucket")
# [machine] front: the pins each front's [pins] holds.
FRONT_PINS = {"face_shovel": PINS, "backhoe": "abcdefghijkt"}


def _rot(v, ang):
	"""Rotate the 2-vectors v[..., 2] by ang[...] (broadcast)."""
	c, s = np.cos(ang), np.sin(ang)
	return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def _angle(v):
	return np.arctan2(v[..., 1], v[..., 0])


def _cross(u, v):
	return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _wrap(a):
	return (a + np.pi) % (2 * np.pi) - np.pi


class Machine:
	"""A machine configuration: the pins at one valid pose, the cylinders
	(retracted pin-to-pin length and usable stroke), the tracker rate
	(rate_hz) and the other [tracker] keys as text (tracker)."""

	def __init__(self, name, pins, retracted, stroke, rate_hz=200.0,
		     boom_foot_height=0.0, boom_foot_ahead_of_swing=0.0, tracker=None,
		     front="face_shovel"):
		self.name = name
		self.front = front
		self.pin_names = FRONT_PINS[front]
		self.pins = {p: np.array(pins[p], dtype=float) for p in self.pin_names}
		self.retracted = np.array(retracted, dtype=float)
		self.stroke = np.array(stroke, dtype=float)
		self.rate_hz = float(rate_hz)
		self.boom_foot_height = float(boom_foot_height)
		self.boom_foot_ahead_of_swing = float(boom_foot_ahead_of_swing)
		self.tracker = dict(tracker or {})

	def perturbed(self, error_m, seed):
		"""A copy whose pins differ by up to error_m (the truth model of a
		machine that is not built exactly as its drawing). Pin a stays at
		the origin since it defines the frame; each other pin moves in a
		random direction by a distance uniform in [error_m/2, error_m],
		so every pin really is off by millimetres, not by nothing."""
		rng = np.random.default_rng(seed)
		pins = {}
		for p in self.pin_names:
			if p == "a" or error_m <= 0:
				pins[p] = self.pins[p].copy()
				continue
			ang = rng.uniform(-np.pi, np.pi)
			r = rng.uniform(0.5, 1.0) * error_m
			pins[p] = self.pins[p] + r * np.array([math.cos(ang), math.sin(ang)])
		return self._with_pins(self.name + "+pin-error", pins)

	def with_pin_offsets(self, offsets):
		"""A copy with explicit pin offsets {pin: (dx, dy)} in metres."""
		pins = {p: self.pins[p] + np.asarray(offsets.get(p, (0.0, 0.0)), float) for p in self.pin_names}
		return self._with_pins(self.name + "+pin-offsets", pins)

	def _with_pins(self, name, pins):
		return Machine(name, pins, self.retracted, self.stroke, self.rate_hz,
			       self.boom_foot_height, self.boom_foot_ahead_of_swing, self.tracker,
			       self.front)


def load_machine(path):
	"""Read a machine INI in the layout of etc/reference-machine.ini (or
	etc/reference-backhoe.ini: [machine] front picks the pins). The
	[tracker] section's keys are kept as text in Machine.tracker."""
	cfg = ini.read(path)
	for sec in ("machine", "pins", "cylinders"):
		if sec not in cfg:
			raise ValueError(f"{path}: [{sec}] missing")
	front = cfg.text("machine", "front", "face_shovel")
	if front not in FRONT_PINS:
		raise ValueError(f"{path}: [machine] front: {front!r} is not one of {', '.join(FRONT_PINS)}")
	pins = {p: cfg.pin("pins", p) for p in FRONT_PINS[front]}
	ret = [cfg.number("cylinders", f"{c}_retracted") for c in CYLINDERS]
	stk = [cfg.number("cylinders", f"{c}_stroke") for c in CYLINDERS]
	return Machine(cfg.text("machine", "name", "machine"), pins, ret, stk,
		       cfg.number("tracker", "rate_hz", 200),
		       cfg.number("machine", "boom_foot_height", 0),
		       cfg.number("machine", "boom_foot_ahead_of_swing", 0),
		       tracker=cfg.get("tracker", {}), front=front)


def geometry_of(machine):
	"""The kinematics of machine's front: Geometry (face shovel) or
	backhoe.BackhoeGeometry, which share their interface."""
	if machine.front == "backhoe":
		from .backhoe import BackhoeGeometry
		return BackhoeGeometry(machine)
	return Geometry(machine)


def circle_intersect(p, rp, q, rq, side):
	"""Points x with |x-p| = rp and |x-q| = rq, on the side of the line
	p->q given by sign(cross(q-p, x-p)) == side. Returns (x, ok) where ok
	is False where the circles do not meet (x is then the nearest
	point: the two-bar linkage stretched or folded flat)."""
	d = q - p
	dist = np.hypot(d[..., 0], d[..., 1])
	a = (rp ** 2 - rq ** 2 + dist ** 2) / (2 * dist)
	h2 = rp ** 2 - a ** 2
	ok = h2 >= 0
	h = np.sqrt(np.maximum(h2, 0.0))
	ux = d / dist[..., None]
	nx = np.stack([-ux[..., 1], ux[..., 0]], axis=-1)
	x = p + a[..., None] * ux + (side * h)[..., None] * nx
	return x, ok


class Geometry:
	"""The kinematics of one machine: joint angles -> pin positions ->
	cylinder lengths, keeping the closure (assembly mode) of the pin pose
	in the configuration."""

	front = "face_shovel"
	pin_names = PINS

	def __init__(self, machine):
		self.m = machine
		P = machine.pins
		self.P0 = P
		self.boom0 = float(_angle(P["i"] - P["a"]))
		self.stick0 = float(_angle(P["k"] - P["i"]))
		self.bucket0 = float(_angle(P["t"] - P["k"]))
		self.rocker0 = float(_angle(P["f"] - P["g"]))
		self.r_gf = float(np.linalg.norm(P["f"] - P["g"]))
		self.r_bf = float(np.linalg.norm(P["f"] - P["b"]))
		# Closure of the four-bar a-g-f-b: which side of g->b f lies on.
		self.side_f = float(np.sign(_cross(P["b"] - P["g"], P["f"] - P["g"])))
		# Stick loop: psi_s = angle at i from (d-i) to (j-i).
		self.r_id = float(np.linalg.norm(P["d"] - P["i"]))
		self.r_ij = float(np.linalg.norm(P["j"] - P["i"]))
		self.psi_s0 = float(_wrap(_angle(P["j"] - P["i"]) - _angle(P["d"] - P["i"])))
		self.side_s = float(np.sign(self.psi_s0))
		# Bucket loop: psi_k = angle at k from (h-k) to (l-k).
		self.r_kl = float(np.linalg.norm(P["l"] - P["k"]))
		psi_k0 = _wrap(_angle(P["l"] - P["k"]) - _angle(P["h"] - P["k"]))
		self.side_k = float(np.sign(psi_k0))
		# Offset of the bucket lever k->l from the bucket angle k->t.
		self.lever_k = float(_wrap(_angle(P["l"] - P["k"]) - self.bucket0))
		self.lmin = machine.retracted
		self.lmax = machine.retracted + machine.stroke
		self._boom_range = None

	# ------------------------------------------------------------ poses
	def boom_pins(self, boom):
		"""Pins g, d, i (boom) and e, f, h (rocker) for boom angle(s).
		Returns (dict, ok): ok False where the four-bar cannot assemble."""
		P = self.P0
		boom = np.asarray(boom, float)
		db = boom - self.boom0
		out = {}
		for p in "gdi":
			out[p] = _rot(np.broadcast_to(P[p], boom.shape + (2,)), db)
		b = np.broadcast_to(P["b"], boom.shape + (2,))
		f, ok = circle_intersect(out["g"], np.full(boom.shape, self.r_gf), b,
					 np.full(boom.shape, self.r_bf), -self.side_f)
		# circle_intersect measures the side on g->b with x-g; our side_f
		# is cross(b-g, f-g), the same quantity: recompute to be sure.
		s = np.sign(_cross(b - out["g"], f - out["g"]))
		if np.any((s != self.side_f) & ok):
			f, ok = circle_intersect(out["g"], np.full(boom.shape, self.r_gf), b,
						 np.full(boom.shape, self.r_bf), self.side_f)
		out["f"] = f
		dr = _angle(f - out["g"]) - self.rocker0
		for p in "eh":
			out[p] = out["g"] + _rot(np.broadcast_to(P[p] - P["g"], boom.shape + (2,)), dr)
		out["a"] = np.broadcast_to(P["a"], boom.shape + (2,)).copy()
		out["b"] = b.copy()
		out["c"] = np.broadcast_to(P["c"], boom.shape + (2,)).copy()
		return out, ok

	def pose(self, boom, stick, bucket):
		"""All pins for the joint angles (arrays broadcast together).
		Returns (pins dict name -> [..., 2], ok)."""
		boom, stick, bucket = np.broadcast_arrays(np.asarray(boom, float),
							  np.asarray(stick, float),
							  np.asarray(bucket, float))
		P = self.P0
		pins, ok = self.boom_pins(boom)
		ds = stick - self.stick0
		for p in "jk":
			pins[p] = pins["i"] + _rot(np.broadcast_to(P[p] - P["i"], boom.shape + (2,)), ds)
		dk = bucket - self.bucket0
		for p in "lt":
			pins[p] = pins["k"] + _rot(np.broadcast_to(P[p] - P["k"], boom.shape + (2,)), dk)
		return pins, ok

	@staticmethod
	def lengths_of(pins):
		"""Pin-to-pin cylinder lengths (boom c-e, stick d-j, bucket h-l)."""
		return np.stack([np.linalg.norm(pins["e"] - pins["c"], axis=-1),
				 np.linalg.norm(pins["j"] - pins["d"], axis=-1),
				 np.linalg.norm(pins["l"] - pins["h"], axis=-1)], axis=-1)

	def lengths(self, boom, stick, bucket):
		pins, ok = self.pose(boom, stick, bucket)
		return self.lengths_of(pins), ok

	def closure_ok(self, pins):
		"""True where the pose keeps the configured assembly mode of all
		three loops (a pose on the other branch is not this machine)."""
		# A pose exactly on a toggle (cross product 0, to rounding) belongs
		# to both branches, so allow a hair of the wrong sign.
		tol = 1e-9
		s_f = _cross(pins["b"] - pins["g"], pins["f"] - pins["g"]) * self.side_f
		s_s = _cross(pins["d"] - pins["i"], pins["j"] - pins["i"]) * self.side_s
		s_k = _cross(pins["h"] - pins["k"], pins["l"] - pins["k"]) * self.side_k
		return (s_f > -tol) & (s_s > -tol) & (s_k > -tol)

	# ------------------------------------------------------- joint ranges
	def boom_range(self):
		"""[lo, hi] boom angles reachable by the boom cylinder's stroke
		with the four-bar assembled, the interval that holds the pin pose.
		Found by a fine scan then bisection on the stroke ends."""
		if self._boom_range is not None:
			return self._boom_range
		grid = self.boom0 + np.linspace(-np.pi / 2, np.pi / 2, 20001)
		pins, ok = self.boom_pins(grid)
		L = np.linalg.norm(pins["e"] - pins["c"], axis=-1)
		good = ok & (L >= self.lmin[0]) & (L <= self.lmax[0])
		i0 = int(np.argmin(np.abs(grid - self.boom0)))
		if not good[i0]:
			raise ValueError("boom cylinder length at the pin pose lies outside its stroke")
		lo = i0
		while lo > 0 and good[lo - 1]:
			lo -= 1
		hi = i0
		while hi < len(grid) - 1 and good[hi + 1]:
			hi += 1

		def edge(a_in, a_out):
			for _ in range(60):
				mid = 0.5 * (a_in + a_out)
				p, k = self.boom_pins(np.array(mid))
				Lm = float(np.linalg.norm(p["e"] - p["c"]))
				if bool(k) and self.lmin[0] <= Lm <= self.lmax[0]:
					a_in = mid
				else:
					a_out = mid
			return a_in

		blo = edge(grid[lo], grid[lo - 1]) if lo > 0 else grid[lo]
		bhi = edge(grid[hi], grid[hi + 1]) if hi < len(grid) - 1 else grid[hi]
		self._boom_range = (float(blo), float(bhi))
		return self._boom_range

	def _psi_range(self, r1, r2, lmin, lmax, side):
		"""Angles psi (between the two arms r1, r2 of a triangle whose
		third side is a cylinder) on the configured side for lengths in
		[lmin, lmax]; returns (psi at lmin, psi at lmax, toggle_lo,
		toggle_hi): toggle_lo True where the cylinder cannot get as short
		as lmin because the arms fold flat first (psi = 0, a toggle),
		toggle_hi where it cannot get as long as lmax (psi = pi)."""
		def psi(L):
			c = (r1 ** 2 + r2 ** 2 - L ** 2) / (2 * r1 * r2)
			return side * np.arccos(np.clip(c, -1.0, 1.0))
		tog_lo = np.abs(r1 - r2) > lmin
		tog_hi = (r1 + r2) < lmax
		return psi(lmin), psi(lmax), tog_lo, tog_hi

	def stick_rel_range(self):
		"""Reachable range of the stick angle relative to the boom angle
		(stick - boom), [lo, hi], and where the stick toggles lie."""
		p_lo, p_hi, _, _ = self._psi_range(self.r_id, self.r_ij, self.lmin[1], self.lmax[1], self.side_s)
		rel0 = self.stick0 - self.boom0
		a = rel0 + (float(p_lo) - self.psi_s0)
		b = rel0 + (float(p_hi) - self.psi_s0)
		return (min(a, b), max(a, b))

	def stick_from_fraction(self, boom, u):
		lo, hi = self.stick_rel_range()
		return np.asarray(boom) + lo + np.asarray(u) * (hi - lo)

	def boom_from_fraction(self, u):
		lo, hi = self.boom_range()
		return lo + np.asarray(u, float) * (hi - lo)

	def _bucket_frame(self, boom, stick):
		"""r = |h-k| and the direction of k->h for the arm pose."""
		pins, _ = self.pose(boom, stick, np.zeros(np.broadcast(np.asarray(boom), np.asarray(stick)).shape))
		v = pins["h"] - pins["k"]
		return np.hypot(v[..., 0], v[..., 1]), _angle(v)

	def bucket_length_range(self, boom, stick):
		"""Reachable bucket cylinder lengths [lo, hi] at the arm pose on the
		configured closure: the stroke, cut where the bucket lever and the
		cylinder fold flat (the bucket toggles, z14 parallel to z15, at
		|h-k| -+ |k-l|). Returns (lo, hi, toggle_at_lo, toggle_at_hi, r,
		direction of k->h)."""
		r, ang_hk = self._bucket_frame(boom, stick)
		fold = np.abs(r - self.r_kl)
		stretch = r + self.r_kl
		tog_lo = fold > self.lmin[2]
		tog_hi = stretch < self.lmax[2]
		lo = np.where(tog_lo, fold, self.lmin[2])
		hi = np.where(tog_hi, stretch, self.lmax[2])
		return lo, hi, tog_lo, tog_hi, r, ang_hk

	def _bucket_angle_at_length(self, L, r, ang_hk):
		c = (r ** 2 + self.r_kl ** 2 - L ** 2) / (2 * r * self.r_kl)
		psi = self.side_k * np.arccos(np.clip(c, -1.0, 1.0))
		return ang_hk + psi - self.lever_k

	def bucket_range(self, boom, stick):
		"""Reachable bucket angles [lo, hi] at the arm pose (boom, stick),
		and which end is a toggle rather than a stroke end: returns (lo,
		hi, toggle_at_lo, toggle_at_hi). hi is the curled-back end."""
		Llo, Lhi, tlo, thi, r, ang = self.bucket_length_range(boom, stick)
		a = self._bucket_angle_at_length(Llo, r, ang)
		b = self._bucket_angle_at_length(Lhi, r, ang)
		# With side_k < 0 a longer cylinder rolls the bucket forward.
		if self.side_k > 0:
			return a, b, tlo, thi
		return b, a, thi, tlo

	def bucket_from_fraction(self, boom, stick, u):
		"""Bucket angle at fraction u of its reachable range (0 = rolled
		forward, 1 = curled back). The fraction runs linearly in cylinder
		length, not in angle: the angle's range ends move with an infinite
		slope where a toggle meets a stroke end, the length's do not, so
		the bucket cylinder never jumps in speed there."""
		Llo, Lhi, _, _, r, ang = self.bucket_length_range(boom, stick)
		u = np.asarray(u, float)
		ul = u if self.side_k > 0 else 1.0 - u
		L = Llo + ul * (Lhi - Llo)
		return self._bucket_angle_at_length(L, r, ang)

	def angles_from_fractions(self, ub, us, uk):
		"""Joint angles for fractions of each joint's reachable range:
		ub of the boom range (0 = down), us of the stick range relative to
		the boom (0 = stick in), uk of the bucket range at that arm pose
		(0 = bucket rolled forward/down, 1 = curled back)."""
		boom = self.boom_from_fraction(ub)
		stick = self.stick_from_fraction(boom, us)
		bucket = self.bucket_from_fraction(boom, stick, uk)
		return boom, stick, bucket

	# ------------------------------------------------------ exact solve
	def solve(self, L):
		"""Exact assembly: joint angles from cylinder lengths L[..., 3] on
		this geometry, keeping the configured closure (lengths beyond a
		toggle give the toggle pose). The yardstick for a tracker that is
		given the wrong pins: its error cannot be expected to beat this
		solve's on the same wrong pins. Vectorised bisection on the boom
		(the boom cylinder length is monotonic over its range), closed
		forms for the stick and the bucket."""
		L = np.asarray(L, float)
		lo, hi = self.boom_range()
		a = np.full(L.shape[:-1], lo)
		b = np.full(L.shape[:-1], hi)
		pa, _ = self.boom_pins(a)
		La = np.linalg.norm(pa["e"] - pa["c"], axis=-1)
		sgn = np.sign(self.lengths(np.array(hi), 0.0, 0.0)[0][..., 0] - self.lengths(np.array(lo), 0.0, 0.0)[0][..., 0])
		for _ in range(60):
			m = 0.5 * (a + b)
			pm, _ = self.boom_pins(m)
			Lm = np.linalg.norm(pm["e"] - pm["c"], axis=-1)
			below = (Lm - L[..., 0]) * sgn < 0
			a = np.where(below, m, a)
			b = np.where(below, b, m)
		boom = 0.5 * (a + b)
		del La
		c = (self.r_id ** 2 + self.r_ij ** 2 - L[..., 1] ** 2) / (2 * self.r_id * self.r_ij)
		psi_s = self.side_s * np.arccos(np.clip(c, -1.0, 1.0))
		stick = boom + (self.stick0 - self.boom0) + (psi_s - self.psi_s0)
		r, ang = self._bucket_frame(boom, stick)
		bucket = self._bucket_angle_at_length(L[..., 2], r, ang)
		return boom, stick, bucket

	# ---------------------------------------------------- singular places
	def bucket_toggle_end(self, boom, stick):
		"""Which end of the bucket range is the bucket toggle (z14
		parallel to z15) at this arm pose: +1 the curled end (fraction 1),
		-1 the forward end (fraction 0), 0 neither (both ends are stroke
		ends)."""
		_, _, tlo, thi = self.bucket_range(boom, stick)
		return np.where(thi, 1, np.where(tlo, -1, 0))

	def find_bucket_toggle_arm(self, ub_near, us_near, end=+1, n=61):
		"""The arm pose (ub, us), nearest to (ub_near, us_near), at which
		the bucket's range ends in the toggle on the given end (+1 curled,
		-1 forward). Derived from the geometry: scans the arm's range.
		Raises ValueError if this machine has no such pose."""
		u = np.linspace(0.0, 1.0, n)
		UB, US = np.meshgrid(u, u, indexing="ij")
		boom = self.boom_from_fraction(UB)
		stick = self.stick_from_fraction(boom, US)
		e = self.bucket_toggle_end(boom, stick)
		cand = e == end
		if not np.any(cand):
			raise ValueError("no arm pose of this machine lets the bucket reach its toggle "
					 "on the %s end" % ("curled" if end > 0 else "forward"))
		d2 = (UB - ub_near) ** 2 + (US - us_near) ** 2
		d2 = np.where(cand, d2, np.inf)
		# Prefer a pose a little inside the region so that the toggle
		# holds under the cycle's small variations: step 2 cells inward.
		idx = np.unravel_index(np.argmin(d2), d2.shape)
		best = idx
		for di in (-2, -1, 0, 1, 2):
			for dj in (-2, -1, 0, 1, 2):
				ii, jj = idx[0] + di, idx[1] + dj
				if 0 <= ii < n and 0 <= jj < n:
					ok = all(cand[min(max(ii + a, 0), n - 1), min(max(jj + b, 0), n - 1)]
						 for a in (-2, 0, 2) for b in (-2, 0, 2))
					if ok and d2[ii, jj] < np.inf:
						best = (ii, jj)
						break
			else:
				continue
			break
		return float(UB[best]), float(US[best])

	def stick_toggle_lengths(self):
		"""Stick cylinder lengths at its two toggles (z9 parallel to z10:
		j on the line i-d): (folded, stretched). Compare with the stroke
		ends lmin[1], lmax[1] to see how far past the stroke they lie."""
		return abs(self.r_id - self.r_ij), self.r_id + self.r_ij

	def stick_stroke_ends(self):
		"""Stick fractions of the two stroke ends (0 = fully retracted
		side... as fractions of the relative range) and which fraction is
		the retracted end."""
		# psi grows with length on the configured side, so the fraction
		# that maps to the shortest length depends on the sign.
		lo, hi = self.stick_rel_range()
		rel0 = self.stick0 - self.boom0
		p_lo, _, _, _ = self._psi_range(self.r_id, self.r_ij, self.lmin[1], self.lmax[1], self.side_s)
		rel_at_min = rel0 + (float(p_lo) - self.psi_s0)
		u_retracted = 0.0 if abs(rel_at_min - lo) < abs(rel_at_min - hi) else 1.0
		return {"retracted": u_retracted, "extended": 1.0 - u_retracted}

	# ---------------------------------------------------------- outputs
	@staticmethod
	def angles_of(pins):
		return (_angle(pins["i"] - pins["a"]), _angle(pins["k"] - pins["i"]),
			_angle(pins["t"] - pins["k"]))

	@staticmethod
	def jacobian(pins):
		"""The 8x8 J = dC/dtheta_v of the vector-loop model (linkage.py)
		at the pose given by its pins (arrays [..., 2]); returns
		[..., 8, 8]. Column n of loop L's rows holds d(d_k z_k)/d theta_k
		= j d_k z_k = (-y, x) of each vector k that turns with theta_v[n],
		with the vector's sign in the loop."""
		J = None
		for k, (p, q) in linkage.VECTORS.items():
			col = linkage.ANGLE_OF[k][0]
			if col is None:
				continue  # a house vector: it never turns
			x = pins[q] - pins[p]
			if J is None:
				J = np.zeros(x.shape[:-1] + (8, 8))
			for loop, sgn in linkage.LOOPS[k]:
				J[..., 2 * loop, col] += sgn * -x[..., 1]
				J[..., 2 * loop + 1, col] += sgn * x[..., 0]
		return J

	@classmethod
	def sigma_of(cls, pins):
		"""Smallest singular value of J at the pose(s)."""
		return np.linalg.svd(cls.jacobian(pins), compute_uv=False)[..., -1]

	def sigma(self, boom, stick, bucket):
		pins, _ = self.pose(boom, stick, bucket)
		return self.sigma_of(pins)
