"""Decode candump -l logs with the DBC, fast enough for hundreds of runs.

bucketd --replay writes one candump line per output frame. Decoding them
frame by frame with cantools costs more than running the tracker, so the
layout of every signal is taken from the DBC once (cantools) and the
signals are then extracted from all frames of a message at once with
NumPy. Only little-endian (Intel, @1) signals are supported; the DBC has
no others, and a Motorola signal is refused rather than misread.
"""

import numpy as np
import cantools


class Layout:
	"""Per message: frame id without the source address, and per signal
	(start, length, signed, scale, offset)."""

	def __init__(self, dbc_path):
		self.db = cantools.database.load_file(dbc_path)
		self.messages = {}
		for m in self.db.messages:
			sigs = {}
			for s in m.signals:
				if s.byte_order != "little_endian":
					raise ValueError(f"{m.name}.{s.name}: big-endian signals are not supported")
				sigs[s.name] = (s.start, s.length, s.is_signed, float(s.scale), float(s.offset))
			self.messages[m.name] = (m.frame_id, sigs)

	def pgn_of(self, name):
		# J1939: the PGN sits in bits 8..25; the low byte is the sender's
		# source address, which bucketd's configuration may change.
		return (self.messages[name][0] >> 8) & 0x1FFFF


def read_candump(path):
	"""(times, ids, payloads as uint64 little-endian) of a candump -l log.
	Blank lines, comments and error frames are skipped."""
	with open(path, "r", encoding="ascii", errors="replace") as f:
		text = f.read()
	fast = _read_uniform(text)
	return fast if fast is not None else _read_lines(text)


def _read_uniform(text):
	"""The common case, all at once: every line `(t) iface XXXXXXXX#` and
	16 hex digits (bucketd's outputs; the generator's sensor frames).
	None if the log is anything else, for the line-by-line reader."""
	tok = text.split()
	if not tok or len(tok) % 3:
		return None
	stamps, frames = tok[0::3], tok[2::3]
	if any(len(x) != 25 or x[8] != "#" for x in frames) or \
	   any(x[0] != "(" or x[-1] != ")" for x in stamps):
		return None
	try:
		t = np.array([x[1:-1] for x in stamps], dtype=float)
		ids = np.array([int(x[:8], 16) for x in frames], dtype=np.int64)
		raw = bytes.fromhex("".join(x[9:] for x in frames))
	except ValueError:
		return None
	return t, ids, np.frombuffer(raw, dtype="<u8").copy()


def _read_lines(text):
	ts, ids, data = [], [], []
	for line in text.splitlines():
		p = line.split()
		if len(p) < 3 or not p[0].startswith("("):
			continue
		ident, sep, hexdata = p[2].partition("#")
		if not sep:
			continue
		try:
			t = float(p[0][1:-1])
			i = int(ident, 16)
			b = bytes.fromhex(hexdata.replace(".", "")) if hexdata else b""
		except ValueError:
			continue
		ts.append(t)
		ids.append(i)
		data.append(int.from_bytes(b.ljust(8, b"\0")[:8], "little"))
	return (np.array(ts, float), np.array(ids, np.int64), np.array(data, np.uint64))


def extract(layout, name, ids, payloads):
	"""Signals of message `name` as {signal: float array}, and the mask of
	frames that carried it."""
	_, sigs = layout.messages[name]
	sel = ((ids >> 8) & 0x1FFFF) == layout.pgn_of(name)
	raw = payloads[sel]
	out = {}
	for sname, (start, length, signed, scale, offset) in sigs.items():
		mask = np.uint64((1 << length) - 1)
		v = (raw >> np.uint64(start)) & mask
		v = v.astype(np.int64)
		if signed:
			v = np.where(v >= (1 << (length - 1)), v - (1 << length), v)
		out[sname] = v * scale + offset
	return out, sel


def decode_outputs(layout, path, names=("BucketTip", "BucketAngles", "TrackerStatus")):
	"""bucketd's output log as {message: {"t": times, signal: values}}."""
	t, ids, payloads = read_candump(path)
	res = {}
	for n in names:
		sig, sel = extract(layout, n, ids, payloads)
		sig["t"] = t[sel]
		res[n] = sig
	return res


def sensor_times(layout, path, names=("BoomCylinder", "StickCylinder", "BucketCylinder")):
	"""Timestamps of each sensor's frames in an input trace."""
	t, ids, _ = read_candump(path)
	return [t[((ids >> 8) & 0x1FFFF) == layout.pgn_of(n)] for n in names]
