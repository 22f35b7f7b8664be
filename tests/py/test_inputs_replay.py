"""The same dig cycle in bucketd's own frames and in a foreign sensor
format mapped only through [inputs] tracks alike (issue 13's criterion).

For each of a few seeds (a randomised family of normal dig cycles: on the
configured machine or on one whose pins are off by up to 5 mm, sensor
zeros and,
for the CANopen sensors, a bucket sensor that counts from the extended
end), tracegen writes the cycle twice from the same samples: through
dbc/bucketd.dbc's own messages, and through the worked example's DBC and
an [inputs] section (dbc/sensors/*). Both are replayed by bucketd; each
output is compared with the generator's truth.

Stated tolerance: the RMS tip errors of the two formats agree within
0.1 mm, no tip frame of one lies more than 1 mm from the other's (the
foreign format's quantisation, 0.1 mm or 5 um against bucketd's 0.01 mm,
is all it may add), and the flags (Valid, Distorted, Stale) and the
rejection counters are the same frame for frame. Measured (8 s, six
members): RMS differences at most 0.006 mm, tip frames at most 0.54 mm
apart for the MH format and identical for the E-Series one.
"""

import os
import random
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

from bucketsim import compare, trace  # noqa: E402

BUCKETD = os.path.join(ROOT, "build", "bucketd")
TRACEGEN = os.path.join(ROOT, "tools", "tracegen")
REF = os.path.join(ROOT, "etc", "reference-machine.ini")
RMS_TOL = 1e-4     # m: RMS tip errors of the two formats agree within 0.1 mm
# m: one tip frame of one format from the other's: half the MH format's
# 0.1 mm step, through the linkage's gain from stroke to tip (about 10 on
# the reference machine), is 0.5 mm; twice that.
FRAME_TOL = 1e-3
STEP_MM = {"mh-j1939": 0.1, "e-canopen": 0.005}  # Position's factor in each DBC
# The generator's samples at 0.01 mm, the step of bucketd's own Stroke: the
# MH format (0.1 mm) then quantises them coarser, as on a machine.
QUANT = "1e-5"


def family(n=3, seed=13):
	"""(family, seed, zeros in mm, extra keys) for n random members."""
	rng = random.Random(seed)
	out = []
	for fam in ("mh-j1939", "e-canopen"):
		for _ in range(n):
			# a zero is a reading, so a whole number of the sensor's steps
			step = STEP_MM[fam]
			zeros = [round(round(rng.uniform(1.0, 90.0) / step) * step, 6) for _ in range(3)]
			out.append((fam, rng.randrange(1, 10000), rng.choice(["normal", "pin-error"]), zeros))
	return out


def inputs_section(fam, zeros):
	"""The worked example's [inputs], its DBC by absolute path, with these
	zeros; the CANopen bucket sensor counts from the extended end."""
	ex = os.path.join(ROOT, "dbc", "sensors", f"temposonics-{fam}.ini.example")
	lines = []
	for line in open(ex, encoding="utf-8"):
		key = line.split("=")[0].strip()
		if key == "dbc":
			line = f"dbc = {os.path.join(ROOT, 'dbc', 'sensors', f'temposonics-{fam}.dbc')}\n"
		elif key.endswith("_zero"):
			continue
		lines.append(line)
	for cyl, z in zip(("boom", "stick", "bucket"), zeros):
		if fam == "e-canopen" and cyl == "bucket":
			# reading at full retraction; it falls as the cylinder extends
			lines.append(f"bucket_zero = {3000.0 + z}\nbucket_scale = -0.001\n")
		else:
			lines.append(f"{cyl}_zero = {z}\n")
	return "".join(lines)


def run(args):
	r = subprocess.run(args, capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	return r


def replay(log, cfg, out):
	with open(out, "w", encoding="ascii") as f:
		r = subprocess.run([BUCKETD, "--replay", log, "-c", cfg, "-q"], stdout=f, stderr=subprocess.PIPE,
				   text=True)
	assert r.returncode == 0, r.stderr
	return compare.Outputs.from_log(out)


@pytest.fixture(scope="module")
def built():
	assert os.access(BUCKETD, os.X_OK), "build/bucketd missing: run make first"


@pytest.mark.parametrize("fam,seed,scenario,zeros", family())
def test_foreign_format_tracks_as_own(tmp_path, built, fam, seed, scenario, zeros):
	cfg = tmp_path / "foreign.ini"
	cfg.write_text(open(REF, encoding="utf-8").read() + "\n" + inputs_section(fam, zeros))
	run([BUCKETD, "--check-config", "-c", str(cfg)])
	faults = ["--bad-dlc", "stick:2:0.2:4", "--dropout", "bucket:5:0.1"]
	if fam == "mh-j1939":
		faults += ["--sensor-fault", "boom:7:0.3:3"]
	common = ["--scenario", scenario, "--duration", "8", "--seed", str(seed), "--quant", QUANT, *faults]
	own, foreign = str(tmp_path / "own.log"), str(tmp_path / "foreign.log")
	run([TRACEGEN, "--config", REF, *common, "-o", own])
	run([TRACEGEN, "--config", str(cfg), "--inputs", str(cfg), *common, "-o", foreign])
	truth = trace.read_truth(str(tmp_path / "own.truth.csv"))

	o_own = replay(own, REF, str(tmp_path / "own.out"))
	o_for = replay(foreign, str(cfg), str(tmp_path / "foreign.out"))
	e_own = compare.tip_errors(o_own, truth, valid_only=False)
	e_for = compare.tip_errors(o_for, truth, valid_only=False)

	# frame for frame: the same ticks and the same flags
	assert np.array_equal(e_own["t"], e_for["t"])
	t_own, t_for = o_own.table("BucketTip"), o_for.table("BucketTip")
	for flag in ("Valid", "Distorted", "Stale"):
		assert np.array_equal(t_own[flag], t_for[flag]), flag
	# valid and fresh: a stale frame holds a sample on purpose (its error
	# is the fault's, not the format's)
	valid = (e_own["valid"] == 1) & (t_own["Stale"][np.isin(t_own["t"], e_own["t"])] == 0)
	assert valid.sum() > 0.8 * len(valid)
	rms_own = float(np.sqrt(np.mean(e_own["err"][valid] ** 2)))
	rms_for = float(np.sqrt(np.mean(e_for["err"][valid] ** 2)))
	apart = np.hypot(e_own["x"] - e_for["x"], e_own["y"] - e_for["y"])[valid]
	print(f"{fam} seed {seed} {scenario}: tip RMS own {rms_own * 1e3:.3f} mm, "
	      f"foreign {rms_for * 1e3:.3f} mm, max apart {apart.max() * 1e3:.3f} mm")
	assert abs(rms_own - rms_for) <= RMS_TOL
	assert apart.max() <= FRAME_TOL

	# the same faults, counted alike
	c_own, c_for = o_own.table("TrackerCounters"), o_for.table("TrackerCounters")
	for sig in ("BadDlc", "OutOfRange", "TooFast", "SensorFault", "UnknownId"):
		assert c_own[sig][-1] == c_for[sig][-1], sig
	assert c_for["BadDlc"][-1] > 0
	if fam == "mh-j1939":
		assert c_for["SensorFault"][-1] > 0


def test_decode_tool_names_mapped_signals(built):
	"""bucketd-decode -c shows a mapped frame by its DBC names and as
	bucketd reads it (docs/sensors.md's example), a not-available raw value
	as the fault it is; --dbc decodes a DBC's messages by identifier."""
	decode = os.path.join(ROOT, "build", "bucketd-decode")
	cfg = os.path.join(ROOT, "tests", "traces", "mh-j1939.ini")
	log = ("(1700000000.000000) can0 18FF0081#39300000000000FF\n"
	       "(1700000000.001000) can0 18FF0081#00FF0000000000FF\n"
	       "(1700000000.002000) can0 0CFF0082#39300000000500FF\n")
	r = subprocess.run([decode, "-c", cfg, "-"], input=log, capture_output=True, text=True, check=True)
	out = r.stdout.splitlines()
	assert out[0].endswith(":: MH_Boom.Position=1234.5 mm, MH_Boom.ErrorCode=0 -> boom=1.209500 m")
	assert out[1].endswith("-> boom: sensor_fault")
	assert out[2].endswith("MH_Stick.ErrorCode=5 -> stick: sensor_fault")  # any priority (pgn_sa)
	dbc = os.path.join(ROOT, "dbc", "sensors", "temposonics-e-canopen.dbc")
	r = subprocess.run([decode, "--dbc", dbc, "-"], input="(1.000000) can0 181#E09304000000\n",
			   capture_output=True, text=True, check=True)
	assert r.stdout.strip().endswith(":: E_Boom_TPDO1.Position=1500 mm, E_Boom_TPDO1.Velocity=0 mm/s")


def level_tip(r, h, pitch, roll, swing):
	"""docs/bus.md, "Chassis tilt", written out again."""
	vx = r * np.cos(pitch) - h * np.cos(roll) * np.sin(pitch)
	vy = -h * np.sin(roll)
	vz = r * np.sin(pitch) + h * np.cos(roll) * np.cos(pitch)
	return vx * np.cos(swing) - vy * np.sin(swing), vx * np.sin(swing) + vy * np.cos(swing), vz


def tilt_config(tmp_path):
	"""An MH cylinder set, bucketd's Swing and a J1939 slope sensor (SSI,
	dbc/sensors/j1939-slope-sensor.dbc) merged into one DBC as an integrator
	would, and its configuration (checked)."""
	import cantools
	db = cantools.database.load_file(os.path.join(ROOT, "dbc", "sensors", "temposonics-mh-j1939.dbc"))
	db.add_dbc_file(os.path.join(ROOT, "dbc", "sensors", "j1939-slope-sensor.dbc"))
	own = cantools.database.load_file(os.path.join(ROOT, "dbc", "bucketd.dbc"))
	db.messages.append(own.get_message_by_name("Swing"))
	db.refresh()
	cantools.database.dump_file(db, str(tmp_path / "machine.dbc"))
	cfg = tmp_path / "tilt.ini"
	cfg.write_text(open(REF, encoding="utf-8").read() + "\n" + inputs_section("mh-j1939", [25.0] * 3)
		       .replace(os.path.join(ROOT, "dbc", "sensors", "temposonics-mh-j1939.dbc"), "machine.dbc") +
		       "swing = Swing.SwingAngle\nswing_status = Swing.SensorStatus\n"
		       "pitch = SSI.PitchAngle\npitch_status = SSI.PitchAngleFigureOfMerit\npitch_match = pgn_sa\n"
		       "roll = SSI.RollAngle\nroll_status = SSI.RollAngleFigureOfMerit\nroll_match = pgn_sa\n")
	run([BUCKETD, "--check-config", "-c", str(cfg)])
	return cfg


@pytest.mark.parametrize("pitch_deg,roll_deg", [(4.0, -2.5), (-6.0, 3.0)])
def test_tilt_through_slope_sensor(tmp_path, built, pitch_deg, roll_deg):
	"""tilt_config()'s machine: BucketTip3D is levelled (TiltApplied 1) and
	its height agrees with the generator's truth levelled by the documented
	convention."""
	cfg = tilt_config(tmp_path)
	log = str(tmp_path / "tilt.log")
	run([TRACEGEN, "--config", str(cfg), "--inputs", str(cfg), "--scenario", "swing", "--duration", "6",
	     "--seed", "21", "--swing", f"--tilt={pitch_deg},{roll_deg}", "-o", log])
	truth = trace.read_truth(str(tmp_path / "tilt.truth.csv"))
	o = replay(log, str(cfg), str(tmp_path / "tilt.out"))
	t3 = o.table("BucketTip3D")
	assert len(t3["t"]) > 1000
	ok = (t3["Valid"] == 1) & (t3["Stale"] == 0)
	assert ok.mean() > 0.9 and np.all(t3["TiltApplied"][t3["Valid"] == 1] == 1)
	t = t3["t"][ok]
	m = load_machine_ini()
	r = m["ahead"] + np.interp(t, truth["time"], truth["tip_x"])
	h = m["height"] + np.interp(t, truth["time"], truth["tip_y"])
	sw = np.interp(t, truth["time"], np.unwrap(truth["swing_angle"]))
	x, y, z = level_tip(r, h, np.radians(pitch_deg), np.radians(roll_deg), sw)
	err = np.sqrt((t3["TipX3D"][ok] - x) ** 2 + (t3["TipY3D"][ok] - y) ** 2 + (t3["TipZ3D"][ok] - z) ** 2)
	zerr = np.abs(t3["TipZ3D"][ok] - z)
	flat = np.abs(t3["TipZ3D"][ok] - h)
	print(f"tilt {pitch_deg}/{roll_deg} deg: 3-D tip RMS {np.sqrt(np.mean(err ** 2)) * 1e3:.1f} mm, "
	      f"height RMS {np.sqrt(np.mean(zerr ** 2)) * 1e3:.1f} mm; the level height would be off by "
	      f"{np.sqrt(np.mean(flat ** 2)) * 1e3:.0f} mm")
	# the 2-D tip's own error (a held sample, the tracker) through the
	# rotation, plus the 1 mm steps of BucketTip3D
	tip = compare.tip_errors(o, truth)
	lim = 2.0 * float(np.sqrt(np.mean(tip["err"] ** 2))) + 0.002
	assert np.sqrt(np.mean(err ** 2)) <= lim
	assert np.sqrt(np.mean(flat ** 2)) > 10 * lim  # the tilt is not a detail


def test_tilt_after_clock_step_back(tmp_path, built):
	"""issue 23: 10 s at tilt 0/0, then a log stamped 50 s earlier at pitch
	10 deg, roll 5 deg (the recording's clock stepped back; replay restarts
	its virtual clock). The step forgets every sample, the tilt with the
	rest, and re-seeds: from the second log's first BucketTip3D on, every
	one is the frame the second log alone gives at that tick. (Before the
	fix the old tilt stayed, stamped 50 s ahead and so "fresh": the new
	tilt samples were refused as older, and the tip was Valid, TiltApplied
	and metres off.)"""
	cfg = tilt_config(tmp_path)
	t0 = 1765584050
	logs = []
	for name, start, tilt, seed in (("a", t0, "0,0", 21), ("b", t0 - 50, "10,5", 22)):
		logs.append(str(tmp_path / f"{name}.log"))
		run([TRACEGEN, "--config", str(cfg), "--inputs", str(cfg), "--scenario", "swing", "--duration", "10",
		     "--seed", str(seed), "--swing", f"--tilt={tilt}", "--start-time", str(start), "-o", logs[-1]])
	joined = str(tmp_path / "joined.log")
	with open(joined, "w", encoding="ascii") as f:
		for log in logs:
			f.write(open(log, encoding="ascii").read())
	both = replay(joined, str(cfg), str(tmp_path / "joined.out"))
	alone = replay(logs[1], str(cfg), str(tmp_path / "b.out"))
	t3, t3b = both.table("BucketTip3D"), alone.table("BucketTip3D")
	assert len(t3b["t"]) > 1000 and t3b["Valid"][-1] == 1 and t3b["TiltApplied"][-1] == 1
	after = t3["t"] < t0  # the second log's ticks
	assert after.sum() >= len(t3b["t"])
	at = {round(t, 6): i for i, t in enumerate(t3["t"]) if t < t0}
	same = 0
	for i, t in enumerate(t3b["t"]):
		j = at.get(round(t, 6))
		assert j is not None, f"no BucketTip3D at {t:.6f} after the step"
		for sig in ("Valid", "Stale", "TiltApplied", "TipX3D", "TipY3D", "TipZ3D"):
			assert t3[sig][j] == t3b[sig][i], f"{sig} at {t:.6f}: {t3[sig][j]} after the step, {t3b[sig][i]} alone"
		same += 1
	print(f"{same} BucketTip3D frames after the step, each the second log's own")


def load_machine_ini():
	from bucketsim.geometry import load_machine
	m = load_machine(REF)
	return {"ahead": m.boom_foot_ahead_of_swing, "height": m.boom_foot_height}


def test_one_signal_two_inputs_refused(tmp_path, built):
	"""--check-config refuses a mapping that gives one signal to two
	inputs, naming the line and both inputs (issue 23, item 4)."""
	section = inputs_section("mh-j1939", [25.0, 25.0, 25.0]).replace(
		"stick = MH_Stick.Position", "stick = MH_Boom.Position").replace(
		"stick_status = MH_Stick.ErrorCode", "stick_status = MH_Boom.ErrorCode")
	cfg = tmp_path / "twice.ini"
	cfg.write_text(open(REF, encoding="utf-8").read() + "\n" + section)
	r = subprocess.run([BUCKETD, "--check-config", "-c", str(cfg)], capture_output=True, text=True)
	out = r.stdout + r.stderr
	assert r.returncode != 0
	assert "[inputs] stick: MH_Boom.Position is already boom's signal (line " in out, out
	assert str(cfg) in out


def test_status_ok_with_a_factor(tmp_path, built):
	"""A health signal with factor 0.1 and status_ok = 0.3 (raw 3, whose
	physical value is 0.30000000000000004) is healthy at raw 3: the
	replay of a normal cycle counts no sensor fault and tracks as the
	same cycle with ErrorCode 0 does (issue 23, item 5)."""
	dbc_src = os.path.join(ROOT, "dbc", "sensors", "temposonics-mh-j1939.dbc")
	text = open(dbc_src, encoding="utf-8").read()
	assert text.count('SG_ ErrorCode : 40|8@1+ (1,0)') == 3
	dbc = tmp_path / "factor.dbc"
	dbc.write_text(text.replace('SG_ ErrorCode : 40|8@1+ (1,0)', 'SG_ ErrorCode : 40|8@1+ (0.1,0)'))
	section = inputs_section("mh-j1939", [25.0, 25.0, 25.0])
	plain = tmp_path / "plain.ini"
	plain.write_text(open(REF, encoding="utf-8").read() + "\n" + section)
	cfg = tmp_path / "factor.ini"
	section = section.replace(f"dbc = {dbc_src}", f"dbc = {dbc}").replace("_status_ok = 0", "_status_ok = 0.3")
	cfg.write_text(open(REF, encoding="utf-8").read() + "\n" + section)
	log = tmp_path / "plain.log"
	run([TRACEGEN, "--config", str(plain), "--inputs", str(plain), "--scenario", "normal",
	     "--duration", "3", "--seed", "5", "--quant", QUANT, "-o", str(log)])
	lines, changed = [], 0
	for line in open(log, encoding="ascii"):
		f = line.split()
		if len(f) == 3 and f[2][:8] in ("18FF0081", "18FF0082", "18FF0083"):
			fid, data = f[2].split("#")
			assert data[10:12] == "00"
			f[2] = f"{fid}#{data[:10]}03{data[12:]}"
			line, changed = " ".join(f) + "\n", changed + 1
		lines.append(line)
	assert changed > 100
	shifted = tmp_path / "status3.log"
	shifted.write_text("".join(lines))
	o_plain = replay(str(log), str(plain), str(tmp_path / "plain.out"))
	o_fac = replay(str(shifted), str(cfg), str(tmp_path / "factor.out"))
	c, c_plain = o_fac.table("TrackerCounters"), o_plain.table("TrackerCounters")
	assert c["SensorFault"][-1] == 0
	for sig in ("BadDlc", "OutOfRange", "TooFast", "SensorFault", "UnknownId"):
		assert np.array_equal(c[sig], c_plain[sig]), sig
	t_plain, t_fac = o_plain.table("BucketTip"), o_fac.table("BucketTip")
	assert np.array_equal(t_plain["Valid"], t_fac["Valid"]) and t_fac["Valid"].sum() > 0


def test_multiplexed_sensor_tracks_as_own(tmp_path, built):
	"""Three cylinders multiplexed onto one identifier (tests/dbc/
	multiplexed.dbc: the multiplexor Which, pages 1-3): each input reads
	only its page's frames, and the replay tracks as the same cycle in
	bucketd's own frames does, frame for frame (issue 26, item 2)."""
	dbc = os.path.join(ROOT, "tests", "dbc", "multiplexed.dbc")
	cfg = tmp_path / "mux.ini"
	cfg.write_text(open(REF, encoding="utf-8").read() + "\n[inputs]\n"
		       f"dbc = {dbc}\nboom = CylinderPages.Boom\nboom_zero = 20\n"
		       "stick = CylinderPages.Stick\nstick_zero = 20\n"
		       "bucket = CylinderPages.Bucket\nbucket_zero = 20\n")
	r = run([BUCKETD, "--check-config", "-c", str(cfg)])
	assert "when Which = 2" in r.stdout + r.stderr
	common = ["--scenario", "normal", "--duration", "6", "--seed", "26", "--quant", QUANT]
	own, mux = str(tmp_path / "own.log"), str(tmp_path / "mux.log")
	run([TRACEGEN, "--config", REF, *common, "-o", own])
	run([TRACEGEN, "--config", str(cfg), "--inputs", str(cfg), *common, "-o", mux])
	pages = {line.split("#")[1][:2] for line in open(mux, encoding="ascii") if "18FF1101#" in line}
	assert pages == {"01", "02", "03"}
	truth = trace.read_truth(str(tmp_path / "own.truth.csv"))
	o_own = replay(own, REF, str(tmp_path / "own.out"))
	o_mux = replay(mux, str(cfg), str(tmp_path / "mux.out"))
	e_own = compare.tip_errors(o_own, truth, valid_only=False)
	e_mux = compare.tip_errors(o_mux, truth, valid_only=False)
	assert np.array_equal(e_own["t"], e_mux["t"])
	t_own, t_mux = o_own.table("BucketTip"), o_mux.table("BucketTip")
	for flag in ("Valid", "Distorted", "Stale"):
		assert np.array_equal(t_own[flag], t_mux[flag]), flag
	valid = e_own["valid"] == 1
	assert valid.sum() > 0.8 * len(valid)
	rms_own = float(np.sqrt(np.mean(e_own["err"][valid] ** 2)))
	rms_mux = float(np.sqrt(np.mean(e_mux["err"][valid] ** 2)))
	assert abs(rms_own - rms_mux) <= RMS_TOL
	c = o_mux.table("TrackerCounters")
	for sig in ("BadDlc", "OutOfRange", "TooFast", "SensorFault", "UnknownId"):
		assert c[sig][-1] == o_own.table("TrackerCounters")[sig][-1], sig
