/* SPDX-License-Identifier: MIT */
/*
 * test_config.c - the configuration parser: the reference file parses to
 * the defaults, every class of error is refused with a message naming the
 * line, section and key, linkages that cannot assemble are refused, and
 * the optional sections round-trip exactly.
 *
 * Most cases edit one line of etc/reference-machine.ini, so each test
 * differs from a known-good file in exactly the way it names.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "bucketd/config.h"

#include "support_file.h"

#define REF_PATH "etc/reference-machine.ini"
#define TEXT_MAX 16384

static char ref_text[TEXT_MAX];

static int load_reference(void **state)
{
	(void)state;
	return read_text_file(REF_PATH, ref_text, sizeof(ref_text));
}

/*
 * Copy the reference text into out with the first line that starts with
 * `prefix` (after leading blanks) replaced by `repl` (NULL: deleted).
 * Returns the 1-based number of that line; fails the test if absent.
 */
static int edit_line(char *out, size_t len, const char *prefix, const char *repl)
{
	const char *p = ref_text;
	int line = 0, hit = 0;

	out[0] = '\0';
	while (*p) {
		const char *eol = strchr(p, '\n');
		size_t n = eol ? (size_t)(eol - p + 1) : strlen(p);
		const char *s = p;

		line++;
		while (*s == ' ' || *s == '\t')
			s++;
		if (!hit && strncmp(s, prefix, strlen(prefix)) == 0) {
			hit = line;
			if (repl) {
				strncat(out, repl, len - strlen(out) - 1);
				strncat(out, "\n", len - strlen(out) - 1);
			}
		} else {
			strncat(out, p, n < len - strlen(out) - 1 ? n : len - strlen(out) - 1);
		}
		p += n;
	}
	assert_true(hit > 0);
	return hit;
}

/* The reference text with `extra` inserted right after the line `after`. */
static int insert_after(char *out, size_t len, const char *after, const char *extra)
{
	char repl[2048];

	snprintf(repl, sizeof(repl), "%s\n%s", after, extra);
	return edit_line(out, len, after, repl) + 1;
}

static void expect_refusal(const char *text, const char *const *needles)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	err[0] = '\0';
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), -1);
	print_message("  refused: %s\n", err);
	for (; *needles; needles++) {
		if (!strstr(err, *needles))
			fail_msg("message '%s' lacks '%s'", err, *needles);
	}
}

/* One edited line must be refused with these pieces in the message. */
struct edit_case {
	const char *prefix; /* the line to replace */
	const char *repl;   /* its replacement, NULL to delete it */
	bool cite_line;     /* the message must start with "line N:" */
	const char *needle[4];
};

static void run_edit_cases(const struct edit_case *c, size_t n)
{
	static char text[TEXT_MAX];

	for (size_t i = 0; i < n; i++) {
		int line = edit_line(text, sizeof(text), c[i].prefix, c[i].repl);
		const char *needles[6];
		char at[32];
		size_t k = 0;

		snprintf(at, sizeof(at), "line %d: ", line);
		if (c[i].cite_line)
			needles[k++] = at;
		for (size_t j = 0; j < 4 && c[i].needle[j]; j++)
			needles[k++] = c[i].needle[j];
		needles[k] = NULL;
		expect_refusal(text, needles);
	}
}

static void test_reference_parses_to_defaults(void **state)
{
	struct bkd_config parsed, def;
	char err[BKD_ERR_MAX];

	(void)state;
	assert_int_equal(config_parse(ref_text, &parsed, err, sizeof(err)), 0);
	config_defaults(&def);
	/* The file says calibrated = yes; the key's default is no. */
	assert_true(parsed.calibrated);
	assert_false(def.calibrated);
	def.calibrated = true;
	assert_string_equal(parsed.name, "reference-face-shovel");
	assert_true(parsed.pin[BKD_PIN_T][0] == 11.5 && parsed.pin[BKD_PIN_T][1] == 1.0);
	assert_true(parsed.pin[BKD_PIN_B][0] == -0.164 && parsed.pin[BKD_PIN_B][1] == 0.948);
	assert_true(parsed.stroke[BKD_CYL_BUCKET] == 2.6);
	assert_true(parsed.alpha == 1e-3 && parsed.beta == 1e3);
	assert_int_equal(parsed.newton_iterations, 1);
	/* Both start from a zeroed struct, so padding compares equal too. */
	assert_memory_equal(&parsed, &def, sizeof(parsed));
	/* The defaults themselves are a valid configuration. */
	assert_int_equal(config_validate(&def, err, sizeof(err)), 0);
}

static void test_load_reference_and_bad_path(void **state)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	(void)state;
	assert_int_equal(config_load(REF_PATH, &cfg, err, sizeof(err)), 0);
	assert_int_equal(config_load("/nonexistent/bucketd.conf", &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "/nonexistent/bucketd.conf: "));
}

static void test_load_prefixes_path(void **state)
{
	static char text[TEXT_MAX];
	char path[] = "/tmp/test_config_XXXXXX";
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	int fd, line;
	FILE *f;

	(void)state;
	line = edit_line(text, sizeof(text), "alpha", "alpha = 1e-3x");
	fd = mkstemp(path);
	assert_true(fd >= 0);
	f = fdopen(fd, "w");
	assert_non_null(f);
	fputs(text, f);
	fclose(f);
	assert_int_equal(config_load(path, &cfg, err, sizeof(err)), -1);
	unlink(path);
	{
		char want[96];

		snprintf(want, sizeof(want), "%s: line %d: [tracker] alpha: ", path, line);
		if (!strstr(err, want))
			fail_msg("'%s' lacks '%s'", err, want);
	}
}

/* [machine] front: the default is the face shovel; a backhoe file has
 * its own pins, and a pin its front does not use is refused, as is a
 * front without a name in the table. */
static void test_front_key(void **state)
{
	char text[sizeof(ref_text)], bh[8192];
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	const char *const unknown[] = { "[machine] front", "face_shovel", "backhoe", NULL };
	const char *const notpin[] = { "[pins] l", "backhoe", NULL };
	const char *const missing[] = { "[pins] l", "missing", NULL };

	(void)state;
	assert_int_equal(config_parse(ref_text, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.front, BKD_FRONT_FACE_SHOVEL);
	insert_after(text, sizeof(text), "[machine]", "front = excavator");
	expect_refusal(text, unknown);
	/* the shovel's file read as a backhoe's: l is not a backhoe pin */
	insert_after(text, sizeof(text), "[machine]", "front = backhoe");
	expect_refusal(text, notpin);
	/* the backhoe's own file, and with its front said to be a shovel's */
	assert_int_equal(read_text_file("etc/reference-backhoe.ini", bh, sizeof(bh)), 0);
	assert_int_equal(config_parse(bh, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.front, BKD_FRONT_BACKHOE);
	assert_false(config_pin_used(&cfg, BKD_PIN_L));
	assert_true(config_pin_used(&cfg, BKD_PIN_K));
	assert_non_null(strstr(bh, "front = backhoe\n"));
	snprintf(text, sizeof(text), "%.*sfront = face_shovel\n%s",
		 (int)(strstr(bh, "front = backhoe\n") - bh), bh,
		 strstr(bh, "front = backhoe\n") + strlen("front = backhoe\n"));
	expect_refusal(text, missing);
}

static void test_missing_keys(void **state)
{
	static const struct edit_case cases[] = {
		{ "boom_stroke", NULL, false, { "[cylinders] boom_stroke: missing" } },
		{ "l =", NULL, false, { "[pins] l: missing" } },
		{ "name", NULL, false, { "[machine] name: missing" } },
		{ "newton_iterations", NULL, false, { "[tracker] newton_iterations: missing" } },
		{ "rate_hz", NULL, false, { "[tracker] rate_hz: missing" } },
		/* A section header gone: its keys land in the section before. */
		{ "[tracker]", NULL, true, { "[cylinders] rate_hz: unknown key",
					     "belongs in [tracker]" } },
	};

	(void)state;
	run_edit_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

static void test_unknown_and_duplicate(void **state)
{
	static char text[TEXT_MAX];
	char want[64];
	int line;

	(void)state;
	line = insert_after(text, sizeof(text), "newton_iterations = 1", "gain = 3");
	snprintf(want, sizeof(want), "line %d: [tracker] gain: unknown key", line);
	expect_refusal(text, (const char *const[]){ want, NULL });

	line = insert_after(text, sizeof(text), "t = 11.500, 1.000", "rate_hz = 100");
	snprintf(want, sizeof(want), "line %d: [pins] rate_hz: unknown key", line);
	expect_refusal(text, (const char *const[]){ want, "belongs in [tracker]", NULL });

	line = insert_after(text, sizeof(text), "newton_iterations = 1", "[hydraulics]");
	snprintf(want, sizeof(want), "line %d: [hydraulics]: unknown section", line);
	expect_refusal(text, (const char *const[]){ want, NULL });

	line = insert_after(text, sizeof(text), "newton_iterations = 1", "alpha = 2e-3");
	snprintf(want, sizeof(want), "line %d: [tracker] alpha: duplicate key", line);
	expect_refusal(text, (const char *const[]){ want, "first set on line", NULL });

	line = insert_after(text, sizeof(text), "newton_iterations = 1", "[pins]");
	snprintf(want, sizeof(want), "line %d: [pins]: duplicate section", line);
	expect_refusal(text, (const char *const[]){ want, NULL });

	/* Key names are case-sensitive: "Alpha" is not "alpha". */
	line = insert_after(text, sizeof(text), "newton_iterations = 1", "Alpha = 1");
	snprintf(want, sizeof(want), "line %d: [tracker] Alpha: unknown key", line);
	expect_refusal(text, (const char *const[]){ want, NULL });

	expect_refusal("rate_hz = 200\n[tracker]\n",
		       (const char *const[]){ "line 1: rate_hz: key before the first section", NULL });
}

static void test_syntax_errors(void **state)
{
	static const struct edit_case cases[] = {
		{ "alpha", "alpha 1e-3", true, { "expected 'key = value'" } },
		{ "alpha", "alpha =", true, { "[tracker] alpha: empty value" } },
		{ "alpha", "= 1e-3", true, { "a value without a key" } },
		{ "[pins]", "[pins", true, { "section header without ']'" } },
		{ "[pins]", "[pins] x", true, { "trailing garbage after the section header" } },
		{ "name", "name =", true, { "[machine] name: empty value" } },
		/* fuzz_config: accepted, then refused by engine_init() */
		{ "name", "name = re*ference", true, { "[machine] name: '*' in the name" } },
	};

	(void)state;
	run_edit_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

static void test_bad_numbers(void **state)
{
	static const struct edit_case cases[] = {
		{ "alpha", "alpha = abc", true, { "[tracker] alpha: not a number, got 'abc'" } },
		{ "alpha", "alpha = 1e-3x", true, { "[tracker] alpha: trailing garbage", "'1e-3x'" } },
		{ "alpha", "alpha = 1e-3 2", true, { "[tracker] alpha: trailing garbage" } },
		{ "alpha", "alpha = 1,5", true, { "[tracker] alpha: trailing garbage" } },
		{ "beta", "beta = nan", true, { "[tracker] beta: not finite" } },
		{ "beta", "beta = inf", true, { "[tracker] beta: not finite" } },
		{ "boom_foot_height", "boom_foot_height = -Infinity", true,
		  { "[machine] boom_foot_height: not finite" } },
		{ "boom_stroke", "boom_stroke = 1e999", true, { "[cylinders] boom_stroke: not finite" } },
		{ "c =", "c = 1.5", true, { "[pins] c: expected 'x, y', got '1.5'" } },
		{ "c =", "c = 1.5, -2.2, 0", true, { "[pins] c: expected 'x, y'" } },
		{ "c =", "c = 1.5, nan", true, { "[pins] c: expected 'x, y'" } },
		{ "c =", "c = 1.5,", true, { "[pins] c: expected 'x, y'" } },
		{ "newton_iterations", "newton_iterations = 2.5", true,
		  { "[tracker] newton_iterations: not an integer" } },
		{ "newton_iterations", "newton_iterations = two", true,
		  { "[tracker] newton_iterations: not an integer" } },
		{ "newton_iterations", "newton_iterations = 3x", true,
		  { "[tracker] newton_iterations: trailing garbage" } },
	};

	(void)state;
	run_edit_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

static void test_out_of_range(void **state)
{
	static const struct edit_case cases[] = {
		{ "rate_hz", "rate_hz = 0", true, { "[tracker] rate_hz: out of range", ">= 0.001 and <= 1000", "got 0" } },
		{ "rate_hz", "rate_hz = 1000.5", true, { "[tracker] rate_hz: out of range" } },
		{ "rate_hz", "rate_hz = -200", true, { "[tracker] rate_hz: out of range" } },
		{ "boom_stroke", "boom_stroke = 0", true, { "[cylinders] boom_stroke: out of range", "> 0" } },
		{ "stick_stroke", "stick_stroke = -2.9", true, { "[cylinders] stick_stroke: out of range" } },
		{ "bucket_retracted", "bucket_retracted = 0", true, { "[cylinders] bucket_retracted: out of range" } },
		{ "sigma_threshold", "sigma_threshold = 0", true, { "[tracker] sigma_threshold: out of range" } },
		{ "alpha", "alpha = 0", true, { "[tracker] alpha: out of range" } },
		{ "beta", "beta = -1e3", true, { "[tracker] beta: out of range" } },
		{ "newton_iterations", "newton_iterations = 0", true, { "[tracker] newton_iterations: out of range", ">= 1 and <= 20" } },
		{ "newton_iterations", "newton_iterations = 21", true, { "[tracker] newton_iterations: out of range" } },
		{ "newton_iterations", "newton_iterations = 99999999999999", true, { "[tracker] newton_iterations: out of range" } },
		/* below the tick grid's millihertz, and a value llround() overflows on */
		{ "rate_hz", "rate_hz = 0.0004", true, { "[tracker] rate_hz: out of range", "got 0.0004" } },
		{ "rate_hz", "rate_hz = 1e-300", true, { "[tracker] rate_hz: out of range" } },
		/* weights a typo puts beyond any useful deformation */
		{ "alpha", "alpha = 1e12", true, { "[tracker] alpha: out of range", "<= 1e+09" } },
		{ "beta", "beta = 1e300", true, { "[tracker] beta: out of range", "<= 1e+09" } },
		{ "k =", "k = 9000, 1800", true, { "[pins] k: x out of range" } },
		{ "k =", "k = 9.0, -180", true, { "[pins] k: y out of range" } },
	};

	(void)state;
	run_edit_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

/* Optional keys: valid ones accepted, bad ones refused like the rest. */
static void test_optional_key_errors(void **state)
{
	static char text[TEXT_MAX];
	static const struct {
		const char *extra, *needle;
	} cases[] = {
		{ "algorithm = gauss", "[tracker] algorithm: expected 'newton' or 'robust', got 'gauss'" },
		{ "output = pretty", "[tracker] output: expected 'deformed' or 'undistorted'" },
		{ "residual_limit = 0", "[tracker] residual_limit: out of range" },
		{ "residual_limit = nan", "[tracker] residual_limit: not finite" },
		{ "smoothing_window = -0.01", "[tracker] smoothing_window: out of range" },
		{ "smoothing_window = 1.001", "[tracker] smoothing_window: out of range" },
		{ "smoothing_window = nan", "[tracker] smoothing_window: not finite" },
		{ "smoothing_window = 80ms", "[tracker] smoothing_window: trailing garbage" },
		{ "length_noise = 0", "[tracker] length_noise: out of range" },
		{ "length_noise = 0.02", "[tracker] length_noise: out of range" },
		{ "motion_noise = -1", "[tracker] motion_noise: out of range" },
		{ "motion_noise = inf", "[tracker] motion_noise: not finite" },
		{ "[sensors]\nstale_after = 0", "[sensors] stale_after: out of range" },
		{ "[sensors]\nmax_speed = -1", "[sensors] max_speed: out of range" },
		/* mm typed into metres: would disable the guard or the rule */
		{ "residual_limit = 50", "[tracker] residual_limit: out of range: must be > 0 and <= 0.5 m" },
		{ "[sensors]\nmax_speed = 1000", "[sensors] max_speed: out of range: must be > 0 and <= 10" },
		{ "[sensors]\nend_stop_tolerance = -0.001", "[sensors] end_stop_tolerance: out of range" },
		{ "[sensors]\nend_stop_tolerance = 5", "[sensors] end_stop_tolerance: out of range" },
		{ "[sensors]\nswing_max_speed = 0", "[sensors] swing_max_speed: out of range" },
		{ "[sensors]\nswing_min = -5000", "[sensors] swing_min: out of range" },
		{ "[sensors]\nswing_min = 1\nswing_max = 1", "[sensors] swing_max: must be > swing_min" },
		{ "[bus]\nsource_address = 0x", "[bus] source_address: not an integer" },
		{ "[bus]\nsource_address = 0x-5", "[bus] source_address: not an integer" },
		{ "[sensors]\nstale_after = 0.5\ninvalid_after = 0.1", "[sensors] invalid_after: must be >= stale_after" },
		{ "[bus]\nsource_address = 254", "[bus] source_address: out of range" },
		{ "[bus]\nsource_address = 0x100", "[bus] source_address: out of range" },
		{ "[bus]\nsource_address = 0xZZ", "[bus] source_address: not an integer" },
		{ "[bus]\noutput_rate_hz = 30", "[bus] output_rate_hz: must divide [tracker] rate_hz" },
		{ "[bus]\noutput_rate_hz = 400", "[bus] output_rate_hz: must divide" },
		{ "[bus]\nstatus_rate_hz = 0", "[bus] status_rate_hz: out of range" },
		{ "[bus]\nstatus_rate_hz = 7", "[bus] status_rate_hz: must divide" },
		{ "[bus]\nbitrate = 250000", "[bus] bitrate: unknown key" },
		{ "[bus]\nname = 0xG0", "[bus] name: expected the 64-bit NAME in hex" },
		{ "[bus]\nname = 0x", "[bus] name: expected the 64-bit NAME in hex" },
		{ "[bus]\nname = 0x10000000000000000", "[bus] name: more than 16 hex digits" },
		{ "[bus]\naddress_range = 128", "[bus] address_range: expected 'LO-HI' or 'none'" },
		{ "[bus]\naddress_range = 200-100", "[bus] address_range: must be LO-HI with LO <= HI <= 253" },
		{ "[bus]\naddress_range = 128-254", "[bus] address_range: must be LO-HI with LO <= HI <= 253" },
		{ "[bus]\naddress_range = 128-300", "[bus] address_range: out of range" },
		{ "[bus]\naddress_range = 128-247 x", "[bus] address_range: trailing garbage" },
		{ "[bus]\nname = 0x3000FF0000000000\naddress_range = 128-247",
		  "[bus] address_range: the NAME 0x3000FF0000000000 is not arbitrary address capable" },
		{ "[bus]\npriority = 8", "[bus] priority: out of range: must be >= 0 and <= 7" },
		{ "[bus]\npriority = -1", "[bus] priority: out of range" },
	};

	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		insert_after(text, sizeof(text), "newton_iterations = 1", cases[i].extra);
		expect_refusal(text, (const char *const[]){ cases[i].needle, NULL });
	}
}

/* Coincident pins; whether the linkage assembles is test_machine.c's. */
static void test_cannot_assemble(void **state)
{
	static const struct edit_case cases[] = {
		{ "k =", "k = 7.200, 5.600", false, { "[pins] i, k: coincident pins" } },
	};

	(void)state;
	run_edit_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

/* config_validate() on a struct, without a file: names the key too. */
static void test_validate_struct(void **state)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&cfg);
	cfg.rate_hz = NAN;
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[tracker] rate_hz: not finite"));
	assert_null(strstr(err, "line "));

	config_defaults(&cfg);
	cfg.pin[BKD_PIN_H][1] = INFINITY;
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[pins] h: not finite"));

	config_defaults(&cfg);
	cfg.algorithm = (enum bkd_algorithm)7;
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[tracker] algorithm"));

	config_defaults(&cfg);
	cfg.name[0] = '\0';
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[machine] name"));
}

/* [tracker] smoothing_window: optional, 0.08 s by default, 0 .. 1 s with
 * both ends allowed (0 = no smoothing), in config_validate() too. */
static void test_smoothing_window(void **state)
{
	static char text[TEXT_MAX];
	const double ok[] = { 0.0, 0.025, 0.08, 1.0 / 3.0, 1.0 };
	struct bkd_config cfg;
	char err[BKD_ERR_MAX], extra[64];

	(void)state;
	config_defaults(&cfg);
	assert_true(cfg.smoothing_window == 0.08);
	/* the filter's settings beside it: on by default */
	assert_true(cfg.length_noise == 3e-4);
	assert_true(cfg.motion_noise == 3.0);
	for (size_t i = 0; i < sizeof(ok) / sizeof(ok[0]); i++) {
		snprintf(extra, sizeof(extra), "smoothing_window = %.17g", ok[i]);
		insert_after(text, sizeof(text), "newton_iterations = 1", extra);
		assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
		assert_true(cfg.smoothing_window == ok[i]);
	}
	config_defaults(&cfg);
	cfg.smoothing_window = 1.5;
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[tracker] smoothing_window: out of range"));
	cfg.smoothing_window = NAN;
	assert_int_equal(config_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[tracker] smoothing_window: not finite"));
}

/*
 * The optional sections round-trip: values written with %.17g (enough
 * digits for any double) come back bit for bit, the enums by name, the
 * address in hex and in decimal.
 */
static void test_optional_round_trip(void **state)
{
	static char text[TEXT_MAX];
	struct bkd_config cfg, want;
	char err[BKD_ERR_MAX], extra[1024];

	(void)state;
	config_defaults(&want);
	want.calibrated = true;
	want.algorithm = BKD_ALG_NEWTON;
	want.output = BKD_OUTPUT_DEFORMED;
	want.residual_limit = 0.0123456789012345;
	want.stale_after_s = 0.0375;
	want.invalid_after_s = 1.0 / 3.0;
	want.max_speed_mps = 0.7071067811865476;
	want.source_address = 0x2A;
	want.output_rate_hz = 50.0;
	want.status_rate_hz = 2.5;
	snprintf(extra, sizeof(extra),
		 "algorithm = newton\noutput = deformed\nresidual_limit = %.17g\n"
		 "[sensors]\nstale_after = %.17g\ninvalid_after = %.17g   # hash comment\n"
		 "max_speed = %.17g ; semicolon comment\n"
		 "[bus]\nsource_address = 0x2a\noutput_rate_hz = %.17g\nstatus_rate_hz = %.17g\n",
		 want.residual_limit, want.stale_after_s, want.invalid_after_s,
		 want.max_speed_mps, want.output_rate_hz, want.status_rate_hz);
	insert_after(text, sizeof(text), "newton_iterations = 1", extra);
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.algorithm, BKD_ALG_NEWTON);
	assert_int_equal(cfg.output, BKD_OUTPUT_DEFORMED);
	assert_int_equal(cfg.source_address, 42);
	assert_true(cfg.invalid_after_s == want.invalid_after_s);
	assert_memory_equal(&cfg, &want, sizeof(cfg));

	/* The J1939 keys: NAME in hex (0x optional), the range, the priority. */
	insert_after(text, sizeof(text), "newton_iterations = 1",
		     "[bus]\nname = a000ff00002a0007\naddress_range = 0x80 - 0x8F\npriority = 3");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_true(cfg.j1939_name == 0xA000FF00002A0007ull);
	assert_true(cfg.address_range.set);
	assert_int_equal(cfg.address_range.lo, 0x80);
	assert_int_equal(cfg.address_range.hi, 0x8F);
	assert_int_equal(cfg.priority, 3);
	insert_after(text, sizeof(text), "newton_iterations = 1", "[bus]\naddress_range = none");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_false(cfg.address_range.set);
	assert_true(cfg.j1939_name == 0xB0008A0000000000ull); /* the default */
	assert_int_equal(cfg.priority, 6);

	/* A leading zero is decimal, never octal; 0X is hex too. */
	insert_after(text, sizeof(text), "newton_iterations = 1", "[bus]\nsource_address = 010");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.source_address, 10);
	insert_after(text, sizeof(text), "newton_iterations = 1", "[bus]\nsource_address = 0X1f");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_int_equal(cfg.source_address, 31);

	/* The new [sensors] keys round-trip. */
	insert_after(text, sizeof(text), "newton_iterations = 1",
		     "[sensors]\nend_stop_tolerance = 0.0005\nswing_min = -1.5\nswing_max = 2.5\n"
		     "swing_max_speed = 0.25");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_true(cfg.end_stop_tolerance == 0.0005 && cfg.swing_min == -1.5 &&
		    cfg.swing_max == 2.5 && cfg.swing_max_speed == 0.25);

	/* Decimal address and the other enum values. */
	insert_after(text, sizeof(text), "newton_iterations = 1",
		     "algorithm = robust\noutput = undistorted\n[bus]\nsource_address = 176");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	config_defaults(&want);
	want.calibrated = true;
	assert_memory_equal(&cfg, &want, sizeof(cfg));
}

/* [machine] calibrated: the six spellings, the default, a bad word. */
static void test_calibrated(void **state)
{
	static char text[TEXT_MAX];
	static const struct { const char *v; bool want; } c[] = {
		{ "yes", true }, { "true", true }, { "1", true },
		{ "no", false }, { "false", false }, { "0", false },
	};
	struct bkd_config cfg;
	char err[BKD_ERR_MAX], line[64];

	(void)state;
	for (size_t i = 0; i < sizeof(c) / sizeof(c[0]); i++) {
		snprintf(line, sizeof(line), "calibrated = %s", c[i].v);
		edit_line(text, sizeof(text), "calibrated", line);
		assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
		assert_int_equal(cfg.calibrated, c[i].want);
	}
	/* Without the key: not calibrated. */
	edit_line(text, sizeof(text), "calibrated", NULL);
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_false(cfg.calibrated);

	edit_line(text, sizeof(text), "calibrated", "calibrated = maybe");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[machine] calibrated: expected yes/no, true/false or 1/0, got 'maybe'"));
	/* In another section it is refused with a pointer to its home. */
	insert_after(text, sizeof(text), "[tracker]", "calibrated = yes");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "(it belongs in [machine])"));
}

/* [machine] geometry_cov: exactly 21 numbers of a covariance; and
 * pin_tolerance, its stand-in. */
static void test_geometry_cov(void **state)
{
	static char text[TEXT_MAX];
	static const char *const bad[][2] = {
		{ "geometry_cov = 1, 2, 3", "[machine] geometry_cov: expected 21 numbers" },
		{ "geometry_cov = 1e-6, 0, 0, 0, 0, 0, 1e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6, 0, 0, "
		  "1e-6, 0, 1e-6, 0", "[machine] geometry_cov: expected 21 numbers" },
		{ "geometry_cov = -1e-6, 0, 0, 0, 0, 0, 1e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6, 0, 0, "
		  "1e-6, 0, 1e-6", "[machine] geometry_cov: not a covariance (value 1" },
		{ "geometry_cov = 1e-6, 2e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6, 0, 0, "
		  "1e-6, 0, 1e-6", "[machine] geometry_cov: not a covariance (value 2" },
		{ "geometry_cov = 1e-6, 0, 0, 0, 0, 0, 1e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6, 0, 0, "
		  "1e-6, 0, x", "[machine] geometry_cov: expected 21 numbers" },
		{ "pin_tolerance = -0.001", "[machine] pin_tolerance: out of range" },
		{ "pin_tolerance = 5", "[machine] pin_tolerance: out of range" },
	};
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	(void)state;
	/* The reference states neither: exact. */
	assert_int_equal(config_parse(ref_text, &cfg, err, sizeof(err)), 0);
	assert_false(cfg.geometry_cov.set);
	assert_true(cfg.pin_tolerance == 0.0);
	insert_after(text, sizeof(text), "calibrated = yes",
		     "geometry_cov = 1e-6, 2e-7, 0, 0, 0, 0, 4e-6, 0, 0, 0, 0, 1e-6, 0, 0, 0, "
		     "1e-6, 0, 0, 1e-6, 0, 9e-6\npin_tolerance = 0.005");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_true(cfg.geometry_cov.set);
	assert_true(cfg.geometry_cov.v[1] == 2e-7 && cfg.geometry_cov.v[6] == 4e-6 &&
		    cfg.geometry_cov.v[20] == 9e-6);
	assert_true(cfg.pin_tolerance == 0.005);
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		insert_after(text, sizeof(text), "calibrated = yes", bad[i][0]);
		expect_refusal(text, (const char *const[]){ bad[i][1], NULL });
	}
}

/* Layout freedom the format promises: CRLF, blank lines, odd spacing. */
static void test_layout(void **state)
{
	static char text[TEXT_MAX], crlf[2 * TEXT_MAX];
	struct bkd_config cfg, def;
	char err[BKD_ERR_MAX];
	size_t o = 0;

	(void)state;
	for (const char *p = ref_text; *p && o + 2 < sizeof(crlf); p++) {
		if (*p == '\n')
			crlf[o++] = '\r';
		crlf[o++] = *p;
	}
	crlf[o] = '\0';
	config_defaults(&def);
	def.calibrated = true;
	assert_int_equal(config_parse(crlf, &cfg, err, sizeof(err)), 0);
	assert_memory_equal(&cfg, &def, sizeof(cfg));

	edit_line(text, sizeof(text), "c =", "\t  c=1.529 ,-2.258\t# spaced oddly");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);
	assert_memory_equal(&cfg, &def, sizeof(cfg));

	edit_line(text, sizeof(text), "[pins]", "  [ pins ]  ; padded header");
	assert_int_equal(config_parse(text, &cfg, err, sizeof(err)), 0);

	/* A line longer than the parser takes is refused, not split. */
	{
		char lng[700];

		memset(lng, ' ', sizeof(lng));
		memcpy(lng, "alpha = 1e-3", 12);
		lng[sizeof(lng) - 1] = '\0';
		edit_line(text, sizeof(text), "alpha", lng);
		expect_refusal(text, (const char *const[]){ "longer than", NULL });
	}
	expect_refusal("", (const char *const[]){ "missing", NULL });
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_reference_parses_to_defaults),
		cmocka_unit_test(test_geometry_cov),
		cmocka_unit_test(test_load_reference_and_bad_path),
		cmocka_unit_test(test_load_prefixes_path),
		cmocka_unit_test(test_missing_keys),
		cmocka_unit_test(test_front_key),
		cmocka_unit_test(test_unknown_and_duplicate),
		cmocka_unit_test(test_syntax_errors),
		cmocka_unit_test(test_bad_numbers),
		cmocka_unit_test(test_out_of_range),
		cmocka_unit_test(test_optional_key_errors),
		cmocka_unit_test(test_cannot_assemble),
		cmocka_unit_test(test_validate_struct),
		cmocka_unit_test(test_smoothing_window),
		cmocka_unit_test(test_optional_round_trip),
		cmocka_unit_test(test_layout),
		cmocka_unit_test(test_calibrated),
	};

	return cmocka_run_group_tests_name("config", tests, load_reference, NULL);
}
