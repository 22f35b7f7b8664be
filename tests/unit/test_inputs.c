/* SPDX-License-Identifier: MIT */
/*
 * test_inputs.c - the [inputs] mapping: its configuration refusals (while
 * parsing and against the DBC), extraction in each byte order and sign,
 * J1939's not-available and error values and the health list counted as
 * sensor faults, a stroke's range rule, DLC and identifier matching, the kernel filters, the
 * chassis tilt's documented rotation of BucketTip3D and a stale or
 * expired tilt sensor flagged.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bucketd/config.h"
#include "bucketd/dbcfile.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"
#include "bucketd/inputs.h"

#include "support_file.h"

#define REF_PATH "etc/reference-machine.ini"
#define TEXT_MAX 16384
#define DEG (3.14159265358979323846 / 180.0)

/* A DBC with one message of each kind the tests need. The database is
 * J1939 (ProtocolType), so its 29-bit messages are parameter groups. */
static const char test_dbc[] =
	"VERSION \"\"\n"
	"BU_: S BUCKETD\n"
	"BO_ 2566848641 Boom: 8 S\n"       /* 0x18FF0081, J1939 */
	" SG_ Pos : 0|16@1+ (0.1,0) [0|6425.5] \"mm\" BUCKETD\n"
	" SG_ Err : 40|8@1+ (1,0) [0|255] \"\" BUCKETD\n"
	"BO_ 2566848642 Stick: 8 S\n"      /* 0x18FF0082: Motorola, signed */
	" SG_ Pos : 7|24@0- (0.01,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ Other : 40|8@1+ (1,0) [0|0] \"\" BUCKETD\n"
	"BO_ 385 Bucket: 6 S\n"            /* 0x181, 11-bit, DLC 6 */
	" SG_ Pos : 0|32@1- (0.005,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ Raw : 32|16@1+ (1,0) [0|0] \"counts\" BUCKETD\n"
	"BO_ 2566853508 Swing: 8 S\n"      /* 0x18FF1384 */
	" SG_ Angle : 0|32@1- (0.000001,0) [0|0] \"rad\" BUCKETD\n"
	"BO_ 2364543875 Slope: 8 S\n"      /* 0x0CF01383: PGN 61459 from 0x83 */
	" SG_ Pitch : 0|16@1+ (0.002,-64) [0|0] \"deg\" BUCKETD\n"
	" SG_ Roll : 16|16@1+ (0.002,-64) [0|0] \"deg\" BUCKETD\n"
	"BO_ 512 Lap: 4 S\n"               /* 0x200: B lies inside A */
	" SG_ A : 0|16@1+ (0.1,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ B : 8|8@1+ (1,0) [0|0] \"\" BUCKETD\n"
	"BO_ 513 Fac: 4 S\n"               /* 0x201: a status with a factor */
	" SG_ P : 7|16@0+ (0.1,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ St : 16|8@1- (0.1,-0.5) [0|0] \"\" BUCKETD\n"
	"BO_ 514 Pages: 8 S\n"             /* 0x202: multiplexed, page 1 and 2 */
	" SG_ Page M : 0|8@1+ (1,0) [0|0] \"\" BUCKETD\n"
	" SG_ BoomPos m1 : 8|16@1+ (0.1,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ StickPos m2 : 8|16@1+ (0.1,0) [0|0] \"mm\" BUCKETD\n"
	" SG_ StickErr m2 : 24|8@1+ (1,0) [0|0] \"\" BUCKETD\n"
	" SG_ Health : 56|8@1+ (1,0) [0|0] \"\" BUCKETD\n"
	"BO_ 515 Flt: 8 S\n"               /* 0x203: an IEEE float */
	" SG_ Pos : 0|32@1- (1,0) [0|0] \"m\" BUCKETD\n"
	"BO_ 516 Long: 20 S\n"             /* 0x204: longer than a classic frame */
	" SG_ Pos : 0|16@1+ (0.1,0) [0|0] \"mm\" BUCKETD\n"
	"BA_DEF_ \"ProtocolType\" STRING ;\n"
	"BA_DEF_DEF_ \"ProtocolType\" \"\";\n"
	"BA_ \"ProtocolType\" \"J1939\";\n"
	"SIG_VALTYPE_ 515 Pos : 1;\n";

#define BASE_INPUTS                                     \
	"[inputs]\n"                                    \
	"dbc = test.dbc\n"                              \
	"boom = Boom.Pos\n"                             \
	"boom_status = Boom.Err\n"                      \
	"boom_status_ok = 0, 3\n"                       \
	"boom_match = pgn_sa\n"                         \
	"stick = Stick.Pos\n"                           \
	"stick_zero = -20\n"                            \
	"bucket = Bucket.Pos\n"

#define TILT_INPUTS              \
	"swing = Swing.Angle\n"  \
	"pitch = Slope.Pitch\n"  \
	"roll = Slope.Roll\n"    \
	"pitch_match = pgn_sa\n" \
	"roll_match = pgn_sa\n"

/* |a - b| <= tol, with both in the message. */
#define near(a, b, tol) do { \
	double a_ = (a), b_ = (b); \
	if (!(fabs(a_ - b_) <= (tol))) \
		fail_msg("%s = %.9g, expected %.9g within %g", #a, a_, b_, (double)(tol)); \
} while (0)

static char ref_text[TEXT_MAX];
static struct bkd_dbc db; /* ~310 KiB: static, as in the shell */

static int setup(void **state)
{
	char err[BKD_ERR_MAX];

	(void)state;
	if (read_text_file(REF_PATH, ref_text, sizeof(ref_text)) != 0)
		return -1;
	if (dbc_parse(test_dbc, "test.dbc", &db, err, sizeof(err))) {
		fprintf(stderr, "test dbc: %s\n", err);
		return -1;
	}
	return 0;
}

/* The reference machine with [inputs] text appended; the line of its
 * first [inputs] line in *first. */
static const char *with_inputs(const char *inputs, int *first)
{
	static char text[TEXT_MAX];
	int lines = 0;

	assert_true(snprintf(text, sizeof(text), "%s\n%s", ref_text, inputs) < (int)sizeof(text));
	for (const char *p = ref_text; *p; p++)
		lines += *p == '\n';
	if (first)
		*first = lines + 2;
	return text;
}

static void parse_ok(const char *inputs, struct bkd_config *cfg)
{
	char err[BKD_ERR_MAX];

	if (config_parse(with_inputs(inputs, NULL), cfg, err, sizeof(err)))
		fail_msg("parse: %s", err);
	if (config_resolve_inputs(cfg, &db, err, sizeof(err)))
		fail_msg("resolve: %s", err);
}

struct refusal {
	const char *extra;      /* appended to BASE_INPUTS, or the whole section */
	bool whole;
	bool at_resolve;        /* refused against the DBC, not while parsing */
	const char *needle[3];
};

static void test_refusals(void **state)
{
	static const struct refusal cases[] = {
		{ "[inputs]\nboom = Boom.Pos\nstick = Stick.Pos\nbucket = Bucket.Pos\n", true, false,
		  { "[inputs] dbc: missing" } },
		{ "[inputs]\ndbc = x.dbc\nboom = Boom.Pos\nbucket = Bucket.Pos\n", true, false,
		  { "[inputs] stick: missing" } },
		{ "swing_zero = 1\n", false, false, { "[inputs] swing_zero: not mapped", "line " } },
		{ "stick_status_ok = 1\n", false, false, { "stick_status_ok: needs stick_status" } },
		{ "bucket_status = Bucket.Raw\nbucket_status_ok = 0, x\n", false, false,
		  { "bucket_status_ok: expected numbers separated by commas" } },
		{ "bucket_status = Bucket.Raw\nbucket_status_ok = 1,2,3,4,5,6,7,8,9\n", false, false,
		  { "bucket_status_ok: more values than a list holds (8)" } },
		{ "bucket_scale = 0\n", false, false, { "[inputs] bucket_scale: must not be 0" } },
		{ "bucket_match = exact\n", false, false, { "bucket_match: expected 'id', 'pgn_sa' or 'pgn'" } },
		{ "swing = Swing.Angle\npitch = Slope.Pitch\n", false, false,
		  { "[inputs] pitch: pitch and roll go together: map roll too" } },
		{ "pitch = Slope.Pitch\nroll = Slope.Roll\n", false, false,
		  { "[inputs] pitch: the tilt rotates the 3-D tip: map swing too" } },
		{ "swing = Nope.Angle\n", false, true, { "[inputs] swing: no message Nope in test.dbc" } },
		{ "swing = Swing.Nope\n", false, true, { "[inputs] swing: message Swing has no signal Nope" } },
		{ "swing = SwingAngle\n", false, true, { "[inputs] swing: ", "MESSAGE.SIGNAL" } },
		{ "stick_status = Boom.Err\n", false, true,
		  { "[inputs] stick_status: must be a signal of Stick" } },
		{ "bucket_match = pgn_sa\n", false, true,
		  { "[inputs] bucket_match: pgn_sa needs a 29-bit identifier" } },
		{ "bucket_match = pgn\n", false, true,
		  { "[inputs] bucket_match: pgn needs a 29-bit identifier" } },
		{ "swing = Bucket.Raw\n", false, true,
		  { "[inputs] swing: unit 'counts' of Bucket.Raw is not an angle", "swing_scale" } },
		{ "swing = Boom.Pos\n", false, true, { "unit 'mm' of Boom.Pos is not an angle" } },
		{ "swing_canopen_node = 3\n", false, false,
		  { "[inputs] swing_canopen_node: not mapped", "line " } },
		{ "bucket_canopen_node = 128\n", false, false, { "bucket_canopen_node", "<= 127" } },
		{ "bucket_canopen_node = 1.5\n", false, false, { "bucket_canopen_node" } },
		{ "heartbeat_timeout = 0\n", false, false, { "[inputs] heartbeat_timeout" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Boom.Pos\nstick = Boom.Pos\nbucket = Bucket.Pos\n",
		  true, true, { "line ", "[inputs] stick: Boom.Pos is already boom's signal (line ",
				"cannot be two inputs" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Boom.Pos\nstick = Stick.Pos\nbucket = Boom.Pos\n",
		  true, true, { "[inputs] bucket: Boom.Pos is already boom's signal" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Boom.Pos\nstick = Stick.Pos\nbucket = Long.Pos\n",
		  true, true, { "[inputs] bucket: test.dbc:", ": Long.Pos: 20 bytes: a CAN FD frame",
				"map a signal of a classic frame" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Pages.BoomPos\nboom_status = Pages.StickErr\n"
		  "stick = Stick.Pos\nbucket = Bucket.Pos\n", true, true,
		  { "[inputs] boom_status: Pages.StickErr is sent only when Pages.Page is 2" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Boom.Pos\nstick = Stick.Nope\nbucket = Long.Pos\n"
		  "swing = Nope.Angle\n", true, true,
		  { "[inputs] stick: message Stick has no signal Nope", "; line ",
		    "[inputs] swing: no message Nope" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Lap.A\nstick = Stick.Pos\nbucket = Bucket.Pos\n",
		  true, true, { "[inputs] boom: Lap.A (test.dbc:", "shares bits with Lap.B (test.dbc:",
				"correct the DBC" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Fac.P\nboom_status = Lap.B\nstick = Stick.Pos\n"
		  "bucket = Bucket.Pos\n", true, true, { "[inputs] boom_status: must be a signal of Fac" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Fac.P\nboom_status = Fac.St\nboom_status_ok = 0.3, 0.35\n"
		  "stick = Stick.Pos\nbucket = Bucket.Pos\n", true, true,
		  { "[inputs] boom_status_ok: 0.35 is no value of Fac.St", "8 bits signed" } },
		{ "[inputs]\ndbc = test.dbc\nboom = Fac.P\nboom_status = Fac.St\nboom_status_ok = 12.3\n"
		  "stick = Stick.Pos\nbucket = Bucket.Pos\n", true, true,
		  { "[inputs] boom_status_ok: 12.3 is no value of Fac.St" } },
	};
	char inputs[2048], err[BKD_ERR_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		const struct refusal *c = &cases[i];
		struct bkd_config cfg;
		int rc;

		assert_true(snprintf(inputs, sizeof(inputs), "%s%s", c->whole ? "" : BASE_INPUTS,
				     c->extra) < (int)sizeof(inputs));
		err[0] = '\0';
		rc = config_parse(with_inputs(inputs, NULL), &cfg, err, sizeof(err));
		if (c->at_resolve) {
			if (rc)
				fail_msg("case %zu: refused while parsing: %s", i, err);
			rc = config_resolve_inputs(&cfg, &db, err, sizeof(err));
			assert_false(cfg.inputs.resolved);
		}
		if (rc == 0)
			fail_msg("case %zu (%s) accepted", i, c->extra);
		print_message("  refused: %s\n", err);
		for (int k = 0; k < 3 && c->needle[k]; k++)
			if (!strstr(err, c->needle[k]))
				fail_msg("case %zu: '%s' lacks '%s'", i, err, c->needle[k]);
	}
}

/* A resolve error names the line of its key. */
static void test_refusal_cites_line(void **state)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX], want[32];
	int first;

	(void)state;
	assert_int_equal(config_parse(with_inputs(BASE_INPUTS "swing = Swing.X\n", &first), &cfg,
				      err, sizeof(err)), 0);
	assert_int_equal(config_resolve_inputs(&cfg, &db, err, sizeof(err)), -1);
	/* [inputs] is line first, swing the tenth line of the section */
	assert_true(snprintf(want, sizeof(want), "line %d: [inputs] swing:", first + 9) <
		    (int)sizeof(want));
	if (!strstr(err, want))
		fail_msg("'%s' lacks '%s'", err, want);
	/* an engine refuses a mapping whose DBC was never read */
	{
		struct bkd_engine *e = malloc(sizeof(*e));

		assert_non_null(e);
		assert_int_equal(config_parse(with_inputs(BASE_INPUTS, NULL), &cfg, err, sizeof(err)), 0);
		assert_int_equal(engine_init(e, &cfg, err, sizeof(err)), -1);
		assert_non_null(strstr(err, "not loaded"));
		free(e);
	}
}

static struct bkd_frame frame(uint32_t id, bool ext, uint8_t len, const uint8_t *data)
{
	struct bkd_frame f = { .id = id, .extended = ext, .len = len };

	memcpy(f.data, data, len);
	return f;
}

/* Each byte order and sign, factor, zero and the unit's scale. */
static void test_byte_orders_and_signs(void **state)
{
	struct bkd_config cfg;
	double v = 0.0;

	(void)state;
	parse_ok(BASE_INPUTS "bucket_scale = -0.001\n", &cfg);
	/* Intel unsigned: raw 12345 x 0.1 mm = 1234.5 mm -> 1.2345 m */
	{
		const uint8_t d[8] = { 0x39, 0x30, 0, 0, 0, 0, 0, 0xFF };
		struct bkd_frame f = frame(0x18FF0081, true, 8, d);

		assert_true(inputs_matches(&cfg.inputs.in[BKD_INPUT_BOOM], &f));
		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BOOM], &f, &v), -1);
		near(v, 1.2345, 1e-12);
	}
	/* Motorola signed, 24 bits from bit 7: 0xFFFC18 = -1000 x 0.01 mm =
	 * -10 mm, zero -20 mm -> +10 mm = 0.010 m */
	{
		const uint8_t d[8] = { 0xFF, 0xFC, 0x18, 0, 0, 0, 0, 0 };
		struct bkd_frame f = frame(0x18FF0082, true, 8, d);

		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_STICK], &f, &v), -1);
		near(v, 0.010, 1e-12);
		/* and positive: 0x000FA0 = 4000 -> 40 mm + 20 mm */
		f.data[0] = 0x00, f.data[1] = 0x0F, f.data[2] = 0xA0;
		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_STICK], &f, &v), -1);
		near(v, 0.060, 1e-12);
	}
	/* Intel signed 32 on an 11-bit id, negative scale: -200 x 5 um =
	 * -1 mm, x -0.001 -> +0.001 m */
	{
		const uint8_t d[6] = { 0x38, 0xFF, 0xFF, 0xFF, 0, 0 };
		struct bkd_frame f = frame(0x181, false, 6, d);

		assert_true(inputs_matches(&cfg.inputs.in[BKD_INPUT_BUCKET], &f));
		f.extended = true;
		assert_false(inputs_matches(&cfg.inputs.in[BKD_INPUT_BUCKET], &f));
		f.extended = false;
		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BUCKET], &f, &v), -1);
		near(v, 0.001, 1e-12);
		/* the top raw patterns of a non-J1939 message are values */
		f.data[0] = 0xFF;
		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BUCKET], &f, &v), -1);
		/* shorter than the DLC the message declares */
		f.len = 5;
		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BUCKET], &f, &v), BKD_REJECT_BAD_DLC);
	}
	near(inputs_half_step(&cfg.inputs.in[BKD_INPUT_BOOM]), 0.00005, 1e-15);
}

/* J1939 not-available / error raw values and the health list. */
static void test_faults(void **state)
{
	struct bkd_config cfg;
	double v;
	struct {
		uint16_t pos;
		uint8_t err;
		int want;
	} cases[] = {
		{ 12345, 0, -1 },
		{ 12345, 3, -1 },                       /* healthy by the list */
		{ 12345, 1, BKD_REJECT_SENSOR_FAULT },  /* not in the list */
		{ 0xFF00, 0, BKD_REJECT_SENSOR_FAULT }, /* not available */
		{ 0xFE10, 0, BKD_REJECT_SENSOR_FAULT }, /* error */
		{ 0xFB00, 0, BKD_REJECT_SENSOR_FAULT }, /* indicator */
		{ 0xFAFF, 0, -1 },                      /* the top valid value */
	};

	(void)state;
	parse_ok(BASE_INPUTS, &cfg);
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		uint8_t d[8] = { (uint8_t)(cases[i].pos & 0xFF), (uint8_t)(cases[i].pos >> 8), 0, 0, 0,
				 cases[i].err, 0, 0xFF };
		struct bkd_frame f = frame(0x18FF0081, true, 8, d);

		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BOOM], &f, &v), cases[i].want);
	}
}

/* *_status_ok values are compared as the status signal's raw values:
 * 0.3 and -0.5 (raw 3 and 0 of factor 0.1, offset -0.5, whose physical
 * values are no exact decimals) match, raw 4 and -1 do not. */
static void test_status_ok_by_raw(void **state)
{
	static const struct { uint8_t st; int want; } cases[] = {
		{ 8, -1 }, { 0, -1 }, { 4, BKD_REJECT_SENSOR_FAULT },
		{ 0xFF, BKD_REJECT_SENSOR_FAULT }, { 0xF8, BKD_REJECT_SENSOR_FAULT },
	};
	struct bkd_config cfg;
	double v;

	(void)state;
	parse_ok("[inputs]\ndbc = test.dbc\nboom = Fac.P\nboom_status = Fac.St\n"
		 "boom_status_ok = 0.3, -0.5\nstick = Stick.Pos\nbucket = Bucket.Pos\n", &cfg);
	assert_int_equal(cfg.inputs.in[BKD_INPUT_BOOM].n_status_ok_raw, 2);
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		uint8_t d[4] = { 0x27, 0x10, cases[i].st, 0 };
		struct bkd_frame f = frame(0x201, false, 4, d);

		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BOOM], &f, &v), cases[i].want);
		if (cases[i].want == -1)
			near(v, 1.0, 1e-12);
	}
}

/* A multiplexed signal is an input of the frames whose multiplexor has
 * its value only; a float signal is read as the IEEE number its bits are. */
static void test_multiplexed_and_float(void **state)
{
	struct bkd_config cfg;
	const struct bkd_input_map *boom, *stick, *bucket;
	uint8_t page1[8] = { 1, 0x10, 0x27, 0, 0, 0, 0, 0 };
	uint8_t page2[8] = { 2, 0x20, 0x4E, 0, 0, 0, 0, 0 };
	uint8_t flt[8] = { 0x00, 0x00, 0xA0, 0x3F, 0, 0, 0, 0 }; /* 1.25f */
	struct bkd_frame f1 = frame(0x202, false, 8, page1), f2 = frame(0x202, false, 8, page2);
	struct bkd_frame f3 = frame(0x203, false, 8, flt);
	double v;

	(void)state;
	parse_ok("[inputs]\ndbc = test.dbc\nboom = Pages.BoomPos\nboom_status = Pages.Health\n"
		 "stick = Pages.StickPos\nstick_status = Pages.StickErr\nbucket = Flt.Pos\n", &cfg);
	boom = &cfg.inputs.in[BKD_INPUT_BOOM];
	stick = &cfg.inputs.in[BKD_INPUT_STICK];
	bucket = &cfg.inputs.in[BKD_INPUT_BUCKET];
	assert_true(inputs_matches(boom, &f1) && !inputs_matches(stick, &f1));
	assert_true(inputs_matches(stick, &f2) && !inputs_matches(boom, &f2));
	assert_int_equal(inputs_read(boom, &f1, &v), -1);
	near(v, 1.0, 1e-12);
	assert_int_equal(inputs_read(stick, &f2, &v), -1);
	near(v, 2.0, 1e-12);
	page2[3] = 7;                                      /* StickErr: a fault */
	f2 = frame(0x202, false, 8, page2);
	assert_int_equal(inputs_read(stick, &f2, &v), BKD_REJECT_SENSOR_FAULT);
	page1[0] = 3;                                      /* a page of no input */
	f1 = frame(0x202, false, 8, page1);
	assert_false(inputs_matches(boom, &f1) || inputs_matches(stick, &f1));
	assert_true(inputs_matches(bucket, &f3));
	assert_int_equal(inputs_read(bucket, &f3, &v), -1);
	assert_true(v == 1.25);
	assert_true(inputs_half_step(bucket) == 0.0);
}

/* A stroke by the engine's end-stop band, 0..stroke widened by
 * end_stop_tolerance, and inputs_read()'s refusals passed on. */
static void test_read_stroke(void **state)
{
	struct bkd_config cfg;
	double v = -1.0;
	struct {
		uint16_t pos;
		uint8_t err;
		int want;
	} boom[] = {
		{ 10000, 0, -1 },                       /* 1.0000 m */
		{ 10001, 0, -1 },                       /* 1.0001: within the band */
		{ 10002, 0, BKD_REJECT_OUT_OF_RANGE },  /* 1.0002 m */
		{ 10000, 1, BKD_REJECT_SENSOR_FAULT },
		{ 0xFF00, 0, BKD_REJECT_SENSOR_FAULT },
	};

	(void)state;
	parse_ok(BASE_INPUTS, &cfg);
	cfg.stroke[BKD_CYL_BOOM] = 1.00006; /* 1.0001 is 0.04 mm above, 1.0002 0.14 mm */
	cfg.end_stop_tolerance = 0.05e-3;
	for (size_t i = 0; i < sizeof(boom) / sizeof(boom[0]); i++) {
		uint8_t d[8] = { (uint8_t)(boom[i].pos & 0xFF), (uint8_t)(boom[i].pos >> 8), 0, 0, 0,
				 boom[i].err, 0, 0xFF };
		struct bkd_frame f = frame(0x18FF0081, true, 8, d);

		assert_int_equal(inputs_read_stroke(&cfg, BKD_CYL_BOOM, &f, &v), boom[i].want);
		if (boom[i].want < 0)
			near(v, boom[i].pos * 1e-4, 1e-12);
		f.len = 7;
		assert_int_equal(inputs_read_stroke(&cfg, BKD_CYL_BOOM, &f, &v), BKD_REJECT_BAD_DLC);
	}
	/* Below the retracted end: stick zero -20 mm, 0.01 mm per bit: raw
	 * -2004 is 0.04 mm below, -2006 0.06 mm. */
	{
		uint8_t d[8] = { 0xFF, 0xF8, 0x2C, 0, 0, 0, 0, 0 };
		struct bkd_frame f = frame(0x18FF0082, true, 8, d);

		assert_int_equal(inputs_read_stroke(&cfg, BKD_CYL_STICK, &f, &v), -1);
		near(v, -0.04e-3, 1e-12);
		f.data[2] = 0x2A;
		assert_int_equal(inputs_read_stroke(&cfg, BKD_CYL_STICK, &f, &v),
				 BKD_REJECT_OUT_OF_RANGE);
	}
	assert_true(inputs_stroke_in_range(-0.5e-5, 1.0, 1e-5));
	assert_true(inputs_stroke_in_range(1.0 + 0.5e-5, 1.0, 1e-5));
	assert_false(inputs_stroke_in_range(-2e-5, 1.0, 1e-5));
	assert_false(inputs_stroke_in_range(1.0 + 2e-5, 1.0, 1e-5));
	assert_false(inputs_stroke_in_range(NAN, 1.0, 1e-5));
}

/* Matching by PGN and source address, and the filters that follow. */
static void test_matching_and_filters(void **state)
{
	struct bkd_config cfg;
	struct bkd_filter fl[16];
	struct bkd_engine *e = malloc(sizeof(*e));
	const uint8_t d[8] = { 0 };
	struct bkd_frame f;
	char err[BKD_ERR_MAX];
	size_t n;

	(void)state;
	assert_non_null(e);
	parse_ok(BASE_INPUTS, &cfg);
	f = frame(0x0CFF0081, true, 8, d); /* priority 3 */
	assert_true(inputs_matches(&cfg.inputs.in[BKD_INPUT_BOOM], &f));
	f.id = 0x18FF0085; /* another sender */
	assert_false(inputs_matches(&cfg.inputs.in[BKD_INPUT_BOOM], &f));
	f.id = 0x0CFF0082; /* the stick matches by id only */
	assert_false(inputs_matches(&cfg.inputs.in[BKD_INPUT_STICK], &f));

	assert_int_equal(engine_init(e, &cfg, err, sizeof(err)), 0);
	n = engine_filters(e, fl, 16);
	assert_int_equal(n, 5); /* the inputs', then the address claims' and requests' */
	assert_int_equal(fl[3].id, 0x00EE0000);
	assert_int_equal(fl[4].id, 0x00EA0000);
	assert_int_equal(fl[0].id, 0x18FF0081);
	assert_int_equal(fl[0].mask, 0x03FFFFFF);
	assert_true(fl[0].extended);
	assert_int_equal(fl[1].mask, 0x1FFFFFFF);
	assert_int_equal(fl[2].id, 0x181);
	assert_int_equal(fl[2].mask, 0x7FF);
	assert_false(fl[2].extended);

	/* pgn: the stick from whatever address it claimed */
	parse_ok(BASE_INPUTS "stick_match = pgn\n", &cfg);
	f.id = 0x0CFF0099;
	assert_true(inputs_matches(&cfg.inputs.in[BKD_INPUT_STICK], &f));
	f.id = 0x0CFF0199; /* another PGN */
	assert_false(inputs_matches(&cfg.inputs.in[BKD_INPUT_STICK], &f));
	assert_int_equal(engine_init(e, &cfg, err, sizeof(err)), 0);
	n = engine_filters(e, fl, 16);
	assert_int_equal(fl[1].id & 0x03FFFF00, 0x00FF0000);
	assert_int_equal(fl[1].mask, 0x03FFFF00);
	free(e);
}

/*
 * inputs_filter() passes exactly the frames inputs_matches() takes: for
 * a PDU1 group (PF < 240: PS is a destination address), a PDU2 group at
 * PF = 240, the first whose PS is part of the PGN, and one at PF = 255,
 * under each match, every identifier that differs from the message's in
 * the priority, the data page, PF, PS or the source address (one bit
 * each, and all of them) is passed by the filter if and only if it
 * matches. PDU1 groups match whatever the destination, PDU2 groups only
 * with their own PS.
 */
static void test_filter_agrees_with_matching(void **state)
{
	static const uint32_t ids[] = { 0x18EF3302, 0x18F00402, 0x18FF0102 };
	static const uint32_t flips[] = { 0x04000000, 0x01000000, 0x00010000, 0x00100000,
					  0x00000100, 0x00008000, 0x00000001, 0x00000080,
					  0x1D11FF81 };
	static const enum bkd_dbc_match how[] = { BKD_DBC_MATCH_ID, BKD_DBC_MATCH_PGN_SA,
						  BKD_DBC_MATCH_PGN };
	const uint8_t d[8] = { 0 };

	(void)state;
	for (size_t i = 0; i < sizeof(ids) / sizeof(ids[0]); i++) {
		for (size_t h = 0; h < sizeof(how) / sizeof(how[0]); h++) {
			struct bkd_input_map m = { .ref = "M.S", .match = how[h] };
			struct bkd_filter fl;

			m.msg.id = ids[i];
			m.msg.extended = true;
			fl = inputs_filter(&m);
			assert_true(fl.extended);
			assert_int_equal(fl.id & fl.mask, ids[i] & fl.mask);
			for (size_t k = 0; k < sizeof(flips) / sizeof(flips[0]); k++) {
				struct bkd_frame f = frame((ids[i] ^ flips[k]) & 0x1FFFFFFF, true, 8, d);
				bool passed = (f.id & fl.mask) == (fl.id & fl.mask);

				if (passed != inputs_matches(&m, &f))
					fail_msg("message %08X, match %d, frame %08X: filter %s, "
						 "matching %s", (unsigned)ids[i], (int)how[h],
						 (unsigned)f.id, passed ? "passes" : "drops",
						 passed ? "refuses" : "takes");
			}
			/* a PDU1 group from its sender to another destination */
			{
				struct bkd_frame f = frame(ids[i] ^ 0x00005500, true, 8, d);
				bool pdu1 = ((ids[i] >> 16) & 0xFF) < 240;

				assert_int_equal(inputs_matches(&m, &f), pdu1 && how[h] != BKD_DBC_MATCH_ID);
			}
		}
	}
	{
		struct bkd_input_map m = { .ref = "M.S", .match = BKD_DBC_MATCH_ID };

		m.msg.id = 0x181;
		assert_int_equal(inputs_filter(&m).mask, 0x7FF);
		assert_false(inputs_filter(&m).extended);
	}
}

/* With a health signal and no *_status_ok, 0 is the one healthy value. */
static void test_health_without_ok_list(void **state)
{
	struct bkd_config cfg;
	double v;

	(void)state;
	parse_ok(BASE_INPUTS "bucket_status = Bucket.Raw\n", &cfg);
	for (uint16_t raw = 0; raw < 4; raw++) {
		uint8_t d[6] = { 0x10, 0x27, 0, 0, (uint8_t)raw, 0 };
		struct bkd_frame f = frame(0x181, false, 6, d);

		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BUCKET], &f, &v),
				 raw == 0 ? -1 : BKD_REJECT_SENSOR_FAULT);
	}
	/* the boom's list (0, 3) still applies to the boom alone */
	{
		uint8_t d[8] = { 0x10, 0x27, 0, 0, 0, 3, 0, 0xFF };
		struct bkd_frame f = frame(0x18FF0081, true, 8, d);

		assert_int_equal(inputs_read(&cfg.inputs.in[BKD_INPUT_BOOM], &f, &v), -1);
	}
}

/* ------------------------------------------------------------ engine */

struct rig {
	struct bkd_config cfg;
	struct bkd_engine e;
	uint64_t k;
	double stroke[BKD_CYL_COUNT]; /* at the pin pose, m */
	struct bkd_frame last3d, last_tip;
	bool got3d;
};

static double dist(const double a[2], const double b[2])
{
	return hypot(a[0] - b[0], a[1] - b[1]);
}

static struct rig *rig_new(const char *inputs)
{
	struct rig *r = calloc(1, sizeof(*r));
	char err[BKD_ERR_MAX];

	assert_non_null(r);
	parse_ok(inputs, &r->cfg);
	/* below 128: outputs from the first tick, no 250 ms claim wait */
	r->cfg.source_address = 0x2B;
	if (engine_init(&r->e, &r->cfg, err, sizeof(err)))
		fail_msg("engine_init: %s", err);
	r->k = engine_tick_index_at_or_after(&r->e, 1700000000000000ull);
	r->stroke[BKD_CYL_BOOM] = dist(r->cfg.pin[BKD_PIN_C], r->cfg.pin[BKD_PIN_E]) - r->cfg.retracted[BKD_CYL_BOOM];
	r->stroke[BKD_CYL_STICK] = dist(r->cfg.pin[BKD_PIN_D], r->cfg.pin[BKD_PIN_J]) - r->cfg.retracted[BKD_CYL_STICK];
	r->stroke[BKD_CYL_BUCKET] = dist(r->cfg.pin[BKD_PIN_H], r->cfg.pin[BKD_PIN_L]) - r->cfg.retracted[BKD_CYL_BUCKET];
	return r;
}

static void put_le(uint8_t *d, uint64_t v, int bytes)
{
	for (int i = 0; i < bytes; i++)
		d[i] = (uint8_t)(v >> (8 * i));
}

static void feed(struct rig *r, uint64_t t, struct bkd_frame f)
{
	struct bkd_stamped_frame sf = { .t_us = t, .f = f };

	engine_on_frame(&r->e, &sf);
}

/* One 5 ms period: the cylinders at the pin pose, the swing at 0, the
 * tilt (when tilt) in degrees, then the tick. */
static void step(struct rig *r, bool tilt, double pitch_deg, double roll_deg)
{
	uint64_t t = engine_tick_time(&r->e, r->k);
	uint8_t d[8] = { 0 };
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	size_t n;

	put_le(d, (uint64_t)llround(r->stroke[0] * 1e4), 2); /* 0.1 mm */
	feed(r, t - 1000, frame(0x18FF0081, true, 8, d));
	memset(d, 0, 8);
	{
		uint32_t raw = (uint32_t)llround((r->stroke[1] * 1e3 - 20.0) * 100.0);

		d[0] = (uint8_t)(raw >> 16), d[1] = (uint8_t)(raw >> 8), d[2] = (uint8_t)raw;
	}
	feed(r, t - 1000, frame(0x18FF0082, true, 8, d));
	memset(d, 0, 8);
	put_le(d, (uint64_t)llround(r->stroke[2] * 1e3 / 0.005), 4);
	feed(r, t - 1000, frame(0x181, false, 6, d));
	memset(d, 0, 8);
	feed(r, t - 1000, frame(0x18FF1384, true, 8, d));
	if (tilt) {
		put_le(d, (uint64_t)llround((pitch_deg + 64.0) / 0.002), 2);
		put_le(d + 2, (uint64_t)llround((roll_deg + 64.0) / 0.002), 2);
		feed(r, t - 1000, frame(0x18F01383, true, 8, d)); /* priority 6 */
	}
	n = engine_on_tick(&r->e, r->k++, out);
	r->got3d = false;
	for (size_t i = 0; i < n; i++) {
		enum bkd_msg m = frames_lookup(out[i].id, out[i].extended);

		if (m == BKD_MSG_BUCKET_TIP_3D) {
			r->last3d = out[i];
			r->got3d = true;
		} else if (m == BKD_MSG_BUCKET_TIP) {
			r->last_tip = out[i];
		}
	}
}

static void decoded(const struct bkd_frame *f, struct bkd_decoded *d)
{
	assert_int_equal(frames_decode(f, d, NULL, 0), 0);
}

/* The tip at the pin pose in the house frame: r ahead of the swing axis,
 * h above the ground there. */
static void house_tip(const struct rig *r, double *rr, double *h)
{
	struct bkd_decoded d;

	decoded(&r->last_tip, &d);
	assert_true(d.u.tip.bits.valid);
	*rr = r->cfg.boom_foot_ahead_of_swing + d.u.tip.x;
	*h = r->cfg.boom_foot_height + d.u.tip.y;
}

/* Pitch (front up +) and roll (right side down +) as docs/bus.md says. */
static void test_tilt_rotates_tip(void **state)
{
	struct rig *r = rig_new(BASE_INPUTS TILT_INPUTS);
	struct bkd_decoded d;
	double rr, h;
	const double th = 10.0 * DEG, ph = 8.0 * DEG;

	(void)state;
	for (int i = 0; i < 40; i++)
		step(r, true, 10.0, 0.0);
	house_tip(r, &rr, &h);
	assert_true(r->got3d);
	decoded(&r->last3d, &d);
	assert_true(d.u.tip3d.bits.valid && d.u.tip3d.tilt_applied && !d.u.tip3d.bits.stale);
	/* front up: the tip rises by r sin(pitch) and comes back */
	near(d.u.tip3d.x, rr * cos(th) - h * sin(th), 0.0011);
	near(d.u.tip3d.y, 0.0, 0.0011);
	near(d.u.tip3d.z, rr * sin(th) + h * cos(th), 0.0011);

	for (int i = 0; i < 40; i++)
		step(r, true, 0.0, 8.0);
	decoded(&r->last3d, &d);
	/* right side down: the tip, h above the axis' foot, leans to the
	 * right (y < 0) and drops */
	near(d.u.tip3d.x, rr, 0.0011);
	near(d.u.tip3d.y, -h * sin(ph), 0.0011);
	near(d.u.tip3d.z, h * cos(ph), 0.0011);
	assert_true(d.u.tip3d.y < -0.5);
	free(r);
}

/* A clock step back (issue 23): the tilt is forgotten with every other
 * sample, so the new clock's tilt is the one applied. Kept, the old tilt
 * lay ahead of the new ticks, fresh, and every new tilt sample was
 * refused as older than it: the tip was Valid, TiltApplied, and level. */
static void test_clock_step_forgets_tilt(void **state)
{
	struct rig *r = rig_new(BASE_INPUTS TILT_INPUTS), *fresh = rig_new(BASE_INPUTS TILT_INPUTS);
	uint64_t t1;
	struct bkd_decoded a, b;

	(void)state;
	for (int i = 0; i < 40; i++)
		step(r, true, 0.0, 0.0);
	t1 = engine_tick_time(&r->e, r->k) - 50000000ull;
	engine_clock_step(&r->e, t1);
	r->k = engine_tick_index_at_or_after(&r->e, t1);
	for (int i = 0; i < 40; i++) {
		step(r, true, 10.0, 5.0);
		step(fresh, true, 10.0, 5.0);
	}
	decoded(&r->last3d, &a);
	decoded(&fresh->last3d, &b);
	assert_true(a.u.tip3d.bits.valid && a.u.tip3d.tilt_applied && !a.u.tip3d.bits.stale);
	near(a.u.tip3d.x, b.u.tip3d.x, 1e-9);
	near(a.u.tip3d.y, b.u.tip3d.y, 1e-9);
	near(a.u.tip3d.z, b.u.tip3d.z, 1e-9);
	free(r);
	free(fresh);
}

/* No tilt mapped: TiltApplied 0 and the level tip, as without [inputs]. */
static void test_no_tilt_level(void **state)
{
	struct rig *r = rig_new(BASE_INPUTS "swing = Swing.Angle\n");
	struct bkd_decoded d;
	double rr, h;

	(void)state;
	for (int i = 0; i < 40; i++)
		step(r, false, 0.0, 0.0);
	house_tip(r, &rr, &h);
	decoded(&r->last3d, &d);
	assert_true(d.u.tip3d.bits.valid);
	assert_false(d.u.tip3d.tilt_applied);
	near(d.u.tip3d.x, rr, 0.0011);
	near(d.u.tip3d.z, h, 0.0011);
	free(r);
}

/* A tilt sensor that stops: stale (held, flagged), then expired (the 3-D
 * tip invalid, TiltApplied 0), then back. The 2-D tip stays valid. */
static void test_stale_tilt_flagged(void **state)
{
	struct rig *r = rig_new(BASE_INPUTS TILT_INPUTS);
	const struct bkd_counters *c = engine_counters(&r->e);
	struct bkd_decoded d;
	bool saw_stale = false;
	uint32_t faults;

	(void)state;
	for (int i = 0; i < 40; i++)
		step(r, true, 5.0, 0.0);
	/* stale_after 0.05 s, invalid_after 0.25 s: 10 and 60 ticks */
	for (int i = 0; i < 100; i++) {
		step(r, false, 0.0, 0.0);
		decoded(&r->last3d, &d);
		if (d.u.tip3d.bits.stale && d.u.tip3d.bits.valid) {
			saw_stale = true;
			assert_true(d.u.tip3d.tilt_applied);
		}
	}
	assert_true(saw_stale);
	assert_false(d.u.tip3d.bits.valid);
	assert_false(d.u.tip3d.tilt_applied);
	assert_true(d.u.tip3d.z == 0.0);
	decoded(&r->last_tip, &d);
	assert_true(d.u.tip.bits.valid && !d.u.tip.bits.stale);

	/* a not-available pitch is a sensor fault, not a reading */
	faults = c->rejected[BKD_REJECT_SENSOR_FAULT];
	{
		const uint8_t na[8] = { 0xFF, 0xFF, 0x00, 0x7D, 0, 0, 0, 0 };

		feed(r, engine_tick_time(&r->e, r->k) - 100, frame(0x18F01383, true, 8, na));
	}
	assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], faults + 1);

	for (int i = 0; i < 5; i++)
		step(r, true, 5.0, 0.0);
	decoded(&r->last3d, &d);
	assert_true(d.u.tip3d.bits.valid && d.u.tip3d.tilt_applied && !d.u.tip3d.bits.stale);
	free(r);
}

/* The engine's counters for mapped frames: a fault, a short frame, an
 * out-of-range stroke, and strangers. */
static void test_engine_counts(void **state)
{
	struct rig *r = rig_new(BASE_INPUTS);
	const struct bkd_counters *c = engine_counters(&r->e);
	uint64_t t = engine_tick_time(&r->e, r->k);
	uint8_t d[8] = { 0x00, 0xFF, 0, 0, 0, 0, 0, 0xFF };

	(void)state;
	feed(r, t, frame(0x18FF0081, true, 8, d));                /* N/A */
	assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], 1);
	feed(r, t, frame(0x18FF0081, true, 7, d));                /* DLC 7 < 8 */
	assert_int_equal(c->rejected[BKD_REJECT_BAD_DLC], 1);
	put_le(d, 30000, 2);                                      /* 3 m > 2.5 m stroke */
	feed(r, t, frame(0x18FF0081, true, 8, d));
	assert_int_equal(c->rejected[BKD_REJECT_OUT_OF_RANGE], 1);
	feed(r, t, frame(0x18FF0083, true, 8, d));                /* not mapped */
	feed(r, t, frame(0x18FF1081, true, 8, d));                /* bucketd's own boom id */
	assert_int_equal(c->unknown_id, 2);
	put_le(d, 10000, 2);
	feed(r, t, frame(0x18FF0081, true, 8, d));
	assert_int_equal(c->frames_in, 1);
	free(r);
}

/* ------------------------------------------------------------ CANopen */

#define CANOPEN_INPUTS BASE_INPUTS "bucket_canopen_node = 1\nheartbeat_timeout = 0.5\n"

/* One tick of step() without the bucket's PDO unless pdo, a heartbeat
 * of state hb (< 0: none) before it; the NMT Starts it sent in *nmt
 * (node of the last in *node) and the stale mask after it. */
struct co_tick {
	int nmt;
	uint8_t node;
	uint8_t stale;
};

static struct co_tick co_step(struct rig *r, bool pdo, int hb)
{
	uint64_t t = engine_tick_time(&r->e, r->k);
	uint8_t d[8] = { 0 };
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	struct co_tick ct = { 0, 0, 0 };
	size_t n;

	put_le(d, (uint64_t)llround(r->stroke[0] * 1e4), 2);
	feed(r, t - 1000, frame(0x18FF0081, true, 8, d));
	memset(d, 0, 8);
	{
		uint32_t raw = (uint32_t)llround((r->stroke[1] * 1e3 - 20.0) * 100.0);

		d[0] = (uint8_t)(raw >> 16), d[1] = (uint8_t)(raw >> 8), d[2] = (uint8_t)raw;
	}
	feed(r, t - 1000, frame(0x18FF0082, true, 8, d));
	if (hb >= 0) {
		uint8_t h[1] = { (uint8_t)hb };

		feed(r, t - 900, frame(0x701, false, 1, h));
	}
	if (pdo) {
		memset(d, 0, 8);
		put_le(d, (uint64_t)llround(r->stroke[2] * 1e3 / 0.005), 4);
		feed(r, t - 800, frame(0x181, false, 6, d));
	}
	n = engine_on_tick(&r->e, r->k++, out);
	for (size_t i = 0; i < n; i++) {
		if (out[i].extended)
			continue;
		assert_int_equal(out[i].id, 0x000);
		assert_int_equal(out[i].len, 2);
		assert_int_equal(out[i].data[0], 0x01);
		ct.nmt++;
		ct.node = out[i].data[1];
	}
	ct.stale = engine_stale_mask(&r->e);
	return ct;
}

/* NMT Start at the first tick, after a boot-up and after a heartbeat
 * loss, and only then; a node not Operational or not heard is a sensor
 * fault: its PDOs are refused, its cylinder is stale. */
static void test_canopen_master(void **state)
{
	struct rig *r = rig_new(CANOPEN_INPUTS);
	const struct bkd_counters *c = engine_counters(&r->e);
	const uint8_t bucket = BKD_STALE_BIT(BKD_CYL_BUCKET);
	struct co_tick ct;
	int starts = 0, i;

	(void)state;
	ct = co_step(r, false, 0x7F); /* pre-operational: no PDOs */
	assert_int_equal(ct.nmt, 1);
	assert_int_equal(ct.node, 1);
	assert_true(ct.stale & bucket);
	/* it goes Operational: heartbeats every 100 ms, PDOs every tick */
	for (i = 0; i < 400; i++) {
		ct = co_step(r, true, i % 20 == 0 ? 0x05 : -1);
		starts += ct.nmt;
		if (i > 0)
			assert_int_equal(ct.stale, 0);
	}
	assert_int_equal(starts, 0);
	assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], 0);

	/* it reboots: boot-up, then pre-operational, no PDOs until started */
	ct = co_step(r, false, 0x00);
	assert_int_equal(ct.nmt, 1);
	assert_true(ct.stale & bucket);
	ct = co_step(r, true, 0x7F); /* a PDO while not Operational: refused */
	assert_int_equal(ct.nmt, 0);
	assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], 1);
	assert_true(ct.stale & bucket);
	ct = co_step(r, true, 0x85); /* Operational, the toggle bit set */
	assert_int_equal(ct.nmt, 0);
	assert_int_equal(ct.stale, 0);

	/* its heartbeat (0.9 ms before that tick) stops, PDOs go on: lost
	 * once more than 0.5 s old, at the 100th tick */
	for (i = 0; i < 99; i++) {
		ct = co_step(r, true, -1);
		assert_int_equal(ct.nmt, 0);
		assert_int_equal(ct.stale, 0);
	}
	ct = co_step(r, true, -1);
	assert_int_equal(ct.nmt, 1);
	assert_true(ct.stale & bucket);
	for (i = 0; i < 300; i++) {
		ct = co_step(r, true, -1);
		assert_int_equal(ct.nmt, 0); /* one Start per loss */
		assert_true(ct.stale & bucket);
	}
	ct = co_step(r, true, 0x05);
	assert_int_equal(ct.stale, 0);
	free(r);
}

/* A node that stays Pre-operational (its Start lost) is started again
 * once every heartbeat timeout (0.5 s, 100 ticks); a Stopped one is not. */
static void test_canopen_start_again(void **state)
{
	struct rig *r = rig_new(CANOPEN_INPUTS);
	int at[4], starts = 0, i;

	(void)state;
	for (i = 0; i < 350; i++) {
		struct co_tick ct = co_step(r, false, i % 20 == 0 ? 0x7F : -1);

		if (ct.nmt) {
			assert_int_equal(ct.node, 1);
			assert_true(starts < 4);
			at[starts++] = i;
		}
	}
	assert_int_equal(starts, 4);
	for (i = 0; i < 4; i++)
		assert_int_equal(at[i], 100 * i);
	for (i = 0; i < 400; i++)
		assert_int_equal(co_step(r, false, i % 20 == 0 ? 0x04 : -1).nmt, 0);
	free(r);
}

/* Never heard: a fault once the timeout has passed since the first
 * tick, with one more NMT Start then; the heartbeat is filtered in. */
static void test_canopen_silent_node(void **state)
{
	struct rig *r = rig_new(CANOPEN_INPUTS);
	struct bkd_filter fl[16];
	size_t n;
	int starts = 0, i;
	bool found = false;

	(void)state;
	for (i = 0; i <= 100; i++) {
		struct co_tick ct = co_step(r, true, -1);

		starts += ct.nmt;
		assert_int_equal(ct.stale, 0);
	}
	assert_int_equal(starts, 1);
	assert_int_equal(co_step(r, true, -1).nmt, 1);
	assert_true(co_step(r, true, -1).stale & BKD_STALE_BIT(BKD_CYL_BUCKET));
	n = engine_filters(&r->e, fl, 16);
	for (size_t j = 0; j < n; j++)
		found |= fl[j].id == 0x701 && fl[j].mask == 0x7FF && !fl[j].extended;
	assert_true(found);
	free(r);
}

/* Two inputs of one node: one node, one NMT Start. */
static void test_canopen_shared_node(void **state)
{
	struct rig *r = rig_new(CANOPEN_INPUTS "stick_canopen_node = 1\n");
	struct co_tick ct = co_step(r, false, 0x7F);

	(void)state;
	assert_int_equal(ct.nmt, 1);
	/* the stick (not a PDO of node 1 here) is at fault with its node */
	assert_true(ct.stale & BKD_STALE_BIT(BKD_CYL_STICK));
	free(r);
}

/* config_load reads the DBC relative to the configuration file. */
static void test_load_relative(void **state)
{
	char dir[] = "/tmp/test_inputs.XXXXXX";
	char path[128], dbcp[128], err[BKD_ERR_MAX];
	struct bkd_config *cfg = malloc(sizeof(*cfg));
	FILE *f;

	(void)state;
	assert_non_null(cfg);
	assert_non_null(mkdtemp(dir));
	snprintf(path, sizeof(path), "%s/machine.ini", dir);
	snprintf(dbcp, sizeof(dbcp), "%s/test.dbc", dir);
	f = fopen(path, "w");
	assert_non_null(f);
	fputs(with_inputs(BASE_INPUTS, NULL), f);
	fclose(f);
	/* no DBC yet: refused with the key */
	assert_int_equal(config_load(path, cfg, err, sizeof(err)), -1);
	print_message("  refused: %s\n", err);
	assert_non_null(strstr(err, "[inputs] dbc: "));
	f = fopen(dbcp, "w");
	assert_non_null(f);
	fputs(test_dbc, f);
	fclose(f);
	if (config_load(path, cfg, err, sizeof(err)))
		fail_msg("%s", err);
	assert_true(cfg->inputs.resolved);
	assert_int_equal(cfg->inputs.in[BKD_INPUT_BOOM].msg.id, 0x18FF0081);
	unlink(dbcp);
	unlink(path);
	rmdir(dir);
	free(cfg);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_refusals),
		cmocka_unit_test(test_refusal_cites_line),
		cmocka_unit_test(test_byte_orders_and_signs),
		cmocka_unit_test(test_faults),
		cmocka_unit_test(test_status_ok_by_raw),
		cmocka_unit_test(test_multiplexed_and_float),
		cmocka_unit_test(test_read_stroke),
		cmocka_unit_test(test_matching_and_filters),
		cmocka_unit_test(test_filter_agrees_with_matching),
		cmocka_unit_test(test_health_without_ok_list),
		cmocka_unit_test(test_tilt_rotates_tip),
		cmocka_unit_test(test_clock_step_forgets_tilt),
		cmocka_unit_test(test_no_tilt_level),
		cmocka_unit_test(test_stale_tilt_flagged),
		cmocka_unit_test(test_engine_counts),
		cmocka_unit_test(test_canopen_master),
		cmocka_unit_test(test_canopen_start_again),
		cmocka_unit_test(test_canopen_silent_node),
		cmocka_unit_test(test_canopen_shared_node),
		cmocka_unit_test(test_load_relative),
	};

	return cmocka_run_group_tests_name("inputs", tests, setup, NULL);
}
