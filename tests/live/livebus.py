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
import subprocess
import sys
import threading
import time

import can
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))

from bucketsim import compare, trace  # noqa: E402

IFACE = os.environ.get("BUCKETD_LIVE_IFACE", "vcan0")
BUCKETD = os.path.join(REPO, os.environ.get("BUCKETD_BUILD", "build"), "bucketd")
CONFIG = os.path.join(REPO, "etc", "reference-machine.ini")
UNPRIV = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"]


def iface_up():
	try:
		with open(f"/sys/class/net/{IFACE}/operstate") as f:
			state = f.read().strip()
		with open(f"/sys/class/net/{IFACE}/flags") as f:
			flags = int(f.read(), 16)
		return bool(flags & 1), state
	except OSError:
		return False, "missing"


class Recorder(threading.Thread):
	"""Every frame on the bus with its kernel receive time, recorded by
	candump -L (C, its own process, so a busy Python player cannot make it
	drop frames). Should candump end anyway, the thread restarts it until
	stopped, appending to the same log."""

	LINE = None

	def __init__(self, path):
		super().__init__(daemon=True)
		self.path = path
		open(path, "w").close()
		self.running = True
		self.proc = None
		self.restarts = 0
		self._msgs = []
		self._offset = 0
		self._lock = threading.Lock()
		self.ready = threading.Event()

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
		# On a starved guest candump lags behind the bus, holding seconds
		# of frames in its socket buffer; stopping it at once would cut
		# the recording short. Let it drain: wait until the log stops
		# growing (bounded, so a wedged recorder cannot hang the suite).
		last = -1
		deadline = time.monotonic() + 60
		while time.monotonic() < deadline:
			size = os.path.getsize(self.path)
			if size == last:
				break
			last = size
			time.sleep(1.0)
		self.running = False
		if self.proc and self.proc.poll() is None:
			self.proc.send_signal(signal.SIGTERM)
		self.join(10)

	@property
	def msgs(self):
		"""The frames recorded so far (parsed incrementally)."""
		import re
		if Recorder.LINE is None:
			Recorder.LINE = re.compile(r"^\((\d+\.\d+)\) \S+ ([0-9A-Fa-f]+)#([0-9A-Fa-f]*)")
		with self._lock:
			with open(self.path, "rb") as f:
				f.seek(self._offset)
				chunk = f.read()
			end = chunk.rfind(b"\n") + 1
			self._offset += end
			for line in chunk[:end].decode("ascii", "replace").splitlines():
				m = Recorder.LINE.match(line)
				if not m:
					continue
				ident = m.group(2)
				data = bytes.fromhex(m.group(3)) if m.group(3) and m.group(3) != "R" else b""
				i = int(ident, 16)
				if len(ident) == 8 and i & 0x20000000:
					continue  # error frame
				self._msgs.append(can.Message(timestamp=float(m.group(1)), arbitration_id=i & 0x1FFFFFFF,
							      is_extended_id=len(ident) == 8, dlc=len(data), data=data))
			return self._msgs


def is_output(db_outputs, m):
	return m.is_extended_id and ((m.arbitration_id >> 8) & 0x1FFFF) in db_outputs.by_pgn \
		and (m.arbitration_id & 0xFF) == 0xB0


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
		self.exit_code = None
		self.stop_seconds = None

	def start(self):
		up, state = iface_up()
		if not up:
			raise RuntimeError(f"{IFACE} is not up ({state}): run the live suite with tools/run-live.sh")
		if not os.access(BUCKETD, os.X_OK):
			raise RuntimeError(f"{BUCKETD} missing: make cmds")
		self.rec = Recorder(trace.sidecar(self.trace_path, ".live.log"))
		self.rec.start()
		self.rec.ready.wait(10)
		self.err = open(self.stderr_path, "w")
		cmd = (UNPRIV if os.geteuid() == 0 else []) + [BUCKETD, "-i", IFACE, "-c", CONFIG, *self.args]
		self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self.err)
		# Ready when it speaks: before it has seen the sensors it sends a
		# TrackerStatus every tick. Waiting is a hang guard, not a timing
		# requirement.
		outs = compare.Outputs()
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
		"""Send the trace in real time, paced by its timestamps. actions:
		(seconds from the trace's start, callable) run when the player
		reaches that time. Frames refused by the socket (link down) are
		counted and dropped, as a real bus would lose them."""
		msgs = list(compare.read_log(self.trace_path))
		self.trace_msgs = msgs
		bus = can.Bus(interface="socketcan", channel=IFACE)
		acts = sorted(actions, key=lambda a: a[0])
		t_first = msgs[0].timestamp
		wall0 = time.perf_counter() + 0.1
		ai = 0
		try:
			for i, m in enumerate(msgs):
				rel = m.timestamp - t_first
				while ai < len(acts) and acts[ai][0] <= rel:
					acts[ai][1]()
					ai += 1
				if self.exit_code is not None:
					break  # an action stopped bucketd: nothing more to play to
				target = wall0 + rel
				now = time.perf_counter()
				if target - now > 0.0005:
					time.sleep(target - now)
					now = time.perf_counter()
				self.lateness.append(now - target)
				try:
					bus.send(m, timeout=0.01)
					self.sent.append(i)
				except can.CanError:
					self.send_errors += 1
			for _, fn in acts[ai:]:
				fn()
		finally:
			bus.shutdown()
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
		time.sleep(0.1)
		self.rec.stop()
		self.err.close()
		return self

	# ----------------------------------------------------------- results
	def split(self):
		"""(inputs, outputs) as recorded, each a list of can.Message."""
		outs = compare.Outputs()
		ins, out = [], []
		for m in self.rec.msgs:
			(out if is_output(outs, m) else ins).append(m)
		return ins, out

	def write_inputs(self, path):
		"""The recorded inputs as a candump -l log (kernel timestamps), for
		bucketd --replay."""
		ins, _ = self.split()
		t = np.array([m.timestamp for m in ins])
		ids = np.array([m.arbitration_id for m in ins], np.int64)
		ext = np.array([m.is_extended_id for m in ins], bool)
		dlc = np.array([m.dlc for m in ins], np.int64)
		data = np.zeros((len(ins), 8), np.uint8)
		for i, m in enumerate(ins):
			data[i, :m.dlc] = np.frombuffer(bytes(m.data), np.uint8)
		trace.write_frames(path, (t, ids, ext, dlc, data), "log", IFACE)
		return path

	def time_map(self):
		"""Kernel time -> trace time, from the delivered inputs: the
		recorded inputs are the trace's frames in order (some lost while
		the link was down), matched by identifier and data."""
		ins, _ = self.split()
		tm = self.trace_msgs
		kt, tt = [], []
		j = 0
		for m in ins:
			key = (m.arbitration_id, bytes(m.data))
			# Advance through the trace to the next frame with this content
			# (a bounded look-ahead: frames lost while the link was down).
			k = j
			while k < len(tm) and k < j + 5000 and (tm[k].arbitration_id, bytes(tm[k].data)) != key:
				k += 1
			if k < len(tm) and k < j + 5000:
				kt.append(m.timestamp)
				tt.append(tm[k].timestamp)
				j = k + 1
		return np.array(kt), np.array(tt)

	def outputs_at_sample_time(self, rate_hz=200.0):
		"""bucketd's outputs as compare.Outputs, each frame re-stamped
		with the trace time of its tick."""
		_, out = self.split()
		kt, tt = self.time_map()
		off = kt - tt
		o = compare.Outputs()
		ctr = []
		for m in out:
			sig = o.by_pgn[(m.arbitration_id >> 8) & 0x1FFFF].decode(bytes(m.data), decode_choices=False)
			ctr.append(int(sig["Counter"]))
		arr = np.array([m.timestamp for m in out])
		ctr = np.array(ctr)
		# Latency modulo the counter's 16 ticks, then its median: each
		# frame's tick is the one with its counter nearest arrival minus
		# that median, so a late frame is still put on its own tick as
		# long as it is within +-8 ticks of the usual latency.
		k_arr = np.floor(arr * rate_hz + 1e-6).astype(np.int64)
		lat = (k_arr - ctr) % 16
		med = int(np.median(lat)) if len(lat) else 0
		k_est = k_arr - med
		k = k_est + ((ctr - k_est + 8) % 16) - 8
		ticks = np.floor(k * 1e6 / rate_hz) / 1e6
		self.latency_ticks = (k_arr - k)
		self.out_ticks = ticks
		self.out_ids = np.array([m.arbitration_id for m in out], np.int64)
		# Age at each tick of the oldest of the three cylinders' newest
		# delivered samples: above stale_after_s bucketd must flag the
		# output, and the tests judge such ticks by that, not by accuracy.
		ins, _ = self.split()
		sensor_ids = {compare.load_dbc().get_message_by_name(n).frame_id for n in trace.MESSAGES.values()}
		st = [np.array([m.timestamp for m in ins if m.arbitration_id == sid and m.is_extended_id])
		      for sid in sorted(sensor_ids)]
		age = np.zeros(len(ticks))
		for s in st:
			j = np.searchsorted(s, ticks + 1e-7, side="right") - 1
			a = np.where(j >= 0, ticks - s[np.maximum(j, 0)], np.inf)
			age = np.maximum(age, a)
		for m, tick, ag in zip(out, ticks, age):
			i = np.searchsorted(kt, tick, side="right") - 1
			if i < 0:
				continue  # before the first input: nothing to compare
			o.add(tick - off[i], m.arbitration_id, m.data, True, float(ag))
		return o

	def report(self, name):
		"""A line on the terminal and a JSON file on how the run went."""
		import json
		lat = np.array(self.lateness) if self.lateness else np.zeros(1)
		info = {"name": name, "frames_sent": len(self.sent), "send_errors": self.send_errors,
			"player_late_ms": {"p50": float(np.percentile(lat, 50) * 1e3),
					   "p99": float(np.percentile(lat, 99) * 1e3), "max": float(lat.max() * 1e3)},
			"recorded": len(self.rec.msgs), "exit_code": self.exit_code,
			"stop_seconds": self.stop_seconds, "timings_s": getattr(self, "timings", {})}
		with open(trace.sidecar(self.trace_path, ".live.json"), "w") as f:
			json.dump(info, f, indent=1)
		print(f"\nlive {name}: sent {info['frames_sent']} (refused {self.send_errors}), player late "
		      f"p50 {info['player_late_ms']['p50']:.1f} ms p99 {info['player_late_ms']['p99']:.1f} ms "
		      f"max {info['player_late_ms']['max']:.0f} ms, exit {self.exit_code}, "
		      f"timings {info['timings_s']}", file=sys.__stderr__, flush=True)
