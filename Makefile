# bucketd - bucket position tracker for hydraulic mining shovels.
#
# make            build build/bucketd, the tools and libbucketd.a
# make test       install what is missing, build, run every suite (CI)
# make demo       the reference machine over virtual CAN, summary + plot
#                 (FRONT=backhoe: the reference backhoe)
# make bench      benchmarks (figures, never pass/fail)
# make figures    docs/figures/ from the generator and the real binary, and
#                 the reduced plan's tables of tests/figures/quick/
# make fuzz       every libFuzzer target for FUZZ_SECONDS (default 60) each
# make bench-check  the tracker's instruction budgets (tests/bench/budgets.txt)
# make help       every target
#
# Layout the rules rely on (add files, not rules):
#   src/*.c          -> build/libbucketd.a   (core and shell, no main())
#   src/cmd/NAME.c   -> build/NAME           (one program per file)
#   tests/unit/test_NAME.c -> build/tests/test_NAME (cmocka)
#   tests/bench/bench_NAME.c -> build/bench/bench_NAME

BUILD    ?= build
CC       ?= cc
PKG_CONFIG ?= pkg-config
PYTHON   ?= .venv/bin/python
PREFIX   ?= /usr/local
DESTDIR  ?=

OPT      ?= -O2
CFLAGS   ?= $(OPT) -g
CFLAGS   += -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes \
            -Wmissing-prototypes -fno-math-errno -ffp-contract=off
# 64-bit time_t and file offsets on 32-bit targets (armhf): glibc's
# _TIME_BITS=64 needs _FILE_OFFSET_BITS=64; on 64-bit targets both are no-ops.
# With them SO_TIMESTAMP is the kernel's 64-bit SO_TIMESTAMP_NEW, so the
# receive timestamps do not wrap in 2038.
CPPFLAGS += -Iinclude -D_POSIX_C_SOURCE=200809L -D_FILE_OFFSET_BITS=64 -D_TIME_BITS=64
# Reference LAPACK, BLAS and libgfortran go in statically when $(CC) finds
# their archives (liblapacke-dev, liblapack-dev, libblas-dev,
# libgfortran-12-dev; tools/deps.sh): the linker then takes only the
# routines bucketd calls, where the shared libraries mapped 2.5 MiB of the
# daemon's resident memory (docs/performance.md, section 4; goal 4 MiB).
# Without one of them (a cross gcc without the target's libgfortran.a, say)
# the shared libraries are used as before (`ldd build/bucketd` shows which).
# libquadmath only exists, and is only needed, where libgfortran uses it
# (x86-64). libgfortran's backtrace calls the unwinder: -static-libgcc
# takes it from libgcc_eh.a instead of libgcc_s.so.1 (so that the
# Debian package then depends on libc alone).
found_a = $(filter /%,$(shell $(CC) -print-file-name=$(1) 2>/dev/null))
LAPACK_A := $(foreach a,liblapacke.a liblapack.a libblas.a libgfortran.a,$(call found_a,$(a)))
# LAPACK_STATIC=required (the Debian package): no fallback, stop instead.
ifeq ($(words $(LAPACK_A)),4)
LDLIBS   += -Wl,-Bstatic -llapacke -llapack -lblas -lgfortran \
            $(if $(call found_a,libquadmath.a),-lquadmath) -Wl,-Bdynamic -lm \
            -static-libgcc
else ifeq ($(LAPACK_STATIC),required)
$(error LAPACK_STATIC=required: $(CC) finds only [$(LAPACK_A)] of liblapacke.a liblapack.a libblas.a libgfortran.a)
else
LDLIBS   += -llapacke -llapack -lblas -lm
endif
CMOCKA_LIBS  := $(shell $(PKG_CONFIG) --libs cmocka 2>/dev/null || echo -lcmocka)

# The version has one home, the first line of debian/changelog: the
# package's version and what the programs' --version prints.
VERSION := $(shell sed -n '1{s/^bucketd [(]//;s/[)] .*//p;}' debian/changelog)
ifeq ($(VERSION),)
$(error no version in the first line of debian/changelog)
endif

# make SAN=1: AddressSanitizer + UndefinedBehaviorSanitizer, no recovery.
ifeq ($(SAN),1)
CFLAGS  += -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
LDFLAGS += -fsanitize=address,undefined
endif

LIB_SRC   := $(sort $(wildcard src/*.c))
CMD_SRC   := $(sort $(wildcard src/cmd/*.c))
UNIT_SRC  := $(sort $(wildcard tests/unit/test_*.c))
UNIT_HELP := $(sort $(wildcard tests/unit/support_*.c))
BENCH_SRC := $(sort $(wildcard tests/bench/bench_*.c))

LIB_OBJ   := $(LIB_SRC:src/%.c=$(BUILD)/obj/%.o) $(BUILD)/obj/gen/bucketd_dbc_text.o
CMDS      := $(CMD_SRC:src/cmd/%.c=$(BUILD)/%)
UNITS     := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
UNIT_HOBJ := $(UNIT_HELP:tests/unit/%.c=$(BUILD)/obj/tests/%.o)
BENCHES   := $(BENCH_SRC:tests/bench/%.c=$(BUILD)/bench/%)
LIB       := $(BUILD)/libbucketd.a

.PHONY: all lib cmds units benches deps test test-unit test-asan test-regress \
        test-py test-live test-deploy test-valgrind test-fuzz regress-rebuild \
        demo bench bench-check bench-live figures figures-quick fuzz soak install uninstall deb cross \
        test-cross codec clean help FORCE
.DEFAULT_GOAL := all
# Keep the objects that pattern chains build (make would delete them).
.SECONDARY:

all: lib cmds
lib: $(LIB)
cmds: $(CMDS)
units: $(UNITS)
benches: $(BENCHES)

$(BUILD)/obj/%.o: src/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/obj/cmd/%.o: src/cmd/%.c debian/changelog
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -DBUCKETD_VERSION='"$(VERSION)"' $(CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/obj/tests/%.o: tests/unit/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itests/unit $(CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/obj/bench/%.o: tests/bench/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itests/unit $(CFLAGS) -MMD -MP -c -o $@ $<

# The text of dbc/bucketd.dbc as a C array (ticktable.h): the tables of
# bucketd-decode --format take their columns from it, so they follow every
# edit of the DBC without a change in the code.
$(BUILD)/gen/bucketd_dbc_text.c: dbc/bucketd.dbc Makefile
	@mkdir -p $(@D)
	{ echo '/* Generated by the Makefile from $<. */'; \
	  echo '#include "bucketd/ticktable.h"'; \
	  echo 'const char bkd_bucketd_dbc_text[] = {'; \
	  od -An -v -tx1 $< | sed 's/ \([0-9a-f][0-9a-f]\)/0x\1,/g'; \
	  echo '0 };'; } > $@.tmp
	mv $@.tmp $@

$(BUILD)/obj/gen/%.o: $(BUILD)/gen/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -MMD -MP -c -o $@ $<

$(LIB): $(LIB_OBJ)
	@mkdir -p $(@D)
	rm -f $@
	$(AR) rcs $@ $^

# Programs depend on the Makefile too: it holds the link flags (static or
# shared LAPACK), and a build dir linked the old way must not survive them.
$(BUILD)/%: $(BUILD)/obj/cmd/%.o $(LIB) Makefile
	$(CC) $(LDFLAGS) -o $@ $< $(LIB) $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(UNIT_HOBJ) $(LIB) Makefile
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) -o $@ $< $(UNIT_HOBJ) $(LIB) $(CMOCKA_LIBS) $(LDLIBS)

$(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(UNIT_HOBJ) $(LIB) Makefile
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) -o $@ $< $(UNIT_HOBJ) $(LIB) $(LDLIBS)

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)

# ---------------------------------------------------------------- tests
# make test: everything, installing what is missing. CI runs this.
test:
	tools/run-tests.sh

# The job targets work as the first command on a fresh Debian 12 machine:
# each first installs what its parts need (tools/deps.sh TARGET..., the
# table there). That happens while make reads this file (an included
# makefile it remakes), before anything is built, and the first time make
# then reads the file again: what the top of it finds with $(CC) (the
# static LAPACK archives) is only there after the install. A plain `make`
# or a suite target installs nothing; nor does DEPS_AUTO=0 (a package
# build, whose build dependencies are declared elsewhere).
DEPS_AUTO  ?= 1
JOBS_ASKED := $(if $(filter 1,$(DEPS_AUTO)),$(filter demo test bench figures figures-quick fuzz install deb bench-check,$(MAKECMDGOALS)))
ifneq ($(JOBS_ASKED),)
-include $(BUILD)/deps.mk
$(BUILD)/deps.mk: FORCE
	tools/deps.sh $(JOBS_ASKED)
	@mkdir -p $(@D)
	@[ -e $@ ] || echo '# written once tools/deps.sh has run (Makefile, JOBS_ASKED)' > $@
endif
FORCE:

deps:
	tools/deps.sh

# Each unit test binary runs from the repository root.
test-unit: units
	tests/unit/run.sh $(UNITS)

test-asan:
	$(MAKE) BUILD=build/asan SAN=1 OPT=-O1 test-unit test-regress

test-regress: cmds
	tests/traces/regress.sh check $(BUILD)

regress-rebuild: cmds
	tests/traces/regress.sh rebuild $(BUILD)

# The Python suite's files spread over PY_JOBS processes (pytest-xdist, one
# file to a process so that its module fixtures are computed once); with
# PY_JOBS=1, or in a .venv without xdist, one process runs them all.
PY_JOBS ?= $(shell nproc 2>/dev/null || echo 1)
test-py: cmds
	$(PYTHON) -m pytest -q $(if $(filter-out 1,$(PY_JOBS)),$(if $(shell $(PYTHON) -c 'import xdist' 2>/dev/null && echo yes),-n $(PY_JOBS) --dist loadfile)) tests/py

# LIVE_ARGS: extra pytest arguments, e.g. LIVE_ARGS="-m 'not realtime'".
test-live: cmds $(BUILD)/tools/canpace
	BUCKETD_BUILD=$(BUILD) tests/live/run.sh $(LIVE_ARGS)

test-deploy: cmds
	tests/deploy/test-deploy.sh

test-valgrind: cmds
	tests/traces/valgrind-replay.sh $(BUILD)

test-fuzz:
	tools/fuzz.sh smoke

# Regenerate the DBC codec with cantools (the test suite checks that the
# checked-in code equals a fresh generation).
codec:
	tools/gen-codec.sh

# ---------------------------------------------------------------- jobs
# make demo FRONT=backhoe: the same on etc/reference-backhoe.ini.
demo: cmds $(BUILD)/tools/canpace
	FRONT=$(or $(FRONT),face_shovel) tools/demo.sh

bench: cmds benches
	tools/bench.sh $(BUILD)

bench-check: cmds benches
	tools/bench-check.sh $(BUILD)

bench-live: cmds $(BUILD)/tools/canecho $(BUILD)/tools/canpace
	tools/bench-live.sh $(BUILD)

# bench-live's echo baseline and paced sender: test tools, never installed.
# They link the library for its shell parts (canpace reads logs with
# candump.c, as replay does).
$(BUILD)/tools/%: tools/%.c $(LIB) Makefile
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(LDFLAGS) -o $@ $< $(LIB) $(LDLIBS)

figures: cmds
	tools/figures.sh

# The reduced plan alone, into tests/figures/quick/ (make figures does it too).
figures-quick: cmds
	FIGURES_QUICK=1 tools/figures.sh

# make fuzz: FUZZ_SECONDS (default 60) per target, then it ends.
fuzz:
	tools/fuzz.sh run

soak: cmds
	tools/soak.sh $(BUILD)

clean:
	rm -rf build

help:
	@sed -n 's/^# make /make /p' Makefile
	@echo "targets: all test test-unit test-asan test-regress test-py test-live"
	@echo "         test-deploy test-valgrind test-fuzz regress-rebuild codec"
	@echo "         demo bench bench-check bench-live figures figures-quick fuzz soak"
	@echo "         install uninstall"
	@echo "         deb cross test-cross clean"

# ---------------------------------------------------------------- install
# (deployment section: install, uninstall, deb, cross, test-cross)
#
# make deb [ARCH=arm64]   the Debian package (debian/, dh) in build/deb/,
#   for this machine or, with ARCH, cross built for ARCH (tools/deb.sh;
#   docs/deploy.md). Its files are those of make install PREFIX=/usr.
# make install [PREFIX=/usr/local] [DESTDIR=]   other distributions:
#   $(BINDIR)      every program of src/cmd/. bin, not sbin: bucketd runs as
#                  an unprivileged (dynamic) user and is also a replay tool.
#   $(UNITDIR)     bucketd@.service as checked in (the unit for /usr), or
#                  its ExecStart= paths rewritten for another BINDIR or
#                  CONFDIR. $(PREFIX)/lib/systemd/system is on systemd's
#                  unit path for both /usr and /usr/local.
#   $(CONFDIR)     bucketd.conf, the uncalibrated reference machine
#                  ($(BUILD)/bucketd.conf), only if there is none: an
#                  installed file is the site's.
#   $(DATADIR)/bucketd/   every dbc/*.dbc and dbc/sensors/*.dbc,
#   $(MANDIR)/manN/       every docs/man/*.N.
# make uninstall removes all of it but a bucketd.conf that differs from the
# installed one (a site's calibration is never deleted).
BINDIR     ?= $(PREFIX)/bin
SYSCONFDIR ?= /etc
CONFDIR    ?= $(SYSCONFDIR)/bucketd
UNITDIR    ?= $(PREFIX)/lib/systemd/system
DATADIR    ?= $(PREFIX)/share
MANDIR     ?= $(DATADIR)/man
INSTALL    ?= install

# The lists a new file joins by being there.
INSTALL_BINS := $(CMDS)
INSTALL_MANS := $(sort $(wildcard docs/man/*.[1-8]))
INSTALL_DBCS := $(sort $(wildcard dbc/*.dbc dbc/sensors/*.dbc))
UNIT         := bucketd@.service
CONF         := $(BUILD)/bucketd.conf
# The checked-in unit names /usr/bin/bucketd and /etc/bucketd/bucketd.conf.
UNIT_AS_IS   := $(and $(filter /usr/bin,$(BINDIR)),$(filter /etc/bucketd,$(CONFDIR)))

# The installed configuration: the reference machine with its one
# calibration fact turned off, so that a gateway never sends Valid=1 from
# pins nobody measured on it, and the drawings' tolerance stated.
$(CONF): etc/reference-machine.ini
	@mkdir -p $(@D)
	@grep -qx 'calibrated = yes' $< || { \
		echo "$@: $< has no line 'calibrated = yes' to turn into 'calibrated = no'" >&2; exit 1; }
	{ printf '%s\n' \
	  '; bucketd.conf: the UNCALIBRATED reference machine, installed as a default.' \
	  '; It is etc/reference-machine.ini of the bucketd sources with' \
	  '; "calibrated = no": bucketd runs on it but sends every output with' \
	  '; Valid=0 until a calibrated configuration of this machine replaces this' \
	  '; file (bucketd.conf(5), [machine] calibrated). Its pins are the' \
	  '; drawings'"'"', within about 5 mm (pin_tolerance), which TipSigma carries' \
	  '; until bucketd-calibrate'"'"'s geometry_cov replaces it.' ';'; \
	  sed 's/^calibrated = yes$$/calibrated = no\npin_tolerance = 0.005/' $<; } >$@.tmp
	mv $@.tmp $@

install: $(INSTALL_BINS) $(CONF)
	$(INSTALL) -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(UNITDIR) $(DESTDIR)$(CONFDIR)
	$(INSTALL) -m 0755 $(INSTALL_BINS) $(DESTDIR)$(BINDIR)/
ifneq ($(UNIT_AS_IS),)
	$(INSTALL) -m 0644 systemd/$(UNIT) $(DESTDIR)$(UNITDIR)/$(UNIT)
else
	sed -e '/^ExecStart=/s|/usr/bin/bucketd |$(BINDIR)/bucketd |' \
	    -e '/^ExecStart=/s| -c /etc/bucketd/| -c $(CONFDIR)/|' \
	    systemd/$(UNIT) > $(DESTDIR)$(UNITDIR)/$(UNIT).tmp
	grep -q '^ExecStart=$(BINDIR)/bucketd .* -c $(CONFDIR)/bucketd.conf$$' \
	    $(DESTDIR)$(UNITDIR)/$(UNIT).tmp
	chmod 0644 $(DESTDIR)$(UNITDIR)/$(UNIT).tmp
	mv $(DESTDIR)$(UNITDIR)/$(UNIT).tmp $(DESTDIR)$(UNITDIR)/$(UNIT)
endif
	$(foreach f,$(INSTALL_DBCS),$(INSTALL) -D -m 0644 $(f) $(DESTDIR)$(DATADIR)/bucketd/$(f:dbc/%=%) &&) true
	$(foreach f,$(INSTALL_MANS),$(INSTALL) -D -m 0644 $(f) $(DESTDIR)$(MANDIR)/man$(subst .,,$(suffix $(f)))/$(notdir $(f)) &&) true
	@if [ -e $(DESTDIR)$(CONFDIR)/bucketd.conf ]; then \
		echo "install: keeping the existing $(DESTDIR)$(CONFDIR)/bucketd.conf"; \
	else \
		echo "$(INSTALL) -m 0644 $(CONF) $(DESTDIR)$(CONFDIR)/bucketd.conf"; \
		$(INSTALL) -m 0644 $(CONF) $(DESTDIR)$(CONFDIR)/bucketd.conf; \
	fi

uninstall: $(CONF)
	rm -f $(INSTALL_BINS:$(BUILD)/%=$(DESTDIR)$(BINDIR)/%) $(DESTDIR)$(UNITDIR)/$(UNIT) \
		$(INSTALL_DBCS:dbc/%=$(DESTDIR)$(DATADIR)/bucketd/%) \
		$(foreach f,$(INSTALL_MANS),$(DESTDIR)$(MANDIR)/man$(subst .,,$(suffix $(f)))/$(notdir $(f)))
	@conf=$(DESTDIR)$(CONFDIR)/bucketd.conf; \
	if [ -e $$conf ] && cmp -s $(CONF) $$conf; then \
		echo "rm -f $$conf"; rm -f $$conf; \
	elif [ -e $$conf ]; then \
		echo "uninstall: keeping $$conf (changed from the installed one)"; \
	fi
	-rmdir $(DESTDIR)$(CONFDIR) $(DESTDIR)$(DATADIR)/bucketd/sensors \
		$(DESTDIR)$(DATADIR)/bucketd 2>/dev/null || true

# ARCH given (command line or environment): cross build; else this machine.
deb:
	tools/deb.sh $(BUILD)/deb $(if $(filter command line environment,$(origin ARCH)),$(ARCH))

# make cross ARCH=arm64: Debian's cross gcc and the target's libraries
# through multiarch (tools/deps-cross.sh), into build/$(ARCH)/. The cross
# gcc searches /usr/lib/$(CROSS_TRIPLET) itself; Debian 12 has no cross
# pkg-config wrapper, so PKG_CONFIG=false selects the plain -l fallbacks.
# make test-cross: the unit tests and the replay regression of that build
# under qemu-user, compared with this machine's (tests/cross/test-cross.sh).
ARCH       ?= arm64
CROSS_TRIPLET_arm64 := aarch64-linux-gnu
CROSS_TRIPLET_armhf := arm-linux-gnueabihf
CROSS_TRIPLET := $(CROSS_TRIPLET_$(ARCH))
CROSS_BUILD   := build/$(ARCH)

cross:
	@[ -n "$(CROSS_TRIPLET)" ] || { echo "cross: unsupported ARCH=$(ARCH)"; exit 2; }
	tools/deps-cross.sh $(ARCH)
	$(MAKE) BUILD=$(CROSS_BUILD) CC=$(CROSS_TRIPLET)-gcc AR=$(CROSS_TRIPLET)-ar \
		PKG_CONFIG=false all units

test-cross: cross cmds units
	tests/cross/test-cross.sh $(ARCH) $(CROSS_BUILD) $(BUILD)

# make test-deploy-guest: the unit's sandbox (its uid, no capabilities, no
# new privileges, its own user namespace) and its system call filter on a
# real vcan0 (a QEMU guest here, 2-6 min; BUILD must be inside the tree,
# which is what the guest shares). Not in make test: test-deploy covers
# the rest on the host in seconds.
.PHONY: test-deploy-guest
test-deploy-guest: cmds
	tools/guest.sh tests/deploy/test-deploy-guest.sh $(BUILD)
