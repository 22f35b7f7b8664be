"""Turn a path and a sensor model into CAN frames, and write them.

The frames are encoded with cantools from dbc/bucketd.dbc (message and
signal names only: the layout is the DBC's business) and written as a
candump .log (candump.py) by default, ASC or BLF (python-can) on request. Beside the
trace go the ground truth (CSV) and a description of what was generated
(JSON: scenario, seed, faults with their absolute times, frame counts).
"""

import csv
import json
import os

import can
import cantools
import numpy as np

from . import candump
from .sensors import SENSORS

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_DBC = os.path.join(REPO, "dbc", "bucketd.dbc")
MESSAGES = {"boom": "BoomCylinder", "stick": "StickCylinder", "bucket": "BucketCylinder"}
SWING_MESSAGE = "Swing"
CANOPEN_HEARTBEAT_S = 0.1  # a CANopen sensor's heartbeat producer time (object 0x1017)
DEFAULT_START = 1765584000  # 2025-12-13 00:00:00 UTC: whole seconds keep truth on the tick grid
TRUTH_COLUMNS = ("time", "boom_angle", "stick_angle", "bucket_angle", "tip_x", "tip_y", "sigma",
		 "boom_stroke", "stick_stroke", "bucket_stroke", "swing_angle",
		 "boom_rate", "stick_rate", "bucket_rate", "phase")


def load_dbc(path=None):
	path = path or DEFAULT_DBC
	if not os.path.exists(path):
		raise FileNotFoundError(f"{path}: the DBC is missing (tracegen encodes with it)")
	return cantools.database.load_file(path)


def _wrap(a):
	return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class Frames:
	"""Frames as parallel arrays: time (s, absolute), id, extended,
	dlc, data (n x 8 bytes)."""

	def __init__(self):
		self.t, self.id, self.ext, self.dlc, self.data = [], [], [], [], []

	def add(self, t, ident, ext, dlc, data):
		self.t.append(np.asarray(t, float))
		n = len(self.t[-1])
		self.id.append(np.broadcast_to(np.asarray(ident, np.int64), (n,)))
		self.ext.append(np.broadcast_to(np.asarray(ext, bool), (n,)))
		self.dlc.append(np.broadcast_to(np.asarray(dlc, np.int64), (n,)))
		self.data.append(np.asarray(data, np.uint8).reshape(n, 8))

	def merged(self):
		if not self.t:
			z = np.zeros(0)
			return z, z.astype(np.int64), z.astype(bool), z.astype(np.int64), np.zeros((0, 8), np.uint8)
		t = np.concatenate(self.t)
		# Round to the microsecond the log formats carry, then sort
		# stably so frames at equal times keep their generation order.
		t = np.round(t * 1e6) / 1e6
		order = np.argsort(t, kind="stable")
		return (t[order], np.concatenate(self.id)[order], np.concatenate(self.ext)[order],
			np.concatenate(self.dlc)[order], np.concatenate(self.data)[order])


def _encode_many(db, name, signals):
	"""Encode one message per row of signals {name: array}; bytes n x 8."""
	msg = db.get_message_by_name(name)
	keys = list(signals)
	cols = [np.asarray(signals[k]) for k in keys]
	n = len(cols[0])
	out = np.zeros((n, 8), np.uint8)
	for i in range(n):
		data = msg.encode({k: c[i].item() for k, c in zip(keys, cols)}, scaling=True,
				  padding=False, strict=False)
		out[i, :len(data)] = np.frombuffer(data, np.uint8)
	return out, msg


def foreign_traffic(duration, load, bitrate, rng, avoid_ids):
	"""Random frames from other nodes: Poisson arrivals at the given bus
	load (fraction of bitrate), random 11- and 29-bit identifiers (never
	one of avoid_ids nor anything in bucketd's 0x18FFxxxx range), random
	DLC 0..8 and data. Bits per frame: 47 (11-bit) or 67 (29-bit) plus 8
	per data byte, plus a fifth for bit stuffing."""
	if load <= 0:
		return None
	mean_bits = 1.2 * (0.5 * 47 + 0.5 * 67 + 8 * 4)
	rate = load * bitrate / mean_bits
	n = rng.poisson(rate * duration)
	t = np.sort(rng.uniform(0.0, duration, n))
	ext = rng.random(n) < 0.5
	ids = np.where(ext, rng.integers(0, 1 << 29, n), rng.integers(0, 1 << 11, n))
	bad = ext & (((ids >> 16) & 0x1FFF) == 0x18FF)
	ids[bad] ^= 0x10000
	avoid = set(int(a) for a in avoid_ids)
	for i in np.nonzero(np.isin(ids, list(avoid)))[0]:
		ids[i] ^= 1
	dlc = rng.integers(0, 9, n)
	data = rng.integers(0, 256, (n, 8), dtype=np.uint8)
	data[np.arange(8)[None, :] >= dlc[:, None]] = 0
	return t, ids, ext, dlc, data


class Trace:
	"""A generated trace: frames, truth table and metadata."""

	def __init__(self, frames, truth, meta):
		self.frames = frames
		self.truth = truth
		self.meta = meta


# Half-step (s) of the central differences of the true angles that give
# the truth's angular rates: small against any motion of the path, large
# against the rounding of the angles.
RATE_HALF_STEP = 1e-4


def _true_rates(path, g, tt):
	"""d/dt of the true boom, stick and bucket angles at times tt, rad/s,
	by central differences of the path's own angles (not of bucketd's)."""
	ends = []
	for dt in (-RATE_HALF_STEP, RATE_HALF_STEP):
		b, st, bk, _ = path.angles(tt + dt)
		pins, _ = g.pose(b, st, bk)
		ends.append(g.angles_of(pins))
	return [_wrap(np.asarray(hi) - np.asarray(lo)) / (2 * RATE_HALF_STEP)
		for lo, hi in zip(ends[0], ends[1])]


def generate(machine, path, sensors, duration, seed, start=DEFAULT_START, truth_machine=None,
	     swing=False, foreign_load=0.0, bitrate=500000, truth_rate=None, db=None, meta=None,
	     inputs=None, tilt=None):
	"""Generate the frames and the truth for `duration` seconds of `path`.

	machine: the configuration the tracker gets (cylinder strokes and
	retracted lengths come from it); truth_machine: the machine as built
	(pins may differ by the pin-error model); path: cycle.Path built on
	the truth geometry; sensors: SensorModel; inputs: a foreign.InputMap
	to encode the sensors through (default: dbc/bucketd.dbc's own
	messages); tilt: (pitch, roll) in rad, constant, sent through inputs'
	pitch and roll at the swing sensor's times."""
	db = db or load_dbc()
	tm = truth_machine or machine
	g = path.g
	rng = np.random.default_rng([seed, 2])
	frames = Frames()
	counts = {}
	fault_frames = []
	for s, name in enumerate(SENSORS):
		t = sensors.sample_times(s, duration, rng)
		b, st, bk, _ = path.angles(t)
		L, _ = g.lengths(b, st, bk)
		stroke_true = L[:, s] - machine.retracted[s]
		v = sensors.measure(stroke_true, machine.stroke[s], rng)
		status = np.zeros(len(t), np.int64)
		dlc = np.full(len(t), 8, np.int64)
		keep, touched = sensors.apply_faults(s, t, v, status, dlc, machine.stroke[s], rng)
		fault_frames.append(touched)
		t, v, status, dlc = t[keep], v[keep], status[keep], dlc[keep]
		if inputs is not None:
			m = inputs.inputs[name]
			data, lens = m.encode(v, status, dlc)
			frames.add(start + t, m.msg.frame_id, m.msg.is_extended_frame, lens, data)
			counts[m.msg.name] = int(len(t))
			continue
		data, msg = _encode_many(db, MESSAGES[name], {"Stroke": v, "SensorStatus": status})
		data[np.arange(8)[None, :] >= dlc[:, None]] = 0
		frames.add(start + t, msg.frame_id, msg.is_extended_frame, dlc, data)
		counts[MESSAGES[name]] = int(len(t))
	if swing:
		t = sensors.sample_times(3, duration, rng)
		_, _, _, sw = path.angles(t)
		if inputs is not None:
			if "swing" not in inputs.inputs:
				raise ValueError(f"{inputs.path}: [inputs] swing: needed for the swing sensor")
			m = inputs.inputs["swing"]
			data, lens = m.encode(_wrap(sw), np.zeros(len(t), int), np.full(len(t), 8))
			frames.add(start + t, m.msg.frame_id, m.msg.is_extended_frame, lens, data)
			counts[m.msg.name] = int(len(t))
		else:
			data, msg = _encode_many(db, SWING_MESSAGE, {"SwingAngle": _wrap(sw), "SensorStatus": np.zeros(len(t), int)})
			frames.add(start + t, msg.frame_id, msg.is_extended_frame, 8, data)
			counts[SWING_MESSAGE] = int(len(t))
	if tilt is not None:
		if inputs is None:
			raise ValueError("a tilt is sent through an [inputs] mapping (--inputs)")
		t = sensors.sample_times(3, duration, rng)
		for msg, data, lens in inputs.encode_tilt(tilt[0], tilt[1], len(t)):
			frames.add(start + t, msg.frame_id, msg.is_extended_frame, lens, data)
			counts[msg.name] = int(len(t))
	# CANopen sensors are Operational: a heartbeat (0x700 + node, state
	# 05) every CANOPEN_HEARTBEAT_S from each, the first one period in (a
	# sensor frame starts the log, and the tick grid, as without them)
	for node in (inputs.canopen_nodes if inputs is not None else []):
		t = np.arange(CANOPEN_HEARTBEAT_S, duration, CANOPEN_HEARTBEAT_S)
		data = np.zeros((len(t), 8), np.uint8)
		data[:, 0] = 0x05
		frames.add(start + t, 0x700 + node, False, 1, data)
		counts[f"heartbeat of node {node}"] = int(len(t))
	ours = [m.frame_id for m in db.messages] + (inputs.ids() if inputs is not None else [])
	ft = foreign_traffic(duration, foreign_load, bitrate, np.random.default_rng([seed, 3]), ours)
	if ft is not None:
		t, ids, ext, dlc, data = ft
		frames.add(start + t, ids, ext, dlc, data)
		counts["foreign"] = int(len(t))

	# Ground truth on the tick grid of the machine's rate.
	rate = truth_rate or machine.rate_hz
	tt = np.arange(int(np.floor(duration * rate)) + 1) / rate
	tt = tt[tt < duration]
	b, st, bk, sw = path.angles(tt)
	pins, _ = g.pose(b, st, bk)
	L = g.lengths_of(pins)
	ba, sa, ka = g.angles_of(pins)
	rates = _true_rates(path, g, tt)
	truth = {
		"time": start + tt,
		"boom_angle": _wrap(ba), "stick_angle": _wrap(sa), "bucket_angle": _wrap(ka),
		"tip_x": pins["t"][:, 0], "tip_y": pins["t"][:, 1],
		"sigma": g.sigma_of(pins),
		"boom_stroke": L[:, 0] - machine.retracted[0],
		"stick_stroke": L[:, 1] - machine.retracted[1],
		"bucket_stroke": L[:, 2] - machine.retracted[2],
		"swing_angle": _wrap(sw),
		"boom_rate": rates[0], "stick_rate": rates[1], "bucket_rate": rates[2],
		"phase": np.array([path.kf[i].phase for i in
				   np.clip(np.searchsorted(path.times, tt, side="right"), 1, len(path.kf) - 1)]),
	}
	info = dict(meta or {})
	info.update({
		"start": start, "duration": duration, "seed": seed, "sensor_rate_hz": sensors.rate_hz,
		"truth_rate_hz": rate, "noise_m": sensors.noise, "quant_m": sensors.quant,
		"jitter_s": sensors.jitter, "phases_s": [float(p) for p in sensors.phases],
		"swing": bool(swing), "foreign_load": foreign_load, "bitrate": bitrate,
		"frames": counts,
		"faults": [dict(f.as_dict(start), frames=fault_frames[f.sensor][i])
			   for i, f in enumerate(sensors.faults)],
		"keyframes": [{"time": start + k.t, "phase": k.phase,
			       "fractions": [float(x) for x in k.u[:3]], "swing_deg": float(k.u[3])}
			      for k in path.kf if k.t <= duration],
		"pins_truth": {p: [float(x) for x in tm.pins[p]] for p in tm.pins},
		"pins_config": {p: [float(x) for x in machine.pins[p]] for p in machine.pins},
		"min_true_sigma": float(truth["sigma"].min()) if len(tt) else None,
	})
	return Trace(frames.merged(), truth, info)


WRITERS = {"log": candump.write, "asc": can.ASCWriter, "blf": can.BLFWriter}


def format_for(path, fmt=None):
	if fmt:
		if fmt not in WRITERS:
			raise ValueError(f"unknown format {fmt!r} (known: {', '.join(WRITERS)})")
		return fmt
	ext = os.path.splitext(path)[1].lstrip(".").lower()
	return ext if ext in WRITERS else "log"


def sidecar(path, suffix):
	"""OUT.log -> OUT.truth.csv / OUT.meta.json."""
	base = os.path.splitext(path)[0]
	return base + suffix


def frames_of(msgs):
	"""The frame arrays of write_frames from python-can messages."""
	t = np.array([m.timestamp for m in msgs])
	ids = np.array([m.arbitration_id for m in msgs], np.int64)
	ext = np.array([m.is_extended_id for m in msgs], bool)
	dlc = np.array([m.dlc for m in msgs], np.int64)
	data = np.zeros((len(msgs), 8), np.uint8)
	for i, m in enumerate(msgs):
		data[i, :m.dlc] = np.frombuffer(bytes(m.data), np.uint8)
	return t, ids, ext, dlc, data


def write_frames(path, frames, fmt=None, channel="vcan0"):
	fmt = format_for(path, fmt)
	t, ids, ext, dlc, data = frames
	d = os.path.dirname(os.path.abspath(path))
	os.makedirs(d, exist_ok=True)
	if fmt == "log":
		candump.write(path, ((float(t[i]), int(ids[i]), bytes(data[i, :int(dlc[i])]), bool(ext[i]))
				     for i in range(len(t))), channel)
		return fmt
	writer = WRITERS[fmt](path)
	try:
		for i in range(len(t)):
			n = int(dlc[i])
			writer.on_message_received(can.Message(
				timestamp=float(t[i]), arbitration_id=int(ids[i]),
				is_extended_id=bool(ext[i]), dlc=n, data=bytes(data[i, :n]),
				channel=channel))
	finally:
		writer.stop()
	return fmt


def write_truth(path, truth):
	cols = TRUTH_COLUMNS
	with open(path, "w", newline="", encoding="utf-8") as f:
		w = csv.writer(f)
		w.writerow(cols)
		n = len(truth["time"])
		for i in range(n):
			row = [f"{truth['time'][i]:.6f}"]
			for c in cols[1:-1]:
				row.append(f"{truth[c][i]:.9g}")
			row.append(truth["phase"][i])
			w.writerow(row)


def read_truth(path):
	"""Read a truth CSV into numpy arrays by column name."""
	with open(path, newline="", encoding="utf-8") as f:
		r = csv.DictReader(f)
		rows = list(r)
	out = {}
	for c in TRUTH_COLUMNS:
		if c == "phase":
			out[c] = np.array([row[c] for row in rows])
		else:
			out[c] = np.array([float(row[c]) for row in rows])
	return out


def write_trace(path, trace, fmt=None, channel="vcan0"):
	"""Write the frames, the truth CSV and the metadata JSON; returns the
	three paths."""
	fmt = write_frames(path, trace.frames, fmt, channel)
	tp = sidecar(path, ".truth.csv")
	mp = sidecar(path, ".meta.json")
	write_truth(tp, trace.truth)
	meta = dict(trace.meta, format=fmt, trace=os.path.basename(path), truth=os.path.basename(tp))
	with open(mp, "w", encoding="utf-8") as f:
		json.dump(meta, f, indent=1, sort_keys=True)
		f.write("\n")
	return path, tp, mp
