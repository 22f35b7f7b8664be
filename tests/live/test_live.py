"""bucketd over a real SocketCAN bus: accuracy, faults, link loss,
shutdown, and live output equal to replay output.

Each fixture starts build/bucketd (unprivileged) on vcan0, plays one
generated trace in real time and records the bus; several tests judge
one run. The accuracy limits, and why they are what they are, are in
docs/testing.md; they are stated here once, as constants.
"""

import os
from pathlib import Path
import re
import signal
import subprocess
import sys

import numpy as np
import pytest

import livebus
import traces
from livebus import LiveRun, sample_tip_errors

from bucketsim import compare, trace
from bucketsim.geometry import Geometry, load_machine

# Tip error limits (m), against the truth at the samples each tick used
# (livebus.LiveRun.reference_at), so the age of the held samples (up to a
# period, more when delivery is late) is not part of the error. Normal:
# what is left is the sensors' 0.2 mm noise and quantisation through the
# linkage and the tracker's per-tick convergence (replays of the live
# traces: 1.5 mm RMS, 5.5-6.6 mm max); the limits are about 3x and 2x
# that. Pin error: the exact
# solve on the configured (wrong) pins is the floor; allow the normal
# margin on top. Toggle: replays (build/bucketd --replay, undistorted
# output, the figures harness's metrics) of the toggle preset's trace of
# this suite (seed 102: 2.40 mm RMS, 35.9 mm max) and of ten other seeds
# of it (9501-9510) reach 3.36 mm RMS and 50.2 mm max at worst; the limits
# are that plus 30 % (a live run in the emulated guest under load
# measured 3.2 mm RMS and 47.6 mm max through the toggle, inside both).
NORMAL_RMS, NORMAL_MAX = 0.005, 0.015
# Backhoe normal cycles (etc/reference-backhoe.ini, sample_instant =
# median: judged against an exact tracker given the same samples and
# receive stamps, livebus.reference_at()): this suite's trace (seed 113)
# and ten other seeds of it (9601-9610), replayed with 2 ms of emulated
# delivery jitter (tests/py/test_sim_live.py's emulation) and judged as
# here, reach 1.82 mm RMS and 8.8 mm max, angle errors 0.54 / 1.28 /
# 2.64 mrad at worst; the limits are that plus 30 %.
BACKHOE_RMS, BACKHOE_MAX = 0.0024, 0.0114
BACKHOE_ANGLE_MAX = {"boom_angle": 0.0007, "stick_angle": 0.00166, "bucket_angle": 0.00343}  # rad
TOGGLE_RMS, TOGGLE_MAX = 0.0044, 0.065
PIN_MARGIN_RMS, PIN_MARGIN_MAX = NORMAL_RMS, NORMAL_MAX
ANGLE_MAX = {"boom_angle": 0.002, "stick_angle": 0.002, "bucket_angle": 0.005}  # rad
# Fewest fresh ticks a run must have, as a fraction of the ticks judged.
# A tick whose inputs were not fresh (the emulated guest was not run for
# longer than stale_after_s) is judged by its flags instead of by accuracy,
# so every tick is judged either way; this only refuses a run in which the
# accuracy verdict would rest on too little. On this 2-core VM with other
# engineers' jobs running, 58-100 % of the ticks were fresh; with three
# busy loops beside the guest (the player 64 s behind over a 30 s trace),
# 44 %.
MIN_FRESH = 0.2
SETTLE = livebus.SETTLE


def config_summary():
	r = subprocess.run([livebus.BUCKETD, "--check-config", "-c", livebus.CONFIG],
			   capture_output=True, text=True, check=True)
	m = re.search(r"stale after ([\d.]+) s, invalid after ([\d.]+) s", r.stdout)
	s = re.search(r"sigma_threshold ([\d.]+)", r.stdout)
	assert m and s, r.stdout
	return {"stale": float(m.group(1)), "invalid": float(m.group(2)), "sigma_t": float(s.group(1))}


CFG = None
# Periods after which a sample is overdue: the engine's, read from its home.
OVERDUE_PERIODS = int(re.search(r"#define BKD_OVERDUE_PERIODS (\d+)",
				(Path(__file__).resolve().parents[2] / "include" / "bucketd" /
				 "engine.h").read_text()).group(1))


def cfg():
	global CFG
	if CFG is None:
		CFG = config_summary()
	return CFG


def live(name, actions=(), stop_at=None):
	"""Play trace `name` through a fresh bucketd (with the trace's own
	configuration, traces.CONFIGS, if it has one); returns the finished
	run with its truth and metadata attached."""
	import json
	import time
	path = traces.ensure(name)
	tm = {}
	t0 = time.monotonic()
	args = ["-c", livebus.stage_config(traces.CONFIGS[name])] if name in traces.CONFIGS else []
	run = LiveRun(path, args).start()
	tm["start"] = round(time.monotonic() - t0, 2)
	run.uid = int(open(f"/proc/{run.proc.pid}/status").read().split("Uid:")[1].split()[0])
	run.exe = os.path.realpath(f"/proc/{run.proc.pid}/exe")
	acts = list(actions)
	if stop_at is not None:
		acts.append((stop_at, lambda: run.stop()))
	t0 = time.monotonic()
	run.play(acts)
	tm["play"] = round(time.monotonic() - t0, 2)
	if run.exit_code is None:
		run.stop()
	t0 = time.monotonic()
	run.truth = trace.read_truth(trace.sidecar(path, ".truth.csv"))
	run.meta = json.load(open(trace.sidecar(path, ".meta.json")))
	run.o = run.outputs_at_sample_time()
	tm["analyse"] = round(time.monotonic() - t0, 2)
	run.timings = tm
	run.report(name)
	return run


def rel(run, t):
	return np.asarray(t) - run.meta["start"]


def fresh(age):
	"""livebus.fresh() with the configured stale_after; ticks that are
	not fresh are judged by their flags (test_starved_ticks_flagged)."""
	return livebus.fresh(age, cfg()["stale"])


def prompt(run, age):
	"""Ticks whose every newest sample was younger than the overdue limit
	(OVERDUE_PERIODS of the sensor's period, less half a period for
	jitter): bucketd owes them an output that is not Stale. Between that
	and stale_after, a sample that came late may be flagged or not."""
	return np.asarray(age) < (OVERDUE_PERIODS - 0.5) / run.meta["sensor_rate_hz"]


def after_stall(r, age):
	return livebus.after_stall(r, age, cfg()["stale"])


def sample_angle_errors(run):
	"""Absolute angle errors (rad) of valid BucketAngles frames against
	the truth at the samples their tick used."""
	a = run.o.table("BucketAngles")
	if len(a["t"]) == 0:
		return {}
	sel = (a["Valid"] == 1) & np.isfinite(a["ref_boom_angle"])
	out = {"t": a["t"][sel], "age": a["age"][sel], "replayed": a["replayed"][sel]}
	for sig, col in (("BoomAngle", "boom_angle"), ("StickAngle", "stick_angle"), ("BucketAngle", "bucket_angle")):
		out[col] = np.abs(compare._wrap(a[sig][sel] - a["ref_" + col][sel]))
	return out


def tip_errors(run, exclude=()):
	"""Tip errors of valid frames on fresh ticks, after SETTLE and outside
	the windows (start, end) in seconds from the trace start."""
	e = sample_tip_errors(run)
	r = rel(run, e["t"])
	keep = livebus.judged(r, e["age"], cfg()["stale"])
	for a, b in exclude:
		keep &= ~((r >= a) & (r < b))
	keep = replay_known(run, e, keep)
	return {k: v[keep] for k, v in e.items()}


def judged(run, table, exclude=()):
	"""Mask of a table's frames after SETTLE, on fresh ticks, outside the
	windows; fails if the player was starved for most of the run."""
	r = rel(run, table["t"])
	base = r >= SETTLE
	for a, b in exclude:
		base &= ~((r >= a) & (r < b))
	ok = replay_known(run, table, base & fresh(table["age"]) & ~after_stall(r, table["age"]))
	assert ok.sum() >= MIN_FRESH * base.sum(), \
		f"the player could not keep real time: only {ok.sum()} of {base.sum()} ticks had fresh inputs"
	return ok


def assert_accuracy(e, rms_lim, max_lim, what):
	assert len(e["err"]) > 100, f"{what}: only {len(e['err'])} valid tip frames to judge"
	rms = float(np.sqrt(np.mean(e["err"] ** 2)))
	mx = float(e["err"].max())
	print(f"accuracy, {what}: tip RMS {rms * 1000:.1f} mm, max {mx * 1000:.1f} mm over {len(e['err'])} ticks "
	      f"(limits {rms_lim * 1000:.1f}, {max_lim * 1000:.1f})", file=sys.__stderr__, flush=True)
	assert rms <= rms_lim and mx <= max_lim, \
		f"{what}: tip error RMS {rms * 1000:.1f} mm (limit {rms_lim * 1000:.0f}), max {mx * 1000:.1f} mm (limit {max_lim * 1000:.0f})"


def counters_continuous(run, name="BucketTip"):
	"""Rolling counters of one output step by one tick: no frame lost."""
	t = run.o.table(name)
	d = np.diff(t["Counter"]) % 16
	return int(np.sum(d != (1 if name in ("BucketTip", "BucketAngles") else 10 % 16)))


@pytest.fixture(scope="module")
def run_normal():
	return live("normal")


@pytest.fixture(scope="module")
def run_toggle():
	return live("toggle")


@pytest.fixture(scope="module")
def run_pin_error():
	return live("pin-error")


@pytest.fixture(scope="module")
def run_dropout():
	return live("dropout")


@pytest.fixture(scope="module")
def run_rejects():
	return live("rejects")


@pytest.fixture(scope="module")
def run_foreign():
	return live("foreign")


@pytest.fixture(scope="module")
def run_mh_j1939():
	return live("mh-j1939")


@pytest.fixture(scope="module")
def run_backhoe_normal():
	return live("backhoe-normal")


# ------------------------------------------------------------------ accuracy
@pytest.mark.realtime
def test_normal_accuracy(run_normal):
	judge_normal(run_normal, NORMAL_RMS, NORMAL_MAX, ANGLE_MAX, "normal cycles")


@pytest.mark.realtime
def test_backhoe_normal_accuracy(run_backhoe_normal):
	"""The reference backhoe's normal cycles, judged as the shovel's."""
	judge_normal(run_backhoe_normal, BACKHOE_RMS, BACKHOE_MAX, BACKHOE_ANGLE_MAX, "backhoe normal cycles")


def judge_normal(run, rms_lim, max_lim, angle_max, what):
	"""Normal cycles: every fresh tick Valid, not Distorted unless it
	says Stale, not Singular, the tip and angles within the limits, one
	BucketTip a tick. A fresh tick (samples younger than stale_after)
	may hold a sample older than its sensor's overdue limit: then Stale,
	and TipSigma counts the stroke the cylinder made since, which may
	pass tip_sigma_limit (Distorted) on a fast pass."""
	assert run.exit_code == 0, run.stderr()
	e = tip_errors(run)
	tip = run.o.table("BucketTip")
	ok = judged(run, tip)
	assert np.all(tip["Valid"][ok] == 1), "invalid tip frames on a healthy bus"
	late = tip["Stale"][ok] == 1
	assert np.all(tip["Distorted"][ok][~late] == 0), \
		f"{int(np.sum(tip['Distorted'][ok][~late]))} prompt ticks Distorted on a healthy bus"
	assert_accuracy(e, rms_lim, max_lim, what)
	a = sample_angle_errors(run)
	ra = rel(run, a["t"])
	keep = livebus.judged(ra, a["age"], cfg()["stale"], a["replayed"])
	print(f"angle errors max, {what}: " + ", ".join(f"{k} {a[k][keep].max() * 1000:.2f} mrad" for k in angle_max),
	      file=sys.__stderr__, flush=True)
	for k, lim in angle_max.items():
		assert a[k][keep].max() <= lim, f"{k} error {a[k][keep].max():.4f} rad"
	st = run.o.table("TrackerStatus")
	assert np.all(st["Singular"][judged(run, st)] == 0)
	# 200 Hz in, 200 Hz out: one BucketTip per tick over the whole run,
	# each one tick after the last (by the rolling counter, in arrival
	# order). Not by counting frames over the span of their tick times:
	# those are inferred from arrival, and a guest that wakes 14 ticks
	# late puts a few frames on a neighbouring tick.
	assert counters_continuous(run) == 0
	assert len(tip["t"]) > 0.9 * 200 * run.meta["duration"]


def test_runs_unprivileged(run_normal):
	import pwd
	assert run_normal.uid != 0, "bucketd ran as root in the live test"
	if os.geteuid() == 0:
		assert run_normal.uid == pwd.getpwnam(livebus.UNPRIV_USER).pw_uid
	# It ran from the staged copy, which nobody can reach wherever the
	# clone lives, not from the build tree.
	assert run_normal.exe == os.path.realpath(livebus.BUCKETD), run_normal.exe


@pytest.mark.realtime
def test_toggle_accuracy(run_toggle):
	run = run_toggle
	assert run.exit_code == 0, run.stderr()
	e = tip_errors(run)
	tip = run.o.table("BucketTip")
	assert np.all(tip["Valid"][judged(run, tip)] == 1)
	assert_accuracy(e, TOGGLE_RMS, TOGGLE_MAX, "bucket toggle cycle")
	assert run.truth["sigma"].min() < 1e-3, "the trace does not reach the toggle"
	st = run.o.table("TrackerStatus")
	sing = st["Singular"] == 1
	assert sing.any(), "bucketd never reported Singular through the bucket toggle"
	true_sigma = np.interp(st["t"], run.truth["time"], run.truth["sigma"])
	# Singular only near the toggle, and clear again once away from it.
	assert true_sigma[sing].max() < 2 * cfg()["sigma_t"]
	assert np.all(st["Singular"][true_sigma > 3 * cfg()["sigma_t"]] == 0)
	away = e["sigma_true"] > 3 * cfg()["sigma_t"]
	assert e["err"][away].max() <= NORMAL_MAX


def test_pin_error_accuracy(run_pin_error):
	run = run_pin_error
	assert run.exit_code == 0, run.stderr()
	# The floor: exact assembly of the true (noise-free) lengths on the
	# configured pins, which is all a tracker given those pins can know.
	m = load_machine(livebus.CONFIG)
	g = Geometry(m)
	tr = run.truth
	L = np.stack([tr[f"{c}_stroke"] for c in ("boom", "stick", "bucket")], -1) + m.retracted
	pins, _ = g.pose(*g.solve(L))
	floor = np.hypot(pins["t"][:, 0] - tr["tip_x"], pins["t"][:, 1] - tr["tip_y"])
	assert np.sqrt(np.mean(floor ** 2)) > 0.005, "the pin-error model did not move the pins"
	e = tip_errors(run)
	assert_accuracy(e, float(np.sqrt(np.mean(floor ** 2))) + PIN_MARGIN_RMS,
			float(floor.max()) + PIN_MARGIN_MAX, "5 mm pin-error model")


@pytest.mark.realtime
def test_starved_ticks_flagged(run_normal, run_toggle, run_foreign):
	"""Where delivery fell behind (a loaded guest) so that a cylinder's
	newest sample was older than stale_after_s, bucketd flagged the
	output Stale or invalid: degraded output is never passed off as
	good. On an unloaded bus there may be no such tick; then this
	checks the opposite, that no tick with a sample younger than the
	overdue limit is flagged stale."""
	c = cfg()
	for run in (run_normal, run_toggle, run_foreign):
		tip = run.o.table("BucketTip")
		r = replay_known(run, tip, rel(run, tip["t"]) >= SETTLE)
		old = r & (tip["age"] > c["stale"] + 0.006)
		assert np.all((tip["Stale"][old] == 1) | (tip["Valid"][old] == 0))
		# A sample younger than the overdue limit is never flagged.
		new = r & prompt(run, tip["age"])
		assert np.all(tip["Stale"][new] == 0)


# -------------------------------------------------------------------- faults
@pytest.mark.realtime
def test_stale_and_recovered(run_dropout):
	run = run_dropout
	assert run.exit_code == 0, run.stderr()
	c = cfg()
	drops = [f for f in run.meta["faults"] if f["kind"] == "dropout"]
	assert len(drops) == 2
	st = run.o.table("TrackerStatus")
	tip = run.o.table("BucketTip")
	rs, rt = rel(run, st["t"]), rel(run, tip["t"])
	bit = {"boom": 1, "stick": 2, "bucket": 4}
	windows = []
	for f in drops:
		a, b = f["start"] - run.meta["start"], f["end"] - run.meta["start"]
		windows.append((a, b + SETTLE))
		# Stale from stale_after into the gap until it ends.
		inside = (rs >= a + c["stale"] + 0.02) & (rs < b)
		assert inside.any()
		assert np.all((st["StaleSensors"][inside].astype(int) & bit[f["sensor"]]) != 0), \
			f"{f['sensor']} not reported stale during its dropout"
		tin = (rt >= a + c["stale"] + 0.02) & (rt < b)
		assert np.all((tip["Stale"][tin] == 1) | (tip["Valid"][tin] == 0))
		# invalid_after_s counts from when the sensor went stale.
		if b - a > c["stale"] + c["invalid"]:
			dead = (rt >= a + c["stale"] + c["invalid"] + 0.02) & (rt < b)
			assert dead.any() and np.all(tip["Valid"][dead] == 0), "no Valid=0 in a long dropout"
			# Invalid outputs carry zeros, never a guess.
			assert np.all(tip["TipX"][dead] == 0) and np.all(tip["TipY"][dead] == 0)
		else:
			# as delivered: a stall of the player beside the gap makes it
			# longer, and then invalid is right
			short = (rt >= a) & (rt < b) & (tip["age"] < c["stale"] + c["invalid"] - 0.006)
			assert np.all(tip["Valid"][short] == 1), "a dropout shorter than invalid_after_s invalidated"
		# Recovered by itself: fresh, valid and accurate after the gap.
		after = (rs >= b + SETTLE) & (rs < b + 2.0) & prompt(run, st["age"])
		assert after.any() and np.all(st["StaleSensors"][after] == 0) and np.all(st["Valid"][after] == 1)
	e = tip_errors(run, exclude=windows)
	assert_accuracy(e, NORMAL_RMS, NORMAL_MAX, "outside the dropouts")


@pytest.mark.realtime
def test_rejected_frames_counted(run_rejects):
	run = run_rejects
	assert run.exit_code == 0, run.stderr()
	meta = run.meta
	n = {k: sum(f["frames"] for f in meta["faults"] if f["kind"] == k)
	     for k in ("bad-dlc", "out-of-range", "sensor-fault", "glitch")}
	assert all(v > 0 for v in n.values()), n
	cnt = run.o.table("TrackerCounters")
	st = run.o.table("TrackerStatus")
	last = {k: int(v[-1]) for k, v in cnt.items() if k not in ("t", "age", "replayed", "placed")}
	assert last["BadDlc"] == n["bad-dlc"] % 256
	assert last["OutOfRange"] == n["out-of-range"] % 256
	assert last["SensorFault"] == n["sensor-fault"] % 256
	# A glitch is a jump faster than max_speed_mps: rejected as too fast.
	assert n["glitch"] <= last["TooFast"] <= n["glitch"] + 3
	total = n["bad-dlc"] + n["out-of-range"] + n["sensor-fault"] + last["TooFast"]
	assert int(st["Rejected"][-1]) == total % 256
	# The counts rise when the faults happen, not before.
	first = min(f["start"] for f in meta["faults"]) - meta["start"]
	assert np.all(st["Rejected"][rel(run, st["t"]) < first] == 0)
	windows = [(f["start"] - meta["start"], f["end"] - meta["start"] + 0.3) for f in meta["faults"]]
	e = tip_errors(run, exclude=windows)
	assert_accuracy(e, NORMAL_RMS, NORMAL_MAX, "between the rejected frames")


@pytest.mark.realtime
def test_foreign_traffic_high_load(run_foreign):
	run = run_foreign
	assert run.exit_code == 0, run.stderr()
	ins, _ = run.split()
	ours = {m.frame_id for m in compare.load_dbc().messages}
	foreign = [m for m in ins if not (m.is_extended_id and m.arbitration_id in ours)]
	assert len(foreign) >= 0.9 * run.meta["frames"]["foreign"], "the foreign traffic did not reach the bus"
	tip = run.o.table("BucketTip")
	assert np.all(tip["Valid"][judged(run, tip)] == 1)
	assert counters_continuous(run) == 0
	assert_accuracy(tip_errors(run), NORMAL_RMS, NORMAL_MAX, f"{len(foreign)} foreign frames")


# ------------------------------------------------------------ link, signals
def _ip(*args):
	subprocess.run(["ip", "link", "set", livebus.IFACE, *args], check=True)


def test_link_down_then_up():
	down_at, up_at = 8.0, 10.0
	run = live("linkdown", actions=[(down_at, lambda: _ip("down")), (up_at, lambda: _ip("up"))])
	assert run.exit_code == 0, f"bucketd did not survive the link loss: {run.exit_code} {run.stderr()}"
	assert livebus.iface_up()[0]
	assert run.send_errors > 0, "the link never went down"
	tip = run.o.table("BucketTip")
	rt = rel(run, tip["t"])
	assert np.any(rt < down_at) and np.any((rt > up_at + 1.0) & (tip["Valid"] == 1)), \
		"no valid output after the link came back"
	e = tip_errors(run, exclude=[(down_at, up_at + 1.0)])
	assert_accuracy(e, NORMAL_RMS, NORMAL_MAX, "around a link loss")
	late = tip_errors(run, exclude=[(0, up_at + 1.0)])
	assert len(late["err"]) > 0.9 * 200 * (run.meta["duration"] - up_at - 1.0 - 0.5)


def test_sigterm_during_run():
	run = live("sigterm", stop_at=5.0)
	assert run.exit_code == 0, f"exit {run.exit_code} on SIGTERM: {run.stderr()}"
	# A hang guard, not a timing figure: bucketd must not need the kill.
	assert run.stop_seconds < 5.0


# ----------------------------------------------------------- live = replay
# A frame the kernel stamps before a tick but hands to bucketd's socket
# after that tick has run ("late frames" in bucketd's stop log) is used by
# the live tick after, where a replay of the stamps feeds it before: the
# outputs of the ticks around it may differ. bucketd runs a tick by the
# clock one period after its time when no later frame has shown that the
# earlier ones are in; a delivery delay beyond that needs the sender's
# vCPU descheduled between stamping and queueing, which the emulated
# guest on a loaded host does and a real bus does not. So: exactly equal
# when bucketd counted no late frame; otherwise each stretch of differing
# ticks back to equal within LATE_RESYNC_TICKS (the tracker converges to
# the same output again), at most one episode per late frame (differing
# ticks fewer than LATE_RESYNC_TICKS apart are one episode: while the
# tracker converges, a tick can agree to the last bit and the next not),
# and at most LATE_RESYNC_TICKS differing ticks per late frame.
LATE_RESYNC_TICKS = 40


def late_explains(run, lost):
	"""Assert that bucketd counted late frames enough to explain `lost`
	ticks whose outputs are not the replay's (LATE_RESYNC_TICKS each)."""
	late = run.daemon_stats().get("late_frames", 0)
	assert lost <= LATE_RESYNC_TICKS * late, \
		f"outputs differ from the replay of the recorded inputs at {lost} ticks, " \
		f"more than {LATE_RESYNC_TICKS} per late frame bucketd counted ({late})"


def replay_known(run, table, keep):
	"""keep, less the rows whose frame is not the replay's frame of its
	tick: a late frame made that tick, and which samples it had is not in
	the recording (livebus.LiveRun.replay_outputs); asserts that late
	frames explain them, but for the rows of segments the recorder could
	not place after a stall beyond the counters' reach, which are
	reported (livebus.replay_verdict)."""
	ones = np.ones(len(keep))
	ok, differ, excused = livebus.replay_verdict(table.get("replayed", ones), table.get("placed", ones), keep,
						     run.daemon_stats(), LATE_RESYNC_TICKS)
	if excused:
		print(f"live != replay: {excused} of {differ} differing ticks lie in segments the recorder could not "
		      f"place (bucketd ran up to {run.daemon_stats().get('most_ticks_at_once')} ticks at once, "
		      f"beyond the counter's {livebus.COUNTER_REACH_TICKS}); not judged", file=sys.__stderr__)
	return ok


def live_replay_diff(run):
	"""Live and replay outputs compared tick by tick: (number of ticks
	compared, sorted indices of ticks whose frames differ, frames the
	replay has that live did not send). The replay is
	LiveRun.replay_outputs(): each output stamped with its tick time, the
	same (kernel) clock as the live ticks recovered from the counters; the
	address claim and DM1 carry no counter to find their live tick by, and
	test_live_j1939.py compares them."""
	rep = run.replay_outputs()
	assert run.replay_status[0] == 0, run.replay_status[1]
	_, out = run.split()
	assert len(out) == len(run.out_ticks)
	liv, unplaced = {}, set()
	placed = getattr(run, "out_placed", np.ones(len(out), bool))
	for m, t, p in zip(out, run.out_ticks, placed):
		liv.setdefault(int(round(t * 200)), []).append((m.arbitration_id, bytes(m.data)))
		if not p:
			unplaced.add(int(round(t * 200)))
	assert len(rep) > 1000
	ks = sorted(rep)
	missing = [k for k in ks if k not in liv]
	differ = [k for k in ks if k in liv and liv[k] != rep[k]]
	if unplaced and livebus.beyond_reach(run.daemon_stats()):
		# Segments the recorder could not place after a stall beyond the
		# counter's reach: their ticks, and as many replay ticks without
		# a live output as they hold (where they belonged), are reported
		# and not compared.
		n_diff, n_miss = len(differ), len(missing)
		differ = [k for k in differ if k not in unplaced]
		if len(missing) <= len(unplaced):
			missing = []
		print(f"live = replay: {n_diff - len(differ)} differing and {n_miss - len(missing)} missing ticks "
		      f"excused: {len(unplaced)} ticks in segments the recorder could not place (bucketd ran "
		      f"{run.daemon_stats().get('most_ticks_at_once')} ticks at once)", file=sys.__stderr__)
	if differ:
		k = differ[0]
		print(f"live != replay first at tick {k} ({ks.index(k)} of {len(ks)} replay ticks): live "
		      + " ".join(f"{i:08X}#{d.hex().upper()}" for i, d in liv[k]) + ", replay "
		      + " ".join(f"{i:08X}#{d.hex().upper()}" for i, d in rep[k]), file=sys.__stderr__)
	return len(ks), differ, missing


@pytest.mark.realtime
def test_live_equals_replay(run_normal):
	run = run_normal
	n, differ, missing = live_replay_diff(run)
	stats = run.daemon_stats()
	assert not missing, f"{len(missing)} of {n} replay ticks have no live output (first at tick {missing[0]}); bucketd: {stats}"
	late = stats.get("late_frames", 0)
	if late == 0:
		assert not differ, f"live and replay differ at {len(differ)} of {n} ticks, first {differ[0]}, with no late frame"
		print(f"live = replay: {n} ticks, all equal, no late frames", file=sys.__stderr__)
		return
	d = np.asarray(differ)
	onsets = d[np.concatenate([[True], np.diff(d) > 1])] if len(d) else d
	ends = d[np.concatenate([np.diff(d) > 1, [True]])] if len(d) else d
	episodes = 1 + int(np.sum(np.diff(d) >= LATE_RESYNC_TICKS)) if len(d) else 0
	print(f"live = replay: {n} ticks, {len(d)} differ in {len(onsets)} stretches, {episodes} episodes (longest "
	      f"stretch {int((ends - onsets).max()) + 1 if len(d) else 0} ticks), {late} late frames", file=sys.__stderr__)
	assert episodes <= late, f"{episodes} episodes of differing ticks but only {late} late frames"
	late_explains(run, len(d))
	assert np.all(ends - onsets < LATE_RESYNC_TICKS), \
		f"live and replay did not agree again within {LATE_RESYNC_TICKS} ticks after a late frame"


# ------------------------------------------------------ foreign sensor set
@pytest.mark.realtime
def test_foreign_sensor_format(run_mh_j1939):
	"""Temposonics MH J1939 sensors' own frames (dbc/sensors/), mapped only
	through [inputs], over vcan: as accurate as bucketd's own frames (the
	normal limits), and the ErrorCode fault at 12 s counted as SensorFault
	and shown as a stale boom, not tracked."""
	run = run_mh_j1939
	assert run.exit_code == 0, run.stderr()
	fault = (12.0, 12.3 + cfg()["stale"] + cfg()["invalid"] + SETTLE)
	e = tip_errors(run, exclude=[fault])
	assert_accuracy(e, NORMAL_RMS, NORMAL_MAX, "MH J1939 sensors through [inputs]")
	tip = run.o.table("BucketTip")
	ok = judged(run, tip, exclude=[fault])
	# Stale only where a sample was overdue (test_starved_ticks_flagged):
	# none on ticks whose samples are younger than the overdue limit.
	young = ok & (tip["age"] < (OVERDUE_PERIODS - 0.5) / run.meta["sensor_rate_hz"])
	assert np.all(tip["Valid"][ok] == 1) and np.all(tip["Stale"][young] == 0)
	c = run.o.table("TrackerCounters")
	frames = run.meta["faults"][0]["frames"]
	assert frames > 0
	assert c["SensorFault"][-1] == frames % 256, (c["SensorFault"][-1], frames)
	assert c["UnknownId"][-1] == 0
	st = run.o.table("TrackerStatus")
	r = rel(run, st["t"])
	during = (r > 12.0 + cfg()["stale"] + 0.02) & (r < 12.3)
	assert during.any() and np.all(st["StaleSensors"][during].astype(int) & 1), \
		"the boom's faulty samples were tracked"
