"""tools/tracegen: generate a synthetic bucketd CAN trace and its truth."""

import argparse
import json
import os
import sys

import numpy as np

from . import family, scenarios, trace
from .foreign import InputMap
from .geometry import load_machine
from .sensors import FAULT_KINDS, SensorModel, Fault


def _parser():
	p = argparse.ArgumentParser(
		prog="tracegen",
		description="Generate dig-cycle CAN traces for bucketd with their ground truth. "
		"Writes OUT (candump .log, or ASC/BLF), OUT.truth.csv and OUT.meta.json "
		"(OUT without its extension).",
		epilog="Fault specs are SENSOR:START:DURATION[:VALUE], sensor boom|stick|bucket, "
		"times in s from the start of the trace; VALUE is the glitch offset (m), the "
		"out-of-range excess (m), the wrong DLC, or the SensorStatus code. "
		"Example: tools/tracegen --config etc/reference-machine.ini --scenario toggle "
		"--duration 35 --seed 1 -o /tmp/toggle.log")
	p.add_argument("--config", default=os.path.join(trace.REPO, "etc", "reference-machine.ini"),
		       help="machine INI (default etc/reference-machine.ini)")
	p.add_argument("--dbc", default=None, help="DBC (default dbc/bucketd.dbc)")
	p.add_argument("--inputs", metavar="INI", default=None,
		       help="encode the sensor frames through the [inputs] section of this bucketd "
		       "configuration (its DBC, signals, zero and scale) instead of bucketd's own messages")
	p.add_argument("--tilt", metavar="PITCH,ROLL", default=None,
		       help="a constant chassis tilt in degrees (pitch front up +, roll right side "
		       "down +), sent through the pitch and roll of --inputs")
	p.add_argument("--scenario", default="normal", help="preset, see --list-scenarios (default normal)")
	p.add_argument("--list-scenarios", action="store_true",
		       help="list the presets, what each does on each front, and exit")
	p.add_argument("--family", choices=family.PLACES, default=None,
		       help="instead of a preset: member --seed of the randomized evaluation family that "
		       "approaches this place of the machine (bucket toggle on the curled or forward end, "
		       "stick stroke end); its length and stroke noise are drawn with it, unless "
		       "--duration or --noise are given")
	p.add_argument("--duration", type=float, default=None, help="seconds (default: the preset's)")
	p.add_argument("--seed", type=int, default=0, help="random seed (default 0); same seed, same bytes")
	p.add_argument("-o", "--output", help="output trace path")
	p.add_argument("--format", choices=sorted(trace.WRITERS), default=None,
		       help="trace format (default from the extension, else log)")
	p.add_argument("--channel", default="vcan0", help="channel name in the log (default vcan0)")
	p.add_argument("--start-time", type=float, default=trace.DEFAULT_START,
		       help="epoch seconds of the first sample (default %(default)s)")
	p.add_argument("--rate", type=float, default=None,
		       help="sensor rate in Hz (default: the config's rate_hz); issue 6 uses 10..200")
	p.add_argument("--truth-rate", type=float, default=None,
		       help="rate of the truth rows (default: the config's rate_hz)")
	p.add_argument("--noise", type=float, default=None,
		       help="stroke noise sigma, m (default 0.2 mm; a --family member draws its own)")
	p.add_argument("--quant", type=float, default=1e-4, help="stroke quantisation, m (default 0.1 mm)")
	p.add_argument("--jitter", type=float, default=1e-4, help="timing jitter sigma, s (default 0.1 ms)")
	p.add_argument("--pin-error", type=float, default=None,
		       help="truth pins differ from the config by up to this, m (default: the preset's)")
	p.add_argument("--swing", action="store_true", help="add the optional swing sensor")
	p.add_argument("--foreign-load", type=float, default=None,
		       help="foreign traffic as a fraction of the bitrate (default: the preset's)")
	p.add_argument("--bitrate", type=float, default=500000, help="for --foreign-load (default 500000)")
	for k in FAULT_KINDS:
		p.add_argument("--" + k, action="append", default=[], metavar="SPEC",
			       help=f"add a {k} fault (repeatable)")
	p.add_argument("--subsample", metavar="IN",
		       help="instead of generating: copy trace IN keeping each sensor's frames at --rate Hz")
	return p


def subsample(src, dst, rate, fmt=None):
	"""Decimate each sensor's frames to `rate` Hz: frame n of an
	identifier (counted from its first) is kept when floor(n * rate /
	source rate) steps up, so any ratio works and timing jitter cannot
	make it keep two frames in a row or skip one. The source rate of an
	identifier is taken from its median frame interval. Other frames
	(foreign traffic) pass unchanged."""
	import can
	from .trace import MESSAGES, SWING_MESSAGE, load_dbc
	db = load_dbc()
	ours = {db.get_message_by_name(n).frame_id for n in list(MESSAGES.values()) + [SWING_MESSAGE]}
	msgs = list(can.LogReader(src))
	times = {}
	for m in msgs:
		if m.arbitration_id in ours:
			times.setdefault(m.arbitration_id, []).append(m.timestamp)
	src_rate = {i: 1.0 / float(np.median(np.diff(t))) for i, t in times.items() if len(t) > 1}
	for i, r in src_rate.items():
		if rate > r * 1.001:
			raise ValueError(f"--rate {rate:g} is above the source rate {r:.4g} Hz of 0x{i:X}")
	count = {}
	kept = []
	for m in msgs:
		i = m.arbitration_id
		if i in src_rate:
			n = count.get(i, 0)
			count[i] = n + 1
			step = src_rate[i] / rate
			if abs(step - round(step)) < 0.01:
				# An integer ratio (200 -> 50 Hz): every round(step)-th frame.
				if n % round(step):
					continue
			elif n and np.floor(n / step + 1e-9) == np.floor((n - 1) / step + 1e-9):
				continue
		kept.append(m)
	trace.write_frames(dst, trace.frames_of(kept), fmt)
	for suffix in (".truth.csv", ".meta.json"):
		s = trace.sidecar(src, suffix)
		if os.path.exists(s):
			d = trace.sidecar(dst, suffix)
			if suffix == ".meta.json":
				meta = json.load(open(s, encoding="utf-8"))
				meta.update(sensor_rate_hz=rate, subsampled_from=os.path.basename(src),
					    trace=os.path.basename(dst))
				with open(d, "w", encoding="utf-8") as f:
					json.dump(meta, f, indent=1, sort_keys=True)
					f.write("\n")
			else:
				with open(s, "rb") as fi, open(d, "wb") as fo:
					fo.write(fi.read())
	return len(kept)


def _tilt(text):
	"""'5,-3' (degrees) -> (pitch, roll) in rad; None for none."""
	if text is None:
		return None
	try:
		p, r = (float(x) * np.pi / 180.0 for x in text.split(","))
	except ValueError:
		raise ValueError(f"--tilt {text!r}: expected PITCH,ROLL in degrees") from None
	return p, r


def list_scenarios(out=sys.stdout):
	"""Every preset with its length and what it does; under a preset whose
	cycles differ per front, one line per front."""
	print("Every preset runs on either front ([machine] front of --config); its cycles "
	      "are found from that machine's geometry.", file=out)
	for name, sc in scenarios.PRESETS.items():
		print(f"{name:18s} {sc.duration:6.0f} s  {sc.doc}", file=out)
		for front, note in sc.fronts.items():
			print(f"{'':29s}{front}: {note}", file=out)


def main(argv=None):
	args = _parser().parse_args(argv)
	if args.list_scenarios:
		list_scenarios()
		return 0
	if not args.output:
		print("tracegen: -o OUT is required", file=sys.stderr)
		return 2
	try:
		if args.subsample:
			if not args.rate:
				raise ValueError("--subsample needs --rate")
			n = subsample(args.subsample, args.output, args.rate, args.format)
			print(f"tracegen: {args.output}: {n} frames at {args.rate:g} Hz from {args.subsample}")
			return 0
		machine = load_machine(args.config)
		noise = 2e-4 if args.noise is None else args.noise
		if args.family:
			draw, path, duration = family.build(machine, args.family, args.seed)
			duration = args.duration or duration
			noise = draw["noise"] if args.noise is None else args.noise
			sc = scenarios.Scenario("family:" + args.family, "randomized evaluation family member "
						"(bucketsim.family)", duration=duration)
			truth_machine, faults = machine, []
		else:
			draw = None
			sc, truth_machine, path, faults, duration = scenarios.build(
				args.scenario, machine, args.duration, args.seed, args.pin_error)
		for k in FAULT_KINDS:
			for spec in getattr(args, k.replace("-", "_")):
				faults.append(Fault.parse(k, spec))
		sm = SensorModel(rate_hz=args.rate or machine.rate_hz, quant=args.quant, noise=noise,
				 jitter=args.jitter, faults=faults, seed=args.seed)
		load = sc.foreign_load if args.foreign_load is None else args.foreign_load
		meta = {"scenario": sc.name, "description": sc.describe(machine.front), "config": os.path.abspath(args.config),
			"pin_error_m": sc.pin_error if args.pin_error is None else args.pin_error}
		if args.inputs:
			meta["inputs"] = os.path.abspath(args.inputs)
		if draw:
			meta["family"] = draw
		tr = trace.generate(machine, path, sm, duration, args.seed, start=args.start_time,
				    truth_machine=truth_machine, swing=args.swing or sc.swing,
				    foreign_load=load, bitrate=args.bitrate, truth_rate=args.truth_rate,
				    db=trace.load_dbc(args.dbc), meta=meta,
				    inputs=InputMap(args.inputs) if args.inputs else None,
				    tilt=_tilt(args.tilt))
		out, tp, mp = trace.write_trace(args.output, tr, args.format, args.channel)
	except (ValueError, FileNotFoundError, OSError) as e:
		print(f"tracegen: {e}", file=sys.stderr)
		return 1
	nf = len(tr.frames[0])
	print(f"tracegen: {out}: {nf} frames, {duration:g} s, scenario {sc.name}, seed {args.seed}, "
	      f"min true sigma {tr.meta['min_true_sigma']:.4f}; truth {tp}")
	return 0
