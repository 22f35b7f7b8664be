"""Logs written by can-utils' own candump, in each of its time formats,
read by bucketd --replay and bucketd-decode (docs/man/bucketd.8, Replay
mode): -l and -ta are read, and give the same replay and the same decoded
frames; -td, -tz and no -t are refused with what to record instead, and a
non-zero exit.

Five candump processes record the same frames off vcan0: a second of the
normal regression trace played by canpace, and a remote request."""

import glob
import os
import socket
import struct
import subprocess
import time

import pytest

import livebus

TRACE = os.path.join(livebus.REPO, "tests", "traces", "normal.log")
BUILD = os.path.join(livebus.REPO, os.environ.get("BUCKETD_BUILD", "build"))
DECODE = os.path.join(BUILD, "bucketd-decode")
HINT = "record with candump -l or candump -ta"
FRAMES = 600          # of the trace: about a second of three sensors
REMOTE_ID = 0x123
# candump -T: each recorder ends this long after the last frame it read,
# so it has read every frame queued on its socket and flushed its file.
QUIET_MS = 5000
RCVLIST = "/proc/net/can/rcvlist_all"
FORMATS = {"l": ["-l"], "ta": ["-ta"], "td": ["-td"], "tz": ["-tz"], "none": []}


def receivers():
	"""The raw sockets that receive everything on the bus (candump's)."""
	with open(RCVLIST) as f:
		return sum(1 for line in f if livebus.IFACE in line.split()[:1])


def send_remote(ident, dlc):
	with socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as sk:
		sk.bind((livebus.IFACE,))
		sk.send(struct.pack("=IB3x8s", ident | socket.CAN_RTR_FLAG, dlc, b""))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
	"""format -> the path of its recording."""
	d = tmp_path_factory.mktemp("candump")
	with open(TRACE) as f:
		lines = [ln for ln in f if ln.startswith("(")][:FRAMES]
	play = d / "play.log"
	play.write_text("".join(lines))
	before = receivers()
	procs = {}
	for name, flags in FORMATS.items():
		cwd = d / name
		cwd.mkdir()
		out = open(cwd / "stdout.log", "w")
		procs[name] = (subprocess.Popen(["candump", *flags, "-T", str(QUIET_MS), livebus.IFACE],
						cwd=cwd, stdout=out, stderr=subprocess.PIPE), out)
	deadline = time.monotonic() + 120
	while receivers() < before + len(FORMATS):
		assert time.monotonic() < deadline, "the candump recorders did not bind within 120 s"
		time.sleep(0.1)
	subprocess.run([livebus.CANPACE, "-c", str(livebus.BUS_CPU), livebus.IFACE, str(play)], check=True)
	send_remote(REMOTE_ID, 4)
	for name, (p, out) in procs.items():
		_, err = p.communicate(timeout=300)
		out.close()
		assert p.returncode == 0, f"candump {FORMATS[name]}: {err.decode()}"
	logs = {name: d / name / "stdout.log" for name in FORMATS}
	(logs["l"],) = [d / "l" / os.path.basename(p) for p in glob.glob(str(d / "l" / "candump-*.log"))]
	return logs


def run(*args):
	return subprocess.run(list(args), capture_output=True, text=True, timeout=300)


def replay(path):
	return run(livebus.BUILT_BUCKETD, "--replay", str(path), "-c", livebus.BUILT_CONFIG, "-qq")


def test_recordings_hold_every_frame(recorded):
	for name, path in recorded.items():
		text = path.read_text()
		assert text.count("\n") == FRAMES + 1, f"candump {FORMATS[name]} recorded {text.count(chr(10))} lines"
	assert "remote request" in recorded["ta"].read_text()
	assert f"{REMOTE_ID:03X}#R4" in recorded["l"].read_text()


def test_absolute_time_is_read(recorded):
	dl, dta = run(DECODE, str(recorded["l"])), run(DECODE, str(recorded["ta"]))
	assert dl.returncode == 0 and dta.returncode == 0, dl.stderr + dta.stderr
	assert dta.stderr == ""
	assert dl.stdout.count("\n") == FRAMES + 1
	assert dl.stdout == dta.stdout
	rl, rta = replay(recorded["l"]), replay(recorded["ta"])
	assert rl.returncode == 0 and rta.returncode == 0, rl.stderr + rta.stderr
	assert "corrupt" not in rta.stderr
	assert rl.stdout and rl.stdout == rta.stdout


@pytest.mark.parametrize("name,says", [("td", "candump -td or -tz"), ("tz", "candump -td or -tz"),
				       ("none", "no time stamps")])
def test_relative_or_no_time_is_refused(recorded, name, says):
	r = replay(recorded[name])
	assert r.returncode == 1
	assert r.stdout == ""
	assert "no line of the log could be read; line 1:" in r.stderr
	assert says in r.stderr and HINT in r.stderr
	d = run(DECODE, str(recorded[name]))
	assert d.returncode == 1
	assert says in d.stderr and HINT in d.stderr and "no line could be read" in d.stderr
