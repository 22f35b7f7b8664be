"""Randomized evaluation families: approaches to a machine's singular
places, drawn from a seed, and machine variants to draw them on.

A family member is one short trace: the arm starts somewhere in its
working range, one channel (the bucket, or the stick) runs to the end of
its reachable range, may stop short of it and reverse, may sit at it,
and leaves again. What it runs to is found from the machine, never
named here:

  bucket-toggle  an end of the bucket's range that is the bucket toggle
                 (lever k-l in line with the cylinder h-l, the bucket
                 loop's Jacobian block singular; on a backhoe the bucket
                 four-bar's dead point, link j-k in line with the lever
                 i-k), on each side where the machine has one: +1
                 curled, -1 rolled forward (a backhoe's: open, dumped);
  stick-end      an end of the stick cylinder's stroke (the nearest the
                 stick gets to its own toggle on a machine whose stick
                 toggle lies past the stroke).

The drawn parameters (a member's "draw", kept in the trace's metadata):
the arm pose at the end, taken from the arm poses where that end is what
the family wants (a scan over the boom and stick range of the machine);
the start pose; the peak cylinder speed of the approach, log-uniform from
creeping to the speed limit (the generator's cylinders' fastest); the
hold at the end, 0 to 3 s; the reversals (none, short of the end, or at
it); the stroke noise, 0.1 to 0.3 mm.

Machine variants are scaled and reshaped copies of a configuration
(variant()), each a full INI text that bucketd must accept
(`bucketd --check-config`, which the figures harness runs on each).
"""

import numpy as np

from . import ini
from .cycle import DEFAULT_SPEED_LIMIT, UK, US, build_path, segment_max_speed
from .geometry import CYLINDERS, FRONT_PINS, geometry_of

FAMILIES = ("bucket-toggle", "stick-end")
PLACES = ("bucket-toggle-curled", "bucket-toggle-forward", "stick-end-retracted", "stick-end-extended")
# Peak cylinder speed of an approach, m/s: log-uniform between these.
CREEP_SPEED = 0.02
# Stroke noise sigma, m.
NOISE_RANGE = (1e-4, 3e-4)
HOLD_RANGE = (0.0, 3.0)
# Peak cylinder speed on the way to the start of the approach, m/s.
REACH_SPEED = 0.3
# Reversal kinds: "none" (arrive, hold, leave), "short" (stop short of
# the end, back off, then go in), "at" (at the end, back off a little
# and return, one to three times).
REVERSALS = ("none", "short", "at")
# Arm scan for the singular places: cells per axis.
SCAN = 41


def arm_cells(g, end, n=SCAN):
	"""Arm poses (ub, us) of a grid over the working range at which the
	bucket's range ends in the toggle on `end` (+1 curled, -1 forward),
	keeping only cells whose grid neighbours do too, so that the drawn
	arm motion cannot slip off the singular place. Shape (m, 2)."""
	u = np.linspace(0.0, 1.0, n)
	UBg, USg = np.meshgrid(u, u, indexing="ij")
	boom = g.boom_from_fraction(UBg)
	stick = g.stick_from_fraction(boom, USg)
	c = g.bucket_toggle_end(boom, stick) == end
	inner = c.copy()
	inner[1:, :] &= c[:-1, :]
	inner[:-1, :] &= c[1:, :]
	inner[:, 1:] &= c[:, :-1]
	inner[:, :-1] &= c[:, 1:]
	inner[0, :] = inner[-1, :] = inner[:, 0] = inner[:, -1] = False
	return np.stack([UBg[inner], USg[inner]], axis=-1)


def singular_places(g):
	"""The places a member can run to on this machine: a list of (key,
	family, end, description). Bucket toggle ends are those the arm scan
	finds; the stick's stroke ends are always there."""
	places = []
	for end, side in ((+1, "curled"), (-1, "forward")):
		if len(arm_cells(g, end)):
			places.append((f"bucket-toggle-{side}", "bucket-toggle", end, f"bucket toggle, {side}"))
	ends = g.stick_stroke_ends()
	for which in ("retracted", "extended"):
		places.append((f"stick-end-{which}", "stick-end", ends[which], f"stick stroke end, {which}"))
	return places


def place(g, key):
	"""(family, end) of the place named key on this machine."""
	for k, fam, end, _ in singular_places(g):
		if k == key:
			return fam, end
	raise ValueError(f"this machine has no place {key!r} (it has: "
			 f"{', '.join(k for k, _, _, _ in singular_places(g))})")


def _duration_for_speed(g, u0, u1, speed):
	"""Duration of a minimum-jerk segment u0 -> u1 whose fastest cylinder
	peaks at `speed` (peak speed scales as 1/duration)."""
	v1 = segment_max_speed(g, u0, u1, 1.0)
	return max(v1 / speed, 0.05) if v1 > 0 else 0.5


def draw(g, family, end, seed, speed_limit=DEFAULT_SPEED_LIMIT):
	"""The random parameters of one member: a dict, JSON-friendly."""
	rng = np.random.default_rng([seed, 16])
	d = {"family": family, "end": float(end), "seed": int(seed)}
	if family == "bucket-toggle":
		cells = arm_cells(g, int(end))
		if not len(cells):
			raise ValueError("this machine has no arm pose where the bucket reaches that toggle")
		ub, us = cells[rng.integers(len(cells))]
		d["arm_end"] = [float(ub), float(us)]
		# Start: the arm up to 0.1 of its range away, the bucket 0.15 to
		# 0.45 of its range back from the toggle (reached briskly).
		d["arm_start"] = [float(np.clip(ub + rng.uniform(-0.1, 0.1), 0.02, 0.98)),
				  float(np.clip(us + rng.uniform(-0.1, 0.1), 0.02, 0.98))]
		other = rng.uniform(0.15, 0.45)
		d["start"] = float(1.0 - other if end > 0 else other)
	elif family == "stick-end":
		ub = rng.uniform(0.15, 0.85)
		uk = rng.uniform(0.25, 0.75)
		d["arm_end"] = [float(ub), float(end)]
		d["arm_start"] = [float(ub), float(abs(end - rng.uniform(0.2, 0.45)))]
		d["bucket"] = float(uk)
		d["start"] = d["arm_start"][1]
	else:
		raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
	# The approach proper: the last `approach` of the channel's range
	# (log-uniform 1.5 to 8 %), run at the drawn speed from rest; the
	# way there ("reach") at a brisk REACH_SPEED.
	d["approach"] = float(np.exp(rng.uniform(np.log(0.015), np.log(0.08))))
	d["speed"] = float(np.exp(rng.uniform(np.log(CREEP_SPEED), np.log(speed_limit))))
	d["hold"] = float(rng.uniform(*HOLD_RANGE))
	d["reversal"] = str(REVERSALS[rng.integers(len(REVERSALS))])
	# How far short of (or back from) the end a reversal turns, as a
	# fraction of the channel's range, and how many times ("at").
	d["reversal_depth"] = float(np.exp(rng.uniform(np.log(0.003), np.log(0.05))))
	d["reversal_count"] = int(rng.integers(1, 4))
	d["noise"] = float(rng.uniform(*NOISE_RANGE))
	d["lead"] = float(rng.uniform(0.8, 1.5))
	return d


def _pose(d, arm, ch_value):
	"""Keyframe channels (boom, stick, bucket, swing) for a member."""
	if d["family"] == "bucket-toggle":
		return [arm[0], arm[1], ch_value, 0.0]
	return [arm[0], ch_value, d["bucket"], 0.0]


def rows(g, d):
	"""The member's keyframe rows (phase, duration, boom, stick, bucket,
	swing deg) in the layout of cycle.NORMAL_CYCLE."""
	end = 1.0 if d["end"] > 0 else 0.0
	back = -1.0 if end == 1.0 else 1.0  # the direction away from the end
	arm0, arm1 = d["arm_start"], d["arm_end"]
	ch = UK if d["family"] == "bucket-toggle" else US
	p_start = _pose(d, arm0, d["start"])
	p_end = _pose(d, arm1, end)
	out = [("start", 0.0, *p_start), ("lead", d["lead"], *p_start)]

	def seg(name, a, b, speed=d["speed"]):
		dur = _duration_for_speed(g, np.array(a, float), np.array(b, float), speed)
		out.append((name, dur, *b))

	# The reach ends where the approach begins (arm already at its end
	# pose), and the leave goes back out there: the far part of the
	# range is not what the family is about.
	p_from = list(p_end)
	p_from[ch] = end + back * d["approach"]
	seg("reach", p_start, p_from, REACH_SPEED)
	cur = p_from
	if d["reversal"] == "short":
		near = list(p_end)
		near[ch] = end + back * d["reversal_depth"]
		off = list(p_end)
		off[ch] = end + back * 3 * d["reversal_depth"]
		seg("approach", cur, near)
		seg("reverse", near, off)
		cur = off
	seg("approach", cur, p_end)
	if d["hold"] > 0.05:
		out.append(("hold", d["hold"], *p_end))
	if d["reversal"] == "at":
		off = list(p_end)
		off[ch] = end + back * d["reversal_depth"]
		for _ in range(d["reversal_count"]):
			seg("reverse", p_end, off)
			seg("return", off, p_end)
	seg("leave", p_end, p_from)
	out.append(("settle", 1.5, *p_from))
	return tuple(out)


def build(machine, key, seed, speed_limit=DEFAULT_SPEED_LIMIT):
	"""(draw dict, path, duration) of the member `seed` of the place
	`key` (singular_places()) on machine."""
	g = geometry_of(machine)
	family, end = place(g, key)
	d = draw(g, family, end, seed, speed_limit)
	d["place"] = key
	path = build_path(g, [rows(g, d)], np.random.default_rng([seed, 17]), speed_limit, vary=False)
	return d, path, path.duration


# ------------------------------------------------------------ variants
def variant(text, scale=1.0, stick=1.0, lever=1.0, name=None):
	"""A configuration text derived from another: every pin scaled by
	`scale` about the boom foot, then the stick's far pins (k, l, t)
	moved out from the boom / stick joint i by `stick` (a longer or
	shorter stick: another reach), and the bucket lever k-l lengthened
	by `lever` (another bucket toggle). Each cylinder's retracted length and
	stroke are scaled with its pin-to-pin length at the pin pose, so the
	pin pose keeps the same fraction of every stroke. The result is only
	a candidate: bucketd --check-config must accept it. A backhoe
	([machine] front = backhoe) is only scaled: its stick and bucket
	lever stay as they are."""
	cfg = ini.parse(text)
	front = cfg.text("machine", "front", "face_shovel")
	pins = FRONT_PINS[front]
	old = {p: np.array(cfg.pin("pins", p), float) for p in pins}
	new = {p: old[p] * scale for p in pins}
	if front == "backhoe":
		if stick != 1.0 or lever != 1.0:
			raise ValueError("a backhoe variant is only scaled (stick and lever are the shovel's)")
		cyl_pins = ("bc", "de", "gj")
	else:
		for p in "klt":
			new[p] = new["i"] + stick * (new[p] - new["i"])
		new["l"] = new["k"] + lever * (new["l"] - new["k"])
		cyl_pins = ("ce", "dj", "hl")
	keys = {"pins": {p: f"{new[p][0]:.4f}, {new[p][1]:.4f}" for p in pins}, "cylinders": {}}
	for c, (p, q) in zip(CYLINDERS, cyl_pins):
		ratio = np.linalg.norm(new[q] - new[p]) / np.linalg.norm(old[q] - old[p])
		for k in ("retracted", "stroke"):
			keys["cylinders"][f"{c}_{k}"] = f"{cfg.number('cylinders', f'{c}_{k}') * ratio:.4f}"
	if name:
		keys["machine"] = {"name": name}
	return ini.with_keys(text, keys)


# (name, variant() arguments): the other machines the figures evaluate on.
VARIANTS = (
	("scaled-0.8", {"scale": 0.8}),
	# A longer bucket lever puts a second bucket toggle, on the rolled-
	# forward end, into part of the arm's range.
	("reshaped-long", {"scale": 1.15, "stick": 1.12, "lever": 1.2}),
)
# The same for the reference backhoe: a smaller machine of its kind.
BACKHOE_VARIANTS = (
	("backhoe-scaled-0.8", {"scale": 0.8}),
)
