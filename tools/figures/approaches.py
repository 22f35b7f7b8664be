"""The randomized evaluation family in `make figures` (issue 16).

Every member of bucketsim.family (approaches to each singular place of
each machine: the bucket toggle ends the machine has, the stick's stroke
ends) on the reference machine and on the variants bucketsim.family
derives from it, each replayed by bucketd with every method of
experiments.METHODS. Per run: maximum and RMS tip error, the time to get
back under 10 mm after the singular stretch, loss of closure; per method
the distribution of the runs' maxima, and the worst run's tip path.
"""


import numpy as np

from bucketsim import family, geometry, ini

from . import experiments, runner

# What every run of the undistorted output must meet (issue 16), and the
# aim for the maximum.
LIMITS = {"max": 0.050, "rms": 0.005, "recovery_s": 0.5}
AIM_MAX_M = 0.030

# Members per place: each bucket toggle end a machine has, each stick
# stroke end.
MEMBERS = {"bucket-toggle": 50, "stick-end": 10}
MEMBERS_QUICK = {"bucket-toggle": 3, "stick-end": 1}
# Member seeds are FAMILY_EVAL_SEED0 + n (evaluation) and
# FAMILY_TUNE_SEED0 + n (tuning); neither range meets the other seed
# sets of experiments.py.
FAMILY_EVAL_SEED0 = 930000
FAMILY_TUNE_SEED0 = 940000
KEEP = ("n", "rms", "max", "lost", "flip", "reseeds", "recovery_s", "singular_true_s", "rms_moving",
	"along_moving", "distorted_s", "invalid_s", "duration_s", "sigma_true_min", "command",
	"sigma_n_over", "sigma_median", "max_plain", "bin_n", "bin_over", "bin_sse", "bin_max")


def machines(env, quick):
	"""[(name, config path)]: the reference and its variants, then the
	reference backhoe and its variants, each variant accepted by bucketd
	--check-config (runner.machine_config)."""
	out = []
	for base, cfg, variants in (("reference", env.config, family.VARIANTS),
				    ("backhoe", runner.BACKHOE_CONFIG, family.BACKHOE_VARIANTS)):
		with open(cfg, "r", encoding="utf-8") as f:
			text = f.read()
		out.append((base, cfg))
		for name, kw in variants[:1] if quick else variants:
			out.append((name, runner.machine_config(env, name, family.variant(text, name=name, **kw))))
	return out


def members(env, quick, seed0=FAMILY_EVAL_SEED0):
	"""{(machine, place, seed): (config, family kind)} of the plan."""
	counts = MEMBERS_QUICK if quick else MEMBERS
	plan = {}
	for name, cfg in machines(env, quick):
		g = geometry.geometry_of(geometry.load_machine(cfg))
		for key, kind, _, _ in family.singular_places(g):
			for n in range(counts[kind]):
				plan[(name, key, seed0 + n)] = (cfg, kind)
	return plan


def member_job(env, machine, cfg, place, seed, sigma_t, methods=None):
	"""One member: its trace, and the run of each method of
	experiments.METHODS (those keyed in `methods`, default all)."""
	tr = runner.make_family_trace(env, machine, cfg, place, seed)
	out = {}
	for key, _, opts in experiments.METHODS:
		if methods is None or key in methods:
			r = runner.run(env, tr, opts, 200.0, cfg, False, sigma_t)
			out[key] = {k: r.get(k) for k in KEEP}
	return {"trace": tr, "config": cfg, "runs": out}


def run_family(jobs, env, quick, seed0=FAMILY_EVAL_SEED0, per_place=None, methods=None):
	"""Generate and run the family once: (plan, {config: its
	sigma_threshold}, {member key: member_job()}). per_place keeps the
	first that many members of each place; methods as member_job()'s."""
	plan = members(env, quick, seed0)
	if per_place is not None:
		plan = {mk: v for mk, v in plan.items() if mk[2] - seed0 < per_place}
	sig_t = {cfg: ini.read(cfg).number("tracker", "sigma_threshold", 0.15) for cfg, _ in plan.values()}
	res = jobs.map(member_job, {mk: (env, mk[0], cfg, mk[1], mk[2], sig_t[cfg], methods)
				    for mk, (cfg, _) in plan.items()})
	return plan, sig_t, res


def meets(r):
	"""Which limits a run breaks: a list of names (empty: it meets them all)."""
	bad = [k for k, lim in LIMITS.items() if not r[k] <= lim]
	if r["lost"]:
		bad.append("lost")
	return bad


def summary(res, plan):
	"""Rows per method x machine x family kind, and per method overall."""
	rows = []
	groups = {}
	for mk, (cfg, kind) in plan.items():
		groups.setdefault((mk[0], kind), []).append(mk)
	for key, mname, _ in experiments.METHODS:
		for (machine, kind), mks in list(groups.items()) + [(("all", "all"), list(plan))]:
			runs = [res[mk]["runs"][key] for mk in mks]
			mx = np.array([r["max"] for r in runs])
			worst = mks[int(np.argmax(mx))]
			rows.append({
				"method": mname, "key": key, "machine": machine, "family": kind, "runs": len(runs),
				"max_median_m": float(np.median(mx)), "max_p95_m": float(np.percentile(mx, 95)),
				"max_worst_m": float(mx.max()),
				"rms_worst_m": max(r["rms"] for r in runs),
				"recovery_worst_s": max(r["recovery_s"] for r in runs),
				"rms_moving_worst_m": max(r["rms_moving"] for r in runs),
				# How far behind the true tip the output ran on average
				# while moving, in the run where it was furthest behind.
				"lag_worst_m": max(-r["along_moving"] for r in runs),
				"lost_runs": sum(1 for r in runs if r["lost"]),
				"over_limits": sum(1 for r in runs if meets(r)),
				"over_aim": int(np.sum(mx > AIM_MAX_M)),
				"worst": "/".join(str(x) for x in worst),
			})
	return rows


def markdown(rows):
	out = ["| method | machine | family | runs | median of max | 95 % of max | worst max | worst RMS | "
	       "worst RMS moving | worst lag | worst recovery | lost | runs over a limit | max over 30 mm |",
	       "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
	for r in rows:
		out.append(f"| {r['method']} | {r['machine']} | {r['family']} | {r['runs']} | "
			   f"{r['max_median_m'] * 1000:.1f} mm | {r['max_p95_m'] * 1000:.1f} mm | "
			   f"{r['max_worst_m'] * 1000:.1f} mm | {r['rms_worst_m'] * 1000:.2f} mm | "
			   f"{r['rms_moving_worst_m'] * 1000:.2f} mm | {r['lag_worst_m'] * 1000:.2f} mm | "
			   f"{r['recovery_worst_s']:.2f} s | "
			   f"{r['lost_runs']} | {r['over_limits']} | {r['over_aim']} |")
	return "\n".join(out) + "\n"


def failures(res, plan, key="undistorted"):
	"""The runs of one method that break a limit, worst maximum first:
	[(member key, limits broken, run, draw)]."""
	out = []
	for mk in plan:
		r = res[mk]["runs"][key]
		bad = meets(r)
		if bad:
			out.append((mk, bad, r, runner.trace_meta(res[mk]["trace"])["family"]))
	out.sort(key=lambda x: -x[2]["max"])
	return out


def worst_series(env, res, plan, sigma_t, key="undistorted"):
	"""The member with the largest maximum of method `key`, and every
	method's run of it with its decoded outputs (the runs are cached: no
	replay). sigma_t: {config path: its sigma_threshold}."""
	mk = max(plan, key=lambda m: res[m]["runs"][key]["max"])
	tr, cfg = res[mk]["trace"], res[mk]["config"]
	return mk, {k: runner.run(env, tr, opts, 200.0, cfg, True, sigma_t[cfg])
		    for k, _, opts in experiments.METHODS}
