/* SPDX-License-Identifier: MIT */
/* test_candump.c - the candump -l reader and writer on good and bad lines. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "bucketd/candump.h"

static enum bkd_candump_kind parse(const char *line, struct bkd_candump_line *out, char *err)
{
	/* every caller passes a char[256] */
	return candump_parse_line(line, out, err, 256);
}

static void test_extended_line(void **state)
{
	struct bkd_candump_line l;
	char err[256] = "";
	const uint8_t want[8] = { 0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77 };

	(void)state;
	assert_int_equal(candump_parse_line("(1700000000.123456) can0 18FF1080#0011223344556677",
					    &l, err, sizeof(err)), BKD_CANDUMP_FRAME);
	assert_true(l.sf.t_us == 1700000000123456ull);
	assert_string_equal(l.ifname, "can0");
	assert_true(l.sf.f.extended);
	assert_false(l.sf.f.error);
	assert_false(l.sf.f.rtr);
	assert_int_equal(l.sf.f.id, 0x18FF1080);
	assert_int_equal(l.sf.f.len, 8);
	assert_memory_equal(l.sf.f.data, want, 8);
}

static void test_standard_and_dots(void **state)
{
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	assert_int_equal(parse("(0000000001.000001) vcan0 7FF#de.ad.BE.ef\n", &l, err), BKD_CANDUMP_FRAME);
	assert_false(l.sf.f.extended);
	assert_int_equal(l.sf.f.id, 0x7FF);
	assert_int_equal(l.sf.f.len, 4);
	assert_int_equal(l.sf.f.data[0], 0xDE);
	assert_int_equal(l.sf.f.data[3], 0xEF);
	assert_true(l.sf.t_us == 1000001ull);

	/* python-can's direction suffix */
	assert_int_equal(parse("(1.000000) vcan0 18FF1081#0001020304050607 R\n", &l, err), BKD_CANDUMP_FRAME);
	assert_int_equal(l.sf.f.len, 8);
	assert_int_equal(parse("(1.000000) vcan0 123#R T", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.rtr);

	/* no data at all, and a CRLF ending */
	assert_int_equal(parse("(5.000000) can1 123#\r\n", &l, err), BKD_CANDUMP_FRAME);
	assert_int_equal(l.sf.f.len, 0);
	assert_int_equal(l.sf.f.id, 0x123);
}

static void test_remote_request(void **state)
{
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	assert_int_equal(parse("(1.000000) can0 123#R", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.rtr);
	assert_int_equal(l.sf.f.len, 0);
	assert_int_equal(parse("(1.000000) can0 18FF1081#R8", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.rtr);
	assert_true(l.sf.f.extended);
	assert_int_equal(l.sf.f.len, 8);
	assert_int_equal(parse("(1.000000) can0 123#R9", &l, err), BKD_CANDUMP_BAD);
}

static void test_error_frame(void **state)
{
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	assert_int_equal(parse("(1.000000) can0 20000080#0000000000000000", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.error);
	assert_false(l.sf.f.extended);
	assert_int_equal(l.sf.f.id, 0x80);
	assert_int_equal(l.sf.f.len, 8);
}

static void test_timestamp_decimals(void **state)
{
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	/* fewer decimals scale up; beyond the microsecond they are cut */
	assert_int_equal(parse("(12.5) can0 123#", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.t_us == 12500000ull);
	assert_int_equal(parse("(12.123456789) can0 123#", &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.t_us == 12123456ull);
}

static void test_blank_and_comment(void **state)
{
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	assert_int_equal(parse("", &l, err), BKD_CANDUMP_BLANK);
	assert_int_equal(parse("   \t\r\n", &l, err), BKD_CANDUMP_BLANK);
	assert_int_equal(parse("# recorded on the reference machine", &l, err), BKD_CANDUMP_BLANK);
}

/* Every malformed line is refused with a reason that names the problem. */
static void test_malformed(void **state)
{
	static const struct { const char *line, *reason; } bad[] = {
		{ "(1.000000) can0 123##1AABB", "CAN FD" },
		{ "(1.000000) can0 18FF1081##0AABB", "CAN FD" },
		{ "1.000000 can0 123#00", "'('" },
		{ "(1000000) can0 123#00", "'.'" },
		{ "(1.) can0 123#00", "decimals" },
		{ "(.5) can0 123#00", "seconds" },
		{ "(1.0000001234) can0 123#00", "decimals" },
		{ "(1234567890123.0) can0 123#00", "seconds" },
		{ "(1.000000 can0 123#00", "')'" },
		{ "(1.000000)can0 123#00", "space" },
		{ "(1.000000) can0", "frame" },
		{ "(1.000000)  ", "interface" },
		{ "(1.000000) averyveryverylongname 123#00", "longer" },
		{ "(1.000000) can0 1234#00", "4 hex digits" },
		{ "(1.000000) can0 12#00", "2 hex digits" },
		{ "(1.000000) can0 123456789#00", "longer than 8" },
		{ "(1.000000) can0 800#00", "above 7FF" },
		{ "(1.000000) can0 98FF1081#00", "flag bits" },
		{ "(1.000000) can0 12G#00", "not a hex digit" },
		{ "(1.000000) can0 123#0", "odd number" },
		{ "(1.000000) can0 123#001", "odd number" },
		{ "(1.000000) can0 123#0011223344556677AA", "more than 8" },
		{ "(1.000000) can0 123#00x1", "not a hex digit" },
		{ "(1.000000) can0 123#1122334455667788_E", "raw DLC" },
		{ "(1.000000) can0 123#00 trailing", "after the frame" },
		{ "(1.000000) can0 123#00 R R", "after the frame" },
		{ "(1.000000) can0 123#00 X", "after the frame" },
		{ "(1.000000) can0 123#00R", "not a hex digit" },
		{ "(1.000000) can0 123", "no '#'" },
		{ "(1.000000) can0 20000080#R", "remote" },
	};
	struct bkd_candump_line l;
	char err[256];

	(void)state;
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		err[0] = '\0';
		if (parse(bad[i].line, &l, err) != BKD_CANDUMP_BAD)
			fail_msg("accepted: \"%s\"", bad[i].line);
		if (!strstr(err, bad[i].reason))
			fail_msg("\"%s\": reason \"%s\" lacks \"%s\"", bad[i].line, err, bad[i].reason);
	}
}

static void test_format(void **state)
{
	struct bkd_stamped_frame sf = { .t_us = 1700000000123456ull };
	char buf[BKD_CANDUMP_LINE_MAX];

	(void)state;
	sf.f = (struct bkd_frame){ .id = 0x18FF20B0, .extended = true, .len = 8,
				   .data = { 0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0xAB } };
	assert_int_equal(candump_format_line(&sf, "can0", buf, sizeof(buf)), 50);
	assert_string_equal(buf, "(1700000000.123456) can0 18FF20B0#00112233445566AB");

	sf.t_us = 1000001;
	sf.f = (struct bkd_frame){ .id = 0x12, .len = 2, .data = { 0xDE, 0xAD } };
	candump_format_line(&sf, NULL, buf, sizeof(buf));
	assert_string_equal(buf, "(0000000001.000001) can0 012#DEAD");

	sf.f = (struct bkd_frame){ .id = 0x123, .rtr = true };
	candump_format_frame(&sf.f, buf, sizeof(buf));
	assert_string_equal(buf, "123#R");
	sf.f.len = 4;
	candump_format_frame(&sf.f, buf, sizeof(buf));
	assert_string_equal(buf, "123#R4");

	sf.f = (struct bkd_frame){ .id = 0x04, .error = true, .len = 8, .data = { 0, 0, 0x08 } };
	candump_format_frame(&sf.f, buf, sizeof(buf));
	assert_string_equal(buf, "20000004#0000080000000000");
}

static void test_format_truncates_like_snprintf(void **state)
{
	struct bkd_frame f = { .id = 0x18FF1081, .extended = true, .len = 8 };
	char buf[6];

	(void)state;
	memset(buf, 'x', sizeof(buf));
	assert_int_equal(candump_format_frame(&f, buf, sizeof(buf)), 25);
	assert_string_equal(buf, "18FF1");
	assert_int_equal(candump_format_frame(&f, NULL, 0), 25);
}

/* What the writer writes, the reader reads back unchanged. */
static void test_round_trip(void **state)
{
	struct bkd_stamped_frame in[] = {
		{ 0, { .id = 0, .len = 0 } },
		{ 1, { .id = 0x7FF, .len = 8, .data = { 1, 2, 3, 4, 5, 6, 7, 8 } } },
		{ 1700000000999999ull, { .id = 0x1FFFFFFF, .extended = true, .len = 3, .data = { 0xFF, 0, 0x80 } } },
		{ 42, { .id = 0x18FF1283, .extended = true, .rtr = true, .len = 8 } },
		{ 43, { .id = 0x1FFFFFFF, .error = true, .len = 8, .data = { 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF } } },
		{ 99999999999999999ull, { .id = 0x100, .len = 1, .data = { 0x5A } } },
	};
	char buf[BKD_CANDUMP_LINE_MAX], err[256];
	struct bkd_candump_line l;

	(void)state;
	for (size_t i = 0; i < sizeof(in) / sizeof(in[0]); i++) {
		int n = candump_format_line(&in[i], "vcan0", buf, sizeof(buf));

		assert_true(n > 0 && (size_t)n < sizeof(buf));
		if (parse(buf, &l, err) != BKD_CANDUMP_FRAME)
			fail_msg("\"%s\" does not parse back: %s", buf, err);
		assert_true(l.sf.t_us == in[i].t_us);
		assert_string_equal(l.ifname, "vcan0");
		assert_int_equal(l.sf.f.id, in[i].f.id);
		assert_int_equal(l.sf.f.extended, in[i].f.extended);
		assert_int_equal(l.sf.f.error, in[i].f.error);
		assert_int_equal(l.sf.f.rtr, in[i].f.rtr);
		assert_int_equal(l.sf.f.len, in[i].f.len);
		if (!in[i].f.rtr)
			assert_memory_equal(l.sf.f.data, in[i].f.data, in[i].f.len);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_extended_line),
		cmocka_unit_test(test_standard_and_dots),
		cmocka_unit_test(test_remote_request),
		cmocka_unit_test(test_error_frame),
		cmocka_unit_test(test_timestamp_decimals),
		cmocka_unit_test(test_blank_and_comment),
		cmocka_unit_test(test_malformed),
		cmocka_unit_test(test_format),
		cmocka_unit_test(test_format_truncates_like_snprintf),
		cmocka_unit_test(test_round_trip),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
