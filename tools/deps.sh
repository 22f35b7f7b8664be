#!/usr/bin/env bash
# deps.sh [--check|--list] [TARGET]... - install what a make target needs,
# if missing. Debian 12, as root (or with sudo). Idempotent: a second run
# changes nothing.
#
#   tools/deps.sh demo fuzz   what `make demo` and `make fuzz` need
#   tools/deps.sh             everything (= `make test`, `make deps`)
#   tools/deps.sh --check     install nothing; list what is missing, exit 1
#   tools/deps.sh --list      print the table below
#
# Every need is in NEEDS, once: the part of the work that uses it, the
# command (or a file, a path or glob starting with /) that must be there,
# and the Debian package that provides it. A need that is not met has its
# package installed; a need still not met afterwards (a package that no
# longer provides it) fails here, naming the part, the need and the
# package, instead of a suite failing later. TARGETS says which parts each
# make target uses. The Python side (python-can, cantools, pytest, numpy,
# scipy, matplotlib, virtme-ng; dask, distributed, pyarrow, pandas and tqdm
# for tools/fleet-replay) goes into .venv, pinned in tools/requirements.txt
# (part "python"; `tools/deps.sh fleet` for fleet-replay alone).
# No libsystemd: src/notify.c speaks the sd_notify protocol itself.
set -euo pipefail
cd "$(dirname "$0")/.."

# part      need                                              Debian package
NEEDS='
build       cc                                                build-essential
build       make                                              make
build       ar                                                binutils
build       pkg-config                                        pkg-config
build       /usr/include/lapacke.h                            liblapacke-dev
build       /usr/lib/x86_64-linux-gnu/liblapack.a             liblapack-dev
build       /usr/lib/x86_64-linux-gnu/libblas.a               libblas-dev
build       /usr/lib/gcc/x86_64-linux-gnu/12/libgfortran.a    libgfortran-12-dev
build       /usr/include/cmocka.h                             libcmocka-dev
python      python3                                           python3
python      /usr/lib/python3.11/ensurepip/__init__.py         python3-venv
vcan        ip                                                iproute2
vcan        modprobe                                          kmod
vcan        candump                                           can-utils
vcan        setpriv                                           util-linux
vcan        taskset                                           util-linux
vcan        qemu-system-x86_64                                qemu-system-x86
vcan        busybox                                           busybox-static
vcan        /boot/vmlinuz-*                                   linux-image-amd64
vcan        file                                              file
fuzz        clang                                             clang
fuzz        /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a  libclang-rt-14-dev
fuzz        /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.asan-x86_64.a    libclang-rt-14-dev
fuzz        setarch                                           util-linux
valgrind    valgrind                                          valgrind
valgrind    callgrind_annotate                                valgrind
bench       /usr/bin/time                                     time
deploy      systemd-analyze                                   systemd
deploy      /bin/kill                                         procps
deploy      man                                               man-db
deploy      strace                                            strace
deploy      install                                           coreutils
deb         dh                                                debhelper
deb         dpkg-buildpackage                                 dpkg-dev
deb         fakeroot                                          fakeroot
deb         lintian                                           lintian
'
# The parts each make target uses (`make test` runs every suite: all).
TARGETS='
build       build
install     build
demo        build python vcan
bench       build python valgrind bench
bench-check build valgrind
figures     build python
fleet       build python
fuzz        build fuzz
deb         build deb
test        build python vcan fuzz valgrind deploy bench deb
'
ALL_PARTS=$(echo "$TARGETS" | awk '$1 == "test" { $1 = ""; print }')

mode=install
case ${1:-} in
--check) mode=check; shift ;;
--list) echo "# part need package$NEEDS"; echo "# target parts$TARGETS"; exit 0 ;;
-h|--help) sed -n '2,20s/^# \{0,1\}//p' "$0"; exit 0 ;;
esac

parts=()
if [ $# -eq 0 ]; then
	read -r -a parts <<<"$ALL_PARTS"
fi
for t in "$@"; do
	p=$(echo "$TARGETS" | awk -v t="$t" '$1 == t { $1 = ""; print }')
	[ -n "$p" ] || { echo "deps: unknown target '$t' (known: $(echo "$TARGETS" | awk 'NF { printf "%s ", $1 }'))" >&2; exit 2; }
	read -r -a more <<<"$p"
	parts+=("${more[@]}")
done

met() { # NEED
	case $1 in
	/*) compgen -G "$1" >/dev/null ;;
	*) command -v "$1" >/dev/null ;;
	esac
}

# unmet: "part need package" lines of the wanted parts whose need is not met
unmet() {
	local part need pkg p
	while read -r part need pkg; do
		[ -n "$part" ] || continue
		for p in "${parts[@]}"; do
			if [ "$p" = "$part" ]; then
				met "$need" || echo "$part $need $pkg"
				break
			fi
		done
	done <<<"$NEEDS"
}

missing=$(unmet)
if [ -n "$missing" ] && [ $mode = install ]; then
	pkgs=$(echo "$missing" | awk '{ print $3 }' | sort -u | tr '\n' ' ')
	echo "deps: installing $pkgs"
	SUDO=; [ "$(id -u)" -eq 0 ] || SUDO=sudo
	$SUDO apt-get update -q
	# shellcheck disable=SC2086 # one word per package
	DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $pkgs
	missing=$(unmet)
fi
if [ -n "$missing" ]; then
	echo "deps: missing (part, need, Debian package):" >&2
	echo "$missing" | sed 's/^/  /' >&2
	exit 1
fi

want_python=0
for p in "${parts[@]}"; do [ "$p" = python ] && want_python=1; done
if [ $want_python = 1 ]; then
	if [ ! -x .venv/bin/python ] || ! cmp -s tools/requirements.txt .venv/.requirements; then
		[ $mode = install ] || { echo "deps: .venv is missing or not tools/requirements.txt" >&2; exit 1; }
		echo "deps: preparing .venv"
		/usr/bin/python3 -m venv .venv
		.venv/bin/pip install -q --disable-pip-version-check -r tools/requirements.txt
		cp tools/requirements.txt .venv/.requirements
	fi
	# The test DBC files of the cantools release pinned in
	# tools/requirements.txt, from its source distribution on PyPI (MIT):
	# tests/py/test_dbc_corpus.py compares bucketd's reader with cantools
	# on them. Unpacked under build/, never checked in.
	corpus=build/dbc-corpus/cantools
	ver=$(sed -n 's/^cantools==//p' tools/requirements.txt)
	if [ "$(cat "$corpus/.version" 2>/dev/null)" != "$ver" ]; then
		[ $mode = install ] || { echo "deps: $corpus (cantools $ver's test DBCs) is missing" >&2; exit 1; }
		echo "deps: cantools $ver's test DBC files into $corpus"
		tmp=$(mktemp -d)
		.venv/bin/pip download -q --disable-pip-version-check --no-binary :all: --no-deps \
			-d "$tmp" "cantools==$ver"
		tar -xzf "$tmp/cantools-$ver.tar.gz" -C "$tmp"
		rm -rf "$corpus"
		mkdir -p "$corpus"
		cp "$tmp/cantools-$ver/tests/files/dbc/"* "$tmp/cantools-$ver/LICENSE" "$corpus/"
		rm -rf "$tmp"
		echo "$ver" > "$corpus/.version"
	fi
fi
exit 0
