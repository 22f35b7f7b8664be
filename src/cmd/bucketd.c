// SPDX-License-Identifier: MIT
/*
 * bucketd - bucket position tracker for hydraulic mining shovels.
 *
 *   bucketd -i can0 [-c FILE]              live on SocketCAN
 *   bucketd --replay IN.log [-c FILE]      replay a candump -l log to stdout
 *   bucketd --check-config [-c FILE]       validate a configuration
 *
 * See bucketd(8). This file only wires the pieces together: options.c
 * parses, loop.c runs live mode, replay.c runs replay mode.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>

#include "bucketd/clock.h"
#include "bucketd/engine.h"
#include "bucketd/j1939.h"
#include "bucketd/log.h"
#include "bucketd/loop.h"
#include "bucketd/options.h"
#include "bucketd/replay.h"

/* From the first line of debian/changelog, through the Makefile. */
#ifndef BUCKETD_VERSION
#error "BUCKETD_VERSION is not defined (the Makefile defines it)"
#endif

/* The [inputs] mapping, one line per input: where its frames come from. */
static void print_inputs(FILE *f, const struct bkd_inputs *in)
{
	if (!in->present) {
		fprintf(f, "inputs:        bucketd's own frames (dbc/bucketd.dbc)\n");
		return;
	}
	fprintf(f, "inputs:        [inputs] of %s\n", in->dbc);
	for (int i = 0; i < BKD_INPUT_COUNT; i++) {
		const struct bkd_input_map *m = &in->in[i];
		char page[BKD_DBC_NAME_MAX + 32] = "";

		if (!m->ref[0])
			continue;
		if (m->sig.mux == BKD_DBC_MULTIPLEXED)
			snprintf(page, sizeof(page), " when %s = %u", m->mux.name,
				 (unsigned)m->sig.mux_value);
		fprintf(f, "  %-6s       %s, id 0x%0*X%s%s, (reading - %g) x %g%s%s\n",
			bkd_input_to_string((enum bkd_input)i), m->ref, m->msg.extended ? 8 : 3,
			(unsigned)m->msg.id, m->match == BKD_DBC_MATCH_PGN_SA ? " by PGN+SA" :
			m->match == BKD_DBC_MATCH_PGN ? " by PGN, any address" : "", page,
			m->zero, m->unit_scale, m->has_status ? ", health " : "",
			m->has_status ? m->status_ref : "");
	}
}

static void print_summary(FILE *f, const struct bkd_config *c, const char *source)
{
	int i;

	fprintf(f, "configuration: %s\n", source);
	fprintf(f, "machine:       %s (%s)\n", c->name,
		c->calibrated ? "calibrated" : "NOT calibrated: every output Valid=0");
	fprintf(f, "front:         %s\n", front_names_table(&(size_t){ 0 })[c->front]);
	if (c->geometry_cov.set)
		fprintf(f, "geometry:      a calibration's covariance (geometry_cov) in TipSigma\n");
	else if (c->pin_tolerance > 0.0)
		fprintf(f, "geometry:      pin_tolerance %g mm in TipSigma\n", 1e3 * c->pin_tolerance);
	else
		fprintf(f, "geometry:      taken as exact (neither geometry_cov nor pin_tolerance)\n");
	for (i = 0; i < BKD_CYL_COUNT; i++)
		fprintf(f, "%-6s cyl.:   %.3f m retracted, %.3f m stroke\n",
			bkd_cyl_to_string((enum bkd_cyl)i),
			c->retracted[i], c->stroke[i]);
	fprintf(f, "tracker:       %s, %g Hz, sigma_threshold %g, alpha %g, beta %g, "
		   "%d Newton step(s), output %s, residual_limit %g m, sample_instant %s\n",
		bkd_algorithm_to_string(c->algorithm), c->rate_hz, c->sigma_threshold, c->alpha,
		c->beta, c->newton_iterations, bkd_output_mode_to_string(c->output),
		c->residual_limit, bkd_sample_instant_to_string(c->sample_instant));
	fprintf(f, "sensors:       stale after %g s, invalid after %g s, max speed %g m/s\n",
		c->stale_after_s, c->invalid_after_s, c->max_speed_mps);
	fprintf(f, "bus:           source address 0x%02X, outputs %g Hz, status %g Hz, "
		   "priority %d\n",
		c->source_address, c->output_rate_hz, c->status_rate_hz, c->priority);
	fprintf(f, "J1939:         NAME 0x%016llX%s%s", (unsigned long long)c->j1939_name,
		c->j1939_name == j1939_name_default()
			? " (the default: set [bus] name with this machine's manufacturer code "
			  "and identity number, docs/j1939.md)"
			: "",
		c->j1939_name >> 63 ? ", arbitrary address capable" : "");
	if (c->address_range.set)
		fprintf(f, ", address range 0x%02X-0x%02X\n", c->address_range.lo,
			c->address_range.hi);
	else
		fprintf(f, ", no address range\n");
	print_inputs(f, &c->inputs);
}

/* --mlock: every page now and later stays in RAM, so a tick never waits
 * for one to be paged in. 0, or -1 with the reason logged. */
static int lock_memory(void)
{
	struct rlimit rl;
	char limit[32] = "unknown";

	if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
		log_info("memory locked (--mlock)");
		return 0;
	}
	if (getrlimit(RLIMIT_MEMLOCK, &rl) == 0) {
		if (rl.rlim_cur == RLIM_INFINITY)
			snprintf(limit, sizeof(limit), "unlimited");
		else
			snprintf(limit, sizeof(limit), "%llu KiB",
				 (unsigned long long)rl.rlim_cur / 1024);
	}
	log_err("--mlock: mlockall: %s (RLIMIT_MEMLOCK is %s): raise it (LimitMEMLOCK= in "
		"the unit, ulimit -l) or run without --mlock",
		strerror(errno), limit);
	return -1;
}

static double wall_seconds(void)
{
	return bkd_us_to_seconds(bkd_clock_us(CLOCK_MONOTONIC));
}

static int run_replay(const struct bkd_options *o, const struct bkd_config *cfg)
{
	static struct bkd_engine engine; /* large; one per process */
	static char inbuf[1 << 16], outbuf[1 << 16];
	struct bkd_replay_stats st;
	char err[BKD_ERR_MAX];
	FILE *in = stdin;
	double t0;
	int rc;

	if (engine_init(&engine, cfg, err, sizeof(err))) {
		log_err("engine: %s", err);
		return BKD_EXIT_FAILURE;
	}
	if (strcmp(o->replay_path, "-") != 0) {
		in = fopen(o->replay_path, "r");
		if (!in) {
			log_err("--replay %s: %s", o->replay_path, strerror(errno));
			return BKD_EXIT_FAILURE;
		}
	}
	/* Big buffers both ways: no syscall per frame. */
	setvbuf(in, inbuf, _IOFBF, sizeof(inbuf));
	setvbuf(stdout, outbuf, _IOFBF, sizeof(outbuf));

	t0 = wall_seconds();
	rc = replay_run(&engine, in, stdout, &st, err, sizeof(err));
	if (in != stdin)
		fclose(in);
	replay_log_summary(&st);
	if (o->stats)
		replay_print_stats(stderr, &st, engine_counters(&engine), wall_seconds() - t0);
	if (rc || replay_check_read(&st, engine_counters(&engine), err, sizeof(err))) {
		log_err("replay: %s", err);
		return BKD_EXIT_FAILURE;
	}
	return BKD_EXIT_OK;
}

int main(int argc, char **argv)
{
	struct bkd_options o;
	struct bkd_config cfg;
	const char *source;
	char err[BKD_ERR_MAX];
	sigset_t sigs;
	int rc;

	/* Before anything else: see loop_signals(). */
	loop_signals(&sigs);
	sigprocmask(SIG_BLOCK, &sigs, NULL);
	if (options_parse(argc, argv, &o, err, sizeof(err))) {
		fprintf(stderr, "bucketd: %s\nTry 'bucketd --help'.\n", err);
		return BKD_EXIT_USAGE;
	}
	o.program_version = BUCKETD_VERSION;
	if (o.help) {
		options_usage(stdout, "bucketd");
		return BKD_EXIT_OK;
	}
	if (o.version) {
		printf("bucketd %s\n", BUCKETD_VERSION);
		return BKD_EXIT_OK;
	}
	log_set_level(BKD_LOG_INFO + o.verbosity);
	/* A closed stdout or a dead peer must be an EPIPE we can report,
	 * not a silent death by signal. */
	signal(SIGPIPE, SIG_IGN);

	/* Only live mode takes the signals through its loop. */
	if (o.replay_path || o.check_config)
		sigprocmask(SIG_UNBLOCK, &sigs, NULL);

	rc = options_load_config(&o, &cfg, &source, err, sizeof(err));
	if (rc) {
		if (o.check_config) {
			printf("invalid: %s\n", err);
			return BKD_EXIT_FAILURE;
		}
		log_err("configuration: %s", err);
		/* A bad override is a usage error, a bad file a runtime one. */
		return rc == -2 ? BKD_EXIT_USAGE : BKD_EXIT_FAILURE;
	}
	if (o.check_config) {
		print_summary(stdout, &cfg, source);
		if (!cfg.calibrated)
			fprintf(stderr, "bucketd: warning: %s\n", BKD_UNCALIBRATED_NOTE);
		printf("valid\n");
		return BKD_EXIT_OK;
	}
	log_info("configuration: %s (%s)", source, cfg.name);
	if (!cfg.calibrated)
		log_warn("%s: %s", source, BKD_UNCALIBRATED_NOTE);
	if (o.mlock && lock_memory())
		return BKD_EXIT_FAILURE;
	if (o.replay_path)
		return run_replay(&o, &cfg);
	return loop_run(&o, &cfg, source);
}
