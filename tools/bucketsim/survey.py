"""tools/surveygen: a synthetic calibration survey session for bucketd-calibrate.

A machine built off its drawing (every pin but a moved by up to
--pin-error, every sensor zero, the cylinder's retracted pin-to-pin
length, by up to --zero-error), put in N random still poses with
minimum-jerk moves between them. Writes, for OUT (a path without
extension):

  OUT.log         the session as bucketd's own sensor frames (candump -l),
                  or with --inputs INI encoded through INI's [inputs]
                  mapping as tools/tracegen --inputs does: the strokes the
                  perturbed machine's sensors report
  OUT.survey.csv  pose,start,end,point,x,y: each pose's still window in
                  the log's seconds and its surveyed points with Gaussian
                  noise of --survey-sd per coordinate
  OUT.truth.ini   the perturbed machine's true configuration (the nominal
                  file's text with its pins and retracted lengths replaced)
  OUT.meta.json   seed, errors, poses, true and nominal values
"""

import argparse
import csv
import json
import os
import re
import sys

import numpy as np

from . import trace
from .cycle import build_path
from .foreign import InputMap
from .geometry import CYLINDERS, Machine, geometry_of, load_machine
from .sensors import SensorModel

SURVEY_HEADER = ("pose", "start", "end", "point", "x", "y")


def perturbed(machine, pin_error, zero_error, seed):
	"""The machine as built: pins as Machine.perturbed() moves them (a
	stays, the frame's origin), each retracted length off by a distance
	uniform in [zero_error/2, zero_error] with a random sign."""
	m = machine.perturbed(pin_error, seed) if pin_error > 0 else machine
	rng = np.random.default_rng([seed, 11])
	dz = rng.uniform(0.5, 1.0, 3) * zero_error * rng.choice([-1.0, 1.0], 3)
	return Machine(machine.name + "+survey-truth", m.pins, machine.retracted + dz,
		       machine.stroke, machine.rate_hz, machine.boom_foot_height,
		       machine.boom_foot_ahead_of_swing, front=machine.front), dz


_PIN_LINE = re.compile(r"^(\s*)([a-z])(\s*=\s*)([^;#\r\n]*?)(\s*(?:[;#].*)?)$")
_CYL_LINE = re.compile(r"^(\s*)(boom|stick|bucket)_retracted(\s*=\s*)([^;#\r\n]*?)(\s*(?:[;#].*)?)$")


def config_text(nominal_path, machine):
	"""The text of nominal_path with machine's pins and retracted lengths."""
	out = []
	sec = None
	with open(nominal_path, encoding="utf-8") as f:
		for line in f.read().split("\n"):
			s = line.strip()
			if s.startswith("["):
				sec = s[1:s.index("]")].strip() if "]" in s else None
			m = _PIN_LINE.match(line) if sec == "pins" else None
			if m and m.group(2) in machine.pin_names:
				x, y = machine.pins[m.group(2)]
				line = f"{m.group(1)}{m.group(2)}{m.group(3)}{x:.6f}, {y:.6f}{m.group(5)}"
			m = _CYL_LINE.match(line) if sec == "cylinders" else None
			if m:
				r = machine.retracted[CYLINDERS.index(m.group(2))]
				line = f"{m.group(1)}{m.group(2)}_retracted{m.group(3)}{r:.6f}{m.group(5)}"
			out.append(line)
	return "\n".join(out)


def pose_fractions(n, rng, lo=0.05, hi=0.95):
	"""n poses as fractions of each joint's range, stratified (one per
	nth of each range, in random order) so that they spread."""
	u = np.empty((n, 3))
	for c in range(3):
		u[:, c] = (rng.permutation(n) + rng.uniform(0.0, 1.0, n)) / n
	return lo + (hi - lo) * u


def session(truth, n_poses, seed, survey_sd=0.002, points="t", hold=3.0, margin=0.5,
	    move=4.0, noise=2e-4, quant=1e-4, jitter=1e-4, start=trace.DEFAULT_START, db=None,
	    inputs=None):
	"""The trace (trace.Trace, sensors of the truth machine, encoded
	through inputs, a foreign.InputMap, when given) and the survey rows
	of a session of n_poses still poses."""
	if n_poses < 1:
		raise ValueError("--poses must be at least 1")
	if hold <= 2 * margin:
		raise ValueError("--hold must be longer than twice --margin")
	rng = np.random.default_rng([seed, 12])
	g = geometry_of(truth)
	u = pose_fractions(n_poses, rng)
	rows = [("start", 0.0, 0.5, 0.5, 0.5, 0.0)]
	for i in range(n_poses):
		rows.append(("move", move, u[i, 0], u[i, 1], u[i, 2], 0.0))
		rows.append(("still", hold, u[i, 0], u[i, 1], u[i, 2], 0.0))
	rows.append(("end", move, 0.5, 0.5, 0.5, 0.0))
	path = build_path(g, [rows], rng, vary=False)
	duration = path.duration
	sm = SensorModel(rate_hz=truth.rate_hz, quant=quant, noise=noise, jitter=jitter, seed=seed)
	tr = trace.generate(truth, path, sm, duration, seed, start=start, truth_machine=truth,
			    db=db or trace.load_dbc(), meta={"scenario": "survey"}, inputs=inputs)
	noise_rng = np.random.default_rng([seed, 13])
	survey = []
	poses = []
	for i in range(n_poses):
		t0 = path.kf[2 * i + 1].t + margin
		t1 = path.kf[2 * i + 2].t - margin
		b, s, k, _ = path.angles(np.array([0.5 * (t0 + t1)]))
		pins, _ = g.pose(b, s, k)
		L = g.lengths_of(pins)[0]
		name = f"p{i + 1:02d}"
		poses.append({"pose": name, "start": start + t0, "end": start + t1,
			      "strokes": [float(x) for x in L - truth.retracted]})
		for p in points:
			x, y = pins[p][0] + noise_rng.normal(0.0, survey_sd, 2)
			survey.append((name, f"{start + t0:.6f}", f"{start + t1:.6f}", p, f"{x:.6f}", f"{y:.6f}"))
	return tr, survey, poses


def write_survey(path, rows):
	with open(path, "w", newline="", encoding="utf-8") as f:
		w = csv.writer(f, lineterminator="\n")
		w.writerow(SURVEY_HEADER)
		w.writerows(rows)


def _parser():
	p = argparse.ArgumentParser(
		prog="surveygen",
		description="Generate a calibration survey session for bucketd-calibrate: a machine "
		"off its nominal configuration, N still poses, the candump log of its sensors and the "
		"surveyed points. Writes OUT.log, OUT.survey.csv, OUT.truth.ini and OUT.meta.json.",
		epilog="Example: tools/surveygen --config etc/reference-machine.ini --poses 20 "
		"--pin-error 0.005 --zero-error 0.005 --seed 1 -o /tmp/survey")
	p.add_argument("--config", default=os.path.join(trace.REPO, "etc", "reference-machine.ini"),
		       help="nominal machine INI (default etc/reference-machine.ini)")
	p.add_argument("--poses", type=int, default=20, help="still poses (default 20)")
	p.add_argument("--pin-error", type=float, default=0.005,
		       help="each pin but a is off by up to this, m (default 0.005)")
	p.add_argument("--zero-error", type=float, default=0.005,
		       help="each sensor zero (retracted length) is off by up to this, m (default 0.005)")
	p.add_argument("--survey-sd", type=float, default=0.002,
		       help="standard deviation of a surveyed coordinate, m (default 0.002)")
	p.add_argument("--points", default="t", help="points surveyed at each pose: t and pins b..l (default t)")
	p.add_argument("--hold", type=float, default=3.0, help="seconds the machine stands still per pose (default 3)")
	p.add_argument("--margin", type=float, default=0.5,
		       help="seconds of the hold left out at each end of the window (default 0.5)")
	p.add_argument("--inputs", metavar="INI", default=None,
		       help="encode the sensor frames through the [inputs] section of this bucketd "
		       "configuration (its DBC), as tools/tracegen --inputs does (default: bucketd's own frames)")
	p.add_argument("--seed", type=int, default=0, help="random seed (default 0); same seed, same bytes")
	p.add_argument("-o", "--output", required=True, help="output path without extension")
	return p


def main(argv=None):
	a = _parser().parse_args(argv)
	try:
		nominal = load_machine(a.config)
		bad = [p for p in a.points if p not in nominal.pin_names or p == "a"]
		if bad or not a.points:
			raise ValueError(f"--points {a.points!r}: t and pins b..{nominal.pin_names[-2]} only")
		if min(a.pin_error, a.zero_error) < 0 or a.survey_sd < 0:
			raise ValueError("errors and --survey-sd must be >= 0")
		truth, dz = perturbed(nominal, a.pin_error, a.zero_error, a.seed)
		tr, rows, poses = session(truth, a.poses, a.seed, a.survey_sd, a.points,
					  a.hold, a.margin, inputs=InputMap(a.inputs) if a.inputs else None)
		d = os.path.dirname(os.path.abspath(a.output))
		os.makedirs(d, exist_ok=True)
		log = a.output + ".log"
		trace.write_frames(log, tr.frames, "log")
		write_survey(a.output + ".survey.csv", rows)
		with open(a.output + ".truth.ini", "w", encoding="utf-8") as f:
			f.write(config_text(a.config, truth))
		meta = {"config": os.path.abspath(a.config), "seed": a.seed, "poses": poses,
			"pin_error_m": a.pin_error, "zero_error_m": a.zero_error, "survey_sd_m": a.survey_sd,
			"points": a.points, "zero_offsets_m": [float(x) for x in dz],
			"pins_truth": {p: [float(x) for x in truth.pins[p]] for p in truth.pin_names},
			"pins_nominal": {p: [float(x) for x in nominal.pins[p]] for p in nominal.pin_names},
			"retracted_truth": [float(x) for x in truth.retracted],
			"retracted_nominal": [float(x) for x in nominal.retracted],
			"duration_s": float(tr.meta["duration"]), "start": tr.meta["start"]}
		if a.inputs:
			meta["inputs"] = os.path.abspath(a.inputs)
		with open(a.output + ".meta.json", "w", encoding="utf-8") as f:
			json.dump(meta, f, indent=1, sort_keys=True)
			f.write("\n")
	except (ValueError, FileNotFoundError, OSError) as e:
		print(f"surveygen: {e}", file=sys.stderr)
		return 1
	print(f"surveygen: {log}: {len(tr.frames[0])} frames, {a.poses} poses, "
	      f"{tr.meta['duration']:.0f} s; survey {a.output}.survey.csv; truth {a.output}.truth.ini")
	return 0


if __name__ == "__main__":
	sys.exit(main())
