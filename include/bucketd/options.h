/* SPDX-License-Identifier: MIT */
/*
 * options.h - bucketd's command line, parsed into a struct (getopt_long).
 *
 * Each override (--alpha, --rate, ...) names one key of the configuration
 * and is parsed and range-checked by that key's row (config_set()), with
 * the file's wording. options_apply() puts them on top of a loaded
 * configuration and re-validates the whole, so an override can never
 * smuggle in a value the configuration file would have been refused for.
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

/* The configuration file read when no -c is given. Without it (and
 * without -c) bucketd refuses to start: there is no built-in machine. */
#define BKD_DEFAULT_CONFIG "/etc/bucketd/bucketd.conf"

/* Most overrides on one command line (a repeated one counts each time). */
#define BKD_MAX_OVERRIDES 32

/* One override as given: the key it sets and its text. */
struct bkd_override {
	const char *option;      /* "alpha" (without the dashes) */
	const char *section;     /* "tracker" */
	const char *key;         /* "alpha" */
	const char *value;       /* the argument, as typed */
};

struct bkd_options {
	const char *config_path; /* -c; NULL: BKD_DEFAULT_CONFIG */
	const char *interface;   /* -i: live mode */
	const char *replay_path; /* --replay: replay mode ("-" = stdin) */
	bool stats;              /* --stats */
	bool check_config;       /* --check-config */
	bool mlock;              /* --mlock: mlockall() before running */
	bool help;               /* --help */
	bool version;            /* --version */
	int verbosity;           /* +1 per -v, -1 per -q */
	const char *program_version; /* the caller's; into the software identification */

	/* Overrides in command-line order; a later one wins. */
	size_t n_overrides;
	struct bkd_override ov[BKD_MAX_OVERRIDES];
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
 * BKD_DEFAULT_CONFIG; then the overrides (options_apply()). *source is
 * set to the path read. Used at start and again on SIGHUP, so a reload
 * follows the same rules. Returns 0; -1 with err if the file is missing,
 * cannot be read or is invalid (without -c and without BKD_DEFAULT_CONFIG
 * the message says what to do); -2 with err if the overrides make it
 * invalid (a usage error).
 */
int options_load_config(const struct bkd_options *o, struct bkd_config *cfg, const char **source,
			char *err, size_t errlen);

/* The --help text: every option, one line each. */
void options_usage(FILE *f, const char *prog);

#endif
