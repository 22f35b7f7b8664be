"""Machine geometry and inverse kinematics of the backhoe front.

The backhoe's counterpart of geometry.Geometry (the face shovel), with the
same interface, so that cycles, scenarios, traces and families run on
either front (geometry.geometry_of picks one from [machine] front).
Independent of the C code on purpose, as for the shovel.

Bodies and pins (docs/model.md, The backhoe): house a b, boom a c d f,
stick f e g h i, rocker h j, link j k, bucket i k t; cylinders b-c (boom),
d-e (stick), g-j (bucket). Outputs: boom angle = direction a->f, stick
angle = f->i, bucket angle = i->t.

Each cylinder closes a triangle of two rigid arms: at a (a-b on the house,
a-c on the boom), at f (f-d on the boom, f-e on the stick) and at h (h-g
on the stick, h-j on the rocker), so the boom and stick angles and the
rocker's follow from the lengths in closed form. The rocker then drives
the bucket through the four-bar h-j-k-i: the bucket is the dyad j-k-i
on the configured side of the line i-j. Where that dyad goes flat (link
j-k in line with the bucket lever i-k) the bucket cylinder's length has
a maximum or minimum over the bucket angle and the loops' Jacobian is
singular: the backhoe's bucket toggle. All of the bucket linkage lives
on the stick, so the bucket's range and its toggle are the same at every
arm pose.

Tracked angles of the vector-loop model (the order of the Jacobian's
columns): boom, stick, rocker, link, bucket, boom cylinder, stick cylinder,
bucket cylinder (each the direction of its body's vectors).
"""

import numpy as np

from .geometry import _angle, _cross, _rot, _wrap, circle_intersect

PINS = "abcdefghijkt"
# Cylinder i: (pin, pin), the pin-to-pin length the sensor measures.
CYLINDER_PINS = ("bc", "de", "gj")

# Vector loops of the model: each loop a list of (from, to, column of the
# tracked angles or None for a house vector). Loop L gives rows 2L, 2L+1.
BOOM, STICK, ROCKER, LINK, BUCKET, BOOM_CYL, STICK_CYL, BUCKET_CYL = range(8)
LOOPS = (
	(("a", "b", None), ("b", "c", BOOM_CYL), ("c", "a", BOOM)),
	(("d", "e", STICK_CYL), ("e", "f", STICK), ("f", "d", BOOM)),
	(("g", "j", BUCKET_CYL), ("j", "h", ROCKER), ("h", "g", STICK)),
	(("h", "j", ROCKER), ("j", "k", LINK), ("k", "i", BUCKET), ("i", "h", STICK)),
)

# Cells of the bucket-length scan that finds the dead point.
_SCAN = 4001


def _norm(v):
	return np.hypot(v[..., 0], v[..., 1])


def _bcast(p, shape):
	return np.broadcast_to(p, shape + (2,))


def _triangle_psi(r1, r2, L, side):
	"""Angle between the arms r1, r2 of a triangle whose third side is L,
	with the sign side (the triangle's closure)."""
	c = (r1 ** 2 + r2 ** 2 - L ** 2) / (2 * r1 * r2)
	return side * np.arccos(np.clip(c, -1.0, 1.0))


class BackhoeGeometry:
	"""The kinematics of one backhoe: joint angles -> pin positions ->
	cylinder lengths, keeping the closure of the pin pose."""

	front = "backhoe"
	pin_names = PINS

	def __init__(self, machine):
		self.m = machine
		P = machine.pins
		self.P0 = P
		self.boom0 = float(_angle(P["f"] - P["a"]))
		self.stick0 = float(_angle(P["i"] - P["f"]))
		self.bucket0 = float(_angle(P["t"] - P["i"]))
		r = lambda p, q: float(np.linalg.norm(P[q] - P[p]))  # noqa: E731
		# Boom triangle at a: psi_a = angle from a->b to a->c.
		self.r_ab, self.r_ac = r("a", "b"), r("a", "c")
		self.psi_a0 = float(_wrap(_angle(P["c"] - P["a"]) - _angle(P["b"] - P["a"])))
		self.side_a = float(np.sign(self.psi_a0))
		# Stick triangle at f: psi_f = angle from f->d to f->e.
		self.r_fd, self.r_fe = r("f", "d"), r("f", "e")
		self.psi_f0 = float(_wrap(_angle(P["e"] - P["f"]) - _angle(P["d"] - P["f"])))
		self.side_f = float(np.sign(self.psi_f0))
		# Bucket triangle at h: psi_h = angle from h->g to h->j.
		self.r_hg, self.r_hj = r("h", "g"), r("h", "j")
		self.psi_h0 = float(_wrap(_angle(P["j"] - P["h"]) - _angle(P["g"] - P["h"])))
		self.side_h = float(np.sign(self.psi_h0))
		# Four-bar h-j-k-i: k on which side of i->j, j on which of h->k.
		self.r_jk, self.r_ik = r("j", "k"), r("i", "k")
		self.side_k = float(np.sign(_cross(P["j"] - P["i"], P["k"] - P["i"])))
		self.side_j = float(np.sign(_cross(P["k"] - P["h"], P["j"] - P["h"])))
		# Bucket lever i->k against the bucket angle i->t.
		self.lever = float(_wrap(_angle(P["k"] - P["i"]) - self.bucket0))
		self.lmin = machine.retracted
		self.lmax = machine.retracted + machine.stroke
		self._bucket_lengths()

	# ------------------------------------------------------------ poses
	def _arm_pins(self, boom, stick):
		"""The boom's pins c, d, f and the stick's e, g, h, i (and the
		house's a, b) for arm angles broadcast together."""
		P = self.P0
		shape = boom.shape
		out = {p: _bcast(P[p], shape).copy() for p in "ab"}
		db = boom - self.boom0
		for p in "cdf":
			out[p] = _rot(_bcast(P[p], shape), db)
		ds = stick - self.stick0
		for p in "eghi":
			out[p] = out["f"] + _rot(_bcast(P[p] - P["f"], shape), ds)
		return out

	def pose(self, boom, stick, bucket):
		"""All pins for the joint angles (arrays broadcast together).
		Returns (pins dict name -> [..., 2], ok): ok False where the
		rocker and the link cannot reach each other."""
		boom, stick, bucket = np.broadcast_arrays(np.asarray(boom, float),
							  np.asarray(stick, float),
							  np.asarray(bucket, float))
		P = self.P0
		pins = self._arm_pins(boom, stick)
		dk = bucket - self.bucket0
		for p in "kt":
			pins[p] = pins["i"] + _rot(_bcast(P[p] - P["i"], boom.shape), dk)
		shape = boom.shape
		pins["j"], ok = circle_intersect(pins["h"], np.full(shape, self.r_hj), pins["k"],
						 np.full(shape, self.r_jk), self.side_j)
		return pins, ok

	@staticmethod
	def lengths_of(pins):
		"""Pin-to-pin cylinder lengths (boom b-c, stick d-e, bucket g-j)."""
		return np.stack([_norm(pins[q] - pins[p]) for p, q in CYLINDER_PINS], axis=-1)

	def lengths(self, boom, stick, bucket):
		pins, ok = self.pose(boom, stick, bucket)
		return self.lengths_of(pins), ok

	def closure_ok(self, pins):
		"""True where the pose keeps the configured assembly mode of every
		loop (a pose on a toggle, to rounding, belongs to both)."""
		tol = 1e-9
		s = [_cross(pins["b"] - pins["a"], pins["c"] - pins["a"]) * self.side_a,
		     _cross(pins["d"] - pins["f"], pins["e"] - pins["f"]) * self.side_f,
		     _cross(pins["g"] - pins["h"], pins["j"] - pins["h"]) * self.side_h,
		     _cross(pins["j"] - pins["i"], pins["k"] - pins["i"]) * self.side_k,
		     _cross(pins["k"] - pins["h"], pins["j"] - pins["h"]) * self.side_j]
		ok = s[0] > -tol
		for x in s[1:]:
			ok = ok & (x > -tol)
		return ok

	# ------------------------------------------------------- joint ranges
	def _psi_ends(self, r1, r2, n, psi0, side):
		"""Angle change (psi - psi0) of a cylinder triangle at cylinder
		n's two stroke ends: (at lmin, at lmax)."""
		return (float(_triangle_psi(r1, r2, self.lmin[n], side)) - psi0,
			float(_triangle_psi(r1, r2, self.lmax[n], side)) - psi0)

	def boom_range(self):
		"""[lo, hi] boom angles over the boom cylinder's stroke."""
		a, b = self._psi_ends(self.r_ab, self.r_ac, 0, self.psi_a0, self.side_a)
		return (self.boom0 + min(a, b), self.boom0 + max(a, b))

	def stick_rel_range(self):
		"""Stick angle relative to the boom angle over the stroke, [lo, hi]
		(lo: the stick pulled in toward the machine)."""
		a, b = self._psi_ends(self.r_fd, self.r_fe, 1, self.psi_f0, self.side_f)
		rel0 = self.stick0 - self.boom0
		return (rel0 + min(a, b), rel0 + max(a, b))

	def boom_from_fraction(self, u):
		lo, hi = self.boom_range()
		return lo + np.asarray(u, float) * (hi - lo)

	def stick_from_fraction(self, boom, u):
		lo, hi = self.stick_rel_range()
		return np.asarray(boom) + lo + np.asarray(u) * (hi - lo)

	def _bucket_at_length(self, L, stick):
		"""(bucket angle, |j - i|) for bucket cylinder length(s) L on the
		stick at angle stick (broadcast). Beyond the dead point the dyad
		is taken flat."""
		L, stick = np.broadcast_arrays(np.asarray(L, float), np.asarray(stick, float))
		P = self.P0
		ds = stick - self.stick0
		h = _rot(_bcast(P["h"] - P["i"], L.shape), ds)   # i at the origin
		g = _rot(_bcast(P["g"] - P["i"], L.shape), ds)
		rocker = _angle(g - h) + _triangle_psi(self.r_hg, self.r_hj, L, self.side_h)
		j = h + self.r_hj * np.stack([np.cos(rocker), np.sin(rocker)], axis=-1)
		zero = np.zeros(L.shape + (2,))
		k, _ = circle_intersect(zero, np.full(L.shape, self.r_ik), j,
					np.full(L.shape, self.r_jk), self.side_k)
		return _angle(k) - self.lever, _norm(j)

	def _bucket_lengths(self):
		"""The bucket cylinder lengths the bucket can take on the configured
		closure: the stroke, cut where the dyad j-k-i goes flat (stretched
		at |j-i| = r_jk + r_ik, folded at |r_jk - r_ik|). Sets
		bucket_L = (lo, hi), bucket_toggle = (at lo, at hi) and curl_at_hi
		(True where extending the cylinder curls the bucket)."""
		lo_r, hi_r = abs(self.r_jk - self.r_ik), self.r_jk + self.r_ik

		def margin(L):
			_, d = self._bucket_at_length(L, self.stick0)
			return np.minimum(hi_r - d, d - lo_r)

		grid = np.linspace(self.lmin[2], self.lmax[2], _SCAN)
		good = margin(grid) >= 0
		L0 = float(_norm(self.P0["j"] - self.P0["g"]))
		i0 = int(np.argmin(np.abs(grid - L0)))
		if not good[i0]:
			raise ValueError("bucket cylinder length at the pin pose lies outside its stroke")
		lo, hi = i0, i0
		while lo > 0 and good[lo - 1]:
			lo -= 1
		while hi < len(grid) - 1 and good[hi + 1]:
			hi += 1

		def edge(a_in, a_out):
			for _ in range(80):
				mid = 0.5 * (a_in + a_out)
				if margin(np.array(mid)) >= 0:
					a_in = mid
				else:
					a_out = mid
			return float(a_in)

		Llo = edge(grid[lo], grid[lo - 1]) if lo > 0 else float(grid[0])
		Lhi = edge(grid[hi], grid[hi + 1]) if hi < len(grid) - 1 else float(grid[-1])
		self.bucket_L = (Llo, Lhi)
		self.bucket_toggle = (lo > 0, hi < len(grid) - 1)
		# Curling under turns the bucket clockwise (x forward, y up): the
		# teeth sweep toward the machine. Unwrap along the stroke.
		Ls = np.linspace(Llo, Lhi, 201)
		ang = np.unwrap(self._bucket_at_length(Ls, self.stick0)[0])
		self.curl_at_hi = bool(ang[-1] < ang[0])

	def _fraction_length(self, u):
		u = np.asarray(u, float)
		ul = u if self.curl_at_hi else 1.0 - u
		return self.bucket_L[0] + ul * (self.bucket_L[1] - self.bucket_L[0])

	def bucket_length_range(self, boom, stick):
		"""Reachable bucket cylinder lengths (lo, hi, toggle at lo, toggle
		at hi), broadcast over the arm pose (the same at every pose)."""
		shape = np.broadcast(np.asarray(boom), np.asarray(stick)).shape
		return (np.full(shape, self.bucket_L[0]), np.full(shape, self.bucket_L[1]),
			np.full(shape, self.bucket_toggle[0]), np.full(shape, self.bucket_toggle[1]))

	def bucket_range(self, boom, stick):
		"""Bucket angles at fraction 0 (open) and 1 (curled) at the arm
		pose, and whether each end is the toggle: (at 0, at 1, toggle at
		0, toggle at 1)."""
		a = self.bucket_from_fraction(boom, stick, 0.0)
		b = self.bucket_from_fraction(boom, stick, 1.0)
		_, _, tlo, thi = self.bucket_length_range(boom, stick)
		if self.curl_at_hi:
			return a, b, tlo, thi
		return a, b, thi, tlo

	def bucket_from_fraction(self, boom, stick, u):
		"""Bucket angle at fraction u of its range (0 = open, dumped; 1 =
		curled under), linear in cylinder length as for the shovel."""
		boom, stick, u = np.broadcast_arrays(np.asarray(boom, float), np.asarray(stick, float),
						     np.asarray(u, float))
		return self._bucket_at_length(self._fraction_length(u), stick)[0]

	def angles_from_fractions(self, ub, us, uk):
		"""Joint angles for fractions of each joint's range: ub boom (0 =
		down), us stick relative to the boom (0 = in), uk bucket (0 =
		open, 1 = curled)."""
		boom = self.boom_from_fraction(ub)
		stick = self.stick_from_fraction(boom, us)
		bucket = self.bucket_from_fraction(boom, stick, uk)
		return boom, stick, bucket

	# ------------------------------------------------------ exact solve
	def solve(self, L):
		"""Exact assembly: joint angles from cylinder lengths L[..., 3],
		closed forms on the configured closure (a length past a toggle
		gives the toggle pose)."""
		L = np.asarray(L, float)
		boom = self.boom0 + _triangle_psi(self.r_ab, self.r_ac, L[..., 0], self.side_a) - self.psi_a0
		rel = _triangle_psi(self.r_fd, self.r_fe, L[..., 1], self.side_f) - self.psi_f0
		stick = boom + (self.stick0 - self.boom0) + rel
		bucket = self._bucket_at_length(L[..., 2], stick)[0]
		return boom, stick, bucket

	# ---------------------------------------------------- singular places
	def bucket_toggle_end(self, boom, stick):
		"""Which end of the bucket range is the toggle: +1 curled (fraction
		1), -1 open (fraction 0), 0 neither; the same at every arm pose."""
		_, _, t0, t1 = self.bucket_range(boom, stick)
		return np.where(t1, 1, np.where(t0, -1, 0))

	def find_bucket_toggle_arm(self, ub_near, us_near, end=+1, n=61):
		"""The arm pose nearest (ub_near, us_near) where the bucket's range
		ends in its toggle on `end`: the pose itself, since the bucket
		linkage rides on the stick. Raises ValueError if this machine has
		no toggle there."""
		if not np.any(self.bucket_toggle_end(0.0, 0.0) == end):
			raise ValueError("this machine's bucket has no toggle on the %s end"
					 % ("curled" if end > 0 else "open"))
		return float(ub_near), float(us_near)

	def stick_toggle_lengths(self):
		"""Stick cylinder lengths at its toggles (e on the line f-d):
		(folded, stretched)."""
		return abs(self.r_fd - self.r_fe), self.r_fd + self.r_fe

	def stick_stroke_ends(self):
		"""Stick fractions of the retracted and the extended stroke end."""
		a, b = self._psi_ends(self.r_fd, self.r_fe, 1, self.psi_f0, self.side_f)
		u_retracted = 0.0 if a < b else 1.0
		return {"retracted": u_retracted, "extended": 1.0 - u_retracted}

	# ---------------------------------------------------------- outputs
	@staticmethod
	def angles_of(pins):
		return (_angle(pins["f"] - pins["a"]), _angle(pins["i"] - pins["f"]),
			_angle(pins["t"] - pins["i"]))

	@staticmethod
	def jacobian(pins):
		"""The 8x8 J = dC/dtheta of the loops LOOPS at the pose given by its
		pins (arrays [..., 2]); [..., 8, 8]. Column n of loop L's rows holds
		(-y, x) of each vector of L that turns with tracked angle n."""
		J = None
		for loop, vecs in enumerate(LOOPS):
			for p, q, col in vecs:
				if col is None:
					continue
				x = pins[q] - pins[p]
				if J is None:
					J = np.zeros(x.shape[:-1] + (8, 8))
				J[..., 2 * loop, col] += -x[..., 1]
				J[..., 2 * loop + 1, col] += x[..., 0]
		return J

	@classmethod
	def constraints(cls, pins):
		"""C: each loop's vector sum (zero on a closed pose), [..., 8]."""
		out = []
		for vecs in LOOPS:
			s = sum(pins[q] - pins[p] for p, q, _ in vecs)
			out += [s[..., 0], s[..., 1]]
		return np.stack(out, axis=-1)

	@classmethod
	def sigma_of(cls, pins):
		"""Smallest singular value of J at the pose(s)."""
		return np.linalg.svd(cls.jacobian(pins), compute_uv=False)[..., -1]

	def sigma(self, boom, stick, bucket):
		pins, _ = self.pose(boom, stick, bucket)
		return self.sigma_of(pins)
