#!/usr/bin/env python3
"""plot_demo.py - the body of `make demo` (tools/demo.sh runs it where
vcan0 is up): start bucketd on the bus, play a trace in real time, show
the decoded outputs as they arrive (a line every 0.5 s), then a summary
table and a PNG of the true and tracked tip paths.

The tip error is the one the live suite judges: each valid BucketTip
against the truth at the samples its tick used (tests/live/livebus.py),
so it shows what the tracker made of what it was given. How late the
bus delivered those samples (their age at the tick; an emulated bus on a
loaded host delivers some frames tens of ms late) is shown beside it,
not folded into it.

  plot_demo.py TRACE.log [--out DIR]        live, on vcan0
  plot_demo.py TRACE.log --replay [--out DIR]  through build/bucketd --replay
                                               (no bus; for a quick look)
  --config INI  the machine bucketd runs (default etc/reference-machine.ini;
                the trace must come from the same one: tools/demo.sh with
                FRONT=backhoe uses etc/reference-backhoe.ini for both)

The live run imports tests/live/livebus.py: put tests/live on PYTHONPATH
(tools/demo.sh does).
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from bucketsim import compare, trace

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, ".."))


class Follow:
	"""The demo's view of the bus while the recording grows: the newest
	BucketTip and TrackerStatus, each with the trace time of the newest
	input recorded before it (the recorded inputs are the trace's frames
	in order, matched by content with livebus.next_match(), as
	LiveRun.matched_inputs_at() matches them). A status line then pairs
	an output with the truth of its own moment, however late the line
	gets printed on a slow machine."""

	def __init__(self, trace_msgs, db_out):
		import livebus
		self.keys = livebus.content_keys(trace_msgs)
		self.times = [m.timestamp for m in trace_msgs]
		self.db = db_out
		self.j = 0          # next trace frame to match
		self.t_in = None    # trace time of the newest matched input
		self.seen = 0       # recorded messages consumed
		self.tip = self.st = None
		self.t_tip = self.t_st = None

	def update(self, msgs):
		import livebus
		for m in msgs[self.seen:]:
			if livebus.is_own_j1939(m):
				continue
			if livebus.is_output(self.db, m):
				msg = self.db.by_pgn[(m.arbitration_id >> 8) & 0x1FFFF]
				if msg.name == "BucketTip":
					self.tip = msg.decode(bytes(m.data), decode_choices=False)
					self.t_tip = self.t_in
				elif msg.name == "TrackerStatus":
					self.st = msg.decode(bytes(m.data), decode_choices=False)
					self.t_st = self.t_in
				continue
			k = livebus.next_match(self.keys, self.j, (m.arbitration_id, bytes(m.data)))
			if k is not None:
				self.t_in = self.times[k]
				self.j = k + 1
		self.seen = len(msgs)


def status_line(rel, f, truth, t0):
	"""One line of the live view at cue time rel (s into the trace): the
	newest tip and status beside the truth at their own trace times."""
	def truth_at(t):
		return min(np.searchsorted(truth["time"], t), len(truth["time"]) - 1)
	t_tip = f.t_tip if f.tip is not None and f.t_tip is not None else t0 + rel
	i = truth_at(t_tip)
	parts = [f"t {t_tip - t0:5.1f} s  {truth['phase'][i]:7s}"]
	if f.tip is not None:
		tip = f.tip
		parts.append(f"tip ({tip['TipX']:6.2f}, {tip['TipY']:6.2f}) m")
		parts.append(f"true ({truth['tip_x'][i]:6.2f}, {truth['tip_y'][i]:6.2f})")
		flags = "".join(c for c, k in (("V", "Valid"), ("D", "Distorted"), ("S", "Stale")) if tip[k])
		parts.append(f"[{flags or '-':3s}]")
	if f.st is not None:
		st = f.st
		j = truth_at(f.t_st if f.t_st is not None else t_tip)
		parts.append(f"sigma {st['Sigma']:.3f} (true {truth['sigma'][j]:.3f})")
		parts.append("SINGULAR" if st["Singular"] else "        ")
		parts.append(f"rejected {int(st['Rejected'])}")
	return "  ".join(parts)


def run_live(path, truth, meta, stale_s, config):
	import can  # noqa: F401
	import livebus
	# bucketd runs as nobody: from a staged copy of the configuration
	run = livebus.LiveRun(path, ["-c", livebus.stage_config(config)]).start()
	# the reference of outputs_at_sample_time() is the trace's own truth
	# model (its pins and truth), as in the live suite
	run.meta, run.truth = meta, truth
	follow = []

	def show(rel):
		if not follow:  # the player has read the trace: run.trace_msgs
			follow.append(Follow(run.trace_msgs, compare.Outputs()))
		follow[0].update(run.rec.msgs)
		print(status_line(rel, follow[0], truth, meta["start"]), flush=True)

	acts = [(k * 0.5, (lambda r: (lambda: show(r)))(k * 0.5)) for k in range(1, int(meta["duration"] * 2) + 1)]
	run.play(acts)
	run.stop()
	if run.exit_code != 0:
		print(f"demo: bucketd exited with {run.exit_code}: {run.stderr()}", file=sys.stderr)
	o = run.outputs_at_sample_time()
	run.o = o
	e = livebus.sample_tip_errors(run)
	# The frames the live suite judges by accuracy: fresh inputs, settled
	# after a stall, no late frame (livebus.judged); the others are the
	# bus's doing.
	e["judged"] = livebus.judged(e["t"] - meta["start"], e["age"], stale_s, e["replayed"])
	tip = o.table("BucketTip")
	ins, out = run.split()
	lat = np.asarray(run.lateness) if len(run.lateness) else np.zeros(1)
	# The bus's lateness while the trace played: after its last frame the
	# samples only age until bucketd stops, which says nothing of the bus.
	played = (tip["t"] >= run.trace_msgs[0].timestamp) & (tip["t"] <= run.trace_msgs[-1].timestamp)
	return o, e, {"t": tip["t"][played], "age": tip["age"][played]}, {
		"frames_in": len(ins), "frames_sent": len(run.sent), "frames_out": len(out),
		"player_late_p99_ms": float(np.percentile(lat, 99) * 1e3), "player_late_max_ms": float(lat.max() * 1e3),
		"exit_code": run.exit_code, "stop_seconds": run.stop_seconds}


def run_replay(path, outdir, config):
	bucketd = os.path.join(REPO, "build", "bucketd")
	outlog = os.path.join(outdir, "demo-replay-out.log")
	with open(outlog, "w") as f:
		subprocess.run([bucketd, "--replay", path, "-c", config],
			       stdout=f, check=True)
	o = compare.Outputs.from_log(outlog)
	n_in = sum(1 for _ in open(path))
	# No bus: the replay's ticks have no delivery delay to show, and the
	# error is against the truth at the tick time.
	e = compare.tip_errors(o, trace.read_truth(trace.sidecar(path, ".truth.csv")))
	return o, e, None, {"frames_in": n_in, "frames_sent": n_in, "frames_out": len(o.raw), "exit_code": 0}


def error_summary(e, age, stale_s):
	"""The tip error figures, and the lateness of the samples beside them."""
	err = e["err"][e["judged"]] if "judged" in e else e["err"]
	sig = e["tip_sigma"][e["judged"]] if "judged" in e else e["tip_sigma"]
	s = {"tip_valid": int(len(e["err"])), "tip_judged": int(len(err)),
	     "tip_over_3_sigma": int(np.sum(err > 3.0 * sig)),
	     "tip_rms": float(np.sqrt(np.mean(err ** 2))) if len(err) else float("nan"),
	     "tip_max": float(err.max()) if len(err) else float("nan"),
	     "tip_p99": float(np.percentile(err, 99)) if len(err) else float("nan")}
	if age is not None and len(age["age"]):
		a = np.asarray(age["age"])
		fin = a[np.isfinite(a)]
		s["age_p50"] = float(np.percentile(fin, 50)) if len(fin) else float("nan")
		s["age_p99"] = float(np.percentile(fin, 99)) if len(fin) else float("nan")
		s["age_max"] = float(fin.max()) if len(fin) else float("nan")
		s["ticks_stale_inputs"] = int(np.sum(~(a < stale_s)))
		s["ticks"] = int(len(a))
	return s


def table(s, extra, sigma_t, stale_s, mode):
	against = "its samples" if mode.startswith("live") else "tick time"
	rows = []
	if mode.startswith("live"):
		rows.append(("tip frames judged", f"{s['tip_judged']} of {s['tip_valid']} valid (fresh inputs, as test-live)"))
	rows += [
		(f"tip error vs {against}, RMS", f"{s['tip_rms'] * 1000:.1f} mm"),
		(f"tip error vs {against}, max", f"{s['tip_max'] * 1000:.1f} mm"),
		(f"tip error vs {against}, p99", f"{s['tip_p99'] * 1000:.1f} mm"),
	]
	if "age_p50" in s:
		rows += [
			("sample age at tick", f"p50 {s['age_p50'] * 1000:.1f}  p99 {s['age_p99'] * 1000:.1f}  "
			 f"max {s['age_max'] * 1000:.0f} ms"),
			("ticks with a stale input", f"{s['ticks_stale_inputs']} of {s['ticks']} while the trace played "
			 f"(> {stale_s * 1000:g} ms)"),
			("player late (bus side)", f"p99 {extra['player_late_p99_ms']:.1f}  max {extra['player_late_max_ms']:.0f} ms"),
		]
	rows += [
		("sigma reported", f"{s.get('sigma_min', float('nan')):.3f} .. {s.get('sigma_max', float('nan')):.3f}"
		 f"  (sigma_t {sigma_t:g})"),
		("sigma true", f"{s['sigma_true_min']:.4f} .. {s['sigma_true_max']:.3f}"),
		("time singular", f"{s.get('time_singular', 0):.2f} s"),
		("time distorted", f"{s.get('time_distorted', 0):.2f} s (TrackerStatus), "
		 f"{s.get('time_distorted_tip', 0):.2f} s (BucketTip: also TipSigma over its limit)"),
		# TipSigma is the error against the samples a tick used: the
		# replay's errors against the tick time add the sampling latency
		("tips more than 3 x TipSigma off", f"{s['tip_over_3_sigma']} of {s['tip_judged']} "
		 f"({100.0 * s['tip_over_3_sigma'] / max(s['tip_judged'], 1):.2f} %)"
		 if mode.startswith("live") else "live only (here the error includes the sampling latency)"),
		("valid tip frames", f"{s['tip_valid']} of {s['tip_frames']}"),
		("frames in", f"{extra['frames_in']} (sent {extra['frames_sent']})"),
		("frames out", f"{extra['frames_out']}"),
		("rejected", f"{s.get('rejected', 0)}"),
	]
	w = max(len(a) for a, _ in rows)
	wb = max(len(b) for _, b in rows)
	lines = ["+" + "-" * (w + 2) + "+" + "-" * (wb + 2) + "+"]
	for a, b in rows:
		lines.append(f"| {a:<{w}} | {b:<{wb}} |")
	lines.append(lines[0])
	return "\n".join(lines)


def plot(o, e, age, truth, meta, png, sigma_t, stale_s, title):
	import matplotlib
	matplotlib.use("Agg")
	import matplotlib.pyplot as plt
	st = o.table("TrackerStatus")
	t0 = meta["start"]
	fig = plt.figure(figsize=(12, 9), dpi=110)
	rows = 3 if age is not None else 2
	gs = fig.add_gridspec(rows, 2, width_ratios=[1.25, 1])
	ax = fig.add_subplot(gs[:, 0])
	ax.plot(truth["tip_x"], truth["tip_y"], "-", color="0.6", lw=4, label="true tip path", zorder=1)
	sing = np.interp(e["t"], st["t"], st["Singular"]) > 0.5 if len(st["t"]) else np.zeros(len(e["t"]), bool)
	ax.plot(e["x"], e["y"], "-", color="tab:blue", lw=1.0, label="bucketd (tracked)", zorder=2)
	if sing.any():
		ax.plot(e["x"][sing], e["y"][sing], ".", color="tab:red", ms=3, label="bucketd, Singular set", zorder=3)
	kt = np.argmin(truth["sigma"])
	ax.plot(truth["tip_x"][kt], truth["tip_y"][kt], "k*", ms=12, label=f"bucket toggle (true sigma {truth['sigma'][kt]:.1e})")
	from bucketsim.geometry import load_machine
	try:
		ground = -load_machine(meta["config"]).boom_foot_height
		ax.axhline(ground, color="saddlebrown", lw=1.5, ls="-", label="ground")
	except (OSError, ValueError, KeyError):
		pass
	ax.set_aspect("equal")
	ax.set_xlabel("tip x, forward of boom foot pin a (m)")
	ax.set_ylabel("tip y, above pin a (m)")
	ax.set_title("Tooth tip path")
	ax.grid(alpha=0.3)
	ax.legend(loc="center left", fontsize=8, framealpha=0.9)
	ax2 = fig.add_subplot(gs[0, 1])
	ax2.plot(truth["time"] - t0, truth["sigma"], color="0.5", lw=2, label="true pose")
	# Only frames with Valid status: without a sound step (before the
	# sensors, after the player stops) the Sigma field carries no value.
	v = st["Valid"] == 1 if len(st["t"]) else np.zeros(0, bool)
	ax2.plot(st["t"][v] - t0, st["Sigma"][v], ".", color="tab:blue", ms=1.5, label="bucketd reference (valid)")
	ax2.axhline(sigma_t, color="tab:red", ls="--", lw=1, label=f"sigma_t = {sigma_t:g}")
	ax2.set_ylabel("sigma (smallest singular value of J)")
	ax2.set_title("Distance from singularity")
	ax2.grid(alpha=0.3)
	ax2.legend(fontsize=8)
	ax3 = fig.add_subplot(gs[1, 1], sharex=ax2)
	j = e["judged"] if "judged" in e else np.ones(len(e["t"]), bool)
	if (~j).any():
		ax3.semilogy(e["t"][~j] - t0, np.maximum(e["err"][~j], 1e-5) * 1000, ".", color="0.75", ms=1.5,
			     label="stale input, catching up after a stall, or a late frame (not judged)")
	ax3.semilogy(e["t"][j] - t0, np.maximum(e["err"][j], 1e-5) * 1000, ".", color="tab:blue", ms=1.5,
		     label="judged (fresh inputs)")
	ax3.legend(fontsize=7, loc="upper left")
	ax3.set_ylabel("tip error (mm)")
	against = "the samples each tick used" if age is not None else "the truth at tick time"
	ej = e["err"][j] if j.any() else np.full(1, np.nan)
	ax3.set_title(f"Tip error against {against}: RMS {np.sqrt(np.mean(ej ** 2)) * 1000:.1f} mm, "
		      f"max {np.max(ej) * 1000:.0f} mm", fontsize=10)
	ax3.grid(alpha=0.3, which="both")
	if age is not None:
		ax4 = fig.add_subplot(gs[2, 1], sharex=ax2)
		a = np.asarray(age["age"]) * 1000
		ok = np.isfinite(a)
		ax4.plot(age["t"][ok] - t0, a[ok], color="tab:orange", lw=0.8, label="age of the tick's oldest input")
		ax4.axhline(stale_s * 1000, color="tab:red", ls="--", lw=1, label=f"stale_after {stale_s * 1000:g} ms")
		ax4.set_ylabel("sample age (ms)")
		ax4.set_title("How late the bus delivered (not part of the error above)", fontsize=10)
		ax4.grid(alpha=0.3)
		ax4.legend(fontsize=8)
		ax4.set_xlabel("time (s)")
	else:
		ax3.set_xlabel("time (s)")
	fig.suptitle(title)
	fig.tight_layout()
	fig.savefig(png)
	plt.close(fig)


def main():
	ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
	ap.add_argument("trace")
	ap.add_argument("--out", default=os.path.join(REPO, "demo-out"))
	ap.add_argument("--replay", action="store_true", help="through bucketd --replay instead of the bus")
	ap.add_argument("--config", default=os.path.join(REPO, "etc", "reference-machine.ini"),
			help="the machine configuration bucketd runs (default etc/reference-machine.ini)")
	a = ap.parse_args()
	os.makedirs(a.out, exist_ok=True)
	truth = trace.read_truth(trace.sidecar(a.trace, ".truth.csv"))
	meta = json.load(open(trace.sidecar(a.trace, ".meta.json")))
	config = os.path.abspath(a.config)
	r = subprocess.run([os.path.join(REPO, "build", "bucketd"), "--check-config", "-c", config],
			   capture_output=True, text=True)
	import re
	m = re.search(r"sigma_threshold ([\d.]+)", r.stdout)
	sigma_t = float(m.group(1)) if m else float("nan")
	m = re.search(r"stale after ([\d.]+) s", r.stdout)
	stale_s = float(m.group(1)) if m else float("nan")
	t = time.monotonic()
	if a.replay:
		o, e, age, extra = run_replay(a.trace, a.out, config)
		mode = "bucketd --replay"
	else:
		print(f"demo: playing {os.path.basename(a.trace)} ({meta['duration']:.0f} s, {meta['description']}) "
		      "onto vcan0 in real time; bucketd runs as nobody", flush=True)
		o, e, age, extra = run_live(a.trace, truth, meta, stale_s, config)
		mode = "live on vcan0"
	s = compare.summary(o, truth)
	s.update(error_summary(e, age, stale_s))
	print()
	print(f"demo summary ({mode}, {time.monotonic() - t:.0f} s):")
	print(table(s, extra, sigma_t, stale_s, mode))
	png = os.path.join(a.out, "demo.png")
	plot(o, e, age, truth, meta, png, sigma_t, stale_s,
	     f"bucketd on {os.path.basename(meta['config'])}: {meta['description']} ({mode})")
	with open(os.path.join(a.out, "summary.json"), "w") as f:
		json.dump({"summary": s, "extra": extra, "mode": mode}, f, indent=1)
	print(f"demo: tip paths plotted in {png}")
	return 0 if extra.get("exit_code") == 0 else 1


if __name__ == "__main__":
	sys.exit(main())
