#!/bin/sh
# figures.sh - make figures: regenerate docs/figures/ and the tables of
# docs/evaluation.md from the trace generator and the real bucketd binary,
# then the reduced plan's tables in tests/figures/quick/ (what
# tests/py/test_figures.py compares its own reduced run with).
#
#   FIGURES_QUICK=1   the reduced plan only (one seed, short traces, coarse
#                     sweeps; make figures-quick): its table.csv, table.md,
#                     family.md and results.json go to tests/figures/quick/
#                     unless FIGURES_OUT is given
#   FIGURES_OUT=DIR   where the PNGs, table.csv, table.md and results.json go
#                     (default docs/figures; the tables in docs/evaluation.md
#                     and tests/figures/quick/ are refreshed only for a full
#                     run into docs/figures)
#   FIGURES_WORK=DIR  traces and bucketd outputs (default build/figures;
#                     emptied first, so nothing stale from an older binary
#                     or generator is ever reused)
#   FIGURES_JOBS=N    parallel runs (default: the number of CPUs)
#   BUCKETD=PATH      the binary (default build/bucketd)
#
# Every file written is a function of the code alone (seeds fixed, no
# times or machine names in it): run twice, the tables come out the same.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
py="$root/.venv/bin/python"
[ -x "$py" ] || { echo "figures: $py missing; run tools/deps.sh" >&2; exit 1; }
out=${FIGURES_OUT:-$root/docs/figures}
work=${FIGURES_WORK:-$root/build/figures}
bucketd=${BUCKETD:-$root/build/bucketd}
[ -x "$bucketd" ] || { echo "figures: $bucketd missing; run make" >&2; exit 1; }

quick=${FIGURES_QUICK:-0}
quick_dir=$root/tests/figures/quick
QUICK_FILES="table.csv table.md family.md results.json"
full_docs=0
if [ "$quick" != 1 ] && [ "$(cd "$out" 2>/dev/null && pwd)" = "$root/docs/figures" ]; then
	full_docs=1
fi
if [ "$quick" = 1 ] && [ -z "${FIGURES_OUT:-}" ]; then
	out=$work/out
fi

rm -rf "$work"
mkdir -p "$work"
# Every run uses one snapshot of the binary: others may relink
# build/bucketd while the figures are being made.
cp "$bucketd" "$work/bucketd"
start=$(date +%s)

# figures OUT WORK [--quick] [--doc FILE]: one plan.
figures() {
	o=$1 w=$2
	shift 2
	set -- --out "$o" --work "$w" --bucketd "$work/bucketd" "$@"
	[ -n "${FIGURES_JOBS:-}" ] && set -- "$@" --jobs "$FIGURES_JOBS"
	PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}" MPLBACKEND=Agg "$py" -m figures "$@"
}

# keep_quick DIR: the reduced plan's tables from DIR into tests/figures/quick/.
keep_quick() {
	mkdir -p "$quick_dir"
	for f in $QUICK_FILES; do
		cp "$1/$f" "$quick_dir/$f"
	done
	echo "figures: the reduced plan's tables in $quick_dir" >&2
}

if [ "$quick" = 1 ]; then
	figures "$out" "$work" --quick
	[ -z "${FIGURES_OUT:-}" ] && keep_quick "$out"
elif [ "$full_docs" = 1 ]; then
	figures "$out" "$work" --doc "$root/docs/evaluation.md"
	figures "$work/quick-out" "$work/quick" --quick > /dev/null
	keep_quick "$work/quick-out"
else
	figures "$out" "$work"
fi
echo "figures: done in $(( $(date +%s) - start )) s" >&2
