"""bucketd as the CANopen master of its sensors (docs/sensors.md,
"CANopen sensors"): three Temposonics E-Series sensors simulated with the
python canopen package (LocalNode from tests/live/e-series.eds, TPDO1 as
in the E-Series example, mapped by tests/traces/e-canopen.ini). The
sensors boot into Pre-operational and send no PDO; bucketd sends NMT
Start to each, they go Operational and bucketd tracks; the bucket's
sensor reboots (boot-up message, Pre-operational, no PDOs), bucketd
starts it again and tracks again. Every Start must follow bucketd's
rules (unexplained_starts()): the first, one after a boot-up, or a repeat
while the node still says Pre-operational (bucketd repeats once a
heartbeat timeout; the recording must show at least half of one).

The sensors' heartbeats and PDOs are sent by the kernel's broadcast
manager (python-can's send_periodic on SocketCAN), so a slow guest delays
neither; bucketd's heartbeat timeout is 3 s here, far above the sensors'
100 ms producer time, so that a guest that starves bucketd for a moment
is not a heartbeat loss."""

import configparser
import logging
import math
import os
import re
import signal
import subprocess
import tempfile
import threading
import time

import canopen
import pytest

import livebus

log = logging.getLogger(__name__)
HERE = os.path.dirname(os.path.abspath(__file__))
EDS = os.path.join(HERE, "e-series.eds")
INI = os.path.join(livebus.REPO, "tests", "traces", "e-canopen.ini")
NODES = {"boom": 1, "stick": 2, "bucket": 3}
PDO_PERIOD_S = 0.01
HEARTBEAT_TIMEOUT_S = 3.0
WAIT_S = 180          # for each step, on a slow guest
# bucketd repeats a Start a heartbeat timeout after the last by its own
# tick times; in the recording a Start that a starved guest sent late and
# the next one sent on time are closer (1 s late and 2.2 s apart, seen).
MIN_REPEAT_S = HEARTBEAT_TIMEOUT_S / 2
POS_STEP_MM = 0.005   # the DBC's position step


def config():
	"""e-canopen.ini with the DBC at its absolute path and the live
	heartbeat timeout, staged for the unprivileged daemon."""
	with open(INI) as f:
		text = f.read()
	dbc = os.path.normpath(os.path.join(os.path.dirname(INI), re.search(r"^dbc\s*=\s*(\S+)", text, re.M).group(1)))
	text = re.sub(r"^dbc\s*=\s*\S+", f"dbc = {dbc}", text, flags=re.M)
	text = re.sub(r"^heartbeat_timeout\s*=.*$", f"heartbeat_timeout = {HEARTBEAT_TIMEOUT_S}", text, flags=re.M)
	fd, path = tempfile.mkstemp(prefix="bucketd-canopen-", suffix=".ini")
	with os.fdopen(fd, "w") as f:
		f.write(text)
	return livebus.stage_config(path), text


def pin_pose_positions(text):
	"""The raw TPDO position of each cylinder at the pin pose (mm / step)."""
	cp = configparser.ConfigParser(inline_comment_prefixes=(";",))
	cp.read_string(text)
	pin = {k: tuple(float(v) for v in cp["pins"][k].split(",")) for k in "cdehjl"}
	ends = {"boom": "ce", "stick": "dj", "bucket": "hl"}
	out = {}
	for cyl, (a, b) in ends.items():
		stroke = math.dist(pin[a], pin[b]) - float(cp["cylinders"][f"{cyl}_retracted"])
		mm = stroke * 1000.0 + float(cp["inputs"][f"{cyl}_zero"])
		out[cyl] = round(mm / POS_STEP_MM)
	return out


# The heartbeat's byte for each NMT state the library reports.
HEARTBEAT_STATE = {"PRE-OPERATIONAL": 0x7F, "OPERATIONAL": 0x05, "STOPPED": 0x04}


class Sensors(threading.Thread):
	"""The simulated sensors: each sends TPDO1 every PDO_PERIOD_S while
	Operational, and nothing else but its heartbeat otherwise.

	The library's LocalNode takes NMT commands in the network's receive
	thread and would there also update its heartbeat task, racing this
	thread's reboot of the node (an update of a task being replaced
	raises and ends the receive thread: the node would stay deaf). So
	the library only keeps the NMT state; this thread owns the heartbeat
	and PDO tasks and follows the state within a loop period."""

	def __init__(self, positions):
		super().__init__(daemon=True)
		self.net = canopen.Network()
		self.net.connect(interface="socketcan", channel=livebus.IFACE)
		self.nodes = {}
		self.sending = {}
		self.heartbeat = {}
		for cyl, nid in NODES.items():
			node = canopen.LocalNode(nid, EDS)
			self.net.add_node(node)
			node.tpdo.read(from_od=True)
			node.tpdo[1]["Position"].raw = positions[cyl]
			node.tpdo[1]["Velocity"].raw = 0
			self.nodes[cyl] = node
			self.sending[cyl] = False
			self.heartbeat[cyl] = None  # (task, byte) once booted
		self.running = True
		self.lock = threading.Lock()

	def power_up(self, cyl):
		"""Boot as a device does (CiA 301): silent while initialising, then
		Pre-operational, and only then the boot-up message and the
		heartbeats, so that an NMT Start that answers the boot-up finds
		the node ready."""
		with self.lock:
			node = self.nodes[cyl]
			if self.sending[cyl]:
				node.tpdo[1].stop()
				self.sending[cyl] = False
			if self.heartbeat[cyl]:
				self.heartbeat[cyl][0].stop()
				self.heartbeat[cyl] = None
			node.nmt.on_command(0, bytes([0x80, node.id]), 0)  # Pre-operational
			self.net.send_message(0x700 + node.id, [0x00])      # boot-up
			period = node.sdo[0x1017].raw / 1000.0
			self.heartbeat[cyl] = (self.net.send_periodic(0x700 + node.id, [0x7F], period), 0x7F)

	def follow(self, cyl, node):
		"""Heartbeat and PDOs as the node's NMT state says now."""
		if self.heartbeat[cyl]:
			task, byte = self.heartbeat[cyl]
			now = HEARTBEAT_STATE.get(node.nmt.state, byte)
			if now != byte:
				task.update([now])
				self.heartbeat[cyl] = (task, now)
		op = node.nmt.state == "OPERATIONAL"
		if op and not self.sending[cyl]:
			node.tpdo[1].start(PDO_PERIOD_S)
		elif not op and self.sending[cyl]:
			node.tpdo[1].stop()
		self.sending[cyl] = op

	def run(self):
		while self.running:
			with self.lock:
				for cyl, node in self.nodes.items():
					self.follow(cyl, node)
			time.sleep(0.005)

	def close(self):
		self.running = False
		self.join(5)
		for cyl, node in self.nodes.items():
			if self.sending[cyl]:
				node.tpdo[1].stop()
			if self.heartbeat[cyl]:
				self.heartbeat[cyl][0].stop()
		self.net.disconnect()


def start_of(m):
	"""The node an NMT Start frame starts, or None for any other frame."""
	if not m.is_extended_id and m.arbitration_id == 0 and len(m.data) == 2 and m.data[0] == 0x01:
		return m.data[1]
	return None


def heartbeat_of(m, node):
	"""The state byte of the node's heartbeat frame, or None for any other
	frame."""
	if not m.is_extended_id and m.arbitration_id == 0x700 + node and len(m.data) >= 1:
		return m.data[0]
	return None


def nmt_starts(msgs, since=0):
	"""(index, node) of every NMT Start in msgs from since on."""
	return [(i, start_of(m)) for i, m in enumerate(msgs) if i >= since and start_of(m) is not None]


def valid_angles(msgs, since=0):
	"""Indices of BucketAngles with Valid=1 from since on."""
	msg = livebus.dbc().get_message_by_name("BucketAngles")
	out = []
	for i, m in enumerate(msgs):
		if i >= since and m.is_extended_id and (m.arbitration_id & 0x00FFFF00) == (msg.frame_id & 0x00FFFF00):
			if msg.decode(bytes(m.data), decode_choices=False)["Valid"] == 1:
				out.append(i)
	return out


def node_timeline(msgs, node, since=0):
	"""The node's heartbeat states as they changed and bucketd's NMT
	Starts of it, from since on: "t=12.345 hb 7f", "t=12.350 start"
	(for a failure's message)."""
	out, last = [], None
	for m in msgs[since:]:
		hb = heartbeat_of(m, node)
		if hb is not None and hb != last:
			last = hb
			out.append(f"t={m.timestamp:.3f} hb {last:02x}")
		elif start_of(m) == node:
			out.append(f"t={m.timestamp:.3f} start")
	return out


def unexplained_starts(msgs, node):
	"""bucketd's NMT Starts of the node that its rules do not explain: the
	first, one after each boot-up, and repeats while the node's heartbeat
	still says Pre-operational, at least MIN_REPEAT_S after the last Start
	in the recording (the python sensors answer a Start late when the
	guest is slow; their heartbeats, from the kernel, go on saying 7F
	meanwhile). A Start of a node whose last heartbeat said another state,
	or a repeat too early, is listed (time, why)."""
	out, state, last_start, booted = [], None, None, True
	for m in msgs:
		hb = heartbeat_of(m, node)
		if hb is not None:
			state = hb & 0x7F  # bit 7: node guarding's toggle
			booted = booted or state == 0x00
		elif start_of(m) == node:
			if booted:
				booted = False
			elif state != HEARTBEAT_STATE["PRE-OPERATIONAL"]:
				out.append((m.timestamp, f"a repeat while the heartbeat says {state}"))
			elif m.timestamp - last_start < MIN_REPEAT_S:
				out.append((m.timestamp, f"a repeat {m.timestamp - last_start:.3f} s after the last"))
			last_start = m.timestamp
	return out


def wait_for(rec, what, pred):
	deadline = time.monotonic() + WAIT_S
	while time.monotonic() < deadline:
		got = pred(rec.msgs)
		if got:
			log.info("past: %s", what)
			return got
		time.sleep(0.2)
	pytest.fail(f"after {WAIT_S} s: {what}")


def first_index(msgs, ident, data, since=0):
	for i, m in enumerate(msgs):
		if i >= since and not m.is_extended_id and m.arbitration_id == ident and bytes(m.data) == data:
			return i
	return None


@pytest.fixture
def canopen_run(tmp_path):
	cfg, text = config()
	sensors = Sensors(pin_pose_positions(text))
	rec = livebus.Recorder(str(tmp_path / "bus.log"))
	rec.start()
	rec.ready.wait(30)
	for cyl in NODES:
		sensors.power_up(cyl)
	sensors.start()
	# the recorder is bound once it has a heartbeat of each sensor
	wait_for(rec, "no Pre-operational heartbeat of every sensor recorded",
		 lambda msgs: all(first_index(msgs, 0x700 + n, b"\x7f") is not None for n in NODES.values()))
	err = open(tmp_path / "bucketd.err", "w")
	cmd = (livebus.UNPRIV if os.geteuid() == 0 else []) + [livebus.BUCKETD, "-i", livebus.IFACE, "-c", cfg]
	proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
	try:
		yield rec, sensors, proc
	finally:
		if proc.poll() is None:
			proc.send_signal(signal.SIGTERM)
		proc.wait(60)
		err.close()
		sensors.close()
		rec.stop()


def test_started_tracked_restarted(canopen_run):
	rec, sensors, proc = canopen_run
	ids = set(NODES.values())

	# bucketd starts the three before any PDO arrives
	starts = wait_for(rec, "no NMT Start for each sensor",
			  lambda msgs: (lambda s: s if {n for _, n in s} == ids else None)(nmt_starts(msgs)))
	first_pdo = min(i for i, m in enumerate(rec.msgs) if not m.is_extended_id and 0x181 <= m.arbitration_id <= 0x183)
	assert first_pdo > min(i for i, _ in starts)
	# ... they go Operational and bucketd tracks
	wait_for(rec, "no Valid BucketAngles after the start", lambda msgs: valid_angles(msgs, first_pdo))
	assert proc.poll() is None

	# the bucket's sensor reboots: bucketd starts it again and tracks again
	reboot = len(rec.msgs)
	sensors.power_up("bucket")
	boot = wait_for(rec, "the boot-up message not recorded",
			lambda msgs: first_index(msgs, 0x703, b"\x00", reboot))
	again = wait_for(rec, "no NMT Start of the bucket's node after its boot-up",
			 lambda msgs: nmt_starts(msgs, boot))
	assert {n for _, n in again} == {NODES["bucket"]}, node_timeline(rec.msgs, NODES["bucket"], reboot)[:40]
	pdo_again = wait_for(rec, "no bucket PDO after the second start",
			     lambda msgs: next((i for i, m in enumerate(msgs) if i > again[0][0] and not m.is_extended_id
						and m.arbitration_id == 0x183), None))
	wait_for(rec, "no Valid BucketAngles after the restart", lambda msgs: valid_angles(msgs, pdo_again))
	# every Start answered a boot-up (or was the first), or repeated one the
	# node had not taken; no heartbeat was lost
	for node in ids:
		odd = unexplained_starts(rec.msgs, node)
		assert not odd, (odd, node_timeline(rec.msgs, node)[:60])
	assert proc.poll() is None


def test_unexplained_starts_rules():
	"""The judge of the Starts, on a made-up recording of node 3."""
	import can

	def msg(t, ident, *data):
		return can.Message(timestamp=t, arbitration_id=ident, is_extended_id=False, data=bytes(data))
	ok = [msg(0.0, 0x703, 0x7F), msg(0.1, 0x000, 0x01, 3), msg(0.2, 0x703, 0x7F), msg(3.2, 0x000, 0x01, 3),
	      msg(3.3, 0x703, 0x05), msg(9.0, 0x703, 0x00), msg(9.01, 0x000, 0x01, 3), msg(9.1, 0x703, 0x05),
	      msg(9.2, 0x000, 0x01, 2)]
	assert unexplained_starts(ok, 3) == []
	early = ok[:3] + [msg(1.2, 0x000, 0x01, 3)]
	assert [why for _, why in unexplained_starts(early, 3)] == ["a repeat 1.100 s after the last"]
	running = ok[:5] + [msg(7.0, 0x000, 0x01, 3)]
	assert [why for _, why in unexplained_starts(running, 3)] == ["a repeat while the heartbeat says 5"]
