/* SPDX-License-Identifier: MIT */
/* test_candump.c - the candump -l and -ta reader and the writer on good and bad lines. */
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
		{ "(1.000000) can0 123##", "flags digit" },
		{ "(1.000000) can0 20000080##0AABB", "CAN FD" },
		{ "(1.000000) can0 123  [2]  11 22", "relative time" },
		{ "(000.100000)  can0  18FF1081   [2]  11 22", "candump -l or candump -ta" },
		{ "  can0  18FF1081   [2]  11 22", "no time stamps" },
		{ "can0 123 [0]", "candump -l or candump -ta" },
		{ "(2026-12-13 00:00:00.001539)  can0  123   [0]", "candump -tA" },
		{ "(1700000000.000000)  can0  123   [2]  11", "byte 2 of 2" },
		{ "(1700000000.000000)  can0  123   [1]  11 22", "after the frame" },
		{ "(1700000000.000000)  can0  123   [1]  1G", "byte 1 of 1" },
		{ "(1700000000.000000)  can0  123   [9]  11", "above 8" },
		{ "(1700000000.000000)  can0  123  [65]  11", "above 64" },
		{ "(1700000000.000000)  can0  123  [100]  11", "[64]" },
		{ "(1700000000.000000)  can0  123   [x]  11", "[8] (CAN)" },
		{ "(1700000000.000000)  can0  1234   [1]  11", "4 hex digits" },
		{ "(1700000000.000000)  can0  12G   [1]  11", "not a hex digit" },
		{ "(1700000000.000000)  can0  123G  [1]  11", "not a hex digit" },
		{ "(1700000000.000000)  can0  20000004  [08]  00", "CAN FD" },
		{ "(1700000000.000000)  can0  123  [08]  remote request", "only a CAN frame" },
		{ "(1700000000.000000)  can0  123   [1]  remote requests", "byte 1 of 1" },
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

/* The lines candump -ta prints: classic, extended, remote, error, CAN FD. */
static void test_absolute_time_form(void **state)
{
	struct bkd_candump_line l;
	char err[256] = "";
	const uint8_t want[8] = { 0xCE, 0x72, 0x00, 0x11, 0x22, 0x33, 0x44, 0x55 };

	(void)state;
	assert_int_equal(parse("(1765584000.001539)  can0  18FF1081   [8]  CE 72 00 11 22 33 44 55",
			       &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.t_us == 1765584000001539ull);
	assert_string_equal(l.ifname, "can0");
	assert_true(l.sf.f.extended && !l.sf.f.fd && !l.sf.f.rtr && !l.sf.f.error);
	assert_int_equal(l.sf.f.id, 0x18FF1081);
	assert_int_equal(l.sf.f.len, 8);
	assert_memory_equal(l.sf.f.data, want, 8);

	/* candump's leading space, a right-aligned name, CRLF */
	assert_int_equal(parse(" (1765584000.000002)   vcan0  123   [0]  \r\n", &l, err), BKD_CANDUMP_FRAME);
	assert_string_equal(l.ifname, "vcan0");
	assert_true(!l.sf.f.extended && l.sf.f.id == 0x123 && l.sf.f.len == 0);

	assert_int_equal(parse("(1765584000.000003)  can0  7FF   [3]  remote request", &l, err),
			 BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.rtr && l.sf.f.id == 0x7FF && l.sf.f.len == 3);

	assert_int_equal(parse("(1765584000.000004)  can0  20000004   [8]  00 08 00 00 00 00 00 00",
			       &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.error && !l.sf.f.extended && l.sf.f.id == 0x4 && l.sf.f.data[1] == 0x08);

	/* CAN FD: a 2-digit length; the data cut to 8 as the socket module does */
	assert_int_equal(parse("(1765584000.000005)  can0  123  [12]  CE 72 00 11 22 33 44 55 66 77 88 99",
			       &l, err), BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.fd && l.sf.f.len == 8);
	assert_memory_equal(l.sf.f.data, want, 8);
	assert_int_equal(parse("(1765584000.000006)  can0  18FF1081  [02]  CE 72", &l, err),
			 BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.fd && l.sf.f.extended && l.sf.f.len == 2);
}

/* The same frame in both forms parses to the same thing. */
static void test_forms_agree(void **state)
{
	static const char *const pairs[][2] = {
		{ "(1765584000.001539) can0 18FF1081#CE7200", "(1765584000.001539)  can0  18FF1081   [3]  CE 72 00" },
		{ "(1765584000.001539) can0 123#R2", "(1765584000.001539)  can0  123   [2]  remote request" },
		{ "(1765584000.001539) can0 20000100#0000000000000000",
		  "(1765584000.001539)  can0  20000100   [8]  00 00 00 00 00 00 00 00" },
		{ "(1765584000.001539) can0 123##1CE72", "(1765584000.001539)  can0  123  [02]  CE 72" },
		{ "(0000000001.000000) can0 123#", "(0000000001.000000)  can0  123   [0]" },
	};
	struct bkd_candump_line a, b;
	char err[256];

	(void)state;
	for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
		if (parse(pairs[i][0], &a, err) != BKD_CANDUMP_FRAME)
			fail_msg("\"%s\": %s", pairs[i][0], err);
		if (parse(pairs[i][1], &b, err) != BKD_CANDUMP_FRAME)
			fail_msg("\"%s\": %s", pairs[i][1], err);
		assert_memory_equal(&a, &b, sizeof(a));
	}
}

/* A CAN FD frame is written with "##" and reads back as one. */
static void test_fd_round_trip(void **state)
{
	struct bkd_candump_line l, back;
	char err[256], text[BKD_CANDUMP_LINE_MAX];

	(void)state;
	assert_int_equal(parse("(1765584000.000001) can0 18FF1081##3" "00112233445566778899AABB", &l, err),
			 BKD_CANDUMP_FRAME);
	assert_true(l.sf.f.fd && l.sf.f.len == 8);
	candump_format_line(&l.sf, l.ifname, text, sizeof(text));
	assert_string_equal(text, "(1765584000.000001) can0 18FF1081##00011223344556677");
	assert_int_equal(parse(text, &back, err), BKD_CANDUMP_FRAME);
	assert_memory_equal(&l, &back, sizeof(l));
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

/* The general parser's verdict on line: a leading space keeps it off the
 * fixed-layout fast path (which wants '(' first) and changes nothing else. */
static enum bkd_candump_kind parse_general(const char *line, struct bkd_candump_line *out,
					   char *err)
{
	char spaced[300];

	snprintf(spaced, sizeof(spaced), " %s", line);
	return candump_parse_line(spaced, out, err, 256);
}

/* Same verdict, same fields and same message both ways. */
static void assert_paths_agree(const char *line)
{
	struct bkd_candump_line a, b;
	char ea[256] = "", eb[256] = "";
	enum bkd_candump_kind ka = parse(line, &a, ea), kb = parse_general(line, &b, eb);

	if (ka != kb)
		fail_msg("\"%s\": kind %d, the general parser %d (%s)", line, ka, kb, eb);
	if (ka == BKD_CANDUMP_FRAME && memcmp(&a, &b, sizeof(a)) != 0)
		fail_msg("\"%s\": the fast path's fields differ from the general parser's", line);
	if (ka == BKD_CANDUMP_BAD)
		assert_string_equal(ea, eb);
}

/* Random frames in the fixed layout, every prefix of each (truncated
 * lines), and one character changed at every position: the fast path
 * and the general parser agree on all of them (ASan sees any read past
 * the end). */
static void test_fast_path_agrees(void **state)
{
	static const char *const ifnames[] = { "can0", "vcan0", "c", "abcdefghijklmno", "x.y" };
	static const char subst[] = "(). #09afAFgR\r\n\t-";
	uint32_t seed = 12345;
	char line[BKD_CANDUMP_LINE_MAX + 2], cut[sizeof(line)];

	(void)state;
	for (int trial = 0; trial < 300; trial++) {
		struct bkd_stamped_frame sf = { 0 };
		size_t n;

		seed = seed * 1103515245u + 12345u;
		sf.t_us = 1000000000000000ull + (uint64_t)seed * 977u;
		sf.f.extended = (seed >> 3) & 1;
		sf.f.id = sf.f.extended ? (seed * 2654435761u) & 0x1FFFFFFFu : (seed >> 8) & 0x7FFu;
		sf.f.len = (uint8_t)((seed >> 12) % 9);
		for (int i = 0; i < 8; i++)
			sf.f.data[i] = (uint8_t)(seed >> (i * 3));
		n = (size_t)candump_format_line(&sf, ifnames[trial % 5], line, sizeof(line));
		if (trial % 3 == 1)
			line[n++] = '\n', line[n] = '\0';
		else if (trial % 3 == 2)
			line[n++] = '\r', line[n++] = '\n', line[n] = '\0';
		assert_paths_agree(line);
		for (size_t k = 0; k < n; k++) {
			memcpy(cut, line, k);
			cut[k] = '\0';
			assert_paths_agree(cut);
			memcpy(cut, line, n + 1);
			cut[k] = subst[(trial + k) % (sizeof(subst) - 1)];
			assert_paths_agree(cut);
		}
	}
}

/* Lines of the fixed shape that the fast path must hand on: each gets the
 * general parser's result and message. */
static void test_fast_path_hands_on(void **state)
{
	static const char *const lines[] = {
		"(1700000000.123456) can0 18FF1081#00112233445566778",  /* odd digits */
		"(1700000000.123456) can0 18FF1081#001122334455667788", /* 9 bytes */
		"(1700000000.123456) can0 3FFFFFFF#00",                  /* flag bits */
		"(1700000000.123456) can0 20000080#0000000000000000",    /* error frame */
		"(1700000000.123456) can0 800#00",                       /* above 7FF */
		"(1700000000.123456) can0 1234#00",                      /* 4 digits */
		"(1700000000.123456) can0 123#R",                        /* remote */
		"(1700000000.123456) can0 123##1AA",                     /* CAN FD */
		"(1700000000.123456) can0 123#00.11",                    /* dots */
		"(1700000000.123456) can0 123#00 R",                     /* direction */
		"(1700000000.123456) can0 123#00 ",                      /* trailing space */
		"(170000000.123456) can0 123#00",                        /* 9 digits of seconds */
		"(1700000000.1234567) can0 123#00",                      /* 7 decimals */
		"(1700000000.123456)\tcan0 123#00",                      /* a tab */
		"(1700000000.123456) can0  123#00",                      /* two spaces */
		"(1700000000.123456) abcdefghijklmnop 123#00",           /* 16-character name */
	};

	(void)state;
	for (size_t i = 0; i < sizeof(lines) / sizeof(lines[0]); i++)
		assert_paths_agree(lines[i]);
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
		cmocka_unit_test(test_absolute_time_form),
		cmocka_unit_test(test_forms_agree),
		cmocka_unit_test(test_fd_round_trip),
		cmocka_unit_test(test_format),
		cmocka_unit_test(test_format_truncates_like_snprintf),
		cmocka_unit_test(test_round_trip),
		cmocka_unit_test(test_fast_path_agrees),
		cmocka_unit_test(test_fast_path_hands_on),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
