/* SPDX-License-Identifier: MIT */
/*
 * options.h - bucketd's command line, parsed into a struct (getopt_long).
 *
 * options_parse() only reads argv; options_apply() puts the evaluation
 * overrides (--alpha, --rate, ...) on top of a loaded configuration and
 * re-validates it, so an override can never smuggle in a value the
 * configuration file would have been refused for.
 */
#ifndef BUCKETD_OPTIONS_H
#define BUCKETD_OPTIONS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "bucketd/config.h"

/* Exit statuses of bucketd (documented in bucketd(8)). */
#define BKD_EXIT_OK 0      /* clean exit (SIGTERM/SIGINT, end of replay, valid config) */
#define BKD_EXIT_FAILURE 1 /* runtime failure: bad config, unreadable log, write error */
#define BKD_EXIT_USAGE 2   /* bad command line */

/* The default configuration file; the built-in reference machine is used
 * when it does not exist and no -c was given. */
#define BKD_DEFAULT_CONFIG "/etc/bucketd/bucketd.conf"

/* Bits of bkd_options.set: which overrides were given. */
enum bkd_override {
	BKD_OV_ALGORITHM = 1u << 0,
	BKD_OV_OUTPUT = 1u << 1,
	BKD_OV_SIGMA = 1u << 2,
	BKD_OV_ALPHA = 1u << 3,
	BKD_OV_BETA = 1u << 4,
	BKD_OV_RATE = 1u << 5,
	BKD_OV_NEWTON_ITER = 1u << 6,
	BKD_OV_OUTPUT_RATE = 1u << 7,
	BKD_OV_STATUS_RATE = 1u << 8,
	BKD_OV_SOURCE_ADDR = 1u << 9,
};

struct bkd_options {
	const char *config_path; /* -c; NULL: the default rules above */
	const char *interface;   /* -i: live mode */
	const char *replay_path; /* --replay: replay mode ("-" = stdin) */
	bool stats;              /* --stats */
	bool check_config;       /* --check-config */
	bool help;               /* --help */
	bool version;            /* --version */
	int verbosity;           /* +1 per -v, -1 per -q */

	/* Overrides, valid where their bit is in set. */
	uint32_t set;
	enum bkd_algorithm algorithm;
	enum bkd_output_mode output;
	double sigma_threshold;
	double alpha;
	double beta;
	double rate_hz;
	int newton_iterations;
	double output_rate_hz;
	double status_rate_hz;
	uint8_t source_address;
};

/*
 * Parse argv. Returns 0, or -1 with a message in err such as
 * "--alpha: expected a number, got 'x'" or "give one of -i, --replay or
 * --check-config". --help and --version succeed with the flag set and
 * skip the mode check. Restarts getopt, so it may be called repeatedly.
 */
int options_parse(int argc, char *const argv[], struct bkd_options *o, char *err, size_t errlen);

/* Apply the overrides in o to cfg, then config_validate(). 0 or -1 + err. */
int options_apply(const struct bkd_options *o, struct bkd_config *cfg, char *err, size_t errlen);

/*
 * The configuration bucketd runs with: o->config_path if given, else
 * BKD_DEFAULT_CONFIG if it exists, else the built-in reference machine
 * (config_defaults()); then the overrides (options_apply()). *source is
 * set to the path read or to "built-in reference machine". Used at start
 * and again on SIGHUP, so a reload follows the same rules. Returns 0; -1
 * with err if the file cannot be read or is invalid; -2 with err if the
 * overrides make it invalid (a usage error).
 */
int options_load_config(const struct bkd_options *o, struct bkd_config *cfg, const char **source,
			char *err, size_t errlen);

/* The --help text: every option, one line each. */
void options_usage(FILE *f, const char *prog);

#endif
