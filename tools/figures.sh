#!/bin/sh
# figures.sh - make figures: regenerate docs/figures/ and the table of
# docs/evaluation.md from the trace generator and the real bucketd binary.
#
#   FIGURES_QUICK=1   the reduced plan (one seed, short traces, coarse sweeps)
#   FIGURES_OUT=DIR   where the PNGs, table.csv, table.md and results.json go
#                     (default docs/figures; the table in docs/evaluation.md
#                     is refreshed only for a full run into docs/figures)
#   FIGURES_WORK=DIR  traces and bucketd outputs (default build/figures;
#                     emptied first, so nothing stale from an older binary
#                     or generator is ever reused)
#   FIGURES_JOBS=N    parallel runs (default: the number of CPUs)
#   BUCKETD=PATH      the binary (default build/bucketd)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
py="$root/.venv/bin/python"
[ -x "$py" ] || { echo "figures: $py missing; run tools/deps.sh" >&2; exit 1; }
out=${FIGURES_OUT:-$root/docs/figures}
work=${FIGURES_WORK:-$root/build/figures}
bucketd=${BUCKETD:-$root/build/bucketd}
[ -x "$bucketd" ] || { echo "figures: $bucketd missing; run make" >&2; exit 1; }

set -- --out "$out" --work "$work"
[ "${FIGURES_QUICK:-0}" = 1 ] && set -- "$@" --quick
[ -n "${FIGURES_JOBS:-}" ] && set -- "$@" --jobs "$FIGURES_JOBS"
if [ "${FIGURES_QUICK:-0}" != 1 ] && [ "$(cd "$out" 2>/dev/null && pwd)" = "$root/docs/figures" ]; then
	set -- "$@" --doc "$root/docs/evaluation.md"
fi

rm -rf "$work"
mkdir -p "$work"
# Every run uses one snapshot of the binary: others may relink
# build/bucketd while the figures are being made.
cp "$bucketd" "$work/bucketd"
set -- "$@" --bucketd "$work/bucketd"
start=$(date +%s)
PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}" MPLBACKEND=Agg "$py" -m figures "$@"
echo "figures: done in $(( $(date +%s) - start )) s" >&2
