#!/usr/bin/env bash
# tools/bench.sh BUILD - `make bench`: figures, never pass/fail.
#
#   1. the tracker step (build/bench/bench_tracker), pinned to one core:
#      median / p99 per step for Algorithm 1, Algorithms 2+3 away from and
#      at a singularity, the undistorted output stage, exact assembly; heap
#      calls per step
#   2-4. tools/bench/run.sh, if present (alternatives, replay, RSS, bus)
#
# BENCH_CPU picks the core (default 0). The machines are shared: compare
# figures within one run.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}
CPU=${BENCH_CPU:-0}

[ -x "$B/bench/bench_tracker" ] || { echo "bench: $B/bench/bench_tracker is missing (make benches)" >&2; exit 1; }
echo "== tracker step (core $CPU, $(nproc) cores, $(uname -m))"
taskset -c "$CPU" "$B/bench/bench_tracker" "${BENCH_STEPS:-200000}"

if [ -x tools/bench/run.sh ]; then
	echo "== tools/bench/run.sh"
	BENCH_CPU=$CPU tools/bench/run.sh "$B"
fi
