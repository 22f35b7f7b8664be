"""Decode bucketd's output frames and compare them with the ground truth.

Shared by the live tests, the demo and the figures: bucketd's outputs
(candump -l from `bucketd --replay`, or frames recorded live) are decoded
with cantools from the DBC, matched to the truth by sample time (the
output's tick time, never its arrival time), and summarised.
"""

import numpy as np

from .trace import load_dbc

OUTPUTS = ("BucketAngles", "BucketRates", "BucketTip", "TrackerStatus", "TrackerCounters", "BusHealth",
           "BucketTip3D")


def _wrap(a):
	return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def read_log(path):
	"""Messages of a log: ASC/BLF by suffix, anything else as candump -l
	(bucketd --replay writes candump lines whatever the file is named)."""
	import can
	if str(path).lower().endswith((".asc", ".blf")):
		return can.LogReader(path)
	return can.CanutilsLogReader(path)


class Outputs:
	"""bucketd's outputs by message: {name: {"t": array, signal: array}}.
	Output identifiers match on the PGN (bits 8..25), whatever the
	configured source address in the low byte."""

	def __init__(self, db=None):
		self.db = db or load_dbc()
		self.by_pgn = {}
		for name in OUTPUTS:
			m = self.db.get_message_by_name(name)
			self.by_pgn[(m.frame_id >> 8) & 0x1FFFF] = m
		self.rows = {name: [] for name in OUTPUTS}
		self.times = {name: [] for name in OUTPUTS}
		self.raw = []  # (t, id, data) of every output frame, in order

	def add(self, t, arbitration_id, data, extended=True, age=0.0):
		"""Add one frame; age (s) is how old the newest input sample bucketd
		had at that tick was (live runs: late delivery), 0 if unknown."""
		if not extended:
			return False
		m = self.by_pgn.get((arbitration_id >> 8) & 0x1FFFF)
		if m is None:
			return False
		self.raw.append((t, arbitration_id, bytes(data)))
		if len(data) != m.length:
			return True
		row = m.decode(bytes(data), decode_choices=False, scaling=True)
		row["age"] = age
		self.rows[m.name].append(row)
		self.times[m.name].append(t)
		return True

	def table(self, name):
		rows = self.rows[name]
		out = {"t": np.array(self.times[name], float)}
		if rows:
			for k in rows[0]:
				out[k] = np.array([r[k] for r in rows], float)
		return out

	@classmethod
	def from_messages(cls, msgs, db=None):
		o = cls(db)
		for m in msgs:
			if not m.is_error_frame:
				o.add(m.timestamp, m.arbitration_id, m.data, m.is_extended_id)
		return o

	@classmethod
	def from_log(cls, path, db=None):
		return cls.from_messages(read_log(path), db)


def tip_errors(outputs, truth, valid_only=True):
	"""Tip error (m) of each BucketTip frame against the truth at its
	sample time, with the frame's flags. Returns dict of arrays."""
	tip = outputs.table("BucketTip")
	t = tip["t"]
	if len(t) == 0:
		return {"t": t, "err": t, "valid": t, "distorted": t, "x": t, "y": t, "tx": t, "ty": t, "age": t,
			"sigma_true": t, "tip_sigma": t}
	inside = (t >= truth["time"][0]) & (t <= truth["time"][-1])
	sel = inside & ((tip["Valid"] == 1) if valid_only else True)
	t = t[sel]
	tx = np.interp(t, truth["time"], truth["tip_x"])
	ty = np.interp(t, truth["time"], truth["tip_y"])
	err = np.hypot(tip["TipX"][sel] - tx, tip["TipY"][sel] - ty)
	return {"t": t, "err": err, "valid": tip["Valid"][sel], "distorted": tip["Distorted"][sel],
		"x": tip["TipX"][sel], "y": tip["TipY"][sel], "tx": tx, "ty": ty, "age": tip["age"][sel],
		"sigma_true": np.interp(t, truth["time"], truth["sigma"]),
		"tip_sigma": tip["TipSigma"][sel] if "TipSigma" in tip else np.full(len(t), np.inf)}


def angle_errors(outputs, truth):
	a = outputs.table("BucketAngles")
	if len(a["t"]) == 0:
		return {}
	sel = (a["Valid"] == 1) & (a["t"] >= truth["time"][0]) & (a["t"] <= truth["time"][-1])
	t = a["t"][sel]
	out = {"t": t}
	if "age" in a:
		out["age"] = a["age"][sel]
	for sig, col in (("BoomAngle", "boom_angle"), ("StickAngle", "stick_angle"), ("BucketAngle", "bucket_angle")):
		# Interpolate the truth's unwrapped angle, then compare wrapped.
		tr = np.interp(t, truth["time"], np.unwrap(truth[col]))
		out[col] = np.abs(_wrap(a[sig][sel] - tr))
	return out


def summary(outputs, truth, rate_hz=None):
	"""The figures the demo and the docs report."""
	e = tip_errors(outputs, truth)
	st = outputs.table("TrackerStatus")
	tip_all = outputs.table("BucketTip")
	s = {
		"tip_frames": int(len(tip_all["t"])),
		"tip_valid": int(len(e["t"])),
		"tip_rms": float(np.sqrt(np.mean(e["err"] ** 2))) if len(e["err"]) else float("nan"),
		"tip_max": float(e["err"].max()) if len(e["err"]) else float("nan"),
		"tip_p99": float(np.percentile(e["err"], 99)) if len(e["err"]) else float("nan"),
		"frames_out": len(outputs.raw),
	}
	if len(tip_all["t"]) > 1 and "Distorted" in tip_all:
		# BucketTip says Distorted also where TipSigma passes the limit
		# (TrackerStatus only for a deformed reference)
		s["time_distorted_tip"] = float(np.sum(tip_all["Distorted"] == 1) *
						np.median(np.diff(tip_all["t"])))
	if len(st["t"]):
		s["sigma_min"] = float(st["Sigma"].min())
		s["sigma_max"] = float(st["Sigma"].max())
		dt = float(np.median(np.diff(st["t"]))) if len(st["t"]) > 1 else 0.0
		s["time_singular"] = float(np.sum(st["Singular"] == 1) * dt)
		s["time_distorted"] = float(np.sum(st["Distorted"] == 1) * dt)
		s["rejected"] = int(st["Rejected"][-1])
		s["status_frames"] = int(len(st["t"]))
	s["sigma_true_min"] = float(truth["sigma"].min())
	s["sigma_true_max"] = float(truth["sigma"].max())
	return s
