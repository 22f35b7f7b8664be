#!/usr/bin/env bash
# test-deploy.sh [BUILD] - the deployment, tested on this machine (make test-deploy):
#   0. the installed configuration, $(BUILD)/bucketd.conf: the reference
#      machine with calibrated = no, and the rule refuses a reference
#      machine without the line calibrated = yes;
#   1. make install into a temporary DESTDIR, checked file by file (path,
#      mode, content) and for nothing extra; PREFIX=/usr/local too;
#      and systemctl --root enable/disable of an instance on such a tree;
#   2. a second install keeps a changed bucketd.conf; uninstall leaves
#      nothing but that changed file (and nothing at all when unchanged);
#   3. systemd-analyze verify on the installed unit (installed under a
#      temporary PREFIX so that its ExecStart= binary and man pages exist);
#   4. systemd-analyze security --offline: exposure <= 2.0 ("OK"), and a
#      bare unit scores above it (the parse of the figure can fail);
#   5. the sd_notify contract (READY, STATUS, WATCHDOG, a stalled loop,
#      SIGHUP valid and invalid, SIGTERM) with a socket this test owns
#      (tests/deploy/test-deploy-notify.py);
#   6. the system calls bucketd makes (strace) against the unit's
#      SystemCallFilter= (tests/deploy/test-deploy-syscalls.py);
#   7. the Debian package: built, installed with apt, upgraded, removed
#      and purged on this machine (tests/deploy/test-deb.sh; it needs root).
# systemd is not PID 1 on the project's machines, so the unit is not
# started here: what systemd would do with it is checked offline, and what
# bucketd must do under it is checked by playing the manager's side.
# Prints one line per check and "N passed, N failed"; non-zero on failure.
set -u
cd "$(dirname "$0")/../.."
BUILD=${1:-build}
PYTHON=${PYTHON:-.venv/bin/python}
# The checkers import the project's Python modules from tools/ (syscalls.check).
export PYTHONPATH=tools${PYTHONPATH:+:$PYTHONPATH}
GOAL=2.0
UNIT=bucketd@.service

passed=0; failed=0
ok() { passed=$((passed + 1)); echo "ok    $*"; }
bad() { failed=$((failed + 1)); echo "FAIL  $*"; }
check() { local what=$1; shift; if "$@"; then ok "$what"; else bad "$what"; fi; }

T=$(mktemp -d /tmp/bucketd-deploy.XXXXXX) && [ -d "$T" ] || { echo "test-deploy: mktemp failed" >&2; exit 1; }
trap 'rm -rf "$T"' EXIT

pid1=$(ps -p 1 -o comm= 2>/dev/null || echo "?")
echo "note: PID 1 is '$pid1'; $([ "$pid1" = systemd ] && echo "systemd runs, but this test never touches the host's units" || echo "systemd is not running: the unit is checked offline, not started")"

PROGS=()
for f in src/cmd/*.c; do f=${f##*/}; PROGS+=("${f%.c}"); done
for f in "${PROGS[@]}"; do
	check "built: $BUILD/$f" test -x "$BUILD/$f"
done

# Quiet make: the file lists below are what is checked.
mk() { make --no-print-directory -s BUILD="$BUILD" "$@" >"$T/make.log" 2>&1 || { cat "$T/make.log"; return 1; }; }

# The files of a tree, as "mode path", sorted.
tree() { (cd "$1" && find . -type f -printf '%m %P\n' | sort); }

# ---------------------------------------------------------------- 0. bucketd.conf
CONF=$BUILD/bucketd.conf
check "make $CONF" mk "$CONF"
n=$(( $(wc -l <etc/reference-machine.ini) + 1 ))
check "$CONF ends with etc/reference-machine.ini, calibrated = yes turned to no and the pins' tolerance stated" \
	cmp -s <(sed 's/^calibrated = yes$/calibrated = no\npin_tolerance = 0.005/' etc/reference-machine.ini) <(tail -n "$n" "$CONF")
check "$CONF states pin_tolerance = 0.005" grep -qx 'pin_tolerance = 0.005' "$CONF"
check "$CONF says calibrated = no" grep -qx 'calibrated = no' "$CONF"
check "$CONF has a header: the uncalibrated reference machine, Valid=0" \
	grep -q '^; .*UNCALIBRATED reference machine' <(head -n "$(( $(wc -l <"$CONF") - n ))" "$CONF")
# The rule can fail: a reference machine without the line.
mkdir -p "$T/nocal/etc" "$T/nocal/debian"
cp Makefile "$T/nocal/" && cp debian/changelog "$T/nocal/debian/"
grep -vx 'calibrated = yes' etc/reference-machine.ini >"$T/nocal/etc/reference-machine.ini"
if make --no-print-directory -s -C "$T/nocal" build/bucketd.conf >"$T/nocal.log" 2>&1; then
	bad "the bucketd.conf rule accepts a reference machine without 'calibrated = yes'"
elif grep -q "has no line 'calibrated = yes'" "$T/nocal.log"; then
	ok "the bucketd.conf rule refuses a reference machine without 'calibrated = yes', saying so"
else
	bad "the bucketd.conf rule failed without saying why:"; cat "$T/nocal.log"
fi

# ---------------------------------------------------------------- 1. install
# What make install must put, from the tree: every program of src/cmd/,
# every DBC, every man page (a new one joins by being there).
want_files() { # PREFIX UNITDIR, without their leading /
	local f
	echo "644 etc/bucketd/bucketd.conf"
	echo "644 $2/$UNIT"
	for f in dbc/*.dbc dbc/sensors/*.dbc; do [ -e "$f" ] && echo "644 $1/share/bucketd/${f#dbc/}"; done
	for f in docs/man/*.[1-8]; do echo "644 $1/share/man/man${f##*.}/${f##*/}"; done
	for f in "${PROGS[@]}"; do echo "755 $1/bin/$f"; done
}
D=$T/destdir
check "make install PREFIX=/usr DESTDIR=..." mk install PREFIX=/usr DESTDIR="$D"
want_files usr usr/lib/systemd/system | sort >"$T/want"
tree "$D" >"$T/got"
if diff -u "$T/want" "$T/got" >"$T/diff"; then ok "installed exactly these files, with these modes"; else bad "installed files"; cat "$T/diff"; fi

same() { cmp -s "$1" "$2"; }
quiet() { "$@" >"$T/quiet.log" 2>&1 || { cat "$T/quiet.log"; return 1; }; }
for f in "${PROGS[@]}"; do
	check "usr/bin/$f is $BUILD/$f" same "$BUILD/$f" "$D/usr/bin/$f"
done
check "the unit for /usr is systemd/$UNIT as checked in" same systemd/$UNIT "$D/usr/lib/systemd/system/$UNIT"
check "bucketd.conf is $CONF (the uncalibrated reference machine)" same "$CONF" "$D/etc/bucketd/bucketd.conf"
for f in dbc/*.dbc dbc/sensors/*.dbc; do
	[ -e "$f" ] && check "${f#dbc/} is $f" same "$f" "$D/usr/share/bucketd/${f#dbc/}"
done
for f in docs/man/*.[1-8]; do
	check "${f##*/} installed" same "$f" "$D/usr/share/man/man${f##*.}/${f##*/}"
done
check "the unit never gives up restarting (StartLimitIntervalSec=0, RestartSec= spaces the attempts)" \
	grep -qx 'StartLimitIntervalSec=0' "$D/usr/lib/systemd/system/$UNIT"
check "ExecStart= names the installed binary and config" \
	grep -qx 'ExecStart=/usr/bin/bucketd -i %I -c /etc/bucketd/bucketd.conf' "$D/usr/lib/systemd/system/$UNIT"
check "the installed bucketd accepts the installed bucketd.conf (--check-config)" \
	quiet "$D/usr/bin/bucketd" --check-config -c "$D/etc/bucketd/bucketd.conf"

L=$T/local
check "make install PREFIX=/usr/local DESTDIR=..." mk install PREFIX=/usr/local DESTDIR="$L"
check "PREFIX=/usr/local: unit in usr/local/lib/systemd/system, ExecStart=/usr/local/bin/bucketd" \
	grep -qx 'ExecStart=/usr/local/bin/bucketd -i %I -c /etc/bucketd/bucketd.conf' \
	"$L/usr/local/lib/systemd/system/$UNIT"
check "PREFIX=/usr/local: bucketd.conf still in /etc" test -f "$L/etc/bucketd/bucketd.conf"

# systemctl --root works without a running systemd: enabling an instance
# must hook it to boot and to its interface's device, and disabling undo it.
E=$T/enable
mk install PREFIX=/usr DESTDIR="$E"
if systemctl --root="$E" enable bucketd@can0.service >"$T/enable.log" 2>&1; then
	(cd "$E/etc/systemd/system" && find . -type l -printf '%P -> %l\n' | sort) >"$T/links"
	printf '%s\n' \
		"multi-user.target.wants/bucketd@can0.service -> /usr/lib/systemd/system/$UNIT" \
		"sys-subsystem-net-devices-can0.device.wants/bucketd@can0.service -> /usr/lib/systemd/system/$UNIT" \
		>"$T/want-links"
	if diff -u "$T/want-links" "$T/links" >"$T/diff"; then
		ok "systemctl --root enable bucketd@can0: wanted by multi-user.target and by the can0 device"
	else
		bad "systemctl enable links:"; cat "$T/diff"
	fi
	systemctl --root="$E" disable bucketd@can0.service >>"$T/enable.log" 2>&1
	if [ -z "$(find "$E/etc/systemd" -type l)" ]; then ok "systemctl --root disable removes them"; else bad "links left after disable"; fi
else
	bad "systemctl --root enable bucketd@can0"; cat "$T/enable.log"
fi

# ---------------------------------------------------------------- 2. reinstall, uninstall
echo "; site calibration, 2026-12-13" >>"$D/etc/bucketd/bucketd.conf"
cp "$D/etc/bucketd/bucketd.conf" "$T/site.conf"
rm -f "$D/usr/bin/bucketd"
check "second make install" mk install PREFIX=/usr DESTDIR="$D"
check "a second install keeps the changed bucketd.conf" same "$T/site.conf" "$D/etc/bucketd/bucketd.conf"
check "a second install says it kept it" grep -q "keeping the existing" "$T/make.log"
check "a second install restores the other files" same "$BUILD/bucketd" "$D/usr/bin/bucketd"
check "make uninstall" mk uninstall PREFIX=/usr DESTDIR="$D"
tree "$D" >"$T/got"
if [ "$(cat "$T/got")" = "644 etc/bucketd/bucketd.conf" ] && same "$T/site.conf" "$D/etc/bucketd/bucketd.conf"; then
	ok "uninstall leaves only the changed bucketd.conf"
else
	bad "uninstall leaves only the changed bucketd.conf:"; cat "$T/got"
fi
check "make uninstall (PREFIX=/usr/local, unchanged config)" mk uninstall PREFIX=/usr/local DESTDIR="$L"
tree "$L" >"$T/got"
if [ ! -s "$T/got" ]; then ok "uninstall of an unchanged install leaves no file"; else bad "files left:"; cat "$T/got"; fi

# ---------------------------------------------------------------- 3. verify
# A real prefix under $T: ExecStart= must name an executable that exists,
# and the Documentation= man pages must be found (MANPATH).
P=$T/prefix
check "make install PREFIX=$P/usr SYSCONFDIR=$P/etc" mk install PREFIX="$P/usr" SYSCONFDIR="$P/etc"
PU=$P/usr/lib/systemd/system/$UNIT
if out=$(MANPATH=$P/usr/share/man systemd-analyze verify "$PU" 2>&1) && [ -z "$out" ]; then
	ok "systemd-analyze verify: no complaint"
else
	bad "systemd-analyze verify:"; echo "$out"
fi
# The verify step can fail: the same unit pointing at a missing binary.
sed 's|^ExecStart=[^ ]*|ExecStart=/nonexistent/bucketd|' "$PU" >"$T/$UNIT"
if MANPATH=$P/usr/share/man systemd-analyze verify "$T/$UNIT" >/dev/null 2>&1; then
	bad "systemd-analyze verify refuses a missing ExecStart= binary"
else
	ok "systemd-analyze verify refuses a missing ExecStart= binary"
fi

# ---------------------------------------------------------------- 4. security
exposure() {
	systemd-analyze security --offline=true "$1" 2>/dev/null |
		sed -n 's/^→ Overall exposure level for [^:]*: \([0-9.]*\) .*/\1/p'
}
e=$(exposure "$PU")
echo "      systemd-analyze security --offline=true: exposure ${e:-?} (goal <= $GOAL)"
if [ -n "$e" ] && awk -v e="$e" -v g="$GOAL" 'BEGIN { exit !(e <= g) }'; then
	ok "security exposure $e <= $GOAL"
else
	bad "security exposure '${e:-unparsed}' <= $GOAL"
	systemd-analyze security --offline=true "$PU" 2>&1 | grep '✗'
fi
printf '[Service]\nType=notify\nExecStart=%s -i %%i\n' "$P/usr/bin/bucketd" >"$T/bare@.service"
eb=$(exposure "$T/bare@.service")
if [ -n "$eb" ] && awk -v e="$eb" -v g="$GOAL" 'BEGIN { exit !(e > g) }'; then
	ok "a unit without hardening scores $eb > $GOAL (the check can fail)"
else
	bad "a unit without hardening should score > $GOAL, got '${eb:-unparsed}'"
fi
check "uninstall from the test prefix" mk uninstall PREFIX="$P/usr" SYSCONFDIR="$P/etc"

# ---------------------------------------------------------------- 5. notify, watchdog, SIGHUP
mkdir -p "$T/notify"
if "$PYTHON" tests/deploy/test-deploy-notify.py "$BUILD/bucketd" etc/reference-machine.ini "$T/notify" >"$T/notify.log" 2>&1; then
	sed -n '/^ok\|^FAIL\|^      /p' "$T/notify.log"
	ok "sd_notify contract (tests/deploy/test-deploy-notify.py)"
else
	cat "$T/notify.log"
	bad "sd_notify contract (tests/deploy/test-deploy-notify.py)"
fi

# ---------------------------------------------------------------- 6. system call filter
# What bucketd calls (strace -f) on the paths this host can drive, against
# the unit's SystemCallFilter=: without systemd as PID 1 this is how the
# filter is known not to kill the daemon.
S=$T/strace
mkdir -p "$S"
if command -v strace >/dev/null; then
	NOTIFY_SOCKET=$S/nobody.sock WATCHDOG_USEC=400000 strace -f -qq -o "$S/live.st" \
		/bin/sh -c 'echo $$ >"$0"; exec "$@"' "$S/pid" \
		"$BUILD/bucketd" -i bkdtest0 -c etc/reference-machine.ini 2>"$S/live.err" &
	tracer=$!
	for _ in $(seq 50); do [ -s "$S/pid" ] && break; sleep 0.1; done
	bpid=$(cat "$S/pid" 2>/dev/null)
	if [ -n "$bpid" ]; then
		sleep 2; kill -HUP "$bpid"; sleep 1; kill -TERM "$bpid"
	else
		kill -TERM "$tracer" 2>/dev/null
	fi
	# Bounded: a daemon that ignores SIGTERM is killed after 10 s, and the
	# check below then fails on the missing summary.
	for _ in $(seq 100); do kill -0 "$tracer" 2>/dev/null || break; sleep 0.1; done
	kill -KILL "$tracer" 2>/dev/null
	wait "$tracer"
	# The trace only proves something if the live loop ran: its exit
	# summary counts the ticks it ran.
	check "the traced live run reached the main loop (ticks run, SIGTERM handled)" \
		grep -Eq '^<6>ticks: [1-9][0-9]* run' "$S/live.err"
	# --mlock too: mlockall() must pass the filter for the real-time drop-in
	# of docs/deploy.md (as root here, so the lock is not refused).
	strace -f -qq -o "$S/replay.st" "$BUILD/bucketd" --replay tests/traces/toggle.log \
		-c etc/reference-machine.ini -q --mlock >/dev/null 2>&1
	if "$PYTHON" tests/deploy/test-deploy-syscalls.py systemd/$UNIT "$S/live.st" "$S/replay.st" >"$S/check.log" 2>&1; then
		sed 's/^/      /' "$S/check.log"
		ok "every system call seen (live retry, watchdog, SIGHUP, SIGTERM, replay) passes SystemCallFilter="
	else
		cat "$S/check.log"
		bad "system calls refused by SystemCallFilter="
	fi
	# The check can fail: an empty trace proves nothing,
	: >"$S/empty.st"
	if "$PYTHON" tests/deploy/test-deploy-syscalls.py systemd/$UNIT "$S/empty.st" >/dev/null 2>&1; then
		bad "the system call check refuses an empty strace log"
	else
		ok "the system call check refuses an empty strace log (it can fail)"
	fi
	# and a call in ~@privileged is refused.
	echo '1 reboot(LINUX_REBOOT_MAGIC1, LINUX_REBOOT_MAGIC2, LINUX_REBOOT_CMD_RESTART) = -1 EPERM' >"$S/bad.st"
	if "$PYTHON" tests/deploy/test-deploy-syscalls.py systemd/$UNIT "$S/bad.st" >/dev/null 2>&1; then
		bad "the system call check refuses reboot()"
	else
		ok "the system call check refuses reboot() (it can fail)"
	fi
else
	bad "strace missing (tools/deps.sh installs it): the system call filter is untested"
fi

# ---------------------------------------------------------------- 7. the Debian package
if tests/deploy/test-deb.sh >"$T/deb.log" 2>&1; then
	sed -n '/^ok\|^FAIL\|^      /p' "$T/deb.log"
	ok "Debian package: build, apt install, upgrade, remove, purge (tests/deploy/test-deb.sh, $(sed -n 's/^test-deb: //p' "$T/deb.log"))"
else
	cat "$T/deb.log"
	bad "Debian package (tests/deploy/test-deb.sh)"
fi

echo
echo "test-deploy: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
