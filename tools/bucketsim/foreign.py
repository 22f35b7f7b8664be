"""Sensor frames in the integrator's own format: the [inputs] section of a
bucketd configuration (bucketd.conf(5), docs/sensors.md) read the way
bucketd reads it, so that the same cycle can be written through any DBC
and mapping with cantools.

A value v (m for a cylinder, rad for the swing) goes on the bus as the
signal reading v / scale + zero (in the signal's unit); the health signal,
when mapped, carries the first healthy value, or the fault's code during
a sensor-fault. A mapping without a health signal on a J1939 message
signals a sensor fault with J1939's "not available" raw value, as such a
sensor does.
"""

import configparser
import math
import os

import cantools
import numpy as np

# The unit tables of bucketd (dbc_unit_metres() in src/dbcfile.c, the
# angle units of config_inputs.c), for the default scale.
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "um": 1e-6, "\u00b5m": 1e-6, "micron": 1e-6}
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0, "\u00b0": math.pi / 180.0}
CYLINDER_INPUTS = ("boom", "stick", "bucket")
ENCODED_INPUTS = CYLINDER_INPUTS + ("swing", "pitch", "roll")


class Mapped:
	"""One input of [inputs]: its message and signal, health signal and
	healthy values, zero and scale."""

	def __init__(self, db, name, sec, where):
		ref = sec[name]
		msg_name, _, sig_name = ref.partition(".")
		try:
			self.msg = db.get_message_by_name(msg_name)
			self.sig = self.msg.get_signal_by_name(sig_name)
		except KeyError:
			raise ValueError(f"{where}: [inputs] {name}: no signal {ref} in the DBC") from None
		self.name = name
		self.status = None
		if f"{name}_status" in sec:
			self.status = self.msg.get_signal_by_name(sec[f"{name}_status"].partition(".")[2])
		ok = sec.get(f"{name}_status_ok", "0")
		self.ok = [float(x) for x in ok.split(",")]
		self.zero = float(sec.get(f"{name}_zero", "0"))
		units = LENGTH_UNITS if name in CYLINDER_INPUTS else ANGLE_UNITS
		scale = sec.get(f"{name}_scale")
		self.scale = float(scale) if scale is not None else units.get(self.sig.unit or "", 0.0)
		if self.scale == 0.0:
			raise ValueError(f"{where}: [inputs] {name}: unit {self.sig.unit!r} needs {name}_scale")

	def not_available(self):
		"""J1939's not-available raw value of the signal, or None where
		the message is not J1939 or the signal has no such value."""
		if self.msg.protocol != "j1939" or self.sig.is_signed or self.sig.length not in (8, 16, 32):
			return None
		return (1 << self.sig.length) - (1 << (self.sig.length - 8))

	def encode(self, values, status, dlc):
		"""Frames for samples values (m or rad), status (0 healthy, else a
		fault code) and dlc (8 = the message's own length, else a wrong
		one): data n x 8 and the DLCs."""
		n = len(values)
		out = np.zeros((n, 8), np.uint8)
		reading = np.asarray(values, float) / self.scale + self.zero
		na = self.not_available()
		for i in range(n):
			sig = {s.name: 0 for s in self.msg.signals}
			if self.sig.multiplexer_ids:
				# a multiplexed signal: its page's frame
				sig[self.sig.multiplexer_signal] = self.sig.multiplexer_ids[0]
			sig[self.sig.name] = float(reading[i])
			faulty = int(status[i]) != 0
			if self.status is not None:
				sig[self.status.name] = int(status[i]) if faulty else self.ok[0]
			elif faulty and na is None:
				raise ValueError(f"{self.name}: {self.msg.name} has no way to say 'sensor fault' "
						 "(no health signal, not J1939)")
			data = self.msg.encode(sig, scaling=True, padding=False, strict=False)
			if faulty and self.status is None:
				# J1939's not-available pattern, as raw bits.
				val = self.msg.decode(data, decode_choices=False, scaling=False)
				val[self.sig.name] = na
				data = self.msg.encode(val, scaling=False, padding=False, strict=False)
			out[i, :len(data)] = np.frombuffer(bytes(data), np.uint8)
		lens = np.where(np.asarray(dlc) == 8, self.msg.length, np.minimum(dlc, self.msg.length - 1))
		out[np.arange(8)[None, :] >= lens[:, None]] = 0
		return out, lens


class InputMap:
	"""The [inputs] section of a bucketd configuration, with its DBC
	(relative to the configuration file, as bucketd reads it)."""

	def __init__(self, path):
		cp = configparser.ConfigParser(inline_comment_prefixes=(";", "#"),
					       comment_prefixes=(";", "#"))
		with open(path, encoding="utf-8") as f:
			cp.read_file(f, source=str(path))
		if not cp.has_section("inputs"):
			raise ValueError(f"{path}: no [inputs] section")
		sec = cp["inputs"]
		dbc = os.path.join(os.path.dirname(os.path.abspath(path)), sec["dbc"])
		self.path = path
		self.db = cantools.database.load_file(dbc)
		self.inputs = {n: Mapped(self.db, n, sec, path) for n in ENCODED_INPUTS if n in sec}
		for n in CYLINDER_INPUTS:
			if n not in self.inputs:
				raise ValueError(f"{path}: [inputs] {n}: missing")
		# the CANopen sensors' node ids (X_canopen_node), each once
		self.canopen_nodes = sorted({int(sec[f"{n}_canopen_node"]) for n in self.inputs
					     if int(sec.get(f"{n}_canopen_node", "0"))})

	def ids(self):
		return [m.msg.frame_id for m in self.inputs.values()]

	def encode_tilt(self, pitch, roll, n):
		"""n frames of a constant tilt (rad): one message per distinct
		message of pitch and roll (an inclinometer sends both in one).
		Returns [(message, data n x 8, dlcs)]."""
		if "pitch" not in self.inputs or "roll" not in self.inputs:
			raise ValueError(f"{self.path}: [inputs] pitch and roll: needed for --tilt")
		out = []
		by_msg = {}
		for name, v in (("pitch", pitch), ("roll", roll)):
			m = self.inputs[name]
			by_msg.setdefault(m.msg.name, []).append((m, v))
		for maps in by_msg.values():
			msg = maps[0][0].msg
			data = np.zeros((n, 8), np.uint8)
			sig = {s.name: 0 for s in msg.signals}
			for m, v in maps:
				sig[m.sig.name] = v / m.scale + m.zero
				if m.status is not None:
					sig[m.status.name] = m.ok[0]
			row = msg.encode(sig, scaling=True, padding=False, strict=False)
			data[:, :len(row)] = np.frombuffer(row, np.uint8)
			out.append((msg, data, np.full(n, msg.length)))
		return out
