#!/usr/bin/env bash
# soak.sh BUILD_DIR - the long run of `make soak` (SOAK_HOURS, default 24).
#
# Makes the one-hour mixed trace with tools/tracegen (cached in
# BUILD_DIR/soak/, remade when the generator or the config changes), then
# tools/soak.py streams SOAK_HOURS copies of it, each shifted by an hour,
# through BUILD_DIR/bucketd --replay - and checks the outputs hour by hour
# against the truth and the daemon's memory at 1 h and at the end. See
# tools/soak.py for the pass marks. Figures: BUILD_DIR/soak/soak.json.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
hours=${SOAK_HOURS:-24}
seed=${SOAK_SEED:-7}
py=${PYTHON:-.venv/bin/python}
dir=$build/soak
bin=$build/bucketd
[ -x "$bin" ] || { echo "soak: $bin not built" >&2; exit 1; }
mkdir -p "$dir"

trace=$dir/hour.log
if [ ! -s "$trace" ] || [ ! -s "$dir/hour.truth.csv" ] ||
	[ -n "$(find tools/bucketsim tools/tracegen etc/reference-machine.ini dbc/bucketd.dbc -newer "$trace" -print -quit)" ] ||
	[ "$(cat "$dir/hour.seed" 2>/dev/null)" != "$seed" ]; then
	echo "soak: generating the one-hour trace (seed $seed)"
	tools/tracegen --config etc/reference-machine.ini --scenario hour --seed "$seed" -o "$trace" >/dev/null
	echo "$seed" >"$dir/hour.seed"
fi
echo "soak: $hours h through $bin"
exec "$py" tools/soak.py --bucketd "$bin" --trace "$trace" --truth "$dir/hour.truth.csv" \
	--config etc/reference-machine.ini --dbc dbc/bucketd.dbc --hours "$hours" --out "$dir"
