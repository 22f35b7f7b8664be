"""Scenario presets: which cycles, which faults, which truth model.

Fault times are fractions of the trace's duration, so every preset works
with any --duration; each preset says what a tracker should show.
Every preset runs on either front ([machine] front of the configuration):
its cycles are found from that machine's geometry (cycle.py), and where
that makes a preset do something different per front, `fronts` says
what it does on each (FRONT_NOTES for the cycle kinds).
"""

import numpy as np

from .cycle import CYCLES, build_path
from .geometry import FRONT_PINS, geometry_of
from .sensors import Fault

# What each cycle kind does on each front (cycle.py), in the words of
# docs/model.md: the shovel's bucket toggle is the bucket cylinder in line
# with the bucket lever (z14 parallel to z15); a backhoe's is the bucket
# four-bar's dead point (link j-k in line with the bucket lever i-k).
FRONT_NOTES = {
	"normal": {
		"face_shovel": "crowds the stick out through the bank, hoists, curls the bucket back",
		"backhoe": "crowds the stick in toward the machine with the bucket curling under, "
			   "curls it full, hoists",
	},
	"toggle": {
		"face_shovel": "the curl at the top of the hoist runs the bucket to its toggle "
			       "(bucket cylinder in line with the bucket lever; a length maximum)",
		"backhoe": "the dump opens the bucket to the four-bar's dead point (link j-k in line "
			   "with the bucket lever i-k; on etc/reference-backhoe.ini a length minimum) "
			   "and holds it there 1.5 s (a backhoe whose dead point is on the curled end "
			   "curls into it)",
	},
	"stick-toggle": {
		"face_shovel": "the stroke end nearest a stick toggle (z9 parallel to z10), held "
			       "through the hoist",
		"backhoe": "the stroke end nearest a stick toggle (e on the line f-d), held through "
			   "the curl and the hoist",
	},
	"fast-dump": {
		"face_shovel": "the dump rolls the bucket forward",
		"backhoe": "the dump opens the bucket (not into the dead point)",
	},
}


class Scenario:
	def __init__(self, name, doc, cycles="normal", faults=(), pin_error=0.0, foreign_load=0.0,
		     swing=False, duration=60.0, mix=None, fronts=None):
		self.name = name
		self.doc = doc
		self.fronts = fronts or {}    # {front: what the preset does there}, where fronts differ
		self.cycles = cycles          # cycle kind, or a list of kinds in order
		self.faults = faults          # (kind, sensor, start fraction, duration s, value)
		self.pin_error = pin_error
		self.foreign_load = foreign_load
		self.swing = swing
		self.duration = duration
		self.mix = mix                # {kind: weight}: random sequence of cycles

	def cycle_kinds(self, n, rng):
		if self.mix:
			kinds = list(self.mix)
			w = np.array([self.mix[k] for k in kinds], float)
			seq = list(rng.choice(kinds, size=n, p=w / w.sum()))
			seq[0] = "normal"
			return seq
		if isinstance(self.cycles, (list, tuple)):
			seq = list(self.cycles)
			return (seq * (n // len(seq) + 1))[:n]
		return [self.cycles] * n

	def describe(self, front):
		"""What the preset does on `front`: its doc and that front's note."""
		note = self.fronts.get(front)
		return f"{self.doc}; {front}: {note}" if note else self.doc

	def make_faults(self, duration):
		return [Fault(k, s, frac * duration, d, v) for (k, s, frac, d, v) in self.faults]


_SINGLE = {
	# Fractions are distinct per sensor so that the combined presets never
	# overlap two faults on one sensor (a test must find each one).
	"dropout": [("dropout", "bucket", 0.10, 0.2, None), ("dropout", "stick", 0.55, 2.0, None)],
	"stuck": [("stuck", "boom", 0.15, 3.0, None)],
	"glitch": [("glitch", "boom", 0.35, 0, 0.05), ("glitch", "stick", 0.40, 0, 0.08),
		   ("glitch", "bucket", 0.45, 0, 0.05), ("glitch", "bucket", 0.85, 0, -0.1)],
	"out-of-range": [("out-of-range", "bucket", 0.25, 0.5, 0.05), ("out-of-range", "boom", 0.65, 0.1, 0.5)],
	"bad-dlc": [("bad-dlc", "stick", 0.30, 0.25, 6), ("bad-dlc", "boom", 0.70, 0.05, 0)],
	"sensor-fault": [("sensor-fault", "boom", 0.50, 0.5, 0x11), ("sensor-fault", "bucket", 0.75, 0.2, 0xFE)],
}

PRESETS = {}


def _notes(*kinds):
	"""{front: what these cycle kinds do there} from FRONT_NOTES."""
	return {f: "; ".join(FRONT_NOTES[k][f] for k in kinds) for f in FRONT_PINS}


def _add(s):
	PRESETS[s.name] = s


_add(Scenario("normal", "normal dig cycles of the machine's front (sigma stays well above sigma_t)",
	      fronts=_notes("normal")))
_add(Scenario("toggle", "every cycle takes the bucket into its toggle (true sigma reaches 0)",
	      cycles="toggle", duration=35.0, fronts=_notes("toggle")))
_add(Scenario("demo", "two cycles: a normal one, then one through the bucket toggle of `toggle`",
	      cycles=["normal", "toggle"], duration=62.0))
_add(Scenario("stick-toggle", "the crowd runs the stick to the end of its stroke next to a stick-cylinder toggle",
	      cycles="stick-toggle", duration=40.0, fronts=_notes("stick-toggle")))
_add(Scenario("pin-error", "normal cycles on a machine whose pins differ from the config by up to 5 mm",
	      pin_error=0.005))
_add(Scenario("toggle-pin-error", "the cycles of `toggle` with the 5 mm pin-error truth model",
	      cycles="toggle", pin_error=0.005, duration=35.0))
for _k, _f in _SINGLE.items():
	_add(Scenario(_k, f"normal cycles with {_k} faults: " +
		      "; ".join(f"{s} at {frac:.0%} of the run" + (f" for {d:g} s" if d else "")
				for (_, s, frac, d, _v) in _f),
		      faults=_f, duration=30.0))
_add(Scenario("fast-dump", "normal cycles whose dump drives the bucket cylinder at up to "
	      "1.8 m/s, above the default [sensors] max_speed (real motion, not glitches)",
	      cycles="fast-dump", duration=30.0, fronts=_notes("fast-dump")))
_add(Scenario("silent", "normal cycles; each sensor in turn falls silent for 0.2 s while the arm moves "
	      "(boom at 20 %, stick at 50 %, bucket at 80 % of the run)",
	      faults=[("dropout", "boom", 0.20, 0.2, None), ("dropout", "stick", 0.50, 0.2, None),
		      ("dropout", "bucket", 0.80, 0.2, None)], duration=30.0))
_add(Scenario("foreign", "normal cycles with foreign traffic at 60 % of a 500 kbit/s bus",
	      foreign_load=0.6, duration=30.0))
_add(Scenario("faults", "every sensor fault of the model in one run, and 20 % foreign traffic",
	      faults=[f for fs in _SINGLE.values() for f in fs], foreign_load=0.2, duration=40.0))
_add(Scenario("swing", "normal cycles with the optional swing sensor", swing=True))
_add(Scenario("hour", "one hour of mixed cycles (70 % normal, 20 % of `toggle`, 10 % of `stick-toggle`), "
	      "5 mm pin error, swing, 10 % foreign traffic, and every fault once per ~6 minutes",
	      mix={"normal": 0.7, "toggle": 0.2, "stick-toggle": 0.1}, pin_error=0.005,
	      foreign_load=0.1, swing=True, duration=3600.0,
	      faults=[(k, s, (frac + j) / 10.0, d, v) for j in range(10)
		      for fs in _SINGLE.values() for (k, s, frac, d, v) in fs]))


def build(name, machine, duration=None, seed=0, pin_error=None):
	"""(scenario, truth machine, path, faults, duration) for a preset."""
	if name not in PRESETS:
		raise ValueError(f"unknown scenario {name!r}; see --list-scenarios")
	sc = PRESETS[name]
	duration = float(duration if duration is not None else sc.duration)
	pe = sc.pin_error if pin_error is None else pin_error
	truth_machine = machine.perturbed(pe, seed) if pe > 0 else machine
	g = geometry_of(truth_machine)
	rng = np.random.default_rng([seed, 4])
	# Enough cycles to cover the duration: a cycle lasts at least 20 s.
	n = int(duration // 20) + 2
	kinds = sc.cycle_kinds(n, rng)
	cycles = [CYCLES[k](g) for k in kinds]
	path = build_path(g, cycles, rng)
	return sc, truth_machine, path, sc.make_faults(duration), duration
