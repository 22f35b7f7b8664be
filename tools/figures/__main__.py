"""make figures: regenerate docs/figures/ from the generator and bucketd.

python -m figures [--out DIR] [--work DIR] [--quick] [--jobs N] [--doc FILE]
(run with tools/ on PYTHONPATH; tools/figures.sh does that).
"""

import argparse
import json
import math
import os
import sys
import time

from bucketsim import ini

from . import approaches, experiments, honesty, runner, table


def main(argv=None):
	ap = argparse.ArgumentParser(prog="figures")
	ap.add_argument("--out", default=os.path.join(runner.ROOT, "docs", "figures"))
	ap.add_argument("--work", default=os.path.join(runner.ROOT, "build", "figures"))
	ap.add_argument("--bucketd", default=runner.DEFAULT_BUCKETD)
	ap.add_argument("--config", default=runner.DEFAULT_CONFIG)
	ap.add_argument("--quick", action="store_true", help="the reduced plan (FIGURES_QUICK=1)")
	ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
	ap.add_argument("--doc", help="markdown file whose table block to refresh")
	a = ap.parse_args(argv)

	t0 = time.time()
	env = runner.Env(a.work, a.bucketd, a.config)
	plan = experiments.Plan(a.quick)
	os.makedirs(a.out, exist_ok=True)
	jobs = runner.Jobs(a.jobs)

	# 1. Traces: every scenario on both seed sets (the tuning sweeps need
	# only the toggle and normal ones).
	tj = {}
	for sc, _ in experiments.SCENARIOS:
		for s in plan.eval_seeds:
			tj[(sc, s)] = (env, sc, s, plan.dur(sc))
	for sc in ("toggle", "normal"):
		for s in plan.tune_seeds:
			tj[(sc, s)] = (env, sc, s, plan.dur(sc))
	for sc, _ in experiments.BACKHOE_SCENARIOS:
		for s in plan.eval_seeds:
			tj[("backhoe", sc, s)] = (env, sc, s, plan.dur(sc, "backhoe"), runner.BACKHOE_CONFIG, "backhoe")
	traces = jobs.map(runner.make_trace, tj)
	sj = {}
	for sc in ("toggle", "normal"):
		for s in plan.eval_seeds:
			for r in plan.rates:
				if r != 200:
					sj[(sc, s, r)] = (env, traces[(sc, s)], sc, s, plan.dur(sc), r)
	# The sigma_t sweep is repeated at ST_RATE on the tuning toggles.
	for s in plan.tune_seeds:
		sj[("toggle", s, experiments.ST_RATE)] = (env, traces[("toggle", s)], "toggle", s,
							plan.dur("toggle"), experiments.ST_RATE)
	sub = jobs.map(runner.make_subsampled, sj)
	for sc in ("toggle", "normal"):
		for s in plan.eval_seeds:
			sub[(sc, s, 200)] = traces[(sc, s)]
	rate_cfg = {r: runner.config_for_rate(env, r) for r in set(plan.rates) | {experiments.ST_RATE}}
	print(f"figures: {len(traces)} traces, {len(sub)} rate variants ({time.time() - t0:.0f} s)", file=sys.stderr)

	# 2. Runs.
	rj = {}
	for sc, _ in experiments.SCENARIOS:
		for s in plan.eval_seeds:
			for key, _, opts in experiments.METHODS:
				rj[("table", sc, s, key)] = (env, traces[(sc, s)], opts, 200.0, None, False)
	for sc, _ in experiments.BACKHOE_SCENARIOS:
		for s in plan.eval_seeds:
			for key, _, opts in experiments.METHODS:
				rj[("table-backhoe", sc, s, key)] = (env, traces[("backhoe", sc, s)], opts, 200.0,
								    runner.BACKHOE_CONFIG, False)
	for sc in ("toggle", "normal"):
		for s in plan.eval_seeds:
			for r in plan.rates:
				for key, _, opts in experiments.METHODS:
					rj[("rate", sc, s, r, key)] = (env, sub[(sc, s, r)], opts, float(r), rate_cfg[r], False)
	for s in plan.tune_seeds:
		for al in plan.alphas:
			for be in plan.betas:
				for out in ("deformed", "undistorted"):
					opts = {"algorithm": "robust", "output": out, "alpha": al, "beta": be}
					rj[("ab", s, al, be, out)] = (env, traces[("toggle", s)], opts, 200.0, None, False)
		for sc in ("toggle", "normal"):
			for st in plan.sigma_ts:
				for out in ("deformed", "undistorted"):
					opts = {"algorithm": "robust", "output": out, "sigma_threshold": st}
					rj[("st", sc, s, st, out)] = (env, traces[(sc, s)], opts, 200.0, None, False)
			rj[("st", sc, s, None, "alg1")] = (env, traces[(sc, s)], {"algorithm": "newton"}, 200.0, None, False)
		r = experiments.ST_RATE
		for st in plan.sigma_ts:
			for out in ("deformed", "undistorted"):
				opts = {"algorithm": "robust", "output": out, "sigma_threshold": st}
				rj[("st-rate", s, st, out)] = (env, sub[("toggle", s, r)], opts, float(r), rate_cfg[r], False)
		rj[("st-rate", s, None, "alg1")] = (env, sub[("toggle", s, r)], {"algorithm": "newton"}, float(r),
						    rate_cfg[r], False)
		# The undistorted stage's smoother span, at 200 Hz and ST_RATE.
		for w in plan.windows:
			for r in (200, experiments.ST_RATE):
				cfg_w = runner.derived_config(env, f"window{w:g}-rate{r:g}", {"tracker": {"smoothing_window": f"{w:g}"}},
							      base=rate_cfg[r] if r != 200 else None)
				tr = traces[("toggle", s)] if r == 200 else sub[("toggle", s, r)]
				rj[("sw", s, w, r)] = (env, tr, {"algorithm": "robust", "output": "undistorted"}, float(r),
						       cfg_w, False)
	# The series of Figs. 4 and 5: the first evaluation seed's toggle trace.
	s0 = plan.eval_seeds[0]
	for key, _, opts in experiments.METHODS:
		rj[("series", key)] = (env, traces[("toggle", s0)], opts, 200.0, None, True)
	res = jobs.map(runner.run, rj)
	# The presets TipSigma is judged on that the table does not run.
	res.update(jobs.map(honesty.preset_job, honesty.preset_runs(env, plan.eval_seeds, plan.dur,
								    dict(experiments.SCENARIOS))))
	print(f"figures: {len(res)} bucketd runs ({time.time() - t0:.0f} s)", file=sys.stderr)

	# 2b. The randomized evaluation family (approaches.py).
	fplan, sig_t, fres = approaches.run_family(jobs, env, plan.quick)
	jobs.close()
	frows = approaches.summary(fres, fplan)
	fmd = approaches.markdown(frows)
	with open(os.path.join(a.out, "family.md"), "w", encoding="utf-8") as f:
		f.write(fmd)
	fails = approaches.failures(fres, fplan)
	print(f"figures: family, {len(fres)} members x {len(experiments.METHODS)} methods, "
	      f"{len(fails)} undistorted runs over a limit ({time.time() - t0:.0f} s)", file=sys.stderr)

	# 2c. How sure: TipSigma against the errors of the undistorted output
	# on the family and the presets (honesty.py).
	hruns = honesty.judged(fres, fplan, lambda sc, s: res[("table", sc, s, honesty.UNDISTORTED[0])]
			       if sc in dict(experiments.SCENARIOS) else res[("honesty", sc, s)], plan.eval_seeds)
	hpool = honesty.pool(hruns, ini.read(env.config).number("tracker", "tip_sigma_limit", 0.010))
	hmd = honesty.markdown(hpool)
	with open(os.path.join(a.out, "honesty.md"), "w", encoding="utf-8") as f:
		f.write(hmd)

	# 3. The table.
	rows = []
	for key, mname, _ in experiments.METHODS:
		for tk, scs in (("table", experiments.SCENARIOS), ("table-backhoe", experiments.BACKHOE_SCENARIOS)):
			for sc, sname in scs:
				row = table.pool([res[(tk, sc, s, key)] for s in plan.eval_seeds])
				row.update(method=mname, scenario=sname)
				rows.append(row)
	table.write_csv(os.path.join(a.out, "table.csv"), rows)
	md = table.markdown(rows)
	with open(os.path.join(a.out, "table.md"), "w", encoding="utf-8") as f:
		f.write(md)

	# 4. The figures (imported here: matplotlib is slow to load and the
	# workers do not need it).
	from . import plots
	cfg = plots.read_tracker_config(env.config)
	files = []
	files.append(plots.fig4(a.out, res, cfg))
	files.append(plots.fig5(a.out, res, cfg))
	files.append(plots.fig6(a.out, res, plan, cfg))
	files.append(plots.fig7(a.out, res, plan, cfg))
	files.append(plots.fig8(a.out, res, plan, cfg))
	files.append(plots.fig9(a.out, res, plan, cfg))
	files.append(plots.fig10(a.out, fres, fplan, approaches.LIMITS, approaches.AIM_MAX_M))
	wmk, wseries = approaches.worst_series(env, fres, fplan, sig_t)
	files.append(plots.fig11(a.out, wmk, wseries, sig_t[fres[wmk]["config"]]))

	summary = {
		"quick": plan.quick,
		"eval_seeds": list(plan.eval_seeds), "tune_seeds": list(plan.tune_seeds),
		"config": os.path.relpath(env.config, runner.ROOT), "tracker": cfg,
		"table": rows,
		"figures": [os.path.basename(f) for f in files],
		"rates": plots.rate_summary(res, plan),
		"alpha_beta": plots.ab_summary(res, plan),
		"sigma_t": plots.st_summary(res, plan),
		"smoothing_window": plots.sw_summary(res, plan),
		"series": plots.series_summary(res, cfg),
		"commands": {"table_example": res[("table", "toggle", s0, "deformed")]["command"],
			     "rate_example": res[("rate", "toggle", s0, plan.rates[0], "alg1")]["command"]},
		"family": {"limits": approaches.LIMITS, "aim_max_m": approaches.AIM_MAX_M,
			   "members": len(fplan), "rows": frows, "worst": list(wmk),
			   "machines": sorted({mk[0] for mk in fplan}),
			   "failures": [{"member": list(mk), "broken": bad,
					 "run": {k: v for k, v in r.items() if k != "command"}, "draw": d}
					for mk, bad, r, d in fails]},
		"honesty": hpool,
		"runs": len(res) + len(fres) * len(experiments.METHODS), "traces": len(traces) + len(sj) + len(fres),
	}
	with open(os.path.join(a.out, "results.json"), "w", encoding="utf-8") as f:
		json.dump(summary, f, indent=1, sort_keys=True, default=_json_default)
		f.write("\n")
	if a.doc:
		refresh_doc(a.doc, md)
		refresh_doc(a.doc, fmd, FAMILY_BEGIN, FAMILY_END)
		refresh_doc(a.doc, hmd, honesty.BEGIN, honesty.END)
	print(md)
	print(f"figures: wrote {', '.join(summary['figures'])}, table.csv, table.md, results.json to {a.out} "
	      f"in {time.time() - t0:.0f} s", file=sys.stderr)
	return 0


def _json_default(o):
	if isinstance(o, float) and not math.isfinite(o):
		return None
	if hasattr(o, "item"):
		return o.item()
	raise TypeError(type(o))


BEGIN = "<!-- table: generated by make figures, do not edit -->"
END = "<!-- end of table -->"
FAMILY_BEGIN = "<!-- family table: generated by make figures, do not edit -->"
FAMILY_END = "<!-- end of family table -->"


def refresh_doc(path, md, begin=BEGIN, end=END):
	"""Put the fresh table between the markers of path, so the report
	never shows numbers other than the ones this run measured."""
	with open(path, "r", encoding="utf-8") as f:
		text = f.read()
	i, j = text.find(begin), text.find(end)
	if i < 0 or j < i:
		print(f"figures: {path} has no table markers; not changed", file=sys.stderr)
		return
	text = text[:i + len(begin)] + "\n" + md + text[j:]
	with open(path, "w", encoding="utf-8") as f:
		f.write(text)


if __name__ == "__main__":
	sys.exit(main())
