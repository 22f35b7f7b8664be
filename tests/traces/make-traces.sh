#!/usr/bin/env bash
# make-traces.sh - regenerate the replay-regression traces in tests/traces/
# with the harness's generator (tools/tracegen), deterministically (fixed
# seeds), each with a header that says what it is and how it was made.
#
#   tests/traces/make-traces.sh          rewrite every NAME.log
#   make regress-rebuild                 then regenerate the expectations
#
# Only the .log files are kept; tracegen's truth CSV and metadata are not
# needed by the regression (it checks bucketd against its own past output;
# accuracy against the truth is the live and python suites' business).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=tests/traces
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# trace NAME DESCRIPTION POSTPROCESS BUCKETD-ARGS TRACEGEN-ARGS...
# POSTPROCESS is "" or the name of a function below that edits the log;
# BUCKETD-ARGS ("" for none) become the "# bucketd-args:" header line that
# tests/traces/regress.sh passes to the replay. A trace with a configuration of
# its own, tests/traces/NAME.ini (tests/traces/regress.sh replays with it), is
# generated for that machine, and through its [inputs] mapping when it
# has one: the sensor frames are then in that DBC's format.
trace() {
	local name=$1 desc=$2 post=$3 bargs=$4 cfg=etc/reference-machine.ini
	local -a inputs=()
	shift 4
	if [ -f "$out/$name.ini" ]; then
		cfg=$out/$name.ini
		if grep -q '^\[inputs\]' "$cfg"; then inputs=(--inputs "$cfg"); fi
	fi
	tools/tracegen --config "$cfg" "${inputs[@]}" "$@" -o "$tmp/$name.log" >/dev/null
	{
		echo "# name: $name"
		echo "# description: $desc"
		echo "# made with: tools/tracegen --config $cfg${inputs[*]:+ ${inputs[*]}} $* -o $name.log"
		[ -z "$post" ] || echo "# then: $post (tests/traces/make-traces.sh)"
		[ -z "$bargs" ] || echo "# bucketd-args: $bargs"
		echo "# regenerate: tests/traces/make-traces.sh; expectations: make regress-rebuild"
		if [ -n "$post" ]; then "$post" <"$tmp/$name.log"; else cat "$tmp/$name.log"; fi
	} >"$out/$name.log"
	echo "$out/$name.log: $(grep -vc '^#' "$out/$name.log") lines"
}

# Corrupt lines of every kind the reader refuses, a frame stamped a second
# before its predecessor, and harmless blank and comment lines, at fixed
# places; injected lines carry the time stamp of the line they precede,
# so only the one meant to go backwards does.
corrupt_lines() {
	awk '
	{ ts = $1; sec = substr(ts, 2, 10) + 0; frac = substr(ts, 13, 6) }
	NR == 100  { print "this is not a candump line" }
	NR == 200  { print ts " vcan0 18FF1081##1AABBCCDD" }          # CAN FD
	NR == 300  { print ts " vcan0 18FF1081#001122334455667788" }  # 9 bytes
	NR == 400  { print substr(ts, 1, 8) }                         # truncated
	NR == 500  { print ts " vcan0 18FF1081#0011223" }             # odd hex digits
	NR == 600  { print ts " vcan0 18FF1#00" }                     # id width
	NR == 700  { l = ts " vcan0 18FF1081#"; for (i = 0; i < 600; i++) l = l "0"; print l } # too long
	NR == 800  { print ""; print "# a comment in the middle is not corrupt" }
	NR == 900  { printf "(%010d.%s) vcan0 18FF1081#E803000000000000\n", sec - 1, frac } # backwards
	NR == 1000 { print ts " vcan0 18FF1081#0011223344556677 trailing" }
	{ print }
	'
}

# CAN error frames (bus errors, controller problems) among the samples:
# the engine counts them in TrackerStatus and goes on.
error_frames() {
	awk '
	NR == 300  { print $1 " vcan0 20000004#0004000000000000" }  # controller: rx warning
	NR == 900  { print $1 " vcan0 20000088#0000080000000000" }  # protocol violation + no ack
	NR == 1500 { print $1 " vcan0 20000040#0000000000000000" }  # bus off
	{ print }
	'
}

# J1939 contention for bucketd's address 0xB0 (docs/bus.md, "J1939"): at
# about 1 s another ECU claims 0x80; at about 2 s an ECU with a lower NAME
# (0x0000010000000001, higher priority) claims 0xB0, and at about 3 s a
# Request for Address Claim to global comes from 0x10.
lower_name_claims() {
	awk '
	NR == 600  { print $1 " vcan0 18EEFF80#0500000000010000" }  # NAME ...05 on 0x80
	NR == 1200 { print $1 " vcan0 18EEFFB0#0100000000010000" }  # NAME ...01 on 0xB0
	NR == 1800 { print $1 " vcan0 18EAFF10#00EE00" }            # request: address claim
	{ print }
	'
}

# An ECU with a higher NAME (lower priority) claims 0xB0 at about 2 s:
# bucketd defends it; then a Request for Address Claim to global, a
# Request for the ECU identification to bucketd (a BAM), and a bus-off
# recovery (error class CAN_ERR_RESTARTED): bucketd claims again.
higher_name_claims() {
	awk '
	NR == 1200 { print $1 " vcan0 18EEFFB0#FEFFFFFFFFFFFFFF" }  # NAME 0xFFFF...FE
	NR == 1800 { print $1 " vcan0 18EAFF10#00EE00" }            # request: address claim
	NR == 2400 { print $1 " vcan0 18EAB010#C5FD00" }            # request: ECU identification
	NR == 3000 { print $1 " vcan0 20000100#0000000000000000" }  # controller restarted
	{ print }
	'
}

trace normal "normal dig cycles on the reference machine, sigma well above sigma_t" "" "" \
	--scenario normal --duration 10 --seed 1
trace toggle "dig cycles through the bucket toggle (true sigma reaches 0 at about 15 s): the robust tracker deforms the reference, flags Singular/Distorted and stays finite" "" "" \
	--scenario toggle --duration 20 --seed 2
trace toggle-newton "the same bucket-toggle run with Algorithm 1 (plain Newton) for comparison" "" "--algorithm newton" \
	--scenario toggle --duration 20 --seed 2
trace stale "the stick sensor drops out for 1.5 s at 3 s (stale, then outputs invalid, then re-seeded on recovery), and the bucket sensor for 0.1 s at 7 s (stale only)" "" "" \
	--scenario normal --duration 10 --seed 3 --dropout stick:3:1.5 --dropout bucket:7:0.1
trace corrupt "normal cycles with corrupt lines of every kind, a backwards time stamp, blank and comment lines: all skipped and counted, replay goes on" corrupt_lines "" \
	--scenario normal --duration 6 --seed 4
trace rejected "frames the engine must reject and count: wrong DLC, stroke out of range, a jump faster than max_speed, SensorStatus != 0, foreign identifiers (10 % bus load), CAN error frames" error_frames "" \
	--scenario normal --duration 10 --seed 5 --bad-dlc stick:2:0.25:4 --out-of-range bucket:4:0.3:0.05 \
	--glitch boom:6:0.2:0.3 --sensor-fault boom:8:0.5:3 --foreign-load 0.1
trace swing "normal cycles with the optional swing sensor: BucketTip3D is sent too" "" "" \
	--scenario swing --duration 8 --seed 6 --swing
trace mh-j1939 "normal cycles from Temposonics MH J1939 sensors (dbc/sensors/temposonics-mh-j1939.dbc, mapped by mh-j1939.ini's [inputs]): an ErrorCode != 0 on the boom for 0.3 s (sensor fault), short frames from the stick, a bucket dropout" "" "" \
	--scenario normal --duration 10 --seed 7 --sensor-fault boom:3:0.3:3 --bad-dlc stick:5:0.2:4 \
	--dropout bucket:7:0.1
trace e-canopen "normal cycles from Temposonics E-Series CANopen sensors (11-bit TPDO1, DLC 6, dbc/sensors/temposonics-e-canopen.dbc, mapped by e-canopen.ini's [inputs]), with short frames from the bucket and a stroke out of range on the stick" "" "" \
	--scenario normal --duration 10 --seed 8 --bad-dlc bucket:4:0.2:4 --out-of-range stick:6:0.3:0.05
trace backhoe-normal "normal dig cycles on the reference backhoe (backhoe-normal.ini links etc/reference-backhoe.ini): the stick crowds in with the bucket curling under, the bucket angle passes pi at every curl" "" "" \
	--scenario normal --duration 12 --seed 12
trace backhoe-toggle "backhoe dig cycles whose dump opens the bucket into its four-bar's dead point (link j-k in line with the bucket lever i-k, true sigma 0 at about 24 s): the robust tracker deforms its reference and flags Singular, the undistorted output stays undistorted" "" "" \
	--scenario toggle --duration 28 --seed 13
trace claim-move "J1939: a lower NAME claims bucketd's 0xB0 at 2 s; with an address range bucketd moves to 0x81 (0x80 is claimed by a third ECU), sends from it after 250 ms and answers the request from there" lower_name_claims "--address-range 128-247" \
	--scenario normal --duration 5 --seed 9
trace claim-cannot "J1939: a lower NAME claims bucketd's 0xB0 at 2 s; without an address range bucketd sends Cannot Claim from 254, no more outputs, and answers the request with Cannot Claim" lower_name_claims "" \
	--scenario normal --duration 5 --seed 9
trace claim-defend "J1939: a higher NAME claims bucketd's 0xB0 at 2 s and bucketd defends it; a request for the address claim and one for the ECU identification answered; a bus-off recovery at 5 s claims again" higher_name_claims "" \
	--scenario normal --duration 7 --seed 10
