"""The traces the live suite plays, generated with tools/tracegen.

`python tests/live/traces.py` makes them all (tests/live/run.sh does so on
the host before it boots the guest, where numpy is slower); the tests
call ensure(), which regenerates a trace only when its recipe changed.
Short traces (20-40 s) keep the suite inside its ten minutes.
"""

import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
OUT = os.path.join(HERE, "out")
CONFIG = os.path.join(REPO, "etc", "reference-machine.ini")

# name: tracegen arguments (besides --config and -o)
TRACES = {
	"normal": ["--scenario", "normal", "--duration", "30", "--seed", "101"],
	"toggle": ["--scenario", "toggle", "--duration", "35", "--seed", "102"],
	"pin-error": ["--scenario", "pin-error", "--duration", "30", "--seed", "103"],
	"dropout": ["--scenario", "dropout", "--duration", "30", "--seed", "104"],
	"rejects": ["--scenario", "normal", "--duration", "24", "--seed", "105",
		    "--bad-dlc", "stick:4:0.25:6", "--bad-dlc", "boom:6:0.05:0",
		    "--out-of-range", "bucket:8:0.3:0.05", "--out-of-range", "boom:10:0.1:0.5",
		    "--sensor-fault", "boom:12:0.3:0x11", "--sensor-fault", "bucket:14:0.2:0xFE",
		    "--glitch", "boom:16:0:0.05", "--glitch", "stick:18:0:0.08",
		    "--glitch", "bucket:20:0:-0.1"],
	# 60 % of a 250 kbit/s bus: a high load for a real bus, and what a
	# python-can player keeps up with in the emulated guest (at 500 kbit/s,
	# 3,400 frames/s, it fell seconds behind)
	"foreign": ["--scenario", "foreign", "--duration", "20", "--seed", "106",
		    "--bitrate", "250000"],
	"linkdown": ["--scenario", "normal", "--duration", "24", "--seed", "107"],
	"sigterm": ["--scenario", "normal", "--duration", "10", "--seed", "108"],
	# the guest's CLOCK_REALTIME stepped back and forward (test_live_bus.py)
	"clockstep": ["--scenario", "normal", "--duration", "24", "--seed", "110"],
	# bucketd's outputs behind a one-frame queue and a shaper (test_live_bus.py)
	"txqueue": ["--scenario", "normal", "--duration", "24", "--seed", "111"],
	# the stick silent for 3 s at 4 s: DM1 appears and clears (test_live_j1939.py)
	"j1939": ["--scenario", "normal", "--duration", "12", "--seed", "112", "--dropout", "stick:4:3"],
	# the sensors' own J1939 frames (Temposonics MH), mapped by [inputs]
	"mh-j1939": ["--scenario", "normal", "--duration", "24", "--seed", "109",
		     "--sensor-fault", "boom:12:0.3:3"],
	# normal cycles of the reference backhoe (test_live.py)
	"backhoe-normal": ["--scenario", "normal", "--duration", "30", "--seed", "113"],
}

# A trace of another machine or recorded on another sensor set: its
# configuration (for the sensor set the regression trace's,
# tests/traces/NAME.ini, whose [inputs] DBC path is relative to it), for
# tracegen --config and for bucketd -c; INPUTS, those whose sensor frames
# tracegen encodes through that file's [inputs] (--inputs).
CONFIGS = {
	"mh-j1939": os.path.join(REPO, "tests", "traces", "mh-j1939.ini"),
	"backhoe-normal": os.path.join(REPO, "etc", "reference-backhoe.ini"),
}
INPUTS = {"mh-j1939"}


def path(name):
	return os.path.join(OUT, name + ".log")


def ensure(name):
	"""The trace `name`, generated if missing or made from other arguments."""
	args = TRACES[name]
	if name in INPUTS:
		args = ["--inputs", CONFIGS[name], *args]
	out = path(name)
	recipe = out + ".args"
	want = json.dumps(args)
	if os.path.exists(out) and os.path.exists(recipe) and open(recipe).read() == want:
		return out
	os.makedirs(OUT, exist_ok=True)
	r = subprocess.run([os.path.join(REPO, "tools", "tracegen"), "--config", CONFIGS.get(name, CONFIG),
			    "-o", out, *args],
			   capture_output=True, text=True)
	if r.returncode != 0:
		raise RuntimeError(f"tracegen {name}: {r.stderr.strip()}")
	with open(recipe, "w") as f:
		f.write(want)
	return out


if __name__ == "__main__":
	for n in (sys.argv[1:] or TRACES):
		print(ensure(n))
