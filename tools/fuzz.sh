#!/usr/bin/env bash
# fuzz.sh - build and run the libFuzzer targets of tests/fuzz/.
#
#   tools/fuzz.sh build        build every target into build/fuzz/
#   tools/fuzz.sh run          make fuzz: fuzz each target for FUZZ_SECONDS
#                              (default 60, so it ends after about 5 min);
#                              new inputs go to build/fuzz/corpus/NAME, crashes
#                              to build/fuzz/crash/NAME (then: copy the crash
#                              into tests/fuzz/regressions/NAME/ and fix it)
#   tools/fuzz.sh smoke        CI: replay the checked-in corpora and every
#                              regression input once, then fuzz each target
#                              for a fixed number of runs from a fixed seed
#                              (FUZZ_SMOKE_SEED, default 1; the runs per
#                              target are in smoke_runs(), about 10 s each
#                              on a quiet 2-core VM): the same result on
#                              every machine for the same code, so a CI run
#                              never fails on the luck of the draw. New
#                              ground is for `run`, whose time-bounded
#                              random search finds what smoke cannot.
#   tools/fuzz.sh merge        minimise build/fuzz/corpus/NAME into
#                              tests/fuzz/corpus/NAME (commit the result)
#
# A target is tests/fuzz/fuzz_NAME.c; its seed inputs are in
# tests/fuzz/corpus/NAME/, the inputs that once crashed it in
# tests/fuzz/regressions/NAME/. The library sources are compiled directly
# with clang (-fsanitize=fuzzer-no-link,address,undefined, no recovery), so
# the fuzz build never touches build/'s gcc objects.
set -euo pipefail
cd "$(dirname "$0")/.."

CLANG=${CLANG:-clang}
OUT=${FUZZ_BUILD:-build/fuzz}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
FUZZ_SMOKE_SEED=${FUZZ_SMOKE_SEED:-1}
# -ffp-contract=off and -fno-math-errno as in the Makefile, so the numbers
# the fuzzer sees are those of the real build.
CFLAGS=(-std=c11 -g -O1 -fno-omit-frame-pointer -fno-math-errno -ffp-contract=off
	-fsanitize=address,undefined -fno-sanitize-recover=all
	-Iinclude -Isrc -D_POSIX_C_SOURCE=200809L)
LIBS=(-llapacke -llapack -lblas -lm)
# ASan's leak checker is on; UBSan stops at the first report. Timeouts and
# memory are bounded so that a hang or a runaway allocation is a finding.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=0:detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
RUN_FLAGS=(-timeout=10 -rss_limit_mb=1024 -max_len=4096 -print_final_stats=1)

targets()
{
	local f
	for f in tests/fuzz/fuzz_*.c; do
		[ -e "$f" ] || continue
		f=${f##*/fuzz_}
		echo "${f%.c}"
	done
}

build()
{
	command -v "$CLANG" >/dev/null || { echo "fuzz: $CLANG not found (tools/deps.sh installs clang)" >&2; exit 1; }
	mkdir -p "$OUT/obj"
	local srcs=() s o objs=() t
	for s in src/*.c src/codec/*.c; do
		[ -e "$s" ] && srcs+=("$s")
	done
	for s in "${srcs[@]}"; do
		o="$OUT/obj/$(echo "${s#src/}" | tr / _).o"
		if [ ! -e "$o" ] || [ "$s" -nt "$o" ] || [ -n "$(find include src -name '*.h' -newer "$o" -print -quit)" ]; then
			"$CLANG" "${CFLAGS[@]}" -fsanitize=fuzzer-no-link -c -o "$o" "$s"
		fi
		objs+=("$o")
	done
	rm -f "$OUT/libbucketd-fuzz.a"
	ar rcs "$OUT/libbucketd-fuzz.a" "${objs[@]}"
	for t in $(targets); do
		# Our own targets are held to the project's warning flags.
		"$CLANG" "${CFLAGS[@]}" -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes \
			-Wmissing-prototypes -Itests/fuzz -fsanitize=fuzzer \
			-DFUZZ_BACKHOE_INI="\"$PWD/etc/reference-backhoe.ini\"" \
			-o "$OUT/fuzz_$t" "tests/fuzz/fuzz_$t.c" $(ls tests/fuzz/support_*.c 2>/dev/null) \
			"$OUT/libbucketd-fuzz.a" "${LIBS[@]}"
	done
	echo "fuzz: built $(targets | wc -l) targets in $OUT"
}

# Findings reported but not fixed yet: "TARGET/NAME<TAB>text of the broken
# property" lines in tests/fuzz/regressions/OPEN. Such an input must still
# break exactly that property (a strict expected failure: once it passes,
# smoke fails until it is moved out of OPEN), and the fuzzer finding that
# same property again is not a new finding. Anything else still fails.
OPEN_LIST=tests/fuzz/regressions/OPEN
open_inputs()
{
	[ -f "$OPEN_LIST" ] && grep -v '^#' "$OPEN_LIST" | awk -F'\t' -v t="$1/" 'index($1, t) == 1 { print $1 }'
}
open_signatures()
{
	[ -f "$OPEN_LIST" ] && grep -v '^#' "$OPEN_LIST" | awk -F'\t' -v t="$1/" 'index($1, t) == 1 { print $2 }'
}

# Run every checked-in input of one target once: the seeds must stay
# harmless and every old crash must stay fixed.
replay_inputs()
{
	local t=$1 dirs=() d n f sig rc=0 open
	open=$(open_inputs "$t")
	for d in "tests/fuzz/corpus/$t" "tests/fuzz/regressions/$t"; do
		[ -d "$d" ] && [ -n "$(ls -A "$d")" ] && dirs+=("$d")
	done
	if [ ${#dirs[@]} -eq 0 ]; then
		echo "fuzz: $t has no corpus" >&2
		return 1
	fi
	n=$(find "${dirs[@]}" -type f | wc -l)
	echo "fuzz: $t: replaying $n checked-in inputs"
	find "${dirs[@]}" -type f | sort | while read -r f; do
		case " $(echo $open) " in *" ${f#tests/fuzz/regressions/} "*) continue ;; esac
		printf '%s\0' "$f"
	done | xargs -0 -r "$OUT/fuzz_$t" "${RUN_FLAGS[@]}" -runs=1 \
		>"$OUT/log/$t.replay" 2>&1 || { tail -40 "$OUT/log/$t.replay" >&2; rc=1; }
	for f in $open; do
		sig=$(grep -v '^#' "$OPEN_LIST" | awk -F'\t' -v k="$f" '$1 == k { print $2 }')
		if "$OUT/fuzz_$t" "${RUN_FLAGS[@]}" -runs=1 "tests/fuzz/regressions/$f" \
			>"$OUT/log/$t.open" 2>&1; then
			echo "fuzz: $f passes now: fixed? move it out of $OPEN_LIST" >&2
			rc=1
		elif grep -qF "property broken: $sig" "$OUT/log/$t.open"; then
			echo "fuzz: $f: OPEN finding, still breaks: $sig"
		else
			echo "fuzz: $f fails differently from its OPEN entry:" >&2
			grep -E 'property broken|ERROR|SUMMARY' "$OUT/log/$t.open" | head -5 >&2
			rc=1
		fi
	done
	return $rc
}

# Executions per target in a smoke run: about 10 s each at the rates of a
# quiet 2-core VM (docs/reliability.md), far less where a run is a whole
# trace of tracker steps.
smoke_runs()
{
	case $1 in
	candump) echo 1000000 ;;
	config) echo 40000 ;;
	dbcfile) echo 130000 ;;
	engine) echo 600 ;;
	frames) echo 300000 ;;
	j1939) echo 30000 ;;
	replay) echo 1000 ;;
	sched) echo 400 ;;
	tracker) echo 800 ;;
	*) echo 10000 ;;
	esac
}

# fuzz_for TARGET smoke|SECONDS. A smoke run starts from the checked-in
# corpus only (no build/ corpus of an earlier run), so that it is the same
# run everywhere.
fuzz_for()
{
	local t=$1 how=$2 limit dirs norand=()
	mkdir -p "$OUT/corpus/$t" "$OUT/crash/$t"
	if [ "$how" = smoke ]; then
		rm -rf "$OUT/smoke-corpus/$t"
		mkdir -p "$OUT/smoke-corpus/$t"
		# -reload=0 and no address randomisation: libFuzzer rereads its
		# corpus on a timer and its comparison tracing sees pointers,
		# the two sources of run-to-run difference under a fixed seed
		limit=(-seed="$FUZZ_SMOKE_SEED" -runs="$(smoke_runs "$t")" -reload=0)
		dirs=("$OUT/smoke-corpus/$t" "tests/fuzz/corpus/$t")
		norand=()
		if setarch "$(uname -m)" -R true 2>/dev/null; then
			norand=(setarch "$(uname -m)" -R)
		else
			echo "fuzz: setarch -R refused here: this smoke run may differ from others" >&2
		fi
		echo "fuzz: $t: ${limit[1]#-} from seed $FUZZ_SMOKE_SEED"
	else
		limit=(-max_total_time="$how")
		dirs=("$OUT/corpus/$t" "tests/fuzz/corpus/$t")
		echo "fuzz: $t: fuzzing for $how s"
	fi
	if ! "${norand[@]}" "$OUT/fuzz_$t" "${RUN_FLAGS[@]}" "${limit[@]}" \
		-artifact_prefix="$OUT/crash/$t/" "${dirs[@]}" \
		>"$OUT/log/$t.fuzz" 2>&1; then
		local sig
		while IFS= read -r sig; do
			[ -n "$sig" ] || continue
			if grep -q 'property broken' "$OUT/log/$t.fuzz" &&
				grep 'property broken' "$OUT/log/$t.fuzz" | grep -qF "property broken: $sig"; then
				echo "fuzz: $t: found the OPEN finding again ($sig); not a new one"
				return 0
			fi
		done < <(open_signatures "$t")
		tail -60 "$OUT/log/$t.fuzz" >&2
		echo "fuzz: $t: FINDING, input(s) in $OUT/crash/$t/" >&2
		return 1
	fi
	grep -E '^stat::number_of_executed_units|^#[0-9]+.*DONE' "$OUT/log/$t.fuzz" | tail -2 | sed "s/^/fuzz: $t: /"
}

cmd=${1:-smoke}
case $cmd in
build)
	build ;;
run|smoke)
	build
	mkdir -p "$OUT/log"
	how=$FUZZ_SECONDS; [ "$cmd" = smoke ] && how=smoke
	passed=0; failed=0
	for t in $(targets); do
		# Fuzz even when an old input still fails: new findings count too.
		ok=1
		replay_inputs "$t" || ok=0
		fuzz_for "$t" "$how" || ok=0
		if [ $ok = 1 ]; then
			passed=$((passed + 1))
		else
			failed=$((failed + 1)); echo "fuzz: $t FAILED" >&2
		fi
	done
	[ $((passed + failed)) -gt 0 ] || { echo "fuzz: no targets" >&2; exit 1; }
	echo "fuzz: $passed passed, $failed failed"
	[ $failed -eq 0 ] ;;
merge)
	build
	for t in $(targets); do
		[ -d "$OUT/corpus/$t" ] || continue
		mkdir -p "tests/fuzz/corpus/$t"
		"$OUT/fuzz_$t" "${RUN_FLAGS[@]}" -merge=1 "tests/fuzz/corpus/$t" "$OUT/corpus/$t"
	done ;;
*)
	sed -n '2,21s/^# \{0,1\}//p' "$0" >&2; exit 2 ;;
esac
