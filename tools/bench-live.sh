#!/usr/bin/env bash
# bench-live.sh [BUILD] - `make bench-live`: bucketd's latency on a real
# SocketCAN bus, against a minimal echo program on the same bus in the same
# run, at 200 Hz and at 1 kHz. Prints figures, never judges them.
#
# Per rate, on vcan0 (tools/guest.sh: the host's if it has vcan, else a
# QEMU guest): a candump -L recorder, build/tools/canecho (echoes each
# BucketCylinder frame), bucketd -i vcan0 at that rate with outputs at that
# rate, and build/tools/canpace sending tracegen's sensor log at its own
# pace. Then tools/bench/latency.py reads the recording: tick lateness,
# input-to-output latency, lost and late ticks, and the echo's latency;
# bucketd's peak RSS is read from /proc before it is stopped.
# docs/performance.md says what the figures mean.
#
# Each rate runs in each mode of BENCH_LIVE_MODES: "default", bucketd as
# it starts with no settings, and "rt", under SCHED_FIFO priority 40 with
# its memory locked (chrt -f 40, --mlock, RLIMIT_MEMLOCK 16 MiB: the
# real-time drop-in of docs/deploy.md).
#
# Environment: BENCH_LIVE_SECONDS (default 300 per rate and mode),
# BENCH_LIVE_RATES (default "200 1000"), BENCH_LIVE_MODES (default
# "default rt"); tools/guest.sh's BUCKETD_GUEST_* settings.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}
PY=${PYTHON:-.venv/bin/python}
export PYTHONPATH="tools${PYTHONPATH:+:$PYTHONPATH}"  # bench and bucketsim, run as modules
SECONDS_PER_RATE=${BENCH_LIVE_SECONDS:-300}
RATES=${BENCH_LIVE_RATES:-200 1000}
MODES=${BENCH_LIVE_MODES:-default rt}
CFG=${BENCH_CONFIG:-etc/reference-machine.ini}
OUT=$B/bench-live
IFACE=vcan0
ECHO_IN=18FF1283  # BucketCylinder (dbc/bucketd.dbc)
ECHO_OUT=18FFEEB1 # not in the DBC: nobody else sends or reads it

# ------------------------------------------------ inside: vcan0 is up
# (the settings come as arguments: guest.sh forwards only BUCKETD_* variables)
if [ "${1:-}" = --inner ]; then
	B=$2 SECONDS_PER_RATE=$3 RATES=$4 CFG=$5 MODES=$6
	OUT=$B/bench-live
	tmp=$(mktemp -d)
	trap 'rm -rf "$tmp"' EXIT
	for r in $RATES; do
		# How fast the tracker runs here: under QEMU's TCG every floating-
		# point instruction is emulated, so this is the figure that says
		# whether live mode can keep up in this guest at all.
		# Ten seconds of the input are enough for a speed.
		head -n $(( r * 3 * 10 )) "$OUT/in_$r.log" > "$tmp/in10.log"
		timeout 120 "$B/bucketd" -c "$CFG" --rate "$r" --output-rate "$r" --replay "$tmp/in10.log" \
			--stats > /dev/null 2> "$OUT/guest_replay_$r.txt" || true
		for m in $MODES; do
			k=$r-$m
			case $m in
			default) run=() ;;
			rt) ulimit -l 16384; run=(chrt -f 40) ;;
			*) echo "bench-live: unknown mode $m (default, rt)" >&2; exit 2 ;;
			esac
			echo "bench-live: $r Hz, $m, for $SECONDS_PER_RATE s on $IFACE ($(uname -r), $(nproc) CPUs)"
			# Record into the guest's own file system: a 9p share is slow.
			candump -L "$IFACE" > "$tmp/rec_$k.log" &
			rec=$!
			"$B/tools/canecho" "$IFACE" "$ECHO_IN" "$ECHO_OUT" 2> "$OUT/echo_$k.err" &
			echo_pid=$!
			"${run[@]}" "$B/bucketd" -i "$IFACE" -c "$CFG" --rate "$r" --output-rate "$r" \
				$([ "$m" = rt ] && echo --mlock) 2> "$OUT/bucketd_$k.err" &
			bpid=$!
			sleep 1
			# A starved guest sends late; stop after the log's length and a
			# margin and judge what was recorded.
			timeout $(( SECONDS_PER_RATE + 30 )) "$B/tools/canpace" "$IFACE" "$OUT/in_$r.log" \
				2> "$OUT/pace_$k.err" || echo "canpace: stopped after $(( SECONDS_PER_RATE + 30 )) s, behind its log" >> "$OUT/pace_$k.err"
			sleep 0.5
			grep -E '^(VmHWM|VmRSS|VmLck|RssAnon|RssFile):' "/proc/$bpid/status" | tr -s ' \t' ' ' \
				> "$OUT/rss_$k.txt" || true
			kill "$bpid" "$echo_pid" 2>/dev/null || true
			wait "$bpid" 2>/dev/null || true
			wait "$echo_pid" 2>/dev/null || true
			sleep 0.2
			kill "$rec" 2>/dev/null || true
			wait "$rec" 2>/dev/null || true
			cp "$tmp/rec_$k.log" "$OUT/rec_$k.log"
		done
	done
	exit 0
fi

# ------------------------------------------------ outside: the host
for f in "$B/bucketd" "$B/tools/canecho" "$B/tools/canpace"; do
	[ -x "$f" ] || { echo "bench-live: $f is missing (make bench-live builds it)" >&2; exit 1; }
done
mkdir -p "$OUT"
rm -f "$OUT"/rec_*.log "$OUT"/rss_*.txt "$OUT/summary.txt"
for r in $RATES; do
	# Sensor input at the tick rate: normal dig cycles, tracegen's noise.
	tools/tracegen --config "$CFG" --scenario normal --duration "$SECONDS_PER_RATE" \
		--rate "$r" --truth-rate 10 --seed 1 -o "$OUT/in_$r.log" > /dev/null
done
# Everything the guest needs is under the repository (shared read-write).
nruns=$(( $(echo "$RATES" | wc -w) * $(echo "$MODES" | wc -w) ))
BUCKETD_GUEST_TIMEOUT=${BUCKETD_GUEST_TIMEOUT:-$(( 300 + (SECONDS_PER_RATE + 200) * nruns ))} \
	tools/guest.sh tools/bench-live.sh --inner "$B" "$SECONDS_PER_RATE" "$RATES" "$CFG" "$MODES" ||
	echo "bench-live: the guest run failed; analysing what it recorded" >&2

{
	echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs, host kernel $(uname -r)"
	for r in $RATES; do
		for m in $MODES; do
			k=$r-$m
			[ -s "$OUT/rec_$k.log" ] || { echo "live [$r Hz, $m]: no recording"; continue; }
			# The tick of every live output: replay the recorded input
			# (kernel stamps) and match frames, as live and replay agree
			# frame for frame.
			"$B/bucketd" -c "$CFG" --rate "$r" --output-rate "$r" --replay "$OUT/rec_$k.log" \
				> "$OUT/replay_$k.log" 2> /dev/null
			"$PY" -m bench.latency "$OUT/rec_$k.log" --rate "$r" --label "$r Hz, $m" \
				--replay-out "$OUT/replay_$k.log" --echo-in "$ECHO_IN" --echo-out "$ECHO_OUT"
			echo "  bucketd --replay speed inside the guest: $(sed -n 's/^ *speed *//p' "$OUT/guest_replay_$r.txt")"
			echo "  sender: $(cat "$OUT/pace_$k.err")"
			if [ -s "$OUT/rss_$k.txt" ]; then
				echo "  bucketd live memory at $r Hz, $m: $(tr '\n' ' ' < "$OUT/rss_$k.txt")"
			fi
			grep -hE 'late by|dropped|lost|mlock' "$OUT/bucketd_$k.err" | tail -n 3 | sed 's/^/  bucketd: /' || true
		done
	done
} | tee "$OUT/summary.txt"
