"""How sure: whether BucketTip.TipSigma describes the tip's error (issue 25).

Over judged outputs (valid, compared with the truth at their sensors'
reference time, metrics.compare()): the share whose error exceeds
HONEST_K x TipSigma (a 2-D Gaussian gives about 1.1 % at 3 sigma of its
major axis, less for a flat one), the median TipSigma on the normal dig
cycles (sharp, not inflated), and the largest error of an output without
Distorted or Stale against 3 x [tracker] tip_sigma_limit. The
reliability table bins the outputs by their TipSigma and gives the error
observed in each bin.

python -m figures.honesty [--members N] [--work DIR] [--out FILE] [--doc FILE]
runs the undistorted output on the evaluation family (N members per
place, default approaches.MEMBERS) and the presets on the evaluation
seeds by itself, and adds each bucket-toggle member's maximum over its
two-point bound; `make figures` builds the same table from the family
and table runs it makes anyway (approaches.run_family(), judged()).
"""

import argparse
import os
import sys

import numpy as np

from . import approaches, experiments, metrics, runner

# What the issue asks of TipSigma.
OVER_MAX = 0.02
NORMAL_MEDIAN_MAX_M = 0.002
PLAIN_LIMITS = 3.0
# The presets judged besides the family.
PRESETS = ("normal", "toggle", "stick-toggle", "fast-dump", "dropout")
# A normal cycle with frames of every kind the health rule rejects
# between good ones (tracegen's fault options: TIME:DURATION:VALUE), so
# that a sample holds while its sensor's frames are refused: judged as
# "rejects/SEED" besides the presets, on the same seeds.
REJECTS = ("--bad-dlc", "stick:4:0.25:6", "--bad-dlc", "boom:6:0.05:0",
	   "--out-of-range", "bucket:8:0.3:0.05", "--out-of-range", "boom:10:0.1:0.5",
	   "--sensor-fault", "boom:12:0.3:0x11", "--sensor-fault", "bucket:14:0.2:0xFE",
	   "--glitch", "boom:16:0:0.05", "--glitch", "stick:18:0:0.08", "--glitch", "bucket:20:0:-0.1")
REJECTS_DURATION_S = 24
# What preset_job() runs: the presets and the run with rejected frames.
JUDGED = PRESETS + ("rejects",)


def pool(runs, limit):
	"""The pooled measures of runs ({name: compare() result}), limit: the
	tip_sigma_limit they ran with, m."""
	n = sum(r["n"] for r in runs.values())
	over = sum(r["sigma_n_over"] for r in runs.values())
	k = len(metrics.SIGMA_BINS)
	b = {f: np.zeros(k) for f in ("bin_n", "bin_over", "bin_sse")}
	bmax = np.zeros(k)
	for r in runs.values():
		for f in b:
			b[f] += np.asarray(r[f], dtype=float)
		bmax = np.maximum(bmax, np.asarray(r["bin_max"], dtype=float))
	normal = [r["sigma_median"] for name, r in runs.items() if name.startswith("normal/")]
	rej = [r for name, r in runs.items() if name.startswith("rejects/")]
	rej_n = sum(r["n"] for r in rej)
	worst = max(runs, key=lambda m: runs[m]["max_plain"])
	return {
		"runs": len(runs), "outputs": int(n), "over": int(over), "over_share": over / n if n else float("nan"),
		"normal_median_m": float(np.median(normal)) if normal else float("nan"),
		"rejects_over_share": sum(r["sigma_n_over"] for r in rej) / rej_n if rej_n else float("nan"),
		"max_plain_m": runs[worst]["max_plain"], "max_plain_run": worst,
		"plain_over_runs": sorted(m for m, r in runs.items() if r["max_plain"] > PLAIN_LIMITS * limit),
		"distorted_share": sum(r["distorted_s"] for r in runs.values()) /
			max(sum(r["duration_s"] for r in runs.values()), 1e-9),
		"limit_m": limit,
		"bins": [{"upper_m": metrics.SIGMA_BINS[i], "n": int(b["bin_n"][i]),
			  "over_share": b["bin_over"][i] / b["bin_n"][i] if b["bin_n"][i] else float("nan"),
			  "rms_m": float(np.sqrt(b["bin_sse"][i] / b["bin_n"][i])) if b["bin_n"][i] else float("nan"),
			  "max_m": float(bmax[i])} for i in range(k)],
	}


def markdown(p):
	"""The reliability table and the headline measures of pool()."""
	mm = lambda v: "-" if not np.isfinite(v) else f"{v * 1e3:.1f} mm"
	out = ["| TipSigma | outputs | share | RMS error | largest error | error > 3 TipSigma |",
	       "|---|---:|---:|---:|---:|---:|"]
	lo = 0.0
	for b in p["bins"]:
		share = b["n"] / p["outputs"] if p["outputs"] else 0.0
		over = "-" if not np.isfinite(b["over_share"]) else f"{b['over_share'] * 100:.2f} %"
		out.append(f"| {lo * 1e3:.1f} - {b['upper_m'] * 1e3:.1f} mm | {b['n']} | {share * 100:.1f} % | "
			   f"{mm(b['rms_m'])} | {mm(b['max_m'])} | {over} |")
		lo = b["upper_m"]
	out += ["",
		f"- judged outputs: {p['outputs']} in {p['runs']} runs; error > 3 TipSigma: "
		f"**{p['over_share'] * 100:.2f} %** (at most {OVER_MAX * 100:.0f} %)",
		f"- with rejected frames between good ones: error > 3 TipSigma: "
		f"**{p['rejects_over_share'] * 100:.2f} %** of their outputs",
		f"- median TipSigma on the normal dig cycles: **{mm(p['normal_median_m'])}** "
		f"(at most {NORMAL_MEDIAN_MAX_M * 1e3:.0f} mm)",
		f"- largest error of an output without Distorted or Stale: **{mm(p['max_plain_m'])}** "
		f"({p['max_plain_run']}); runs over {PLAIN_LIMITS:g} x tip_sigma_limit = "
		f"{mm(PLAIN_LIMITS * p['limit_m'])}: {len(p['plain_over_runs'])}"
		+ (f" ({', '.join(p['plain_over_runs'][:6])}{', ...' if len(p['plain_over_runs']) > 6 else ''})"
		   if p["plain_over_runs"] else ""),
		f"- time Distorted: {p['distorted_share'] * 100:.1f} % of the runs' time"]
	return "\n".join(out) + "\n"


# The undistorted output: the one whose TipSigma is judged.
UNDISTORTED = experiments.METHODS[2]


def rejects_trace(env, seed):
	"""Generate (once) the REJECTS trace of seed; returns its path."""
	tr = runner.trace_path(env, "rejects", seed, REJECTS_DURATION_S)
	if not os.path.exists(tr) or not os.path.exists(tr[:-4] + ".truth.csv"):
		runner.tracegen(["--config", env.config, "--scenario", "normal", "--seed", seed,
				 "--duration", REJECTS_DURATION_S, "-o", tr, *REJECTS])
	return tr


def preset_job(env, sc, seed, duration):
	"""A preset's trace (or the REJECTS one) and its undistorted run."""
	tr = rejects_trace(env, seed) if sc == "rejects" else runner.make_trace(env, sc, seed, duration)
	return runner.run(env, tr, dict(UNDISTORTED[2]))


def preset_runs(env, seeds, dur, have=()):
	"""{("honesty", preset, seed): preset_job() arguments} of the runs of
	JUDGED that are not among `have` (scenarios run elsewhere with the
	undistorted output on the same seeds); dur(preset) is the length of
	its trace (None: the preset's own)."""
	return {("honesty", sc, s): (env, sc, s, dur(sc)) for sc in JUDGED if sc not in have for s in seeds}


def judged(fres, fplan, preset_run, seeds):
	"""{name: run} of the runs TipSigma is judged on: each family
	member's undistorted run (approaches.run_family()) and each run of
	JUDGED on each seed, preset_run(preset, seed)."""
	runs = {"/".join(map(str, mk)): fres[mk]["runs"][UNDISTORTED[0]] for mk in fplan}
	for sc in JUDGED:
		for s in seeds:
			runs[f"{sc}/{s}"] = preset_run(sc, s)
	return runs


def _bound(cfg, tr):
	"""The member's two-point bound (toggle_bound.member_bound(), d' = 1)."""
	import json

	from bucketsim import geometry

	from . import toggle_bound
	g = geometry.geometry_of(geometry.load_machine(cfg))
	noise = runner.trace_meta(tr)["family"]["noise"]
	return toggle_bound.member_bound(g, runner.trace_truth(tr), noise, 1.0)[0]


def bound_ratios(runs):
	"""Per machine and bucket-toggle place, the members' maximum tip error
	over their two-point bound (issue 25, item 4): a markdown table."""
	groups = {}
	for name, r in runs.items():
		if r.get("bound"):
			machine, place, _ = name.split("/")
			groups.setdefault((machine, place), []).append(r["max"] / r["bound"])
	out = ["| machine | place | members | median of max / bound | 95 % | worst |", "|---|---|---:|---:|---:|---:|"]
	for (machine, place), x in sorted(groups.items()):
		x = np.array(x)
		out.append(f"| {machine} | {place} | {len(x)} | {np.median(x):.2f} | {np.percentile(x, 95):.2f} | "
			   f"{x.max():.2f} |")
	return "\n".join(out) + "\n"


def main(argv=None):
	from bucketsim import ini
	ap = argparse.ArgumentParser(prog="figures.honesty")
	ap.add_argument("--work", default=os.path.join(runner.ROOT, "build", "figures"))
	ap.add_argument("--members", type=int, default=None, help="members per place (default: the full family)")
	ap.add_argument("--seed0", type=int, default=approaches.FAMILY_EVAL_SEED0)
	ap.add_argument("--preset-seeds", type=int, default=None, help="seeds per preset (default: all)")
	ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
	ap.add_argument("--json", help="file to write pool()'s numbers to")
	ap.add_argument("--out", help="markdown file to write the table to")
	ap.add_argument("--doc", help="markdown file whose honesty block to refresh")
	a = ap.parse_args(argv)
	env = runner.Env(a.work)
	seeds = experiments.EVAL_SEEDS if a.seed0 == approaches.FAMILY_EVAL_SEED0 else experiments.TUNE_SEEDS
	seeds = seeds[:a.preset_seeds] if a.preset_seeds is not None else seeds
	with runner.Jobs(a.jobs) as jobs:
		fplan, _, fres = approaches.run_family(jobs, env, False, a.seed0, a.members, (UNDISTORTED[0],))
		pres = jobs.map(preset_job, preset_runs(env, seeds, lambda sc: None))
		runs = judged(fres, fplan, lambda sc, s: pres[("honesty", sc, s)], seeds)
		toggles = {"/".join(map(str, mk)): (fres[mk]["config"], fres[mk]["trace"])
			   for mk in fplan if mk[1].startswith("bucket-toggle")}
		for name, b in jobs.map(_bound, toggles).items():
			runs[name] = dict(runs[name], bound=b)
	limit = ini.read(env.config).number("tracker", "tip_sigma_limit", 0.010)
	p = pool(runs, limit)
	md = markdown(p)
	ratios = bound_ratios(runs)
	if a.json:
		import json
		with open(a.json, "w", encoding="utf-8") as f:
			json.dump(p, f, indent=1, default=lambda o: None if isinstance(o, float) else o.item())
	if a.out:
		with open(a.out, "w", encoding="utf-8") as f:
			f.write(md + "\n" + ratios)
	if a.doc:
		from .__main__ import refresh_doc
		refresh_doc(a.doc, md, BEGIN, END)
	print(md)
	print(ratios)
	return 0


BEGIN = "<!-- honesty table: generated by make figures, do not edit -->"
END = "<!-- end of honesty table -->"

if __name__ == "__main__":
	sys.exit(main())
