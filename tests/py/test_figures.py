"""A reduced `make figures` (FIGURES_QUICK=1) into a temporary directory.

Checks that every file is produced, that the PNGs are real images, and
that the table's numbers are finite and consistent with each other and
with what the scenarios are: RMS never above the maximum, distorted time
within the trace, Algorithms 2+3 never losing the closure on normal
cycles, the deformed output distorted on the bucket toggle and nowhere
on normal cycles. Any of these fails if the figures code or bucketd
regresses.
"""

import csv
import json
import math
import os
import subprocess

import pytest

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIGURES_SH = os.path.join(REPO, "tools", "figures.sh")
BUCKETD = os.path.join(REPO, "build", "bucketd")
PNGS = ("fig4-tip-paths.png", "fig5-sigma.png", "fig6-rate.png", "fig7-alpha-beta.png",
	"fig8-sigma-threshold.png", "fig9-smoothing-window.png", "fig10-family-max-cdf.png",
	"fig11-family-worst.png")
METHODS = ("Algorithm 1", "Algorithms 2+3, deformed output", "Algorithms 2+3, undistorted output")
SCENARIOS = ("normal", "bucket toggle", "stick toggle", "5 mm pin error", "dropouts",
	     "backhoe normal", "backhoe bucket dead point", "backhoe stick toggle", "backhoe 5 mm pin error")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
	assert os.access(BUCKETD, os.X_OK), "build/bucketd missing: make test-py builds it first"
	out = tmp_path_factory.mktemp("figures")
	env = dict(os.environ, FIGURES_QUICK="1", FIGURES_OUT=str(out / "out"),
		   FIGURES_WORK=str(out / "work"), BUCKETD=BUCKETD)
	r = subprocess.run([FIGURES_SH], env=env, cwd=REPO, capture_output=True, text=True, timeout=600)
	assert r.returncode == 0, r.stderr[-4000:]
	return out / "out"


@pytest.fixture(scope="module")
def rows(quick):
	with open(quick / "table.csv", newline="") as f:
		return list(csv.DictReader(f))


def test_every_file_is_produced(quick):
	for name in PNGS:
		p = quick / name
		assert p.exists(), name
		with open(p, "rb") as f:
			assert f.read(8) == b"\x89PNG\r\n\x1a\n", name
		assert p.stat().st_size > 20000, f"{name}: suspiciously small"
	for name in ("table.csv", "table.md", "family.md", "results.json"):
		assert (quick / name).stat().st_size > 0, name


def test_table_has_every_method_and_scenario(rows):
	got = {(r["method"], r["scenario"]) for r in rows}
	assert got == {(m, s) for m in METHODS for s in SCENARIOS}
	assert len(rows) == len(got)


def test_table_numbers_finite_and_consistent(rows):
	for r in rows:
		what = f"{r['method']} / {r['scenario']}"
		v = {k: float(r[k]) for k in ("rms_m", "max_m", "p99_m", "distorted_s", "singular_s",
					       "invalid_s", "trace_s", "extra_reseeds")}
		for k, x in v.items():
			assert math.isfinite(x), f"{what}: {k} = {x}"
			assert x >= 0, f"{what}: {k} = {x}"
		assert v["rms_m"] > 0, what  # noise alone gives an error
		assert v["rms_m"] <= v["max_m"], what
		assert v["p99_m"] <= v["max_m"], what
		assert v["distorted_s"] <= v["trace_s"], what
		assert v["singular_s"] <= v["trace_s"], what
		assert v["invalid_s"] <= v["trace_s"], what
		runs, lost = int(r["runs"]), int(r["lost_runs"])
		assert 0 <= lost <= runs and runs >= 1, what
		assert r["lost"] == ("yes" if lost else "no"), what


def _row(rows, method, scenario):
	(r,) = [x for x in rows if x["method"] == method and x["scenario"] == scenario]
	return r


@pytest.mark.parametrize("scenario", ["normal", "backhoe normal"])
def test_robust_tracker_holds_normal_cycles(rows, scenario):
	for m in METHODS[1:]:
		r = _row(rows, m, scenario)
		assert r["lost"] == "no", m
		# sigma stays well above sigma_t on a normal cycle: nothing to deform.
		assert float(r["distorted_s"]) == 0.0, m
		assert float(r["max_m"]) < 0.05, m


@pytest.mark.parametrize("scenario", ["bucket toggle", "backhoe bucket dead point"])
def test_deformed_output_is_flagged_on_the_toggle(rows, scenario):
	r = _row(rows, "Algorithms 2+3, deformed output", scenario)
	assert float(r["distorted_s"]) > 0.0
	assert float(r["singular_s"]) >= float(r["distorted_s"]) - 1e-9
	# The undistorted output re-solves on the true geometry while the
	# reference is deformed: it must beat the deformed output there.
	u = _row(rows, "Algorithms 2+3, undistorted output", scenario)
	assert float(u["max_m"]) < float(r["max_m"])


def test_results_json_matches_table(quick, rows):
	with open(quick / "results.json") as f:
		res = json.load(f)
	assert res["quick"] is True
	assert set(res["figures"]) == set(PNGS)
	assert not set(res["eval_seeds"]) & set(res["tune_seeds"])
	for a, b in zip(res["table"], rows):
		assert a["method"] == b["method"] and a["scenario"] == b["scenario"]
		assert math.isclose(a["rms_m"], float(b["rms_m"]), rel_tol=1e-5)
	for key, series in res["rates"].items():
		for p in series:
			assert math.isfinite(p["rms_m"]) and p["rms_m"] <= p["max_m"], key


def test_family_summary_consistent(quick):
	"""The randomized family ran on the reference and at least one derived
	machine, every method on every member, and each row's figures are
	ordered as a distribution's must be."""
	with open(quick / "results.json") as f:
		fam = json.load(f)["family"]
	assert fam["members"] > 0
	assert "reference" in fam["machines"] and len(fam["machines"]) >= 2
	assert "backhoe" in fam["machines"]
	rows = fam["rows"]
	assert {r["method"] for r in rows} == set(METHODS)
	for r in rows:
		what = f"{r['method']} / {r['machine']} / {r['family']}"
		assert r["runs"] >= 1, what
		assert 0 < r["max_median_m"] <= r["max_p95_m"] <= r["max_worst_m"], what
		assert 0 < r["rms_worst_m"] <= r["max_worst_m"], what
		assert r["recovery_worst_s"] >= 0, what
		assert 0 <= r["lost_runs"] <= r["over_limits"] <= r["runs"], what
	(total,) = [r for r in rows if r["machine"] == "all" and r["method"] == METHODS[2]]
	assert total["runs"] == fam["members"]
	# The family reaches the bucket toggle: the deformed output is far
	# worse there than the undistorted one.
	(dfm,) = [r for r in rows if r["machine"] == "all" and r["method"] == METHODS[1]]
	assert dfm["max_worst_m"] > total["max_worst_m"]
