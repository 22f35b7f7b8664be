"""Traces from the harness's generator, runs of the real bucketd binary.

Nothing here models the tracker: a run is `bucketd --replay` on a trace
the generator wrote (tools/tracegen's command line, called in-process),
and every number comes from bucketd's output frames. Traces and outputs
go to a work directory under names that spell out how they were made,
so a reader can replay any one of them by hand.
"""

import json
import os
import subprocess
from concurrent.futures import ProcessPoolExecutor

from bucketsim import ini

from . import decode, metrics

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_BUCKETD = os.path.join(ROOT, "build", "bucketd")
DEFAULT_CONFIG = os.path.join(ROOT, "etc", "reference-machine.ini")
# The second front the figures evaluate: the reference backhoe.
BACKHOE_CONFIG = os.path.join(ROOT, "etc", "reference-backhoe.ini")
DEFAULT_DBC = os.path.join(ROOT, "dbc", "bucketd.dbc")


class Jobs:
	"""A process pool with a dictionary of futures by key."""

	def __init__(self, n):
		self.pool = ProcessPoolExecutor(max(1, n))

	def close(self):
		self.pool.shutdown()

	def __enter__(self):
		return self

	def __exit__(self, *exc):
		self.pool.shutdown(wait=exc[0] is None, cancel_futures=exc[0] is not None)

	def map(self, fn, jobs):
		"""{key: fn(*args)} for jobs {key: args}, run in the pool."""
		fut = {k: self.pool.submit(fn, *a) for k, a in jobs.items()}
		try:
			return {k: f.result() for k, f in fut.items()}
		except BaseException:
			# One failed run fails the lot: do not wait for the rest.
			self.pool.shutdown(wait=False, cancel_futures=True)
			raise


class Env:
	"""Where things are: the binary, the configuration, the DBC, the work
	directory. Picklable, so worker processes get a copy."""

	def __init__(self, work, bucketd=DEFAULT_BUCKETD, config=DEFAULT_CONFIG, dbc=DEFAULT_DBC):
		self.work = os.path.abspath(work)
		self.bucketd = os.path.abspath(bucketd)
		self.config = os.path.abspath(config)
		self.dbc = os.path.abspath(dbc)
		os.makedirs(os.path.join(self.work, "traces"), exist_ok=True)
		os.makedirs(os.path.join(self.work, "runs"), exist_ok=True)
		os.makedirs(os.path.join(self.work, "configs"), exist_ok=True)


def tracegen(args):
	"""tools/tracegen ARGS, in this process: the generator's own command
	line (bucketsim.cli.main), without a Python start-up per trace."""
	import contextlib
	import io

	from bucketsim import cli
	err = io.StringIO()
	with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
		rc = cli.main([str(a) for a in args])
	if rc != 0:
		raise RuntimeError(f"tracegen {' '.join(map(str, args))}: exit {rc}\n{err.getvalue().strip()}")


def trace_path(env, scenario, seed, duration=None, rate=None):
	d = f"-d{duration:g}" if duration else ""
	base = f"{scenario}-s{seed}{d}"
	if rate:
		base += f"-r{rate:g}"
	return os.path.join(env.work, "traces", base + ".log")


def make_trace(env, scenario, seed, duration=None, config=None, machine=None):
	"""Generate (once) a 200 Hz trace of a preset on the configuration
	(or config, whose traces are named after machine); returns its path."""
	out = trace_path(env, f"{machine}-{scenario}" if machine else scenario, seed, duration)
	if not os.path.exists(out) or not os.path.exists(out[:-4] + ".truth.csv"):
		args = ["--config", config or env.config, "--scenario", scenario, "--seed", seed, "-o", out]
		if duration:
			args += ["--duration", f"{duration:g}"]
		tracegen(args)
	return out


def make_subsampled(env, src, scenario, seed, duration, rate):
	"""The trace src with each sensor's frames thinned to rate Hz (the
	generator's --subsample); same truth, same noise draws."""
	out = trace_path(env, scenario, seed, duration, rate)
	if not os.path.exists(out) or not os.path.exists(out[:-4] + ".truth.csv"):
		tracegen(["--subsample", src, "--rate", f"{rate:g}", "-o", out])
	return out


def trace_truth(trace):
	"""The truth CSV the generator wrote beside `trace` (metrics.read_truth())."""
	return metrics.read_truth(trace[:-4] + ".truth.csv")


def trace_meta(trace):
	"""The generator's meta JSON beside `trace`: its draw ("family": the
	member's noise, speeds, ...)."""
	with open(trace[:-4] + ".meta.json", encoding="utf-8") as f:
		return json.load(f)


def make_family_trace(env, machine, config, place, seed):
	"""Generate (once) member `seed` of the evaluation family at `place`
	on the machine whose configuration is `config`; returns its path."""
	out = os.path.join(env.work, "traces", f"family-{machine}-{place}-s{seed}.log")
	if not os.path.exists(out) or not os.path.exists(out[:-4] + ".truth.csv"):
		tracegen(["--config", config, "--family", place, "--seed", seed, "-o", out])
	return out


def machine_config(env, name, text):
	"""Write a machine configuration (a family.variant() text) to the work
	directory and have bucketd validate it (--check-config); returns the
	path. A variant that bucketd refuses stops the figures."""
	path = os.path.join(env.work, "configs", f"machine-{name}.ini")
	with open(path, "w", encoding="utf-8") as f:
		f.write(text)
	r = subprocess.run([env.bucketd, "--check-config", "-c", path], capture_output=True, text=True)
	if r.returncode != 0:
		raise RuntimeError(f"{path}: bucketd --check-config refused it:\n{(r.stdout + r.stderr).strip()}")
	return path


def config_for_rate(env, rate):
	"""The configuration with [sensors] staleness scaled to the sensor
	period. At 200 Hz a sensor is stale after 0.05 s (10 periods); at
	10 Hz every sample is 0.1 s apart, so the default would flag every
	output stale. Past 2.5 periods is stale here, 5 periods invalid,
	never less than the configuration's defaults."""
	stale = max(0.05, 2.5 / rate)
	invalid = max(0.25, 5.0 / rate)
	return derived_config(env, f"rate{rate:g}",
			      {"sensors": {"stale_after": f"{stale:g}", "invalid_after": f"{invalid:g}"}})


def derived_config(env, name, sections, base=None):
	"""The configuration (or base) with the given keys set, as
	ini.with_keys does it (sections = {"tracker": {"smoothing_window":
	"0.04"}, ...}), written to the work directory; the result is
	validated by bucketd like any configuration."""
	with open(base or env.config, "r", encoding="utf-8") as f:
		text = ini.with_keys(f.read(), sections)
	path = os.path.join(env.work, "configs", name + ".ini")
	tmp = path + f".{os.getpid()}"
	with open(tmp, "w", encoding="utf-8") as f:
		f.write(text)
	os.replace(tmp, path)
	return path


_LAYOUT = {}


def _layout(dbc):
	if dbc not in _LAYOUT:
		_LAYOUT[dbc] = decode.Layout(dbc)
	return _LAYOUT[dbc]


_INPUTS = {}


def _inputs(lay, trace):
	"""Truth and sensor times of a trace, read once per process: each
	trace is replayed many times."""
	if trace not in _INPUTS:
		_INPUTS.clear()
		_INPUTS[trace] = (trace_truth(trace), decode.sensor_times(lay, trace))
	return _INPUTS[trace]


def option_args(opts):
	"""bucketd command-line overrides from a dict such as
	{"algorithm": "robust", "output": "deformed", "alpha": 1e-3}."""
	args = []
	for k in ("algorithm", "output", "sigma_threshold", "alpha", "beta", "newton_iterations"):
		if k in opts:
			v = opts[k]
			args += ["--" + k.replace("_", "-"), v if isinstance(v, str) else f"{v:.6g}"]
	return args


def run(env, trace, opts, rate=200.0, config=None, series=False, sigma_t=None):
	"""Replay trace through bucketd with opts at tick rate `rate`; every
	output and status frame on every tick. Returns metrics.compare()'s
	dict, with the singular-stretch measures when sigma_t (the threshold
	they are judged by) is given, and the decoded outputs under "out"
	when series is set."""
	cfg = config or env.config
	tag = "_".join(f"{k}={v}" for k, v in sorted(opts.items()))
	name = f"{os.path.basename(trace)[:-4]}__{tag}__rate{rate:g}__{os.path.basename(cfg)[:-4]}.log"
	out = os.path.join(env.work, "runs", name)
	cmd = [env.bucketd, "--replay", trace, "-c", cfg, "-q",
	       "--rate", f"{rate:g}", "--output-rate", f"{rate:g}", "--status-rate", f"{rate:g}"]
	cmd += option_args(opts)
	if not os.path.exists(out):
		tmp = out + f".{os.getpid()}"
		with open(tmp, "w") as f:
			r = subprocess.run(cmd, stdout=f, stderr=subprocess.PIPE, text=True)
		if r.returncode != 0:
			os.unlink(tmp)
			raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr.strip()}")
		os.replace(tmp, out)
	lay = _layout(env.dbc)
	o = decode.decode_outputs(lay, out)
	truth, sensor_t = _inputs(lay, trace)
	res = metrics.compare(o, truth, sensor_t, rate, sigma_t)
	# relative to the repository, not to where make figures was started
	res["command"] = " ".join(os.path.relpath(c, ROOT) if os.path.isabs(c) else c for c in cmd)
	if series:
		res["out"] = o
		res["truth"] = truth
	else:
		del res["t"], res["err"]
	return res
