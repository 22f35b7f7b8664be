"""Run build/bucketd on a real SocketCAN bus (vcan0), play a trace onto it
in real time, record everything on the bus, and give the results back.

bucketd runs unprivileged (setpriv to nobody:nogroup with no groups), as
in the field: setting up the bus is the harness's business, never the
daemon's. Recording uses a second socket, so it sees the played inputs
and bucketd's outputs with kernel receive timestamps, like candump -l.

Outputs are judged by their sample time, never their arrival time: the
tick of an output frame follows from its rolling counter (tick index mod
16) and its arrival; the trace time of that tick follows from the
kernel stamps of the inputs delivered before it (so a late player or a
slow guest shifts the truth we compare with, not the verdict).
"""

import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import can
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))

from bucketsim import candump, compare, j1939, trace
from bucketsim.foreign import InputMap
from bucketsim.geometry import Machine, geometry_of, load_machine

IFACE = os.environ.get("BUCKETD_LIVE_IFACE", "vcan0")
# The binary as built; BUCKETD is the staged copy that every run starts.
BUILT_BUCKETD = os.path.join(REPO, os.environ.get("BUCKETD_BUILD", "build"), "bucketd")
CANPACE = os.path.join(REPO, os.environ.get("BUCKETD_BUILD", "build"), "tools", "canpace")
# The player shifts the rest of the trace when it was held up longer than
# this (us, canpace -k); a shorter delay it catches up, sending the few
# frames that fell due together, as a sender woken late on a busy machine
# would. 20 ms: four sensor periods, well under stale_after_s (50 ms).
# Shifting at every small delay instead made the emulated guest's runs
# half again as long (18 s over a 30 s trace at host load 3-4).
KEEP_US = 20000
# The recorder's end mark (Recorder.stop): a standard identifier and a
# payload that no trace of the suite sends.
SENTINEL_ID = 0x7FF
SENTINEL_DATA = b"END-LIVE"
BUILT_CONFIG = os.path.join(REPO, "etc", "reference-machine.ini")
UNPRIV_USER = "nobody"
UNPRIV = ["setpriv", f"--reuid={UNPRIV_USER}", "--regid=nogroup", "--clear-groups"]
# The CPUs the player and bucketd run on. vcan hands a frame to the
# receivers from the backlog of the CPU that sent it, so frames one sender
# sends from two CPUs can reach the recorder (and bucketd) out of order,
# which one real interface never does; from one CPU they arrive in the
# order sent. bucketd gets a CPU of its own where there are two, so that
# the player (SCHED_FIFO) never holds it up.
BUS_CPU = min(os.sched_getaffinity(0))
DAEMON_CPU = max(os.sched_getaffinity(0))


def stage(files):
	"""Copies of `files` (path -> mode) in a new world-readable directory
	of the temporary file system, removed at exit: what bucketd reads as
	nobody must be readable by nobody wherever the clone lives (root's
	0700 home, a mktemp -d directory). Returns the copies' paths, in
	order."""
	import atexit
	import shutil
	import tempfile
	d = tempfile.mkdtemp(prefix="bucketd-stage-")
	os.chmod(d, 0o755)
	atexit.register(shutil.rmtree, d, True)
	out = []
	for src, mode in files.items():
		dst = os.path.join(d, os.path.basename(src))
		shutil.copyfile(src, dst)
		os.chmod(dst, mode)
		out.append(dst)
	return out


def stage_config(path):
	"""A staged copy of the configuration at `path` (stage()) that nobody
	can read, with the DBC its [inputs] names staged beside it and the
	`dbc =` line pointing at that copy. Returns the copy's path."""
	import re
	with open(path, encoding="utf-8") as f:
		text = f.read()
	m = re.search(r"^(dbc\s*=\s*)([^;\s]+)", text, re.M)
	if not m:
		return stage({path: 0o644})[0]
	dbc = os.path.join(os.path.dirname(os.path.abspath(path)), m.group(2))
	(dbc_copy,) = stage({dbc: 0o644})
	d = os.path.dirname(dbc_copy)
	cfg = os.path.join(d, os.path.basename(path))
	with open(cfg, "w", encoding="utf-8") as f:
		f.write(text[:m.start(2)] + os.path.basename(dbc) + text[m.end(2):])
	os.chmod(cfg, 0o644)
	return cfg


# The daemon runs from the staged binary with the staged configuration
# (named with -c, like every run); a missing binary stays missing, for
# conftest.py to report.
if os.access(BUILT_BUCKETD, os.X_OK):
	BUCKETD, CONFIG = stage({BUILT_BUCKETD: 0o755, BUILT_CONFIG: 0o644})
else:
	BUCKETD, CONFIG = BUILT_BUCKETD, BUILT_CONFIG


def iface_up():
	try:
		with open(f"/sys/class/net/{IFACE}/operstate") as f:
			state = f.read().strip()
		with open(f"/sys/class/net/{IFACE}/flags") as f:
			flags = int(f.read(), 16)
		return bool(flags & 1), state
	except OSError:
		return False, "missing"


def send_mark(ident, data):
	"""One classic frame with a standard identifier from a socket of its
	own: a mark in the recording (the recorder's end mark, a test's
	"the fault starts here"). A socket delivers in order, so what the
	recording holds after it was sent after it."""
	with socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as sk:
		sk.bind((IFACE,))
		sk.send(struct.pack("=IB3x8s", ident, len(data), data))


class Recorder(threading.Thread):
	"""Every frame on the bus with its kernel receive time, recorded by
	candump -L (C, its own process, so a busy Python player cannot make it
	drop frames). Should candump end anyway, the thread restarts it until
	stopped, appending to the same log."""

	def __init__(self, path):
		super().__init__(daemon=True)
		# candump writes to a file of the machine it runs on (/tmp: the
		# guest's own memory), not through the guest's 9p share, whose
		# round trips to the host cost the emulator while it plays; stop()
		# copies it to `path`.
		import tempfile
		self.final_path = path
		fd, self.path = tempfile.mkstemp(prefix="bucketd-live-", suffix=".log")
		os.close(fd)
		self.running = True
		self.proc = None
		self.restarts = 0
		self._msgs = []
		self._offset = 0
		self._lock = threading.Lock()
		self.ready = threading.Event()
		self.incomplete = None

	def run(self):
		with open(self.path, "ab") as out:
			while self.running:
				# -D: keep going when the link goes down; -r: a receive
				# buffer for seconds of traffic, so a starved guest delays
				# the recording instead of losing it.
				self.proc = subprocess.Popen(["candump", "-L", "-D", "-r", str(16 << 20), IFACE], stdout=out,
							     stderr=subprocess.DEVNULL)
				self.ready.set()
				self.proc.wait()
				if self.running:
					self.restarts += 1
					time.sleep(0.05)

	def stop(self):
		"""Stop once candump has recorded everything sent so far: on a
		starved guest it lags seconds behind the bus, holding the rest in
		its socket buffer, and a log that stopped growing for a while is
		no proof it has caught up. So send a sentinel frame (SENTINEL_ID,
		which nothing else on the bus uses) and wait until it is in the
		log (a socket delivers in order); bounded, so a wedged recorder
		cannot hang the suite. The sentinel is left out of msgs."""
		deadline = time.monotonic() + 180
		try:
			send_mark(SENTINEL_ID, SENTINEL_DATA)
			mark = f"{SENTINEL_ID:03X}#{SENTINEL_DATA.hex().upper()}".encode()
			while time.monotonic() < deadline:
				with open(self.path, "rb") as f:
					f.seek(max(0, os.path.getsize(self.path) - 4096))
					if mark in f.read():
						break
				time.sleep(0.2)
			else:
				self.incomplete = "candump had not recorded the end mark after 180 s"
		except OSError as e:
			self.incomplete = f"cannot send the end mark: {e}"
		self.running = False
		if self.proc and self.proc.poll() is None:
			self.proc.send_signal(signal.SIGTERM)
		self.join(10)
		import shutil
		shutil.copyfile(self.path, self.final_path)
		os.unlink(self.path)
		self.path = self.final_path  # a copy: the parse offset holds

	@property
	def msgs(self):
		"""The frames recorded so far (parsed incrementally)."""
		with self._lock:
			with open(self.path, "rb") as f:
				f.seek(self._offset)
				chunk = f.read()
			end = chunk.rfind(b"\n") + 1
			self._offset += end
			for line in chunk[:end].decode("ascii", "replace").splitlines():
				fr = candump.parse_line(line)
				if fr is None or fr.error:
					continue
				if not fr.extended and fr.ident == SENTINEL_ID and fr.data == SENTINEL_DATA:
					continue  # the recorder's own end mark
				self._msgs.append(can.Message(timestamp=fr.t, arbitration_id=fr.ident & 0x1FFFFFFF,
							      is_extended_id=fr.extended, dlc=len(fr.data), data=fr.data))
			return self._msgs


# Output frames further apart in arrival than this start a new segment of
# the counter unwrap (ticks_from_counters): bucketd sends every tick, so a
# longer silence is a stall (outputs delayed, sent in a burst after it) or
# a loss (link down, ticks too late to send).
SEGMENT_GAP_S = 0.040


_DBC = []


def dbc():
	"""The project's DBC, loaded once (cantools is slow in the guest)."""
	if not _DBC:
		_DBC.append(compare.load_dbc())
	return _DBC[0]


# How far back (s) a segment's anchor is searched against the replay
# (ticks_from_counters, replay=): well past the lateness bucketd still
# sends at (it drops the outputs of a tick served a second late).
LATE_SEARCH_S = 2.0
# The rolling counter names a tick modulo this: a segment whose every
# frame came this many ticks after its tick or more is beyond what the
# counter and causality can place; only the replay's content can.
COUNTER_REACH_TICKS = 16


def _replay_shift(ks, frames, replay, most):
	"""(m, confirmed): the m in 0..most for which the frames put on ticks
	ks - 16 m equal the replay's frames of those ticks most often,
	looking at up to 64 frames spread over the segment. The causal anchor
	(m = 0) stands unless another matches more of them and more than
	half: a segment the replay does not cover at m = 0 (after the last
	input, where bucketd sends the same invalid frames tick after tick)
	or that matches throughout is not moved. confirmed: the replay does
	not cover the segment, or more than half of its frames are the
	replay's at the m chosen; else no placement tried is borne out by
	the content, and the segment may lie 16 ticks (or a multiple) off."""
	pick = np.unique(np.linspace(0, len(ks) - 1, min(len(ks), 64)).astype(int))

	def score(m):
		return sum(frames[i] in replay.get(int(ks[i]) - 16 * m, ()) for i in pick)
	best, best_m = score(0), 0
	if best == len(pick) or not any(int(ks[i]) in replay for i in pick):
		return 0, True
	for m in range(1, most + 1):
		s = score(m)
		if s > best and 2 * s > len(pick):
			best, best_m = s, m
	covered = sum(int(ks[i]) - 16 * best_m in replay for i in pick)
	return best_m, 2 * best > covered


def place_outputs(arr, ctr, rate_hz, gap_s=SEGMENT_GAP_S, frames=None, replay=None):
	"""(tick index of each output frame, whether its placement is known):
	ticks_from_counters()'s ticks, and False for the frames of a segment
	the replay covers but does not confirm at any placement tried
	(_replay_shift()): the recorder could not place them. Without a
	replay every placement counts as known."""
	arr = np.asarray(arr, float)
	ctr = np.asarray(ctr, np.int64)
	k = np.zeros(len(arr), np.int64)
	placed = np.ones(len(arr), bool)
	if len(arr) == 0:
		return k, placed
	k_arr = np.floor(arr * rate_hz + 1e-6).astype(np.int64)
	cut = np.flatnonzero(np.diff(arr) > gap_s) + 1
	for seg in np.split(np.arange(len(arr)), cut):
		u = np.concatenate([[0], np.cumsum((np.diff(ctr[seg])) % 16)])
		bound = int(np.min(k_arr[seg] - u))
		first = bound - ((bound - int(ctr[seg[0]])) % 16)
		k[seg] = first + u
		if replay:
			most = int(np.ceil(LATE_SEARCH_S * rate_hz / 16))
			m, placed[seg] = _replay_shift(k[seg], [frames[i] for i in seg], replay, most)
			k[seg] -= 16 * m
	return k, placed


def ticks_from_counters(arr, ctr, rate_hz, gap_s=SEGMENT_GAP_S, frames=None, replay=None):
	"""Tick index of each output frame from its rolling counter (tick
	index mod 16) and its arrival time (s), frames in arrival order.

	Within a segment (no arrival gap above gap_s) bucketd sent every
	tick's frames, so the counter is unwrapped frame by frame: a step of
	(ctr - previous) mod 16 ticks, 0 between frames of one tick. A segment
	is anchored by causality: no frame arrives before its tick, so the
	segment's first tick is at most min(arrival tick - unwrapped offset);
	the largest such index with the first frame's counter is it, provided
	the segment's quickest frame took less than 16 ticks (80 ms at
	200 Hz). A burst after a stall is thus put on its own ticks however
	late it came, and a real gap (link down for 2 s, outputs lost) starts
	afresh from arrival times instead of miscounting the lost ticks.

	On a starved guest every frame of a segment can be 16 ticks late or
	more, and causality alone then puts the segment a multiple of 16
	ticks too late. Given the frames ((identifier, data) per frame) and
	the replay of the recorded inputs (replay: tick -> [(identifier,
	data)], LiveRun.replay_outputs()), such a segment is moved back by the
	multiple of 16 ticks at which its frames are the replay's frames of
	the same ticks: bucketd computes a tick's outputs from the samples
	stamped by then, live as in replay, so the content names the tick
	that the counter can only name modulo 16. Only earlier ticks are
	tried (a frame never precedes its tick), up to LATE_SEARCH_S.
	place_outputs() says which segments the content did not confirm."""
	return place_outputs(arr, ctr, rate_hz, gap_s, frames, replay)[0]


def beyond_reach(stats):
	"""Whether bucketd's own counts (LiveRun.daemon_stats()) show a stall
	the counters cannot span: COUNTER_REACH_TICKS or more ticks run at
	one wake-up (its first tick's outputs went out that late), or its
	tick grid restarted (a stall past its catch-up limit)."""
	return stats.get("most_ticks_at_once", 0) >= COUNTER_REACH_TICKS or stats.get("grid_restarts", 0) > 0


def replay_verdict(replayed, placed, keep, stats, per_late):
	"""Live against the replay of the recorded inputs on the rows `keep`
	selects. A row differs where its frame is not the replay's frame of
	its tick (replayed == 0). Differing rows of segments the recorder
	could not place (placed == 0, place_outputs()) are excused only when
	beyond_reach(stats); every other differing row needs a late frame
	that bucketd counted, at most per_late rows each, else AssertionError.
	Returns (keep less every differing row, rows differing, rows excused
	as unplaced)."""
	keep = np.asarray(keep, bool)
	differ = keep & (np.asarray(replayed) == 0)
	excused = differ & (np.asarray(placed) == 0) if beyond_reach(stats) else np.zeros(len(keep), bool)
	lost = int((differ & ~excused).sum())
	late = stats.get("late_frames", 0)
	assert lost <= per_late * late, \
		f"outputs differ from the replay of the recorded inputs at {lost} ticks, " \
		f"more than {per_late} per late frame bucketd counted ({late})" + \
		(f"; {int((differ & (np.asarray(placed) == 0)).sum())} of them in segments the recorder could "
		 f"not place, but bucketd never ran {COUNTER_REACH_TICKS} ticks at once"
		 if np.any(differ & (np.asarray(placed) == 0)) and not excused.any() else "")
	return keep & ~differ, int(differ.sum()), int(excused.sum())


def is_output(db_outputs, m):
	return m.is_extended_id and ((m.arbitration_id >> 8) & 0x1FFFF) in db_outputs.by_pgn \
		and (m.arbitration_id & 0xFF) == 0xB0


def decode_rows(outputs, msgs):
	"""(message, data, {signal: value}) of each output frame (msgs:
	can.Message of outputs.by_pgn's messages), the values those of
	cantools' decode(decode_choices=False, scaling=True), or None for a
	frame of the wrong length. The DBC's output signals are little-endian
	integers, extracted here from all frames of a message at once."""
	msg_of = [outputs.by_pgn[(m.arbitration_id >> 8) & 0x1FFFF] for m in msgs]
	datas = [bytes(m.data) for m in msgs]
	rows = [None] * len(msgs)
	for msg in set(msg_of):
		sel = [i for i, mm in enumerate(msg_of) if mm is msg and len(datas[i]) == msg.length]
		if not sel:
			continue
		if any(sg.byte_order != "little_endian" or sg.is_float for sg in msg.signals) or msg.length > 8:
			for i in sel:
				rows[i] = msg.decode(datas[i], decode_choices=False, scaling=True)
			continue
		raw = np.array([int.from_bytes(datas[i], "little") for i in sel], np.uint64)
		cols = {}
		for sg in msg.signals:
			v = ((raw >> np.uint64(sg.start)) & np.uint64((1 << sg.length) - 1)).astype(np.int64)
			if sg.is_signed:
				v = np.where(v >= (1 << (sg.length - 1)), v - (1 << sg.length), v)
			# cantools keeps the raw integer when scale and offset change nothing
			cols[sg.name] = v.tolist() if sg.scale == 1 and sg.offset == 0 else \
				(v * float(sg.scale) + float(sg.offset)).tolist()
		names = list(cols)
		for n, i in enumerate(sel):
			rows[i] = {name: cols[name][n] for name in names}
	return [(msg, data, row) for msg, data, row in zip(msg_of, datas, rows)]


MATCH_LOOKAHEAD = 5000  # trace frames searched for the next delivered input


def content_keys(msgs):
	"""(identifier, data) of each message: what next_match() compares."""
	return [(m.arbitration_id, bytes(m.data)) for m in msgs]


def next_match(keys, j, key):
	"""The index of the next trace frame from j on with this content
	(content_keys()), or None: a recorded input is the next trace frame
	like it, within a bounded look-ahead (frames lost while the link
	was down)."""
	for k in range(j, min(len(keys), j + MATCH_LOOKAHEAD)):
		if keys[k] == key:
			return k
	return None


def is_own_j1939(m):
	"""bucketd's address claim and diagnostics (from 0xB0, or Cannot
	Claim from the null address): neither an input nor a counted output."""
	return j1939.is_service(m.arbitration_id, m.is_extended_id) and \
		j1939.sa(m.arbitration_id) in (0xB0, j1939.ADDR_NULL)


_TRUTH = {}


def truth_geometry(config, pins_truth):
	"""(machine of the configuration, geometry of the truth machine: its
	pins pins_truth, or the configuration's own), made once per pair:
	a geometry caches its joint ranges, the costly part of a solve."""
	with open(config) as f:
		key = (f.read(), repr(pins_truth))  # by content: staged files are rewritten
	if key not in _TRUTH:
		m = load_machine(config)
		pins = pins_truth if pins_truth is not None else {p: list(v) for p, v in m.pins.items()}
		_TRUTH[key] = (m, geometry_of(Machine(m.name + "+truth", pins, m.retracted, m.stroke, m.rate_hz,
						     m.boom_foot_height, m.boom_foot_ahead_of_swing, front=m.front)))
	return _TRUTH[key]


def at_median_stamp(when, stamp, period, cyl):
	"""Each cylinder's trace time moved as bucketd moves its stroke under
	sample_instant = median: by the median of the receive stamps less its
	own, at most one sensor period either way."""
	tm = np.median(np.stack([stamp[c] for c in cyl]), axis=0)
	return {c: when[c] + np.clip(tm - stamp[c], -period[c], period[c]) for c in cyl}


class LiveRun:
	"""One bucketd process and one played trace."""

	def __init__(self, trace_path, args=()):
		self.trace_path = trace_path
		self.args = list(args)
		self.proc = None
		self.rec = None
		self.stderr_path = trace.sidecar(trace_path, ".bucketd.err")
		self.sent = []        # (index into trace, wall time) of frames sent
		self.send_errors = 0
		self.lateness = []
		self.behind_s = 0.0
		self.err = None
		self.exit_code = None
		self.stop_seconds = None

	def start(self):
		up, state = iface_up()
		if not up:
			raise RuntimeError(f"{IFACE} is not up ({state}): run the live suite with tests/live/run.sh")
		if not os.access(BUCKETD, os.X_OK):
			raise RuntimeError(f"{BUCKETD} missing: make cmds")
		self.rec = Recorder(trace.sidecar(self.trace_path, ".live.log"))
		self.rec.start()
		self.rec.ready.wait(10)
		self.err = open(self.stderr_path, "w")
		cmd = ["taskset", "-c", str(DAEMON_CPU)] + (UNPRIV if os.geteuid() == 0 else []) + \
			[BUCKETD, "-i", IFACE, "-c", CONFIG, *self.args]
		self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self.err)
		# Ready when it speaks: before it has seen the sensors it sends a
		# TrackerStatus every tick. Waiting is a hang guard, not a timing
		# requirement.
		outs = compare.Outputs(dbc())
		deadline = time.monotonic() + 30
		while time.monotonic() < deadline:
			if self.proc.poll() is not None:
				raise RuntimeError(f"bucketd exited with {self.proc.returncode} at start: {self.stderr()}")
			if any(is_output(outs, m) for m in list(self.rec.msgs)):
				return self
			time.sleep(0.05)
		raise RuntimeError("bucketd sent nothing within 30 s of starting: " + self.stderr())

	def stderr(self):
		self.err.flush()
		try:
			return open(self.stderr_path).read()[-2000:]
		except OSError:
			return ""

	def play(self, actions=(), tail=0.5):
		"""Send the trace with tools/canpace.c, paced by its timestamps
		(C, absolute-time sleeps: in the emulated guest a python-can
		sender stalled for up to 150 ms and then burst). Held up by more
		than KEEP_US, the player shifts the rest of the trace rather than
		bursting (canpace -k), so the bus sees a late sensor, not seconds
		of samples bunched together. actions: (seconds
		of trace time, callable), run when the player reaches that point
		of the trace (canpace -a cues). Frames refused by the socket (link
		down) are counted and dropped by the player, as a real bus would
		lose them."""
		msgs = list(compare.read_log(self.trace_path))
		self.trace_msgs = msgs
		acts = sorted(actions, key=lambda a: a[0])
		late_path = trace.sidecar(self.trace_path, ".pace.txt")
		if os.path.exists(late_path):
			os.unlink(late_path)
		# Half a second to start the player and let it read the log.
		# One CPU (BUS_CPU): frames delivered in the order they were
		# stamped, as from one real interface (canpace.c, -c).
		cmd = [CANPACE, "-s", str(int((time.monotonic() + 0.5) * 1e6)), "-l", late_path, "-k", str(KEEP_US),
		       "-c", str(BUS_CPU)]
		if os.geteuid() == 0:
			cmd += ["-p", "10"]
		for at, _ in acts:
			cmd += ["-a", f"{at:.6f}"]
		self.player = subprocess.Popen(cmd + [IFACE, self.trace_path], stdout=subprocess.PIPE,
					       stderr=subprocess.PIPE, text=True)
		for at, fn in acts:
			line = self.player.stdout.readline()
			if not line.startswith("at "):
				break  # the player ended early; its status says why
			fn()
			if self.exit_code is not None:
				break  # an action stopped bucketd: nothing more to play to
		if self.exit_code is not None and self.player.poll() is None:
			self.player.terminate()
		_, err = self.player.communicate(timeout=(msgs[-1].timestamp - msgs[0].timestamp) + 300)
		self.player_log = err.strip()
		if self.player.returncode not in (0, -signal.SIGTERM):
			raise RuntimeError(f"canpace exited with {self.player.returncode}: {self.player_log}")
		if os.path.exists(late_path):
			pace = np.loadtxt(late_path, dtype=np.int64, ndmin=2)
			self.lateness = list(pace[:, 0] * 1e-6)
			self.sent = list(np.nonzero(pace[:, 1] == 0)[0])
			self.send_errors = int(np.sum(pace[:, 1] != 0))
			self.behind_s = float(pace[-1, 2] * 1e-6) if len(pace) else 0.0
		time.sleep(tail)
		return self

	def stop(self, sig=signal.SIGTERM, timeout=10.0):
		t0 = time.monotonic()
		if self.proc.poll() is None:
			self.proc.send_signal(sig)
		try:
			self.exit_code = self.proc.wait(timeout)
		except subprocess.TimeoutExpired:
			self.proc.kill()
			self.exit_code = self.proc.wait()
			self.exit_code = f"hung (killed after {timeout} s)"
		self.stop_seconds = time.monotonic() - t0
		# Stopped mid-trace (the SIGTERM test): the player goes too, so
		# that the recorder's drain below sees the bus fall quiet.
		player = getattr(self, "player", None)
		if player is not None and player.poll() is None:
			player.terminate()
		time.sleep(0.1)
		self.rec.stop()
		self.err.close()
		if self.rec.incomplete:
			raise RuntimeError(f"the recording is incomplete: {self.rec.incomplete}")
		return self

	# ----------------------------------------------------------- results
	def _classes(self):
		"""(inputs, outputs, own J1939 service frames) as recorded, each a
		list of can.Message, in one pass over the recording; the class of
		a frame depends on its identifier only, so it is worked out once
		per identifier. Kept until the recording grows."""
		msgs = self.rec.msgs
		cached = getattr(self, "_classes_of", None)
		if cached is not None and cached[0] == len(msgs):
			return cached[1]
		outs = compare.Outputs(dbc())
		kind = {}
		sets = ([], [], [])
		for m in msgs:
			key = (m.arbitration_id, m.is_extended_id)
			c = kind.get(key)
			if c is None:
				c = kind[key] = 2 if is_own_j1939(m) else 1 if is_output(outs, m) else 0
			sets[c].append(m)
		self._classes_of = (len(msgs), sets)
		return sets

	def split(self):
		"""(inputs, outputs) as recorded, each a list of can.Message (a
		copy: callers may extend it)."""
		ins, out, _ = self._classes()
		return list(ins), list(out)

	def own_j1939(self):
		"""bucketd's J1939 service frames as recorded (can.Message)."""
		return list(self._classes()[2])

	def write_inputs(self, path):
		"""The recorded inputs as a candump -l log (kernel timestamps), for
		bucketd --replay."""
		ins, _ = self.split()
		candump.write(path, ((m.timestamp, m.arbitration_id, bytes(m.data), m.is_extended_id) for m in ins), IFACE)
		return path

	def config_args(self):
		"""The -c argument this run's bucketd was started with."""
		return self.args if "-c" in self.args else ["-c", CONFIG]

	def config_path(self):
		"""The configuration file this run's bucketd read."""
		args = self.config_args()
		return args[args.index("-c") + 1]

	def replay_outputs(self, rate_hz=200.0):
		"""bucketd --replay of the recorded inputs, with this run's
		configuration: tick index -> [(identifier, data)] of the frames
		the replay sent at that tick, in order, the J1939 service frames left
		out (they carry no counter). Computed once per run; {} when the
		replay fails (the counters alone then place the outputs)."""
		if getattr(self, "_replay", None) is not None:
			return self._replay
		self._replay = {}
		inputs = self.write_inputs(trace.sidecar(self.trace_path, ".live-input.log"))
		r = subprocess.run([BUCKETD, "--replay", inputs, *self.config_args()], capture_output=True, text=True)
		self.replay_status = (r.returncode, r.stderr[-2000:])
		if r.returncode != 0:
			return self._replay
		per_tick = round(1e6 / rate_hz)
		for line in r.stdout.splitlines():
			fr = candump.parse_line(line)
			if fr is None or fr.error or j1939.is_service(fr.ident & 0x1FFFFFFF):
				continue
			self._replay.setdefault(fr.t_us // per_tick, []).append((fr.ident & 0x1FFFFFFF, bytes(fr.data)))
		return self._replay

	def matched_inputs(self):
		"""(recorded message, trace message) for each delivered input: the
		recorded inputs are the trace's frames in order (some lost while
		the link was down), matched by identifier and data."""
		return [(m, t) for m, t, _ in self.matched_inputs_at()]

	def matched_inputs_at(self):
		"""matched_inputs() with each input's position in the recording."""
		tm = self.trace_msgs
		keys = content_keys(tm)
		outs = compare.Outputs(dbc())
		triples = []
		j = 0
		for pos, m in enumerate(self.rec.msgs):
			if is_output(outs, m):
				continue
			k = next_match(keys, j, (m.arbitration_id, bytes(m.data)))
			if k is not None:
				triples.append((m, tm[k], pos))
				j = k + 1
		return triples

	def time_map(self):
		"""Kernel time -> trace time, from the delivered inputs."""
		pairs = self.matched_inputs()
		return (np.array([m.timestamp for m, _ in pairs]), np.array([t.timestamp for _, t in pairs]))

	def outputs_at_sample_time(self, rate_hz=200.0):
		"""bucketd's outputs as compare.Outputs, each frame re-stamped
		with the trace time of its tick, and each BucketTip and
		BucketAngles row given the truth at the samples its tick used
		(ref_x, ref_y, ref_boom_angle, ...; see reference_at())."""
		_, out = self.split()
		triples = self.matched_inputs_at()
		pairs = [(m, t) for m, t, _ in triples]
		kt = np.array([m.timestamp for m, _ in pairs])
		tt = np.array([t.timestamp for _, t in pairs])
		ipos = np.array([p for _, _, p in triples], np.int64)
		off = kt - tt
		outs_db = compare.Outputs(dbc())
		opos = np.array([p for p, m in enumerate(self.rec.msgs) if is_output(outs_db, m)], np.int64)
		o = compare.Outputs(dbc())
		# Decode each output once, a message's frames at a time (cantools
		# frame by frame is slow in the emulated guest); the rows go into o
		# as Outputs.add() would put them.
		rows = decode_rows(o, out)
		ctr = np.array([int(r["Counter"]) if r is not None else -1 for _, _, r in rows], np.int64)
		arr = np.array([m.timestamp for m in out])
		k, placed = place_outputs(arr, ctr, rate_hz, frames=[(m.arbitration_id, bytes(m.data)) for m in out],
					  replay=self.replay_outputs(rate_hz))
		self.out_placed = placed
		ticks = np.floor(k * 1e6 / rate_hz) / 1e6
		self.latency_ticks = np.floor(arr * rate_hz + 1e-6).astype(np.int64) - k
		self.out_ticks = ticks
		self.out_ids = np.array([m.arbitration_id for m in out], np.int64)
		# Per cylinder, the newest sample each tick had: stamped at or
		# before the tick and recorded before the tick's first output. A
		# frame the kernel handed over only after bucketd had sent that
		# tick's outputs (a late frame: its sender's vCPU was not run
		# between stamping and delivering it) was not in that tick, and
		# the recording shows it. Its age (above stale_after_s bucketd
		# must flag the output, and the tests judge such ticks by that,
		# not by accuracy) and its trace time (the truth the tick can
		# know of: a tick holds samples taken up to a period earlier,
		# more when delivery is late).
		first = np.concatenate([[True], np.diff(k) != 0]) if len(k) else np.zeros(0, bool)
		tick_pos = opos[np.flatnonzero(first)][np.cumsum(first) - 1] if len(k) else opos
		db = dbc()
		age = np.zeros(len(ticks))
		when, stamp, period = {}, {}, {}
		self.held_back = 0
		ids = np.array([m.arbitration_id if m.is_extended_id else -1 for m, _ in pairs], np.int64)
		# A trace in a foreign sensor format (tracegen --inputs): each
		# cylinder's frames are its mapped message's.
		inputs = getattr(self, "meta", {}).get("inputs")
		fmap = InputMap(inputs).inputs if inputs else None
		for c, name in trace.MESSAGES.items():
			fid = fmap[c].msg.frame_id if fmap else db.get_message_by_name(name).frame_id
			sel = np.flatnonzero(ids == fid)
			sel = sel[np.argsort(kt[sel], kind="stable")]
			skt, stt, spos = kt[sel], tt[sel], ipos[sel]
			if len(skt) == 0:
				age[:] = np.inf
				when[c] = stamp[c] = np.full(len(ticks), np.nan)
				continue
			j = np.searchsorted(skt, ticks + 1e-7, side="right") - 1
			bad = (j >= 0) & (spos[np.maximum(j, 0)] > tick_pos)
			self.held_back += int(bad.sum())
			while bad.any():
				j[bad] -= 1
				bad = (j >= 0) & (spos[np.maximum(j, 0)] > tick_pos)
			ok = j >= 0
			age = np.maximum(age, np.where(ok, ticks - skt[np.maximum(j, 0)], np.inf))
			when[c] = np.where(ok, stt[np.maximum(j, 0)], np.nan)
			stamp[c] = np.where(ok, skt[np.maximum(j, 0)], np.nan)
			period[c] = float(np.median(np.diff(stt))) if len(stt) > 1 else 0.0
		# The truth at the samples, once per tick that sent a BucketTip or
		# BucketAngles frame (the assembly solve is the slow part).
		need = np.array([r is not None and msg.name in ("BucketTip", "BucketAngles") for msg, _, r in rows], bool)
		uk, inv = np.unique(k[need], return_inverse=True)
		first = np.flatnonzero(need)[np.unique(inv, return_index=True)[1]]
		ref_u = self.reference_at({c: w[first] for c, w in when.items()},
					  {c: w[first] for c, w in stamp.items()}, period)
		ref = {f: np.full(len(k), np.nan) for f in ref_u}
		for f, v in ref_u.items():
			ref[f][need] = v[inv]
		# Trace time of each tick: kernel time less the offset of the
		# newest input delivered by then.
		order = np.argsort(kt, kind="stable")
		i_in = np.searchsorted(kt[order], ticks, side="right") - 1
		off = off[order]
		replay = self.replay_outputs(rate_hz)
		for n, (m, (msg, data, row)) in enumerate(zip(out, rows)):
			if i_in[n] < 0:
				continue  # before the first input: nothing to compare
			t = ticks[n] - off[i_in[n]]
			o.raw.append((t, m.arbitration_id, data))
			if row is None:
				continue
			row["age"] = float(age[n])
			# 1 where the replay of the recorded inputs sent this frame at
			# this tick, 0 where it sent another: then a frame reached
			# bucketd only after its tick had run (a late frame), and
			# which samples the tick had is not in the recording.
			rk = replay.get(int(k[n]))
			row["replayed"] = np.nan if rk is None else float((m.arbitration_id, data) in rk)
			# 0 where the replay bore out no placement of the frame's
			# segment (place_outputs()): its tick is not known.
			row["placed"] = float(placed[n])
			if msg.name in ("BucketTip", "BucketAngles"):
				row.update({f: float(v[n]) for f, v in ref.items()})
			o.rows[msg.name].append(row)
			o.times[msg.name].append(t)
		return o

	def reference_at(self, when, stamp=None, period=None):
		"""The truth at the samples a tick used: each cylinder's true
		(noise-free) length at the trace time of its newest delivered
		sample, assembled exactly on the truth machine (the trace's
		pins_truth; the generator's own geometry, not bucketd's). The
		three samples are up to a period apart (the sensors' phases), so
		this is what an exact tracker would report at that tick; comparing
		with the truth at the tick time instead would charge bucketd for
		the age of its inputs. Returns arrays ref_x, ref_y and
		ref_{boom,stick,bucket}_angle (NaN before a cylinder's first
		sample). The machine is this run's configuration (its front).
		Where the configuration says [tracker] sample_instant = median,
		bucketd brings each stroke to the median of the samples' receive
		stamps (stamp, as `when`), by at most its sensor's period (period:
		{cylinder: s}); so does
		this, each length the truth's that much after its sample's trace
		time: an exact tracker given those samples and stamps. Replay
		judges that mode against the machine's pose at the median sample
		time (tools/figures), where stamps are the sample times."""
		m, g = truth_geometry(self.config_path(), self.meta.get("pins_truth"))
		tr = self.truth
		cyl = ("boom", "stick", "bucket")
		if m.tracker.get("sample_instant", "newest") == "median":
			when = at_median_stamp(when, stamp, period, cyl)
		L = np.stack([np.interp(np.nan_to_num(when[c], nan=tr["time"][0]), tr["time"], tr[f"{c}_stroke"])
			      for c in cyl], -1) + m.retracted
		boom, stick, bucket = g.solve(L)
		p, _ = g.pose(boom, stick, bucket)
		known = np.all([np.isfinite(when[c]) for c in cyl], axis=0)
		nan = np.where(known, 0.0, np.nan)
		return {"ref_x": p["t"][:, 0] + nan, "ref_y": p["t"][:, 1] + nan,
			"ref_boom_angle": boom + nan, "ref_stick_angle": stick + nan, "ref_bucket_angle": bucket + nan}

	def daemon_stats(self):
		"""bucketd's own counts from its stop log: frames in and out (sent),
		late frames (stamped before a tick that had already run), input
		frames lost in the kernel, late wake-ups, ticks run, grid restarts,
		clock steps, output frames the kernel refused (tx dropped)."""
		import re
		if getattr(self, "stats", None) is not None:
			return self.stats  # what an emulated run says its daemon counted
		if self.err is None:
			return {}  # no daemon of ours ran (an emulated run)
		try:
			text = open(self.stderr_path).read()
		except OSError:
			return {}
		out = {}
		for key, pat in (("frames_in", r"; in (\d+), out"), ("late_frames", r"(\d+) late frames"),
				 ("kernel_drops", r"(\d+) input frames lost in the kernel"),
				 ("late_wakeups", r"(\d+) late wake-ups \(at most"),
				 ("most_ticks_at_once", r"at most (\d+) ticks at once"),
				 ("frames_out", r"; in \d+, out (\d+)"), ("ticks", r"ticks: (\d+) run"),
				 ("grid_restarts", r"(\d+) grid restarts"), ("clock_steps", r"(\d+) clock steps,"),
				 ("tx_dropped", r"tx dropped (\d+)")):
			m = re.findall(pat, text)
			if m:
				out[key] = int(m[-1])
		return out

	def report(self, name):
		"""A line on the terminal and a JSON file on how the run went."""
		import json
		lat = np.array(self.lateness) if len(self.lateness) else np.zeros(1)
		ins, outs = self.split()
		olat = getattr(self, "latency_ticks", np.zeros(1))
		olat = olat if len(olat) else np.zeros(1)
		info = {"name": name, "frames_sent": len(self.sent), "send_errors": self.send_errors,
			"player_late_ms": {"p50": float(np.percentile(lat, 50) * 1e3),
					   "p99": float(np.percentile(lat, 99) * 1e3), "max": float(lat.max() * 1e3)},
			"player_behind_s": self.behind_s,
			"recorded": len(self.rec.msgs), "recorded_inputs": len(ins), "recorded_outputs": len(outs),
			"output_latency_ticks": {"p50": float(np.percentile(olat, 50)),
						 "p99": float(np.percentile(olat, 99)), "max": int(np.max(olat))},
			"bucketd": self.daemon_stats(), "player": getattr(self, "player_log", ""),
			"samples_held_back": getattr(self, "held_back", 0),
			"outputs_unplaced": int(np.sum(~getattr(self, "out_placed", np.ones(0, bool)))),
			"exit_code": self.exit_code,
			"stop_seconds": self.stop_seconds, "timings_s": getattr(self, "timings", {})}
		if getattr(self, "o", None) is not None and getattr(self, "truth", None) is not None:
			info["honesty"] = honesty(self.o.table("BucketTip"), sample_tip_errors(self))
		with open(trace.sidecar(self.trace_path, ".live.json"), "w") as f:
			json.dump(info, f, indent=1)
		print(f"\nlive {name}: sent {info['frames_sent']} (refused {self.send_errors}), player late "
		      f"p50 {info['player_late_ms']['p50']:.2f} ms p99 {info['player_late_ms']['p99']:.2f} ms "
		      f"max {info['player_late_ms']['max']:.1f} ms, behind by {self.behind_s:.2f} s at the end; recorded {len(ins)} inputs, {len(outs)} outputs "
		      f"(latency p50 {info['output_latency_ticks']['p50']:.0f} p99 {info['output_latency_ticks']['p99']:.0f} "
		      f"max {info['output_latency_ticks']['max']} ticks); {info['samples_held_back']} samples delivered after their tick's outputs; "
		      f"{info['outputs_unplaced']} outputs in segments the replay could not place; bucketd {info['bucketd']}; exit {self.exit_code}, "
		      f"timings {info['timings_s']}", file=sys.__stderr__, flush=True)
		if "honesty" in info:
			h = info["honesty"]
			print(f"live {name}: Distorted {h['time_distorted_s']:.2f} s; valid tips more than 3 x TipSigma "
			      f"off: {h['over_3_tip_sigma']} of {h['tips']} ({h['over_share'] * 100:.2f} %)",
			      file=sys.__stderr__, flush=True)


# s after the first frame, after a fault ends, or after a stall, before
# an output is judged by its accuracy
SETTLE = 0.1


def fresh(age, stale_s):
	"""Ticks at which every cylinder's newest delivered sample was fresh
	(younger than stale_after, less a margin of about one sensor period):
	where bucketd owes a valid, accurate output. A loaded machine can
	starve the player; such ticks are judged by their flags instead."""
	return np.asarray(age) < stale_s - 0.006


def after_stall(r, age, stale_s, settle=SETTLE):
	"""Frames within `settle` after a tick whose inputs were not fresh:
	the player stalled (the emulated guest) and the tracker is catching
	up on the burst that followed. Judged like the end of a fault."""
	r = np.asarray(r)
	stalls = np.sort(r[~fresh(age, stale_s)])
	if len(stalls) == 0:
		return np.zeros(len(r), bool)
	i = np.searchsorted(stalls, r, side="right") - 1
	last = np.where(i >= 0, stalls[np.maximum(i, 0)], -np.inf)
	return (r - last) < settle


def judged(r, age, stale_s, replayed=None):
	"""The frames the live suite judges by accuracy: after SETTLE from
	the start (r: seconds from the trace start), on fresh ticks, not
	within SETTLE after a stall, and (given their replayed column) not
	where the tick lacked a late frame (the replay sent another frame)."""
	r = np.asarray(r)
	ok = (r >= SETTLE) & fresh(age, stale_s) & ~after_stall(r, age, stale_s)
	if replayed is not None:
		ok &= np.asarray(replayed) != 0
	return ok


def sample_tip_errors(run):
	"""Tip error (m) of each valid BucketTip frame of a finished run
	(run.o from outputs_at_sample_time(), run.truth) against the truth at
	the samples its tick used (LiveRun.reference_at), with the frame's
	position, flags, age and the true sigma at its tick: the error the
	live suite judges, and the demo shows."""
	tip = run.o.table("BucketTip")
	t = tip["t"]
	if len(t) == 0:
		return {k: t for k in ("t", "err", "x", "y", "valid", "distorted", "age", "replayed", "placed",
				       "sigma_true", "tip_sigma")}
	tr = run.truth
	sel = (t >= tr["time"][0]) & (t <= tr["time"][-1]) & (tip["Valid"] == 1) & np.isfinite(tip["ref_x"])
	return {"t": t[sel], "err": np.hypot(tip["TipX"][sel] - tip["ref_x"][sel], tip["TipY"][sel] - tip["ref_y"][sel]),
		"x": tip["TipX"][sel], "y": tip["TipY"][sel],
		"valid": tip["Valid"][sel], "distorted": tip["Distorted"][sel], "age": tip["age"][sel],
		"replayed": tip["replayed"][sel], "placed": tip["placed"][sel],
		"sigma_true": np.interp(t[sel], tr["time"], tr["sigma"]),
		"tip_sigma": tip["TipSigma"][sel] if "TipSigma" in tip else np.full(int(sel.sum()), np.inf)}


def honesty(tip, e):
	"""How sure the run's tips said they were: the time BucketTip said
	Distorted (tip: its table, one frame per output tick), and of the
	valid frames e (sample_tip_errors(), or those judged) the share more
	than 3 x TipSigma off. Reporting only: no limit is checked here."""
	t = np.asarray(tip["t"])
	dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
	n = len(e["err"])
	over = int(np.sum(np.asarray(e["err"]) > 3.0 * np.asarray(e["tip_sigma"])))
	return {"time_distorted_s": float(np.sum(np.asarray(tip.get("Distorted", [])) == 1) * dt),
		"tips": n, "over_3_tip_sigma": over, "over_share": over / n if n else float("nan")}
