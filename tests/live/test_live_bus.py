"""Bus-level cases of docs/reliability.md that need a real SocketCAN
interface: a sensor that switched to CAN FD is counted, not lost; the
guest's CLOCK_REALTIME stepped back and forward under a running bucketd;
a transmit queue that fills, so that the kernel refuses bucketd's
outputs (ENOBUFS)."""

import os
import re
import signal
import subprocess
import time

import can
import numpy as np
import pytest

import livebus
import traces
from livebus import LiveRun

from bucketsim import compare
from bucketsim.geometry import load_machine

BOOM_ID = 0x18FF1081  # BoomCylinder from source address 0x81 (the DBC)


def _ip(*args):
	subprocess.run(["ip", "link", "set", livebus.IFACE, *args], check=True)


@pytest.fixture
def fd_bus():
	"""The interface with an FD MTU (72) for the test, classic (16) after:
	vcan takes the MTU only while it is down."""
	_ip("down")
	_ip("mtu", "72")
	_ip("up")
	try:
		yield livebus.IFACE
	finally:
		_ip("down")
		_ip("mtu", "16")
		_ip("up")


def test_fd_frames_counted(fd_bus):
	db = livebus.dbc()
	counters = db.get_message_by_name("TrackerCounters")
	p = subprocess.Popen([livebus.BUCKETD, "-i", fd_bus, "-c", livebus.CONFIG],
			     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
	seen = 0
	try:
		with can.Bus(interface="socketcan", channel=fd_bus, fd=True) as bus:
			time.sleep(1.0)  # bucketd has opened its socket
			for _ in range(5):
				bus.send(can.Message(arbitration_id=BOOM_ID, is_extended_id=True,
						     is_fd=True, data=bytes(12)))
			deadline = time.monotonic() + 5.0
			while time.monotonic() < deadline and seen != 5:
				m = bus.recv(timeout=0.5)
				if m is not None and (m.arbitration_id & ~0xFF) == (counters.frame_id & ~0xFF):
					seen = counters.decode(m.data)["CanFd"]
	finally:
		p.send_signal(signal.SIGTERM)
		_out, err = p.communicate(timeout=30)
	assert p.returncode == 0, err.decode()
	assert seen == 5, f"TrackerCounters.CanFd {seen}: {err.decode()}"


# ------------------------------------------------- faults during a played trace
# A mark in the recording (livebus.send_mark) where a test changed the
# guest: a standard identifier that no trace sends, nor the recorder's end
# mark, and a payload naming the change.
MARK_ID = 0x7FE
# The longest stretch of trace time a run may go without an output, and
# without a valid position: a tick or two after a clock step, a sensor
# period until every sensor has spoken again, and stalls of the emulated
# guest (bucketd not run for up to a few hundred ms). A backward step used
# to stop the outputs for as long as the step (30 times this).
QUIET_MAX_S = 1.0
# Fewest outputs of a kind a stretch of trace must have, as a fraction of
# one a tick; and fewest valid ones among them. Trace time never runs
# ahead of the wall clock (the player only falls behind), so a daemon that
# ticks has at least one tick per period of trace time.
MIN_PER_TICK = 0.9
MIN_VALID = 0.9


def rate_hz():
	return load_machine(livebus.CONFIG).rate_hz


def mark(label):
	"""An action for LiveRun.play: a MARK_ID frame with payload `label`."""
	data = label.encode().ljust(8)[:8]
	return lambda: livebus.send_mark(MARK_ID, data)


def played(name, actions):
	"""Trace `name` played through a fresh bucketd with `actions` cued by
	trace time (LiveRun.play); the finished run, with its whole stop log
	(run.log), its lifetime in s (run.seconds: ticks it must have run) and
	the positions of the marks in the recording (run.marks, label ->
	index into run.rec.msgs)."""
	run = LiveRun(traces.ensure(name)).start()
	t0 = time.monotonic()
	try:
		run.play(actions)
	finally:
		run.seconds = time.monotonic() - t0
		run.stop()
	run.report(name)
	with open(run.stderr_path) as f:
		run.log = f.read()
	run.marks = {bytes(m.data).decode().strip(): i for i, m in enumerate(run.rec.msgs)
		     if not m.is_extended_id and m.arbitration_id == MARK_ID}
	return run


# The position outputs: one of each a tick (once every sensor has been
# seen), each with Valid and a rolling counter.
POSITIONS = ("BucketAngles", "BucketTip")


class Recording:
	"""A run's recording judged by order and trace time, never by wall
	time across a change of the clock: each frame's trace time is that of
	the newest played input recorded before it (the player keeps the
	trace's pace on CLOCK_MONOTONIC; the kernel's stamps follow
	CLOCK_REALTIME). out_pos, out_t: every output frame's position in the
	recording and trace time; pos[name]: the position outputs' "pos",
	"t", "valid" and "counter" arrays."""

	def __init__(self, run):
		triples = run.matched_inputs_at()
		assert triples, "no played input was recorded"
		self.ipos = np.array([p for _, _, p in triples], np.int64)
		self.itt = np.array([t.timestamp for _, t, _ in triples]) - run.trace_msgs[0].timestamp
		self.end = float(self.itt[-1])
		outs = compare.Outputs(livebus.dbc())
		named = {livebus.dbc().get_message_by_name(n).frame_id >> 8 & 0x1FFFF: n for n in POSITIONS}
		rows = {n: [] for n in POSITIONS}
		out_pos = []
		for p, m in enumerate(run.rec.msgs):
			if not livebus.is_output(outs, m):
				continue
			out_pos.append(p)
			pgn = (m.arbitration_id >> 8) & 0x1FFFF
			if pgn in named:
				r = outs.by_pgn[pgn].decode(bytes(m.data), decode_choices=False)
				rows[named[pgn]].append((p, int(r["Valid"]), int(r["Counter"])))
		self.out_pos = np.array(out_pos, np.int64)
		self.out_t = self.at(self.out_pos)
		self.pos = {}
		for n, v in rows.items():
			a = np.array(v, np.int64).reshape(-1, 3)
			self.pos[n] = {"pos": a[:, 0], "valid": a[:, 1] == 1, "counter": a[:, 2], "t": self.at(a[:, 0])}

	def at(self, p):
		"""Trace time (s from its first frame) at recording positions p: 0
		before the first input."""
		p = np.asarray(p, np.int64)
		i = np.searchsorted(self.ipos, p, "right") - 1
		return np.where(i >= 0, self.itt[np.maximum(i, 0)], 0.0)

	def longest_quiet(self, t):
		"""Longest stretch of trace time, from the start to the last input
		recorded, with none of the frames at trace times t."""
		edges = np.concatenate([[0.0], np.sort(t), [self.end]])
		return float(np.max(np.diff(edges)))

	def between(self, name, a, b, settle=0.0):
		"""Mask of `name`'s frames recorded between positions a and b, from
		`settle` s of trace after a, and before the last input (after it
		the sensors are silent)."""
		o = self.pos[name]
		return (o["pos"] > a) & (o["pos"] < min(b, self.ipos[-1])) & (o["t"] >= float(self.at(a)) + settle)

	def span(self, a, b, settle=0.0):
		"""Trace time between positions a and b (b: at most the last input),
		less `settle`."""
		return min(float(self.at(b)), self.end) - float(self.at(a)) - settle


def counter_gaps(ctr):
	"""Steps of a position output's rolling counter other than one tick."""
	return int(np.sum(np.diff(ctr) % 16 != 1))


# The clock steps: 300 times BKD_SCHED_STEP_US, so nothing else looks like
# one (a stall moves both clocks alike, a slewing NTP daemon 0.5 ms/s),
# and far longer than any stall of the guest. Cued by trace time.
STEP_S = 30.0
STEP_BACK_AT, STEP_FORWARD_AT = 6.0, 14.0


@pytest.fixture
def step_clock():
	"""step(seconds): set the guest's CLOCK_REALTIME that far from where it
	is (root: the guest runs the suite as root). Afterwards, pass or fail,
	the clock is where it would have been without the steps: its offset
	from CLOCK_MONOTONIC as before the test."""
	if os.geteuid() != 0:
		pytest.fail("stepping CLOCK_REALTIME needs root: run the live suite with tests/live/run.sh")
	offset = time.clock_gettime_ns(time.CLOCK_REALTIME) - time.clock_gettime_ns(time.CLOCK_MONOTONIC)

	def step(seconds):
		time.clock_settime_ns(time.CLOCK_REALTIME,
				      time.clock_gettime_ns(time.CLOCK_REALTIME) + int(seconds * 1e9))
	try:
		yield step
	finally:
		time.clock_settime_ns(time.CLOCK_REALTIME, time.clock_gettime_ns(time.CLOCK_MONOTONIC) + offset)


def test_clock_step_both_ways(step_clock):
	"""CLOCK_REALTIME stepped back by STEP_S and later forward by as much
	while bucketd runs: both steps counted, the grid restarted each time
	(never a gap of no ticks), outputs and valid positions never missing
	for more than QUIET_MAX_S of trace, and a full rate of positions,
	nearly all valid, between and after the steps (the engine forgot its
	samples at each step and took the sensors' new ones)."""
	def back():
		step_clock(-STEP_S)
		mark("clk-back")()

	def forward():
		step_clock(STEP_S)
		mark("clk-fwd")()

	run = played("clockstep", [(STEP_BACK_AT, back), (STEP_FORWARD_AT, forward)])
	assert run.exit_code == 0, f"bucketd exited {run.exit_code}: {run.log[-2000:]}"
	assert set(run.marks) == {"clk-back", "clk-fwd"}, f"marks recorded: {run.marks}"
	b, f, n = run.marks["clk-back"], run.marks["clk-fwd"], len(run.rec.msgs)
	# The steps reached the kernel's receive stamps: the frames recorded
	# after each mark are stamped on the stepped clock.
	stamps = np.array([m.timestamp for m in run.rec.msgs])
	assert np.median(stamps[b:f]) < np.median(stamps[:b]) - STEP_S / 2, "the recording's stamps did not step back"
	assert np.median(stamps[f:]) > np.median(stamps[b:f]) + STEP_S / 2, "the recording's stamps did not step forward"
	# bucketd's own account: two clock steps (the stop log's STATUS= line
	# and its tick summary), a warning each, and no grid restart for a
	# stretch without ticks.
	st = run.daemon_stats()
	assert re.search(r"stopped: .*; clock steps 2; ", run.log), run.log[-2000:]
	assert st.get("clock_steps") == 2 and st.get("grid_restarts") == 0, st
	assert len(re.findall(r"CLOCK_REALTIME stepped by more than", run.log)) == 2, run.log[-2000:]
	r = Recording(run)
	tip = r.pos["BucketTip"]
	quiet = r.longest_quiet(r.out_t)
	assert quiet <= QUIET_MAX_S, f"no output for {quiet:.2f} s of trace (steps at {r.at(b):.2f} and {r.at(f):.2f} s)"
	quiet = r.longest_quiet(tip["t"][tip["valid"]])
	assert quiet <= QUIET_MAX_S, f"no valid position for {quiet:.2f} s of trace"
	for what, a, z in (("before the steps", 0, b), ("after the step back", b, f), ("after the step forward", f, n)):
		sel = r.between("BucketTip", a, z, livebus.SETTLE)
		span = r.span(a, z, livebus.SETTLE)
		assert sel.sum() >= MIN_PER_TICK * rate_hz() * span, f"{what}: {sel.sum()} BucketTip frames in {span:.2f} s of trace"
		assert tip["valid"][sel].mean() >= MIN_VALID, f"{what}: only {tip['valid'][sel].mean():.0%} of the positions valid"


# The transmit queue that fills: bucketd's outputs (source address 0xB0,
# the low byte of their extended identifiers) classified into a band of a
# prio qdisc that holds a queue of txqueuelen (1) frames drained by a token
# bucket at SHAPE_RATE, a few of its 440 output frames a second; every
# other frame (the played sensors, the marks, the recorder's end mark) goes
# through an unshaped band. vcan itself never fills. The fault is the
# filter that sends bucketd's frames into the shaped band; removing the
# qdisc ends it. Cued by trace time.
SHAPE_RATE = "8kbit"
TXQ_ON_AT, TXQ_OFF_AT = 6.0, 14.0
SHAPED_QDISC = "21:"


def _tc(*args):
	r = subprocess.run(["tc", *args], capture_output=True, text=True)
	assert r.returncode == 0, f"tc {' '.join(args)}: {r.stderr.strip()}"
	return r.stdout


@pytest.fixture
def tx_queue():
	"""vcan0 with txqueuelen 1 and the qdiscs of the shaped band in place;
	yields (on, off, state): on() sends bucketd's frames into it, off()
	records the shaped queue's statistics (`tc -s`, in state["stats"])
	and puts the interface back as it was. Afterwards, pass or fail, the
	same: its own txqueuelen first, so that removing the qdisc leaves
	vcan's default (none: txqueuelen 0), not a default qdisc sized by
	txqueuelen 1."""
	dev = livebus.IFACE
	subprocess.run(["modprobe", "-a", "sch_prio", "sch_tbf", "cls_basic", "em_canid"], check=True)
	qlen_path = f"/sys/class/net/{dev}/tx_queue_len"
	with open(qlen_path) as fq:
		qlen = fq.read().strip()
	state = {}

	def on():
		_tc("filter", "add", "dev", dev, "parent", "1:", "protocol", "all", "prio", "1",
		    "basic", "match", "canid(eff 0xB0:0xFF)", "flowid", "1:2")

	def restore():
		subprocess.run(["ip", "link", "set", dev, "txqueuelen", qlen], check=True)
		return subprocess.run(["tc", "qdisc", "del", "dev", dev, "root"], capture_output=True, text=True)

	def off():
		state["stats"] = _tc("-s", "qdisc", "show", "dev", dev)
		r = restore()
		assert r.returncode == 0, f"tc qdisc del: {r.stderr.strip()}"

	try:
		subprocess.run(["ip", "link", "set", dev, "txqueuelen", "1"], check=True)
		with open(qlen_path) as fq:
			assert fq.read().strip() == "1", f"{dev} did not take txqueuelen 1"
		_tc("qdisc", "add", "dev", dev, "root", "handle", "1:", "prio", "bands", "2", "priomap", *["0"] * 16)
		_tc("qdisc", "add", "dev", dev, "parent", "1:1", "handle", "10:", "pfifo", "limit", "10000")
		_tc("qdisc", "add", "dev", dev, "parent", "1:2", "handle", "20:", "tbf", "rate", SHAPE_RATE,
		    "burst", "100", "latency", "10ms")
		# No limit: a pfifo takes the interface's txqueuelen.
		_tc("qdisc", "add", "dev", dev, "parent", "20:1", "handle", SHAPED_QDISC, "pfifo")
		yield on, off, state
	finally:
		restore()


def test_txqueue_full(tx_queue):
	"""bucketd's outputs into a one-frame queue drained at SHAPE_RATE for
	8 s of trace: the kernel refuses most with ENOBUFS; bucketd keeps
	ticking and tracking (the outputs that get through keep coming and are
	valid), counts every refused frame (tx dropped, at least the queue's
	own drop count; sent = recorded) and says so in BusHealth, warns once
	a minute at most, and once the qdisc is gone every tick's outputs go
	out again."""
	on, off, state = tx_queue

	# Marked outside the fault: what the recording holds before the first
	# mark was sent unshaped, and after the second once the qdisc was gone.
	def fault_on():
		mark("txq-on")()
		on()

	def fault_off():
		off()
		mark("txq-off")()

	run = played("txqueue", [(TXQ_ON_AT, fault_on), (TXQ_OFF_AT, fault_off)])
	assert run.exit_code == 0, f"bucketd exited {run.exit_code}: {run.log[-2000:]}"
	assert set(run.marks) == {"txq-on", "txq-off"}, f"marks recorded: {run.marks}"
	a, z, n = run.marks["txq-on"], run.marks["txq-off"], len(run.rec.msgs)
	# The kernel refused frames, and bucketd counted each (at least the
	# shaped queue's drops: ENOBUFS; a full send buffer adds EAGAIN), and
	# every frame it counted as sent is on the bus.
	st = run.daemon_stats()
	m = re.search(rf"qdisc pfifo {SHAPED_QDISC} .*\n\s*Sent \d+ bytes \d+ pkt \(dropped (\d+)", state["stats"])
	assert m, state["stats"]
	queue_drops = int(m.group(1))
	assert queue_drops > 0, f"the queue never filled: {state['stats']}"
	assert st.get("tx_dropped", 0) >= queue_drops, f"bucketd counted {st.get('tx_dropped')} refused, the queue {queue_drops}"
	_, outs = run.split()
	outs += run.own_j1939()  # the address claim and DM1 are sent frames too
	assert st.get("frames_out") == len(outs), f"bucketd counted {st.get('frames_out')} sent, {len(outs)} recorded"
	# It kept ticking, and said so without flooding the log.
	assert st.get("ticks", 0) >= MIN_PER_TICK * rate_hz() * run.seconds, f"{st.get('ticks')} ticks in {run.seconds:.1f} s"
	warned = len(re.findall(r"send queue full, output frames dropped", run.log))
	assert 1 <= warned <= 1 + int(run.seconds // 60), f"{warned} send-queue warnings in {run.seconds:.0f} s"
	r = Recording(run)
	gaps = {w: sum(counter_gaps(r.pos[p]["counter"][r.between(p, x, y, settle)]) for p in POSITIONS)
		for w, x, y, settle in (("before", 0, a, 0.0), ("during", a, z, 0.0), ("after", z, n, livebus.SETTLE))}
	assert gaps["before"] == 0 and gaps["after"] == 0, f"position frames lost outside the fault: {gaps}"
	assert gaps["during"] > 0, f"no position frame lost while the queue was full: {gaps}"
	# And said so on the bus: BusHealth frames that got through during the
	# fault carry BusTrouble, the last one, well after it, is clear and
	# counts every refused frame.
	bh = compare.Outputs.from_messages(outs, livebus.dbc()).table("BusHealth")
	assert len(bh["t"]) > 0, "no BusHealth recorded"
	assert bh["BusTrouble"].max() == 1, "no BusHealth said BusTrouble while the queue was full"
	assert bh["BusTrouble"][-1] == 0 and bh["TxDropped"][-1] == st.get("tx_dropped", 0) % 65536, \
		f"last BusHealth: BusTrouble {bh['BusTrouble'][-1]}, TxDropped {bh['TxDropped'][-1]}; bucketd {st}"
	# What the queue let through kept coming and kept tracking (the sensors'
	# frames were not shaped).
	quiet = r.longest_quiet(r.out_t)
	assert quiet <= QUIET_MAX_S, f"no output for {quiet:.2f} s of trace (fault from {r.at(a):.2f} to {r.at(z):.2f} s)"
	through = np.concatenate([r.pos[p]["valid"][r.between(p, a, z, livebus.SETTLE)] for p in POSITIONS])
	assert len(through) > 0 and through.mean() >= MIN_VALID, \
		f"{through.mean() if len(through) else 0:.0%} of {len(through)} positions let through valid"
	# Afterwards every tick's outputs again, valid.
	tip = r.pos["BucketTip"]
	sel = r.between("BucketTip", z, n, livebus.SETTLE)
	span = r.span(z, n, livebus.SETTLE)
	assert sel.sum() >= MIN_PER_TICK * rate_hz() * span, f"{sel.sum()} BucketTip frames in {span:.2f} s after the fault"
	assert tip["valid"][sel].mean() >= MIN_VALID, f"only {tip['valid'][sel].mean():.0%} valid after the fault"
