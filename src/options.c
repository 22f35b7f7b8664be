// SPDX-License-Identifier: MIT
/*
 * options.c - bucketd's command line.
 *
 * An override is a row naming a key of the configuration (config.c's key
 * table): its value is parsed and range-checked by config_set(), exactly
 * as a line of the file would be, and options_apply() re-validates the
 * whole configuration afterwards (rates that must divide each other, the
 * geometry), so the file and the command line obey the same rules.
 */
#include <getopt.h>
#include <string.h>
#include <unistd.h>

#include "bucketd/errmsg.h"
#include "bucketd/machine.h"
#include "bucketd/options.h"

enum {
	OPT_REPLAY = 256,
	OPT_STATS,
	OPT_CHECK_CONFIG,
	OPT_MLOCK,
	OPT_VERSION,
	OPT_OVERRIDE, /* OPT_OVERRIDE + i: overrides[i] */
};

/* The overrides: option, argument in --help, key, a note for --help. */
static const struct override_row {
	const char *option, *arg, *section, *key;
	bool hex_range; /* --help shows the key's range in hex */
} overrides[] = {
	{ "algorithm", "newton|robust", "tracker", "algorithm", false },
	{ "output", "deformed|undistorted", "tracker", "output", false },
	{ "sigma-threshold", "X", "tracker", "sigma_threshold", false },
	{ "alpha", "X", "tracker", "alpha", false },
	{ "beta", "X", "tracker", "beta", false },
	{ "rate", "HZ", "tracker", "rate_hz", false },
	{ "newton-iterations", "N", "tracker", "newton_iterations", false },
	{ "output-rate", "HZ", "bus", "output_rate_hz", false },
	{ "status-rate", "HZ", "bus", "status_rate_hz", false },
	{ "source-address", "0xNN", "bus", "source_address", true },
	{ "j1939-name", "0xNAME", "bus", "name", false },
	{ "address-range", "LO-HI|none", "bus", "address_range", false },
	{ "priority", "0-7", "bus", "priority", false },
};

#define N_OVERRIDES (sizeof(overrides) / sizeof(overrides[0]))

static const struct option fixed_options[] = {
	{ "interface", required_argument, NULL, 'i' },
	{ "config", required_argument, NULL, 'c' },
	{ "replay", required_argument, NULL, OPT_REPLAY },
	{ "stats", no_argument, NULL, OPT_STATS },
	{ "check-config", no_argument, NULL, OPT_CHECK_CONFIG },
	{ "mlock", no_argument, NULL, OPT_MLOCK },
	{ "verbose", no_argument, NULL, 'v' },
	{ "quiet", no_argument, NULL, 'q' },
	{ "help", no_argument, NULL, 'h' },
	{ "version", no_argument, NULL, OPT_VERSION },
};

#define N_FIXED (sizeof(fixed_options) / sizeof(fixed_options[0]))

void options_usage(FILE *f, const char *prog)
{
	fprintf(f,
		"Usage: %s -i IFACE [-c FILE] [OPTION]...     track the bucket live on SocketCAN\n"
		"       %s --replay IN.log [-c FILE] [OPTION]... > OUT.log\n"
		"       %s --check-config [-c FILE] [OPTION]...\n"
		"\n"
		"Modes:\n"
		"  -i, --interface IFACE      live mode on the CAN interface IFACE (e.g. can0)\n"
		"      --replay FILE          replay a candump -l or -ta log (FILE or - for stdin);\n"
		"                             output frames go to stdout in candump -l format\n"
		"      --check-config         parse and validate the configuration, print a\n"
		"                             summary, exit 0 if valid, 1 if not\n"
		"\n"
		"Options:\n"
		"  -c, --config FILE          machine configuration (default " BKD_DEFAULT_CONFIG ";\n"
		"                             without either, bucketd does not start)\n"
		"      --stats                replay: print lines, frames, rejects, ticks and\n"
		"                             speed to stderr at the end\n"
		"      --mlock                lock all memory in RAM (mlockall) before running;\n"
		"                             fails if RLIMIT_MEMLOCK does not allow it\n"
		"  -v, --verbose              log debug lines too (the default is info)\n"
		"  -q, --quiet                log less: -q notices, -qq warnings, -qqq errors only\n"
		"  -h, --help                 this text\n"
		"      --version              print the version and exit\n"
		"\n"
		"Overrides (applied after the file, then validated like the file):\n",
		prog, prog, prog);
	for (size_t i = 0; i < N_OVERRIDES; i++) {
		char opt[64];

		snprintf(opt, sizeof(opt), "--%s %s", overrides[i].option, overrides[i].arg);
		fprintf(f, "      %-31s[%s] %s", opt, overrides[i].section, overrides[i].key);
		if (overrides[i].hex_range)
			fprintf(f, " (0..0x%02X)", BKD_SOURCE_ADDRESS_MAX);
		fputc('\n', f);
	}
	fprintf(f,
		"\n"
		"Exit status: 0 ok, 1 runtime or configuration error, 2 bad command line.\n"
		"See bucketd(8) and bucketd.conf(5).\n");
}

/* Record override i with its value, checked by the key's own row. */
static int add_override(struct bkd_options *o, size_t i, const char *arg, char *err, size_t errlen)
{
	const struct override_row *r = &overrides[i];
	struct bkd_config scratch;
	char where[64];

	snprintf(where, sizeof(where), "--%s: ", r->option);
	config_defaults(&scratch);
	if (config_set(&scratch, r->section, r->key, arg, where, err, errlen))
		return -1;
	if (o->n_overrides >= BKD_MAX_OVERRIDES)
		return bkd_fail(err, errlen, "more than %d overrides", BKD_MAX_OVERRIDES);
	o->ov[o->n_overrides++] = (struct bkd_override){ r->option, r->section, r->key, arg };
	return 0;
}

/* A non-empty value for an option that names something. */
static int need_name(const char *opt, const char *arg, const char *what, const char **out,
		     char *err, size_t errlen)
{
	if (!*arg)
		return bkd_fail(err, errlen, "--%s: empty %s", opt, what);
	*out = arg;
	return 0;
}

static int parse_one(int c, const char *arg, struct bkd_options *o, char *err, size_t errlen)
{
	if (c >= OPT_OVERRIDE && (size_t)(c - OPT_OVERRIDE) < N_OVERRIDES)
		return add_override(o, (size_t)(c - OPT_OVERRIDE), arg, err, errlen);
	switch (c) {
	case 'i':
		return need_name("interface", arg, "interface name", &o->interface, err, errlen);
	case 'c':
		return need_name("config", arg, "file name", &o->config_path, err, errlen);
	case OPT_REPLAY:
		return need_name("replay", arg, "file name (use - for stdin)", &o->replay_path, err,
				 errlen);
	case OPT_STATS:
		o->stats = true;
		return 0;
	case OPT_CHECK_CONFIG:
		o->check_config = true;
		return 0;
	case OPT_MLOCK:
		o->mlock = true;
		return 0;
	case 'v':
		o->verbosity++;
		return 0;
	case 'q':
		o->verbosity--;
		return 0;
	case 'h':
		o->help = true;
		return 0;
	case OPT_VERSION:
		o->version = true;
		return 0;
	}
	return bkd_fail(err, errlen, "internal: unhandled option %d", c);
}

static int check_modes(const struct bkd_options *o, char *err, size_t errlen)
{
	int modes = !!o->interface + !!o->replay_path + !!o->check_config;

	if (modes == 0)
		return bkd_fail(err, errlen, "give one of -i IFACE, --replay FILE or --check-config");
	if (modes > 1)
		return bkd_fail(err, errlen, "-i, --replay and --check-config exclude each other");
	if (o->stats && !o->replay_path)
		return bkd_fail(err, errlen, "--stats only applies to --replay");
	if (o->mlock && o->check_config)
		return bkd_fail(err, errlen, "--mlock applies to -i and --replay, not --check-config");
	return 0;
}

int options_parse(int argc, char *const argv[], struct bkd_options *o, char *err, size_t errlen)
{
	struct option lo[N_FIXED + N_OVERRIDES + 1];
	int c;

	memset(o, 0, sizeof(*o));
	memcpy(lo, fixed_options, sizeof(fixed_options));
	for (size_t i = 0; i < N_OVERRIDES; i++)
		lo[N_FIXED + i] = (struct option){ overrides[i].option, required_argument, NULL,
						   OPT_OVERRIDE + (int)i };
	lo[N_FIXED + N_OVERRIDES] = (struct option){ NULL, 0, NULL, 0 };
	/* optind = 0 makes glibc re-initialise getopt, so tests (and a
	 * second parse) start from a clean state; opterr = 0 because the
	 * message goes through err, not straight to stderr. */
	optind = 0;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":i:c:vqh", lo, NULL)) != -1) {
		if (c == '?') {
			if (optopt && optopt < 256)
				return bkd_fail(err, errlen, "unknown option '-%c'", optopt);
			return bkd_fail(err, errlen, "unknown option '%s'", argv[optind - 1]);
		}
		if (c == ':') {
			if (optopt && optopt < 256)
				return bkd_fail(err, errlen, "option '-%c' needs a value", optopt);
			return bkd_fail(err, errlen, "option '%s' needs a value", argv[optind - 1]);
		}
		if (parse_one(c, optarg, o, err, errlen))
			return -1;
	}
	if (optind < argc)
		return bkd_fail(err, errlen, "unexpected argument '%s'", argv[optind]);
	if (o->help || o->version)
		return 0;
	return check_modes(o, err, errlen);
}

int options_apply(const struct bkd_options *o, struct bkd_config *cfg, char *err, size_t errlen)
{
	char why[BKD_ERR_MAX], where[64];

	for (size_t i = 0; i < o->n_overrides; i++) {
		const struct bkd_override *v = &o->ov[i];

		snprintf(where, sizeof(where), "--%s: ", v->option);
		if (config_set(cfg, v->section, v->key, v->value, where, err, errlen))
			return -1;
	}
	if (config_validate(cfg, why, sizeof(why)))
		return bkd_fail(err, errlen, "%s%s",
				o->n_overrides ? "with the command-line overrides: " : "", why);
	return 0;
}

int options_load_config(const struct bkd_options *o, struct bkd_config *cfg, const char **source,
			char *err, size_t errlen)
{
	const char *path = o->config_path ? o->config_path : BKD_DEFAULT_CONFIG;
	char why[BKD_ERR_MAX];

	*source = path;
	if (!o->config_path && access(path, F_OK) != 0)
		return bkd_fail(err, errlen,
				"no configuration: %s does not exist and no -c FILE was given; "
				"install this machine's calibrated configuration there or name "
				"one with -c (see bucketd.conf(5))",
				BKD_DEFAULT_CONFIG);
	if (config_load(path, cfg, err, errlen))
		return -1;
	if (o->program_version)
		snprintf(cfg->software_version, sizeof(cfg->software_version), "%s",
			 o->program_version);
	if (machine_validate(cfg, why, sizeof(why)))
		return bkd_fail(err, errlen, "%s: %s", path, why);
	return options_apply(o, cfg, err, errlen) ? -2 : 0;
}
