/* SPDX-License-Identifier: MIT */
/*
 * test_ticktable.c - the tick table's columns from the compiled-in DBC, and
 * its rows: one per tick (a change of Counter, or a message again), empty
 * or null where a message was not sent.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/ticktable.h"

static struct bkd_tick_table table;
static struct bkd_dbc scratch;

static int setup(void **state)
{
	char err[256];

	(void)state;
	if (tick_table_init(&table, &scratch, err, sizeof(err))) {
		fprintf(stderr, "%s\n", err);
		return -1;
	}
	return 0;
}

static int column(const char *name)
{
	for (size_t c = 0; c < table.n_col; c++)
		if (strcmp(table.col[c].name, name) == 0)
			return (int)c;
	return -1;
}

static void test_columns_follow_the_dbc(void **state)
{
	size_t want = 0;

	(void)state;
	/* every signal of the five messages, by the DBC the table read */
	for (size_t m = 0; m < scratch.n_msg; m++) {
		const char *n = scratch.msg[m].name;

		if (!strcmp(n, "BucketAngles") || !strcmp(n, "BucketRates") || !strcmp(n, "BucketTip") ||
		    !strcmp(n, "BucketTip3D") || !strcmp(n, "TrackerStatus"))
			want += scratch.msg[m].signal_count;
	}
	assert_int_equal(table.n_col, want);
	/* unique names bare, shared ones qualified, SI units */
	assert_true(column("BoomAngle") >= 0 && column("Singular") >= 0);
	assert_true(column("Valid") < 0 && column("BucketTip.Valid") >= 0 && column("TrackerStatus.Valid") >= 0);
	assert_string_equal(table.col[column("SampleAge")].unit, "s");
	assert_int_equal(table.col[column("SampleAge")].decimals, 3);
	assert_int_equal(table.col[column("TipX")].decimals, 4);
	assert_int_equal(table.col[column("Reseeded")].decimals, 0);
}

static struct bkd_stamped_frame angles(uint64_t t, uint8_t counter, double boom)
{
	struct bkd_angles_msg v = { .boom = boom, .bits = { .valid = true, .counter = counter } };
	struct bkd_stamped_frame sf = { .t_us = t };

	frames_encode_angles(&v, 0xB0, &sf.f);
	return sf;
}

static struct bkd_stamped_frame status(uint64_t t, uint8_t counter)
{
	struct bkd_status_msg v = { .sigma = 0.5, .valid = true, .singular = true, .counter = counter };
	struct bkd_stamped_frame sf = { .t_us = t };

	frames_encode_status(&v, 0xB0, &sf.f);
	return sf;
}

static void test_rows_are_ticks(void **state)
{
	struct bkd_tick_row r;
	struct bkd_stamped_frame a1 = angles(1000000005000u, 1, 0.5), s1 = status(1000000005000u, 1);
	struct bkd_stamped_frame a2 = angles(1000000010000u, 2, -0.25), a3 = angles(1000000015000u, 2, 0.125);
	struct bkd_stamped_frame stranger = { .t_us = 1, .f = { .id = 0x123, .len = 8 } };
	char line[4096];

	(void)state;
	memset(&table.row, 0, sizeof(table.row));
	table.pending = false;
	assert_false(tick_table_feed(&table, &stranger, &r));
	assert_false(tick_table_flush(&table, &r));
	assert_false(tick_table_feed(&table, &a1, &r));
	assert_false(tick_table_feed(&table, &s1, &r));      /* same tick */
	assert_true(tick_table_feed(&table, &a2, &r));       /* Counter 2: a new one */
	assert_true(r.have[0] && r.have[4] && !r.have[1] && r.t_us == 1000000005000u);
	tick_table_format(&table, &r, BKD_TICK_CSV, line, sizeof(line));
	assert_memory_equal(line, "1000000.005000,0.5000,0.0000,0.0000,1,0,0,0,1,,", 47);
	assert_true(tick_table_feed(&table, &a3, &r));       /* BucketAngles again */
	assert_int_equal(r.t_us, 1000000010000u);
	tick_table_format(&table, &r, BKD_TICK_JSONL, line, sizeof(line));
	assert_non_null(strstr(line, "{\"Time\":1000000.010000,\"BoomAngle\":-0.2500,"));
	assert_non_null(strstr(line, "\"Singular\":null,"));
	assert_true(tick_table_flush(&table, &r));
	assert_int_equal(r.t_us, 1000000015000u);
	assert_false(tick_table_flush(&table, &r));
}

static void test_header_and_schema(void **state)
{
	char buf[8192];
	int n;

	(void)state;
	n = tick_table_header(&table, BKD_TICK_CSV, buf, sizeof(buf));
	assert_int_equal(n, (int)strlen(buf));
	assert_memory_equal(buf, "Time,BoomAngle,StickAngle,BucketAngle,BucketAngles.Valid,", 57);
	assert_int_equal(tick_table_header(&table, BKD_TICK_JSONL, buf, sizeof(buf)), 0);
	tick_table_schema(&table, buf, sizeof(buf));
	assert_non_null(strstr(buf, "name,unit,type\nTime,s,real\nBoomAngle,rad,real\n"));
	assert_non_null(strstr(buf, "\nSampleAge,s,real\n"));
	assert_non_null(strstr(buf, "\nReseeded,,integer\n"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_columns_follow_the_dbc),
		cmocka_unit_test(test_rows_are_ticks),
		cmocka_unit_test(test_header_and_schema),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
