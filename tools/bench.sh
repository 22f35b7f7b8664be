#!/usr/bin/env bash
# tools/bench.sh BUILD - `make bench`: figures, never pass/fail.
#
#   1. the tracker step (build/bench/bench_tracker), pinned to one core:
#      median / p99 per step for Algorithm 1, Algorithms 2+3 away from and
#      at a singularity, the undistorted output stage, exact assembly; heap
#      calls per step
#   1b. instructions per tracker step under callgrind (bench_tracker --ir,
#      tools/bench/tracker_ir.py), if valgrind is installed: these repeat
#      exactly on a shared machine, so compare them across commits; with
#      the budgets and goals of tests/bench/budgets.txt beside them
#   1c. instructions per whole replay tick (tools/bench/replay_tick_ir.py:
#      bucketd --replay of the budgets' tick trace less an empty replay,
#      over its ticks), with its budget and goal, if valgrind is installed
#   1d. the DBC reader: load time and memory of a 600-message, 2 MB
#      database (build/bench/bench_dbc)
#   2-4. tools/bench/run.sh, if present (alternatives, replay, RSS, bus);
#      part 3 prints the hour replay's multiple of real time by CPU time
#      over BENCH_REPLAY_RUNS runs (default 3), part 4 its peak RSS
#   5. tools/fleet-replay: logs per second with 1 and 2 local Dask workers
#      and the scaling (tools/bench/fleet.py; BENCH_FLEET_LOGS,
#      BENCH_FLEET_SECONDS), if .venv has dask and pyarrow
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

if command -v valgrind >/dev/null && command -v callgrind_annotate >/dev/null; then
	steps=${BENCH_IR_STEPS:-$(awk '$1 == "steps" { print $2 }' tests/bench/budgets.txt)}
	echo "== tracker step, instructions (callgrind, $steps steps per case)"
	out=$(mktemp "${TMPDIR:-/tmp}/bench-ir.XXXXXX")
	taskset -c "$CPU" valgrind --tool=callgrind --callgrind-out-file="$out" \
		"$B/bench/bench_tracker" --ir "$steps" >/dev/null 2>&1
	python3 tools/bench/tracker_ir.py "$out"
	# the budgets and goals beside the figures (a figure here; make
	# bench-check is the check)
	python3 tools/bench/tracker_ir.py --check tests/bench/budgets.txt "$out" || true
	rm -f "$out"
	if [ -x "$B/bucketd" ]; then
		echo "== whole replay tick, instructions (callgrind)"
		PYTHONPATH=tools python3 -m bench.replay_tick_ir "$B/bucketd" etc/reference-machine.ini tests/bench/budgets.txt
	fi
else
	echo "== tracker step, instructions: valgrind is not installed, skipped"
fi

# The DBC reader on a whole machine's J1939 database (600 messages, 5,000
# signals, 2 MB; tests/dbc/make_large.py).
if [ -x "$B/bench/bench_dbc" ]; then
	echo "== DBC reader (core $CPU)"
	mkdir -p "$B/bench-data"
	${PYTHON:-.venv/bin/python} tests/dbc/make_large.py "$B/bench-data/large.dbc" >/dev/null
	taskset -c "$CPU" "$B/bench/bench_dbc" "$B/bench-data/large.dbc" 20
fi

if [ -x tools/bench/run.sh ]; then
	echo "== tools/bench/run.sh"
	BENCH_CPU=$CPU tools/bench/run.sh "$B"
fi

if .venv/bin/python -c 'import distributed, pyarrow' 2>/dev/null; then
	echo "== fleet-replay: logs per second, 1 and 2 Dask workers"
	PYTHONPATH=tools .venv/bin/python -m bench.fleet "$B"
else
	echo "== fleet-replay: .venv has no dask or pyarrow (tools/deps.sh fleet), skipped"
fi
