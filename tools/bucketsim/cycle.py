"""Keyframed dig cycles: crowd, hoist, curl, swing, dump, return.

Each front digs its own way (normal_cycle()): the face shovel crowds the
stick out through the bank and hoists, then curls; the backhoe crowds the
stick in toward the machine with the bucket curling under, curls it full,
then hoists.

A keyframe holds the arm as fractions of each joint's reachable range on
this machine (geometry.Geometry.angles_from_fractions), so the same
cycle description fits any machine whose configuration assembles: boom
0 = down, 1 = up; stick 0 = in, 1 = out (as fractions of the stick's
range relative to the boom); bucket 0 = rolled forward, 1 = curled back
(of its range at that arm pose; on the reference machine both ends are
bucket toggles). On a backhoe stick 0 = in (under the boom, toward the
machine), 1 = out; bucket 0 = open (dumped; on the reference backhoe the
four-bar's dead point), 1 = curled under. Between keyframes every channel follows a minimum-jerk
profile (zero velocity and acceleration at the keyframes), so the
motion is smooth; each segment is stretched until no cylinder moves
faster than the speed limit.
"""

import numpy as np

# Channels of a keyframe: boom, stick, bucket fractions and swing (rad).
UB, US, UK, SW = range(4)

# A dig cycle as (phase name, nominal duration s, boom, stick, bucket,
# swing deg). The first row is the start pose (duration unused); the last
# pose is the start pose of the next cycle.
NORMAL_CYCLE = (
	("start", 0.0, 0.10, 0.40, 0.45, 0.0),
	("crowd", 4.5, 0.25, 0.62, 0.55, 0.0),
	("hoist", 5.0, 0.80, 0.70, 0.62, 0.0),
	("curl", 2.5, 0.85, 0.70, 0.78, 0.0),
	("swing", 5.0, 0.88, 0.66, 0.78, 90.0),
	("dump", 2.5, 0.85, 0.64, 0.30, 90.0),
	("return", 6.5, 0.10, 0.40, 0.45, 0.0),
)

# The backhoe's: the stick far out, the bucket open at the face; the crowd
# pulls the stick in with the bucket curling under (digging toward the
# machine), the curl closes it, the hoist lifts it clear.
BACKHOE_CYCLE = (
	("start", 0.0, 0.35, 0.85, 0.30, 0.0),
	("crowd", 5.0, 0.25, 0.35, 0.55, 0.0),
	("curl", 2.5, 0.25, 0.12, 0.80, 0.0),
	("hoist", 5.0, 0.80, 0.30, 0.80, 0.0),
	("swing", 5.0, 0.85, 0.55, 0.80, 90.0),
	("dump", 2.5, 0.85, 0.70, 0.20, 90.0),
	("return", 6.5, 0.35, 0.85, 0.30, 0.0),
)

DEFAULT_SPEED_LIMIT = 0.45  # m/s of cylinder stroke, under the 0.5 m/s of real shovels
# A fast dump: the bucket cylinder peaks near this, above bucketd's default
# [sensors] max_speed of 1.0 m/s. A row may carry its segment's own speed
# limit as a 7th element.
FAST_DUMP_SPEED = 1.8


def min_jerk(tau):
	"""0 -> 1 on tau in [0, 1] with zero end velocity and acceleration."""
	tau = np.clip(tau, 0.0, 1.0)
	return tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)


class Keyframe:
	__slots__ = ("t", "u", "phase")

	def __init__(self, t, u, phase):
		self.t = float(t)
		self.u = np.asarray(u, float)
		self.phase = phase


class Path:
	"""Piecewise minimum-jerk motion through keyframes, as joint angles."""

	def __init__(self, geometry, keyframes):
		self.g = geometry
		self.kf = keyframes
		self.times = np.array([k.t for k in keyframes])
		self.U = np.stack([k.u for k in keyframes])

	@property
	def duration(self):
		return float(self.times[-1])

	def fractions(self, t):
		"""Keyframe channels at the times t (array, s from path start)."""
		t = np.asarray(t, float)
		idx = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
		t0 = self.times[idx]
		t1 = self.times[idx + 1]
		tau = np.where(t1 > t0, (t - t0) / np.where(t1 > t0, t1 - t0, 1.0), 1.0)
		s = min_jerk(tau)[..., None]
		return self.U[idx] + s * (self.U[idx + 1] - self.U[idx])

	def angles(self, t):
		"""(boom, stick, bucket, swing) in rad at the times t."""
		u = self.fractions(t)
		boom, stick, bucket = self.g.angles_from_fractions(u[..., UB], u[..., US], u[..., UK])
		return boom, stick, bucket, np.deg2rad(u[..., SW])

	def phase_at(self, t):
		idx = int(np.clip(np.searchsorted(self.times, t, side="right"), 1, len(self.kf) - 1))
		return self.kf[idx].phase


def segment_max_speed(geometry, u0, u1, duration, n=200):
	"""Largest cylinder speed (m/s) on a minimum-jerk segment u0 -> u1."""
	tau = np.linspace(0.0, 1.0, n)
	u = u0 + min_jerk(tau)[:, None] * (u1 - u0)
	b, s, k = geometry.angles_from_fractions(u[:, UB], u[:, US], u[:, UK])
	L, _ = geometry.lengths(b, s, k)
	v = np.abs(np.diff(L, axis=0)) / (duration / (n - 1))
	return float(v.max()) if len(v) else 0.0


def build_path(geometry, cycles, rng, speed_limit=DEFAULT_SPEED_LIMIT, vary=True):
	"""A path through a list of cycle descriptions (each a sequence of
	rows like NORMAL_CYCLE). With vary, each cycle's poses move by up to
	+-0.04 of a range and its durations by up to +-10 % (seeded), so no
	two cycles are the same; poses tagged exact (bucket fraction of
	exactly 0 or 1, a toggle target) are kept exact."""
	kfs = []
	t = 0.0
	prev = None
	for ci, cyc in enumerate(cycles):
		rows = cyc if ci == 0 else cyc[1:]
		for row in rows:
			name, dur = row[0], row[1]
			u = np.array(row[2:6], float)
			if vary and ci > 0 and name == "start":
				pass
			if vary and name != "start" or (vary and ci > 0):
				jit = rng.uniform(-0.04, 0.04, 3)
				for c in range(3):
					# Ends of a range are targets (toggles, stroke ends):
					# keep them where they are.
					if 0.0 < u[c] < 1.0:
						u[c] = float(np.clip(u[c] + jit[c], 0.02, 0.98))
				dur = dur * rng.uniform(0.9, 1.1)
			if prev is None:
				kfs.append(Keyframe(0.0, u, name))
				prev = u
				continue
			# Stretch the segment until the cylinders stay under the limit.
			dur = max(dur, 0.5)
			limit = row[6] if len(row) > 6 else speed_limit
			for _ in range(40):
				if segment_max_speed(geometry, prev, u, dur) <= limit:
					break
				dur *= 1.1
			t += dur
			kfs.append(Keyframe(t, u, name))
			prev = u
	return Path(geometry, kfs)


def _with(cycle, phase, **changes):
	"""A copy of a cycle with some channels of one phase replaced."""
	out = []
	for row in cycle:
		row = list(row)
		if row[0] == phase:
			for key, val in changes.items():
				row[{"dur": 1, "ub": 2, "us": 3, "uk": 4, "swing": 5}[key]] = val
		out.append(tuple(row))
	return tuple(out)


def normal_cycle(geometry):
	"""The dig cycle of the machine's front."""
	return BACKHOE_CYCLE if geometry.front == "backhoe" else NORMAL_CYCLE


def toggle_cycle(geometry):
	"""A cycle that takes the bucket into its toggle: on a machine whose
	bucket toggles on the curled end (the face shovel), the curl at the
	top; on one whose bucket toggles only when open (the reference
	backhoe's four-bar dead point), the dump."""
	# The backhoe's bucket linkage rides on the stick: its toggle ends are
	# the same at every arm pose.
	if geometry.front == "backhoe" and int(geometry.bucket_toggle_end(0.0, 0.0)) != 1:
		return dump_toggle_cycle(geometry)
	return curl_toggle_cycle(geometry)


def curl_toggle_cycle(geometry):
	"""A cycle that curls the bucket into its toggle at the top. The arm
	pose at the top is the one nearest the normal cycle's where this
	machine's bucket range ends in the toggle on the curled side (found
	from the geometry), and the curl goes to exactly that end."""
	top = dict((r[0], r) for r in NORMAL_CYCLE)["curl"]
	ub, us = geometry.find_bucket_toggle_arm(top[2], top[3], end=+1)
	cyc = _with(NORMAL_CYCLE, "hoist", ub=ub, us=us)
	cyc = _with(cyc, "curl", ub=ub, us=us, uk=1.0, dur=4.0)
	# Hold the arm while the bucket sits in the toggle, then swing.
	cyc = _with(cyc, "swing", ub=ub, us=us, uk=0.85)
	return cyc


def dump_toggle_cycle(geometry):
	"""A backhoe cycle whose dump opens the bucket into its toggle (the
	four-bar's dead point, found from the geometry at the dump's arm
	pose) and holds it there a moment before the return."""
	dump = dict((r[0], r) for r in BACKHOE_CYCLE)["dump"]
	ub, us = geometry.find_bucket_toggle_arm(dump[2], dump[3], end=-1)
	cyc = _with(BACKHOE_CYCLE, "dump", ub=ub, us=us, uk=0.0, dur=4.0)
	rows = []
	for row in cyc:
		rows.append(row)
		if row[0] == "dump":
			rows.append(("hold", 1.5) + row[2:])
	return tuple(rows)


def stick_toggle_cycle(geometry):
	"""A cycle whose crowd runs the stick to the end of its stroke nearest
	a stick-cylinder toggle (z9 parallel to z10), found from the
	geometry: the end whose toggle lies the fewest metres of cylinder
	length past the stroke."""
	folded, stretched = geometry.stick_toggle_lengths()
	ends = geometry.stick_stroke_ends()
	past_retracted = geometry.lmin[1] - folded
	past_extended = stretched - geometry.lmax[1]
	u_end = ends["retracted"] if past_retracted <= past_extended else ends["extended"]
	cyc = _with(normal_cycle(geometry), "crowd", us=u_end, dur=6.0)
	# Keep the stick at the stroke end while the boom hoists (and, on a
	# backhoe, while the bucket curls first).
	for phase in ("curl", "hoist") if geometry.front == "backhoe" else ("hoist",):
		cyc = _with(cyc, phase, us=u_end)
	return cyc


def fast_dump_cycle(geometry):
	"""A normal cycle whose dump throws the bucket open as fast as the
	hydraulics allow: its segment is as short as FAST_DUMP_SPEED lets it
	be, so the bucket cylinder moves faster than the default max_speed
	for a few hundred ms."""
	cyc = _with(normal_cycle(geometry), "dump", dur=0.5)
	return tuple(row + (FAST_DUMP_SPEED,) if row[0] == "dump" else row for row in cyc)


CYCLES = {
	"normal": normal_cycle,
	"toggle": toggle_cycle,
	"stick-toggle": stick_toggle_cycle,
	"fast-dump": fast_dump_cycle,
}
