"""The comparison table: methods x scenarios, pooled over seeds."""

import csv
import math

import numpy as np

COLUMNS = ("method", "scenario", "runs", "rms_m", "max_m", "p99_m", "distorted_s", "singular_s",
	   "invalid_s", "trace_s", "extra_reseeds", "lost_runs", "lost")


def pool(results):
	"""One table row from the runs of one method on one scenario's seeds:
	RMS over all their valid outputs, the largest error, the mean time
	per run with distorted output, and loss of closure if any run lost it."""
	n = sum(r["n"] for r in results)
	sq = sum(r["rms"] ** 2 * r["n"] for r in results if r["n"])
	lost = sum(1 for r in results if r["lost"])
	return {
		"runs": len(results),
		"rms_m": math.sqrt(sq / n) if n else float("nan"),
		"max_m": max(r["max"] for r in results),
		"p99_m": float(np.mean([r["p99"] for r in results])),
		"distorted_s": float(np.mean([r["distorted_s"] for r in results])),
		"singular_s": float(np.mean([r.get("singular_s", 0.0) for r in results])),
		"invalid_s": float(np.mean([r["invalid_s"] for r in results])),
		"trace_s": float(np.mean([r["duration_s"] for r in results])),
		# metrics.compare() counts the re-seeds after the first seed.
		"extra_reseeds": float(np.mean([r.get("reseeds", 0) for r in results])),
		"sigma_true_min": min(r["sigma_true_min"] for r in results),
		"sigma_ref_min": min(r.get("sigma_ref_min", float("nan")) for r in results),
		"rms_tick_m": math.sqrt(sum(r["rms_tick"] ** 2 * r["n"] for r in results if r["n"]) / n) if n else float("nan"),
		# The highest true sigma at which a run's error first passed 5 cm.
		"sigma_true_first_5cm": max((r["sigma_true_first_5cm"] for r in results
					     if r.get("sigma_true_first_5cm") is not None), default=None),
		"lost_runs": lost,
		"lost": "yes" if lost else "no",
	}


def write_csv(path, rows):
	with open(path, "w", newline="", encoding="utf-8") as f:
		w = csv.DictWriter(f, fieldnames=COLUMNS)
		w.writeheader()
		for r in rows:
			w.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in COLUMNS})


def markdown(rows):
	out = ["| method | scenario | RMS tip error | max tip error | distorted output | reference deformed | "
	       "re-seeds per run | inf sigma true / reference | loss of closure |",
	       "|---|---|---:|---:|---:|---:|---:|---:|---|"]
	for r in rows:
		out.append(f"| {r['method']} | {r['scenario']} | {r['rms_m'] * 1000:.1f} mm | {r['max_m'] * 1000:.0f} mm | "
			   f"{r['distorted_s']:.2f} s of {r['trace_s']:.0f} s | {r['singular_s']:.2f} s | "
			   f"{r['extra_reseeds']:.1f} | {r['sigma_true_min']:.3f} / {r['sigma_ref_min']:.3f} | {r['lost']} ({r['lost_runs']}/{r['runs']}) |")
	return "\n".join(out) + "\n"
