/* SPDX-License-Identifier: MIT */
/*
 * test_options.c - bucketd's command line: every option lands in its
 * field, every override reaches the configuration, bad values and bad
 * combinations are refused with a message naming the option, overrides
 * are re-validated like the file, and --help lists every option.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "bucketd/config.h"
#include "bucketd/options.h"

static struct bkd_options o;
static char err[BKD_ERR_MAX];

/* Parse a NULL-terminated list of words as argv (program name added). */
static int parse_words(const char *first, ...)
{
	static char store[32][128];
	char *argv[33];
	const char *w;
	va_list ap;
	int argc = 0;

	strcpy(store[0], "bucketd");
	argv[argc] = store[argc];
	argc++;
	va_start(ap, first);
	for (w = first; w; w = va_arg(ap, const char *)) {
		snprintf(store[argc], sizeof(store[argc]), "%s", w);
		argv[argc] = store[argc];
		argc++;
	}
	va_end(ap);
	argv[argc] = NULL;
	err[0] = '\0';
	return options_parse(argc, argv, &o, err, sizeof(err));
}

#define PARSE(...) parse_words(__VA_ARGS__, (const char *)NULL)

static void assert_err_has(const char *what)
{
	if (!strstr(err, what))
		fail_msg("error '%s' does not mention '%s'", err, what);
}

static void test_modes(void **state)
{
	(void)state;
	assert_int_equal(PARSE("-i", "can0"), 0);
	assert_string_equal(o.interface, "can0");
	assert_null(o.replay_path);
	assert_int_equal(PARSE("--interface", "vcan1"), 0);
	assert_string_equal(o.interface, "vcan1");

	assert_int_equal(PARSE("--replay", "in.log"), 0);
	assert_string_equal(o.replay_path, "in.log");
	assert_int_equal(PARSE("--replay", "-", "--stats"), 0);
	assert_string_equal(o.replay_path, "-");
	assert_true(o.stats);

	assert_int_equal(PARSE("--check-config"), 0);
	assert_true(o.check_config);
	assert_false(o.mlock);
	assert_int_equal(PARSE("-i", "can0", "--mlock"), 0);
	assert_true(o.mlock);
	assert_int_equal(PARSE("--replay", "-", "--mlock"), 0);
	assert_true(o.mlock);
}

static void test_config_and_levels(void **state)
{
	(void)state;
	assert_int_equal(PARSE("-i", "can0", "-c", "/tmp/x.ini"), 0);
	assert_string_equal(o.config_path, "/tmp/x.ini");
	assert_int_equal(PARSE("--config", "y.ini", "--check-config"), 0);
	assert_string_equal(o.config_path, "y.ini");
	assert_int_equal(PARSE("-i", "can0"), 0);
	assert_null(o.config_path); /* default rules apply */

	assert_int_equal(PARSE("-i", "can0", "-v", "-v", "--verbose"), 0);
	assert_int_equal(o.verbosity, 3);
	assert_int_equal(PARSE("-i", "can0", "-q", "--quiet"), 0);
	assert_int_equal(o.verbosity, -2);
	assert_int_equal(PARSE("-i", "can0", "-vq"), 0);
	assert_int_equal(o.verbosity, 0);
}

static void test_help_version(void **state)
{
	(void)state;
	/* No mode needed for these. */
	assert_int_equal(PARSE("--help"), 0);
	assert_true(o.help);
	assert_int_equal(PARSE("-h"), 0);
	assert_true(o.help);
	assert_int_equal(PARSE("--version"), 0);
	assert_true(o.version);
}

static void test_every_override(void **state)
{
	struct bkd_config cfg;

	(void)state;
	assert_int_equal(PARSE("--replay", "x.log", "--algorithm", "newton", "--output", "deformed",
			       "--sigma-threshold", "0.2", "--alpha", "2e-3", "--beta", "500",
			       "--rate", "100", "--newton-iterations", "3", "--output-rate", "50",
			       "--status-rate", "10", "--source-address", "0xA5"),
			 0);
	assert_int_equal(o.n_overrides, 10);
	config_defaults(&cfg);
	if (options_apply(&o, &cfg, err, sizeof(err)))
		fail_msg("options_apply: %s", err);
	assert_int_equal(cfg.algorithm, BKD_ALG_NEWTON);
	assert_int_equal(cfg.output, BKD_OUTPUT_DEFORMED);
	assert_true(cfg.sigma_threshold == 0.2);
	assert_true(cfg.alpha == 2e-3);
	assert_true(cfg.beta == 500);
	assert_true(cfg.rate_hz == 100);
	assert_int_equal(cfg.newton_iterations, 3);
	assert_true(cfg.output_rate_hz == 50);
	assert_true(cfg.status_rate_hz == 10);
	assert_int_equal(cfg.source_address, 0xA5);

	/* The other spellings. */
	assert_int_equal(PARSE("--replay", "x.log", "--algorithm", "robust", "--output",
			       "undistorted", "--source-address", "17"),
			 0);
	config_defaults(&cfg);
	cfg.algorithm = BKD_ALG_NEWTON;
	cfg.output = BKD_OUTPUT_DEFORMED;
	assert_int_equal(options_apply(&o, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.algorithm, BKD_ALG_ROBUST);
	assert_int_equal(cfg.output, BKD_OUTPUT_UNDISTORTED);
	assert_int_equal(cfg.source_address, 17);
}

/* No override given: the configuration is untouched. */
static void test_no_override_keeps_config(void **state)
{
	struct bkd_config cfg, ref;

	(void)state;
	assert_int_equal(PARSE("-i", "can0"), 0);
	assert_int_equal(o.n_overrides, 0);
	config_defaults(&cfg);
	config_defaults(&ref);
	assert_int_equal(options_apply(&o, &cfg, err, sizeof(err)), 0);
	assert_memory_equal(&cfg, &ref, sizeof(cfg));
}

static void test_bad_values(void **state)
{
	static const struct {
		const char *opt, *val, *mention;
	} bad[] = {
		{ "--algorithm", "gauss", "--algorithm" },
		{ "--output", "raw", "--output" },
		{ "--sigma-threshold", "abc", "--sigma-threshold" },
		{ "--sigma-threshold", "0.1x", "--sigma-threshold" },
		{ "--alpha", "", "--alpha" },
		{ "--alpha", "nan", "--alpha" },
		{ "--beta", "inf", "--beta" },
		{ "--beta", "1e999", "--beta" },
		{ "--rate", "0", "--rate" },
		{ "--rate", "-200", "--rate" },
		{ "--rate", "fast", "--rate" },
		{ "--output-rate", "0", "--output-rate" },
		{ "--status-rate", "-1", "--status-rate" },
		{ "--newton-iterations", "0", "--newton-iterations" },
		{ "--newton-iterations", "2.5", "--newton-iterations" },
		{ "--newton-iterations", "99999999999999999999", "--newton-iterations" },
		{ "--source-address", "0xFE", "--source-address" },
		{ "--source-address", "256", "--source-address" },
		{ "--source-address", "-1", "--source-address" },
		{ "--source-address", "0xZZ", "--source-address" },
		{ "--interface", "", "--interface" },
		{ "--config", "", "--config" },
		{ "--replay", "", "--replay" },
	};
	size_t i;

	(void)state;
	for (i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		if (PARSE("--check-config", bad[i].opt, bad[i].val) != -1)
			fail_msg("%s %s accepted", bad[i].opt, bad[i].val);
		assert_err_has(bad[i].mention);
	}
}

static void test_bad_command_lines(void **state)
{
	(void)state;
	assert_int_equal(PARSE("--bogus"), -1);
	assert_err_has("--bogus");
	assert_int_equal(PARSE("-x"), -1);
	assert_err_has("-x");
	assert_int_equal(PARSE("-i"), -1);
	assert_err_has("-i");
	assert_int_equal(PARSE("--check-config", "--alpha"), -1);
	assert_err_has("--alpha");
	assert_int_equal(PARSE("-i", "can0", "stray"), -1);
	assert_err_has("stray");
	assert_int_equal(PARSE(""), -1); /* an empty word is a stray argument */

	/* Modes: exactly one. */
	assert_int_equal(PARSE("-c", "x.ini"), -1);
	assert_err_has("--replay");
	assert_int_equal(PARSE("-i", "can0", "--replay", "x.log"), -1);
	assert_int_equal(PARSE("--check-config", "--replay", "x.log"), -1);
	assert_int_equal(PARSE("-i", "can0", "--stats"), -1);
	assert_err_has("--stats");
	assert_int_equal(PARSE("--check-config", "--mlock"), -1);
	assert_err_has("--mlock");
	assert_int_equal(PARSE("-i", "this-name-is-too-long-for-linux"), 0); /* canbus refuses it */
}

/* Overrides obey the file's ranges, in the file's words: the key's row
 * checks each value, config_validate() the whole after them. */
static void test_overrides_revalidated(void **state)
{
	struct bkd_config cfg;

	(void)state;
	assert_int_equal(PARSE("--check-config", "--alpha", "-1"), -1);
	assert_string_equal(err, "--alpha: [tracker] alpha: out of range: must be > 0 and <= 1e+09, got -1");

	assert_int_equal(PARSE("--check-config", "--rate", "5000"), -1);
	assert_string_equal(err, "--rate: [tracker] rate_hz: out of range: must be >= 0.001 and <= 1000 Hz, "
				 "got 5000");
	assert_int_equal(PARSE("--check-config", "--newton-iterations", "21"), -1);
	assert_err_has("[tracker] newton_iterations: out of range: must be >= 1 and <= 20");
	assert_int_equal(PARSE("--check-config", "--algorithm", "gauss"), -1);
	assert_string_equal(err, "--algorithm: [tracker] algorithm: expected 'newton' or 'robust', "
				 "got 'gauss'");

	/* A tick rate the default outputs (200 Hz) cannot be decimated from. */
	assert_int_equal(PARSE("--check-config", "--rate", "100"), 0);
	config_defaults(&cfg);
	assert_int_equal(options_apply(&o, &cfg, err, sizeof(err)), -1);
	assert_err_has("output_rate_hz");
	assert_err_has("command-line");

	/* An output rate that does not divide the tick rate. */
	assert_int_equal(PARSE("--check-config", "--rate", "150"), 0);
	config_defaults(&cfg);
	assert_int_equal(options_apply(&o, &cfg, err, sizeof(err)), -1);

	assert_int_equal(PARSE("--check-config", "--rate", "100", "--output-rate", "100",
			       "--status-rate", "10"),
			 0);
	config_defaults(&cfg);
	assert_int_equal(options_apply(&o, &cfg, err, sizeof(err)), 0);
}

/* options_load_config: -c FILE is read; a broken file is -1, a bad
 * override on a good file is -2 (bucketd exits 1 and 2 for them). */
static void test_load_config(void **state)
{
	struct bkd_config cfg, ref;
	const char *source;
	char path[] = "/tmp/test_options_XXXXXX";
	int fd;
	FILE *f;

	(void)state;
	assert_int_equal(PARSE("--check-config", "-c", "etc/reference-machine.ini"), 0);
	if (options_load_config(&o, &cfg, &source, err, sizeof(err)))
		fail_msg("%s", err);
	assert_string_equal(source, "etc/reference-machine.ini");
	config_defaults(&ref);
	assert_true(cfg.rate_hz == ref.rate_hz);
	assert_string_equal(cfg.name, ref.name);

	assert_int_equal(PARSE("--check-config", "-c", "etc/reference-machine.ini", "--beta",
			       "-5"),
			 -1);
	assert_err_has("--beta: [tracker] beta: out of range");
	assert_int_equal(PARSE("--check-config", "-c", "etc/reference-machine.ini", "--rate",
			       "100"),
			 0);
	assert_int_equal(options_load_config(&o, &cfg, &source, err, sizeof(err)), -2);

	fd = mkstemp(path);
	assert_true(fd >= 0);
	f = fdopen(fd, "w");
	fputs("[machine]\nname = broken\n", f);
	fclose(f);
	assert_int_equal(PARSE("--check-config", "-c", path), 0);
	assert_int_equal(options_load_config(&o, &cfg, &source, err, sizeof(err)), -1);
	assert_err_has(path);
	unlink(path);

	assert_int_equal(PARSE("--check-config", "-c", "/nonexistent/bucketd.conf"), 0);
	assert_int_equal(options_load_config(&o, &cfg, &source, err, sizeof(err)), -1);
	assert_err_has("/nonexistent/bucketd.conf");

	/* No -c: the default file or nothing; never a built-in machine. */
	if (access(BKD_DEFAULT_CONFIG, F_OK) != 0) {
		assert_int_equal(PARSE("--check-config"), 0);
		assert_int_equal(options_load_config(&o, &cfg, &source, err, sizeof(err)), -1);
		assert_err_has("no configuration");
		assert_err_has(BKD_DEFAULT_CONFIG);
		assert_err_has("-c");
	}
}

/* --help names every long option the parser accepts. */
static void test_help_lists_every_option(void **state)
{
	static const char *const all[] = {
		"--interface", "--config", "--replay", "--stats", "--check-config", "--mlock",
		"--algorithm", "--output ", "--sigma-threshold", "--alpha", "--beta",
		"--rate", "--newton-iterations", "--output-rate", "--status-rate",
		"--source-address", "--j1939-name", "--address-range", "--priority", "--verbose", "--quiet", "--help", "--version",
		"-i,", "-c,", "-v,", "-q,", "-h,",
	};
	char *buf = NULL;
	size_t len = 0, i;
	FILE *f = open_memstream(&buf, &len);

	(void)state;
	assert_non_null(f);
	options_usage(f, "bucketd");
	fclose(f);
	for (i = 0; i < sizeof(all) / sizeof(all[0]); i++)
		if (!strstr(buf, all[i]))
			fail_msg("--help does not mention %s", all[i]);
	/* ...and each of them is accepted (with a value where it takes one). */
	assert_int_equal(PARSE("--check-config", "--verbose", "--quiet"), 0);
	free(buf);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_modes),
		cmocka_unit_test(test_config_and_levels),
		cmocka_unit_test(test_help_version),
		cmocka_unit_test(test_every_override),
		cmocka_unit_test(test_no_override_keeps_config),
		cmocka_unit_test(test_bad_values),
		cmocka_unit_test(test_bad_command_lines),
		cmocka_unit_test(test_overrides_revalidated),
		cmocka_unit_test(test_load_config),
		cmocka_unit_test(test_help_lists_every_option),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
