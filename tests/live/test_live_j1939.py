"""bucketd as a J1939 node on a real SocketCAN bus (issue 17,
docs/bus.md "J1939"): two bucketd that want one address (the lower NAME
wins, the other moves or goes quiet), requests answered, DM1 appearing
and clearing with a sensor that falls silent, and interoperation with
can-utils' tools on the kernel's J1939 stack (testj1939 receives
bucketd's broadcasts, BAM reassembled by the kernel; j1939acd takes
bucketd's address). The kernel stack is needed only by the last tests:
without the can-j1939 module they fail and say so, they are not
skipped."""

import os
import signal
import subprocess
import time

import pytest

import livebus
import traces
from livebus import LiveRun

from bucketsim import j1939

SA = 0xB0
# bucketd's own messages (dbc/bucketd.dbc): proprietary-B, PF 0xFF
OWN_PF = 0xFF
NAME_LOW = 0xB000FF0000000001   # wins against NAME_HIGH (lower is higher priority)
NAME_HIGH = 0xB000FF0000000002
REQUESTER = 0x10
SPN_STICK = 520192 + 1
FMI_STALE = 9
HANG_S = 30  # hang guards, never verdicts


def _pf(ident):
	return (ident >> 16) & 0xFF


def _prio(ident):
	return (ident >> 26) & 7


def _is_own_msg(m, sa=SA, prio=None):
	"""One of bucketd's own messages (not a J1939 service frame) from sa."""
	return m.is_extended_id and _pf(m.arbitration_id) == OWN_PF and j1939.sa(m.arbitration_id) == sa \
		and (prio is None or _prio(m.arbitration_id) == prio)


def _claims(msgs):
	"""(index, message, NAME, source address) of every address claim."""
	out = []
	for i, m in enumerate(msgs):
		if m.is_extended_id and j1939.pgn(m.arbitration_id) == j1939.PGN_ADDRESS_CLAIM and len(m.data) == 8:
			out.append((i, m, int.from_bytes(bytes(m.data), "little"), j1939.sa(m.arbitration_id)))
	return out


class Daemon:
	"""One bucketd on the bus, unprivileged as in the field, its log in a file."""

	def __init__(self, tmp_path, tag, *args):
		self.log_path = tmp_path / f"bucketd-{tag}.err"
		self.err = open(self.log_path, "w")
		cmd = (livebus.UNPRIV if os.geteuid() == 0 else []) + \
			[livebus.BUCKETD, "-i", livebus.IFACE, "-c", livebus.CONFIG, *args]
		self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self.err)

	def stop(self):
		if self.proc.poll() is None:
			self.proc.send_signal(signal.SIGTERM)
		try:
			rc = self.proc.wait(10)
		except subprocess.TimeoutExpired:
			self.proc.kill()
			rc = f"hung ({self.proc.wait()})"
		self.err.close()
		return rc

	def log(self):
		if not self.err.closed:
			self.err.flush()
		return open(self.log_path).read()


def _wait_for(rec, pred, what, daemons=()):
	deadline = time.monotonic() + HANG_S
	while time.monotonic() < deadline:
		for d in daemons:
			if d.proc.poll() is not None:
				raise AssertionError(f"bucketd exited with {d.proc.returncode}: {d.log()[-2000:]}")
		if any(pred(m) for m in list(rec.msgs)):
			return
		time.sleep(0.05)
	raise AssertionError(f"{what} not seen within {HANG_S} s")


def _recorder(tmp_path, name):
	rec = livebus.Recorder(str(tmp_path / f"{name}.log"))
	rec.start()
	rec.ready.wait(10)
	return rec


@pytest.mark.parametrize("fallback", ["none", "128-135"])
def test_two_instances_lower_name_wins(tmp_path, fallback):
	"""A holds 0xB0 (NAME_HIGH, priority 5); B (NAME_LOW, priority 6) starts
	and claims it. A gives it up at once: it claims 0x80 of its range and
	sends from there, or sends Cannot Claim and falls silent. After A's
	move, nothing of A's (priority 5) leaves from 0xB0; B sends from
	0xB0."""
	rec = _recorder(tmp_path, f"two-{fallback}")
	a = Daemon(tmp_path, "a", "--j1939-name", f"0x{NAME_HIGH:016X}", "--priority", "5",
		   "--address-range", fallback)
	b = None
	try:
		_wait_for(rec, lambda m: _is_own_msg(m, prio=5), "A's outputs from 0xB0", [a])
		b = Daemon(tmp_path, "b", "--j1939-name", f"0x{NAME_LOW:016X}", "--priority", "6")
		_wait_for(rec, lambda m: _is_own_msg(m, prio=6), "B's outputs from 0xB0", [a, b])
		time.sleep(2.0)
	finally:
		rc_a = a.stop()
		rc_b = b.stop() if b else None
		rec.stop()
	assert rc_a == 0 and rc_b == 0, (rc_a, rc_b, a.log()[-1000:])
	msgs = rec.msgs
	claims = _claims(msgs)
	b_claim = next(i for i, _, name, sa in claims if name == NAME_LOW and sa == SA)
	moved_to = 0x80 if fallback != "none" else j1939.ADDR_NULL
	a_yield = [i for i, _, name, sa in claims if name == NAME_HIGH and i > b_claim]
	assert a_yield, f"A sent no claim after B's: {[(hex(n), hex(s)) for _, _, n, s in claims]}"
	assert j1939.sa(msgs[a_yield[0]].arbitration_id) == moved_to
	# never again from 0xB0 once A has moved
	late = [m for m in msgs[a_yield[0]:] if _is_own_msg(m, prio=5)]
	assert not late, f"{len(late)} frames of A from 0xB0 after it gave the address up"
	# A's outputs from the new address, or none at all
	a_new = [m for m in msgs[a_yield[0]:] if _is_own_msg(m, sa=0x80, prio=5)]
	if fallback != "none":
		assert a_new, "A sent nothing from 0x80 after moving there"
	else:
		assert not any(_is_own_msg(m, sa=s, prio=5) for m in msgs[a_yield[0]:] for s in range(256)), \
			"A sent outputs after Cannot Claim"
	# B never yields: no Cannot Claim, no move
	assert not [1 for i, _, name, sa in claims if name == NAME_LOW and sa != SA]
	assert any(_is_own_msg(m, prio=6) for m in msgs[a_yield[0]:])
	assert f"lost to NAME 0x{NAME_LOW:016X}" in a.log(), a.log()[-1000:]


def _send(ident, data):
	"""One extended frame from a raw socket of its own."""
	import socket
	import struct
	with socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as sk:
		sk.bind((livebus.IFACE,))
		sk.send(struct.pack("=IB3x8s", ident | socket.CAN_EFF_FLAG, len(data), bytes(data)))


def _bam(msgs, after, pgn, sa=SA):
	"""The payload of the first BAM of pgn from sa after index `after`:
	TP.CM (control 32, size, packets, PGN), then TP.DT 1..n."""
	for i in range(after, len(msgs)):
		m = msgs[i]
		if m.arbitration_id & 0x3FFFFFF != (j1939.PGN_TP_CM << 8 | 0xFF << 8 | sa) & 0x3FFFFFF:
			continue
		d = bytes(m.data)
		if d[0] != 32 or int.from_bytes(d[5:8], "little") != pgn:
			continue
		size, packets, data = d[1] | d[2] << 8, d[3], b""
		for n in msgs[i + 1:]:
			if n.arbitration_id & 0x3FFFFFF == (j1939.PGN_TP_DT << 8 | 0xFF << 8 | sa) & 0x3FFFFFF:
				assert n.data[0] == len(data) // 7 + 1, "TP.DT out of sequence"
				data += bytes(n.data[1:])
				if n.data[0] == packets:
					return data[:size]
		return None
	return None


def _version():
	r = subprocess.run([livebus.BUCKETD, "--version"], capture_output=True, text=True, check=True)
	return r.stdout.split()[1]


def test_requests_and_dm1(tmp_path):
	"""A played trace whose stick sensor falls silent for 3 s at 4 s: a
	Request for the address claim (global) and one for the software
	identification (to bucketd) are answered; DM1 reports the stick as
	'abnormal update rate' with the amber lamp while it is silent, and a
	DM1 without codes reports it cleared."""
	path = traces.ensure("j1939")
	run = LiveRun(path)
	run.start()
	try:
		run.play(actions=[
			(1.5, lambda: _send(*j1939.request_frame(j1939.PGN_ADDRESS_CLAIM, REQUESTER))),
			(2.0, lambda: _send(*j1939.request_frame(j1939.PGN_SOFT_ID, REQUESTER, SA))),
		])
	finally:
		run.stop()
	assert run.exit_code == 0, run.stderr()
	check_requests_and_dm1(run.rec.msgs, open(run.stderr_path).read())


def check_requests_and_dm1(msgs, log):
	"""The verdicts of test_requests_and_dm1 on a recording (can.Message,
	in order) and bucketd's log."""
	ids = [m.arbitration_id for m in msgs]
	req_claim = ids.index(j1939.request_frame(j1939.PGN_ADDRESS_CLAIM, REQUESTER)[0])
	req_soft = ids.index(j1939.request_frame(j1939.PGN_SOFT_ID, REQUESTER, SA)[0])
	# the claim first of all bucketd's frames, and again after the request
	own = [m for m in msgs if livebus.is_own_j1939(m) or _is_own_msg(m)]
	assert own and j1939.pgn(own[0].arbitration_id) == j1939.PGN_ADDRESS_CLAIM
	assert any(j1939.pgn(m.arbitration_id) == j1939.PGN_ADDRESS_CLAIM and j1939.sa(m.arbitration_id) == SA
		   for m in msgs[req_claim + 1:]), "the Request for Address Claim went unanswered"
	soft = _bam(msgs, req_soft + 1, j1939.PGN_SOFT_ID)
	assert soft == b"\x02bucketd*" + _version().encode() + b"*", soft
	# DM1 while the stick is silent, then cleared
	stick = [m.timestamp for m in msgs if m.arbitration_id == 0x18FF1182]
	gaps = [(a, b) for a, b in zip(stick, stick[1:]) if b - a > 1.0]
	assert len(gaps) == 1, f"the stick's dropout: gaps {gaps}"
	g0, g1 = gaps[0]
	dm1 = [(m.timestamp, bytes(m.data)) for m in msgs
	       if m.arbitration_id == (0x18 << 24 | j1939.PGN_DM1 << 8 | SA)]
	# (its occurrence count is the stick's how-many-th silence: a stalled
	# guest can make an earlier one)
	during = [(t, d) for t, d in dm1 if g0 < t <= g1 and
		  any(c[:2] == (SPN_STICK, FMI_STALE) for c in j1939.dm_codes(d))]
	assert during, f"no DM1 with the stick's code during its dropout: {dm1[:10]}"
	assert all(d[0] & 0x0C == 0x04 for _, d in during), "amber lamp not on"
	last_input = max(m.timestamp for m in msgs if not livebus.is_own_j1939(m) and not _is_own_msg(m))
	cleared = [t for t, d in dm1 if g1 < t < last_input and not j1939.dm_codes(d)]
	assert cleared, f"no DM1 without codes after the stick came back: {[(t, d.hex()) for t, d in dm1 if t > g1][:10]}"
	assert "J1939 address 0xB0 held" in log


# bucketd's NAME when [bus] name is not given (docs/bus.md, "J1939")
DEFAULT_NAME = 0xB0008A0000000000


def _is_cannot_claim(m, name):
	return m.is_extended_id and m.arbitration_id == 0x18EEFFFE and len(m.data) == 8 and \
		int.from_bytes(bytes(m.data), "little") == name


def _kernel_j1939():
	"""Load can-j1939; the reason it is not there, else None."""
	r = subprocess.run(["modprobe", "can-j1939"], capture_output=True, text=True)
	if r.returncode != 0:
		return f"modprobe can-j1939 failed: {r.stderr.strip()}"
	import socket
	try:
		socket.socket(socket.PF_CAN, socket.SOCK_DGRAM, 7).close()  # CAN_J1939
	except OSError as e:
		return f"no CAN_J1939 sockets after modprobe can-j1939: {e}"
	return None


def _testj1939_messages(out):
	"""testj1939 -r's output as {(source address, PGN): [payload, ...]}: a
	line "SA PGN: b0 .. b7" per message, longer ones continued on lines
	"OFFSET    b8 .." (offset: 5 hex digits)."""
	import re
	got, last = {}, None
	for line in out.splitlines():
		m = re.match(r"^([0-9a-f]{2}) ([0-9a-f]{5}):((?: [0-9a-f]{2})*)$", line)
		if m:
			last = got.setdefault((int(m.group(1), 16), int(m.group(2), 16)), [])
			last.append(bytes.fromhex(m.group(3).replace(" ", "")))
			continue
		m = re.match(r"^([0-9a-f]{5}) {4}((?: [0-9a-f]{2})+)$", line)
		if m and last is not None and int(m.group(1), 16) == len(last[-1]):
			last[-1] += bytes.fromhex(m.group(2).replace(" ", ""))
	return got


def test_kernel_stack_receives_bam(tmp_path):
	"""testj1939 on the kernel's J1939 stack (promiscuous, broadcast)
	receives bucketd's software identification and its DM1 (three
	cylinders never heard, so three codes): messages longer than a frame,
	which the kernel puts together from bucketd's BAM."""
	why = _kernel_j1939()
	assert why is None, f"the kernel J1939 stack is not available in this kernel: {why}"
	spy = subprocess.Popen(["testj1939", "-r", "-B", "-P", "-w8", livebus.IFACE],
			       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
	time.sleep(0.5)
	d = Daemon(tmp_path, "spy")
	try:
		time.sleep(2.0)
		_send(*j1939.request_frame(j1939.PGN_SOFT_ID, REQUESTER, SA))
		out, err = spy.communicate(timeout=HANG_S)
	finally:
		rc = d.stop()
		if spy.poll() is None:
			spy.kill()
	assert rc == 0, d.log()[-1000:]
	got = _testj1939_messages(out)
	soft = got.get((SA, j1939.PGN_SOFT_ID), [])
	assert b"\x02bucketd*" + _version().encode() + b"*" in soft, f"testj1939 saw {sorted(got)}; stderr {err}"
	dm1 = got.get((SA, j1939.PGN_DM1), [])
	assert any(len(p) == 2 + 4 * 3 and len(j1939.dm_codes(p)) == 3 for p in dm1), \
		f"no three-code DM1 through the kernel stack: {[p.hex() for p in dm1]}"


def test_j1939acd_takes_the_address(tmp_path):
	"""can-utils' address claiming daemon claims 0xB0 with a lower NAME:
	bucketd (no address range) sends Cannot Claim and nothing more from
	0xB0."""
	why = _kernel_j1939()
	assert why is None, f"the kernel J1939 stack is not available in this kernel: {why}"
	name = 0x1122334455667788
	rec = _recorder(tmp_path, "j1939acd")
	d = Daemon(tmp_path, "acd")
	acd = None
	try:
		_wait_for(rec, _is_own_msg, "bucketd's outputs", [d])
		acd = subprocess.Popen(["j1939acd", "-r", str(SA), f"{name:016x}", livebus.IFACE],
				       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
		_wait_for(rec, lambda m: _is_cannot_claim(m, DEFAULT_NAME), "bucketd's Cannot Claim", [d])
		time.sleep(1.5)
	finally:
		rc = d.stop()
		if acd is not None:
			acd.terminate()
			acd_out = acd.communicate(timeout=10)[0]
		rec.stop()
	assert rc == 0, d.log()[-1000:]
	msgs = rec.msgs
	claims = _claims(msgs)
	theirs = [i for i, _, n, sa in claims if n == name and sa == SA]
	assert theirs, f"j1939acd did not claim 0xB0: {acd_out}"
	cc = [i for i, m in enumerate(msgs) if _is_cannot_claim(m, DEFAULT_NAME) and i > theirs[0]]
	assert cc
	late = [m for m in msgs[cc[0]:] if j1939.sa(m.arbitration_id) == SA and
		j1939.pgn(m.arbitration_id) != j1939.PGN_ADDRESS_CLAIM]
	assert not late, f"{len(late)} frames from 0xB0 after bucketd's Cannot Claim"
	assert f"lost to NAME 0x{name:016X}" in d.log()
