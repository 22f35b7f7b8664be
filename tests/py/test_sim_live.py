"""The live suite's judging code, checked without a bus.

tests/live needs vcan0 (a guest here), so its analysis -- recovering each
output's tick from its rolling counter, mapping kernel time to trace time,
the fresh-tick rule, the accuracy and fault verdicts, the live-versus-
replay alignment -- would otherwise only run there. This emulates a live
run on the host: the trace's frames get a kernel-time offset and random
delivery lateness, bucketd --replay on them gives the outputs, and those
are stamped with their tick time plus a latency, as a recording would.
The same test functions must pass on that, and must fail when the
outputs are made wrong.
"""

import json
import os
import re
import subprocess

import can
import numpy as np
import pytest

import livebus
import test_live as T
import traces
from bucketsim import compare, trace


class _Rec:
	def __init__(self, msgs):
		self.msgs = msgs


def _emulate(name, tmp, seed=0, late_s=0.002, corrupt=None, out_late_s=0.0):
	"""The run of trace `name` as a recording would show it: inputs
	delivered up to late_s late, outputs sent out_late_s after their tick
	(a starved daemon) and after a 60 ms stall every 1.5 s when
	out_late_s is set."""
	path = traces.ensure(name)
	msgs = list(compare.read_log(path))
	rng = np.random.default_rng(seed)
	off = 31556926.123456  # the guest's clock is not the trace's
	ins, tprev = [], 0.0
	for m in msgs:
		t = max(m.timestamp + off + abs(rng.normal(0, late_s)), tprev)
		tprev = t
		ins.append(can.Message(timestamp=round(t, 6), arbitration_id=m.arbitration_id,
				       is_extended_id=m.is_extended_id, dlc=m.dlc, data=m.data))
	inlog = str(tmp / f"{name}-in.log")
	data = np.zeros((len(ins), 8), np.uint8)
	for i, m in enumerate(ins):
		data[i, :m.dlc] = np.frombuffer(bytes(m.data), np.uint8)
	trace.write_frames(inlog, (np.array([m.timestamp for m in ins]),
				   np.array([m.arbitration_id for m in ins]),
				   np.array([m.is_extended_id for m in ins]),
				   np.array([m.dlc for m in ins]), data))
	config = traces.CONFIGS.get(name, livebus.CONFIG)
	r = subprocess.run([livebus.BUCKETD, "--replay", inlog, "-c", config],
			   capture_output=True, text=True, check=True)
	outs, arrive = [], 0.0
	db = compare.load_dbc()
	tip = db.get_message_by_name("BucketTip")
	for line in r.stdout.splitlines():
		mm = re.match(r"^\((\d+\.\d+)\) \S+ ([0-9A-F]+)#([0-9A-F]*)$", line)
		tick = float(mm.group(1))
		# bucketd sends a tick's frames in order, after the tick.
		sent = tick
		if out_late_s:
			stall = (tick - off) % 1.5
			sent = tick + out_late_s + (0.06 - stall if stall < 0.06 else 0.0)
		arrive = max(arrive, sent + 0.0007 + abs(rng.normal(0, 0.0015)))
		ident, payload = int(mm.group(2), 16), bytes.fromhex(mm.group(3))
		if corrupt and ((ident >> 8) & 0x1FFFF) == ((tip.frame_id >> 8) & 0x1FFFF):
			payload = corrupt(tip, payload)
		outs.append(can.Message(timestamp=arrive, arbitration_id=ident, is_extended_id=True, data=payload))
	run = livebus.LiveRun(path, ["-c", config] if name in traces.CONFIGS else [])
	run.rec = _Rec(sorted(ins + outs, key=lambda m: m.timestamp))
	run.trace_msgs = msgs
	run.exit_code, run.uid, run.send_errors, run.stop_seconds = 0, 65534, 0, 0.1
	run.exe = os.path.realpath(livebus.BUCKETD)  # the staged copy its replay ran
	run.truth = trace.read_truth(trace.sidecar(path, ".truth.csv"))
	run.meta = json.load(open(trace.sidecar(path, ".meta.json")))
	run.o = run.outputs_at_sample_time()
	return run


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
	if not os.access(livebus.BUCKETD, os.X_OK):
		pytest.fail(f"{livebus.BUCKETD} missing: make cmds")
	return tmp_path_factory.mktemp("emulated")


@pytest.fixture(scope="module")
def normal(tmp):
	return _emulate("normal", tmp)


def test_tick_recovered_from_counter(normal):
	tip = normal.o.table("BucketTip")
	# Trace time of each output lies on the 200 Hz grid up to the
	# emulated delivery lateness, and no tick is used twice.
	frac = (tip["t"] * 200) % 1
	dist = np.minimum(frac, 1 - frac) / 200
	assert np.percentile(dist, 90) < 0.004
	# The recovered kernel-time ticks of BucketTip step by exactly one.
	tid = compare.load_dbc().get_message_by_name("BucketTip").frame_id
	ticks = normal.out_ticks[normal.out_ids == tid]
	np.testing.assert_allclose(np.diff(ticks), 0.005, atol=2e-6)


def test_tick_recovered_when_every_frame_is_late(tmp):
	"""A starved daemon: every output 100 ms (20 ticks) late, and a
	stall every 1.5 s. The counter and causality alone put each segment
	16 ticks too late (the ticks the emulation had would then fail the
	verdicts); matched against the replay, every frame is on its tick."""
	run = _emulate("normal", tmp, seed=3, out_late_s=0.1)
	tid = compare.load_dbc().get_message_by_name("BucketTip").frame_id
	ticks = run.out_ticks[run.out_ids == tid]
	np.testing.assert_allclose(np.diff(ticks), 0.005, atol=2e-6)
	T.test_normal_accuracy(run)
	T.test_live_equals_replay(run)
	_, out = run.split()
	arr = np.array([m.timestamp for m in out])
	by_pgn = compare.Outputs().by_pgn
	ctr = np.array([int(by_pgn[(m.arbitration_id >> 8) & 0x1FFFF]
			    .decode(bytes(m.data), decode_choices=False)["Counter"]) for m in out])
	causal = livebus.ticks_from_counters(arr, ctr, 200.0)
	want = np.floor(run.out_ticks * 200 + 0.5).astype(np.int64)
	assert np.all((want - causal) % 16 == 0) and np.any(causal != want)


def test_normal_verdicts(normal, tmp):
	T.test_normal_accuracy(normal)
	T.test_runs_unprivileged(normal)
	T.test_live_equals_replay(normal)


def _tip_off(msg, payload):
	"""A BucketTip frame 4 cm forward of what bucketd sent."""
	sig = msg.decode(payload, decode_choices=False)
	sig["TipX"] += 0.04
	return msg.encode(sig)


def test_backhoe_verdicts(tmp):
	"""The backhoe's live test judges its run on the backhoe's geometry:
	it passes emulated, and fails on a tip 4 cm off."""
	T.test_backhoe_normal_accuracy(_emulate("backhoe-normal", tmp))
	with pytest.raises(AssertionError, match="differ from the replay"):
		T.test_backhoe_normal_accuracy(_emulate("backhoe-normal", tmp, corrupt=_tip_off))


def test_fault_verdicts(tmp):
	T.test_toggle_accuracy(_emulate("toggle", tmp))
	T.test_pin_error_accuracy(_emulate("pin-error", tmp))
	T.test_stale_and_recovered(_emulate("dropout", tmp))
	T.test_rejected_frames_counted(_emulate("rejects", tmp))


def test_wrong_outputs_fail(tmp):
	"""The verdicts can fail: a tip 4 cm off, or a lost frame, is caught."""
	with pytest.raises(AssertionError, match="differ from the replay"):
		T.test_normal_accuracy(_emulate("normal", tmp, corrupt=_tip_off))

	def drop_valid(msg, payload):
		sig = msg.decode(payload, decode_choices=False)
		sig["Valid"] = 0
		return msg.encode(sig)
	with pytest.raises(AssertionError, match="invalid tip frames|only|differ from the replay"):
		T.test_normal_accuracy(_emulate("normal", tmp, corrupt=drop_valid))


def test_late_frames_not_judged(tmp):
	"""A late frame: bucketd ran a tick before the kernel handed it a
	sample stamped before that tick, and held its output for a few ticks
	where the replay (which has every frame on time) moved on. Such ticks
	are not judged by accuracy when bucketd counted late frames enough to
	explain them, and fail the run when it did not."""
	held = {"n": 0, "last": None}

	def hold(msg, payload):
		held["n"] += 1
		sig = msg.decode(payload, decode_choices=False)
		if held["n"] % 1000 < 6 and held["last"] is not None and held["n"] > 1000:
			sig.update({k: held["last"][k] for k in ("TipX", "TipY")})
		else:
			held["last"] = sig
		return msg.encode(sig)
	run = _emulate("normal", tmp, corrupt=hold)
	held["n"], held["last"] = 0, None
	run.stats = {"late_frames": run.o.table("BucketTip")["replayed"].size // 1000}
	T.test_normal_accuracy(run)
	run.stats = {"late_frames": 0}
	with pytest.raises(AssertionError, match="differ from the replay"):
		T.test_normal_accuracy(run)


def test_starved_player_fails(tmp):
	"""A player that falls behind by more than stale_after_s most of the
	time must fail the run, not pass it on what is left."""
	run = _emulate("normal", tmp, late_s=0.3)
	with pytest.raises(AssertionError, match="could not keep real time"):
		T.test_normal_accuracy(run)


def test_demo_line_pairs_output_with_its_time(normal):
	"""make demo's live line (tools/plot_demo.py) shows the newest tip
	beside the truth at that tip's own trace time, however late the line
	is printed: here at the cue for 1 s with 10 s recorded (a slow guest
	reads the player's cues late). Read in pieces or at once, the view
	is the same."""
	import plot_demo
	msgs = normal.rec.msgs
	t0 = normal.meta["start"]
	cut = next(i for i, m in enumerate(msgs) if m.timestamp - msgs[0].timestamp > 10.0)
	once = plot_demo.Follow(normal.trace_msgs, compare.Outputs())
	once.update(msgs[:cut])
	pieces = plot_demo.Follow(normal.trace_msgs, compare.Outputs())
	for n in range(0, cut, 997):
		pieces.update(msgs[:n])
	pieces.update(msgs[:cut])
	assert (pieces.t_tip, pieces.tip, pieces.st) == (once.t_tip, once.tip, once.st)
	line = plot_demo.status_line(1.0, once, normal.truth, t0)
	m = re.match(r"t +([\d.]+) s .*tip \( *([-\d.]+), *([-\d.]+)\) m +true \( *([-\d.]+), *([-\d.]+)\) +\[V", line)
	assert m, line
	assert abs(float(m[1]) - 10.0) < 0.1, line
	x, y, tx, ty = (float(v) for v in m.groups()[1:])
	# the line rounds to 1 cm; a tick's motion adds a few mm
	assert np.hypot(x - tx, y - ty) <= 0.03, line
