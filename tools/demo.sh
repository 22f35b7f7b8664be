#!/usr/bin/env bash
# demo.sh - `make demo`: the main job on the reference machine. Brings up
# a vcan bus (in a virtme-ng guest where the host kernel has no CAN, via
# tools/guest.sh), starts bucketd on it unprivileged, plays two dig
# cycles (a normal one, then one that curls the bucket through its
# toggle) with the C player build/tools/canpace, prints the decoded
# outputs as they arrive (a line every 0.5 s), ends with a summary table,
# and writes demo-out/demo.png (true and tracked tip paths, sigma, the tip
# error against the samples each tick used, and beside it how late the bus
# delivered them). bucketd runs as nobody from a staged copy of itself and
# its configuration (tests/live/livebus.py), so the clone may live in a
# private directory.
#   SEED=N tools/demo.sh     another pair of cycles
#   FRONT=backhoe tools/demo.sh  the same on the reference backhoe
#                                (etc/reference-backhoe.ini; its cycles
#                                curl the bucket through the four-bar's
#                                dead point); FRONT=face_shovel, the
#                                default, is etc/reference-machine.ini
set -u
cd "$(dirname "$0")/.."
# The guest mounts the home folder read-only: give matplotlib its cache here.
export MPLCONFIGDIR=${MPLCONFIGDIR:-$PWD/build/mplconfig}
mkdir -p "$MPLCONFIGDIR"
PY=.venv/bin/python
OUT=demo-out
# make demo builds both first (and installs what they need: tools/deps.sh demo).
for f in build/bucketd build/tools/canpace; do
	[ -x "$f" ] || { echo "demo: $f missing (make demo builds it)" >&2; exit 1; }
done
case "${FRONT:-face_shovel}" in
face_shovel) CONFIG=etc/reference-machine.ini ;;
backhoe) CONFIG=etc/reference-backhoe.ini; OUT=demo-out/backhoe ;;
*) echo "demo: FRONT=$FRONT: not face_shovel or backhoe" >&2; exit 2 ;;
esac
mkdir -p "$OUT"
tools/tracegen --config "$CONFIG" --scenario demo --seed "${SEED:-1}" -o "$OUT/demo.log" || exit 1
# plot_demo.py imports livebus from tests/live; guest.sh passes PYTHONPATH on.
PYTHONPATH="$PWD/tests/live${PYTHONPATH:+:$PYTHONPATH}" tools/guest.sh "$PY" tools/plot_demo.py "$OUT/demo.log" --config "$CONFIG" --out "$OUT"
rc=$?
[ $rc -eq 0 ] && echo "demo: PNG in $PWD/$OUT/demo.png, summary in $OUT/summary.json"
exit $rc
