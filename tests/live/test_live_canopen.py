"""bucketd as the CANopen master of its sensors (docs/sensors.md,
"CANopen sensors"): three Temposonics E-Series sensors simulated with the
python canopen package (LocalNode from tests/live/e-series.eds, TPDO1 as
in the E-Series example, mapped by tests/traces/e-canopen.ini). The
sensors boot into Pre-operational and send no PDO; bucketd sends NMT
Start to each, they go Operational and bucketd tracks; the bucket's
sensor reboots (boot-up message, Pre-operational, no PDOs), bucketd
starts it again and tracks again.

The sensors' heartbeats and PDOs are sent by the kernel's broadcast
manager (python-can's send_periodic on SocketCAN), so a slow guest delays
neither; bucketd's heartbeat timeout is 3 s here, far above the sensors'
100 ms producer time, so that a guest that starves bucketd for a moment
is not a heartbeat loss."""

import configparser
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

HERE = os.path.dirname(os.path.abspath(__file__))
EDS = os.path.join(HERE, "e-series.eds")
INI = os.path.join(livebus.REPO, "tests", "traces", "e-canopen.ini")
NODES = {"boom": 1, "stick": 2, "bucket": 3}
PDO_PERIOD_S = 0.01
HEARTBEAT_TIMEOUT_S = 3.0
WAIT_S = 180          # for each step, on a slow guest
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


class Sensors(threading.Thread):
	"""The simulated sensors: each sends TPDO1 every PDO_PERIOD_S while
	Operational, and nothing else but its heartbeat otherwise."""

	def __init__(self, positions):
		super().__init__(daemon=True)
		self.net = canopen.Network()
		self.net.connect(interface="socketcan", channel=livebus.IFACE)
		self.nodes = {}
		self.sending = {}
		for cyl, nid in NODES.items():
			node = canopen.LocalNode(nid, EDS)
			self.net.add_node(node)
			node.tpdo.read(from_od=True)
			node.tpdo[1]["Position"].raw = positions[cyl]
			node.tpdo[1]["Velocity"].raw = 0
			self.nodes[cyl] = node
			self.sending[cyl] = False
		self.running = True
		self.lock = threading.Lock()

	def power_up(self, cyl):
		"""Boot: boot-up message, then Pre-operational with heartbeats."""
		with self.lock:
			node = self.nodes[cyl]
			if self.sending[cyl]:
				node.tpdo[1].stop()
				self.sending[cyl] = False
			node.nmt.send_command(0x81)  # reset node: INITIALISING, boot-up sent
			node.nmt.send_command(0x80)  # PRE-OPERATIONAL: heartbeat from 0x1017
			assert node.nmt.state == "PRE-OPERATIONAL"

	def run(self):
		while self.running:
			with self.lock:
				for cyl, node in self.nodes.items():
					op = node.nmt.state == "OPERATIONAL"
					if op and not self.sending[cyl]:
						node.tpdo[1].start(PDO_PERIOD_S)
					elif not op and self.sending[cyl]:
						node.tpdo[1].stop()
					self.sending[cyl] = op
			time.sleep(0.005)

	def close(self):
		self.running = False
		self.join(5)
		for cyl, node in self.nodes.items():
			if self.sending[cyl]:
				node.tpdo[1].stop()
			node.nmt.stop_heartbeat()
		self.net.disconnect()


def nmt_starts(msgs, since=0):
	"""(index, node) of every NMT Start in msgs from since on."""
	return [(i, m.data[1]) for i, m in enumerate(msgs) if i >= since and not m.is_extended_id
		and m.arbitration_id == 0 and len(m.data) == 2 and m.data[0] == 0x01]


def valid_angles(msgs, since=0):
	"""Indices of BucketAngles with Valid=1 from since on."""
	msg = livebus.dbc().get_message_by_name("BucketAngles")
	out = []
	for i, m in enumerate(msgs):
		if i >= since and m.is_extended_id and (m.arbitration_id & 0x00FFFF00) == (msg.frame_id & 0x00FFFF00):
			if msg.decode(bytes(m.data), decode_choices=False)["Valid"] == 1:
				out.append(i)
	return out


def wait_for(rec, what, pred):
	deadline = time.monotonic() + WAIT_S
	while time.monotonic() < deadline:
		got = pred(rec.msgs)
		if got:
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

	# bucketd starts the three, once each, before any PDO arrives
	starts = wait_for(rec, "no NMT Start for each sensor",
			  lambda msgs: (lambda s: s if {n for _, n in s} == ids else None)(nmt_starts(msgs)))
	assert sorted(n for _, n in starts) == sorted(ids)
	first_pdo = min(i for i, m in enumerate(rec.msgs) if not m.is_extended_id and 0x181 <= m.arbitration_id <= 0x183)
	assert first_pdo > max(i for i, _ in starts)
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
	assert [n for _, n in again] == [NODES["bucket"]]
	pdo_again = wait_for(rec, "no bucket PDO after the second start",
			     lambda msgs: next((i for i, m in enumerate(msgs) if i > again[0][0] and not m.is_extended_id
						and m.arbitration_id == 0x183), None))
	wait_for(rec, "no Valid BucketAngles after the restart", lambda msgs: valid_angles(msgs, pdo_again))
	# nothing else was started: no heartbeat was lost
	all_starts = [n for _, n in nmt_starts(rec.msgs)]
	assert sorted(all_starts[:3]) == sorted(ids) and all_starts[3:] == [NODES["bucket"]], all_starts
	assert proc.poll() is None
