/* SPDX-License-Identifier: MIT */
/*
 * test_decimal.c - bkd_put_dec() against snprintf("%0*llu") over the
 * boundaries of its two-digit steps and the width padding.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/decimal.h"

static void check(uint64_t v, int width)
{
	char got[BKD_DEC_MAX + 1], want[32];
	size_t n = bkd_put_dec(got, v, width);

	got[n] = '\0';
	snprintf(want, sizeof(want), "%0*llu", width, (unsigned long long)v);
	assert_string_equal(got, want);
	assert_int_equal(n, strlen(want));
}

static void test_against_printf(void **state)
{
	static const uint64_t vals[] = { 0, 1, 9, 10, 11, 99, 100, 101, 999, 1000, 65535,
					 999999, 1000000, 1765584000, 4294967296ull,
					 10000000000000000000ull, UINT64_MAX };

	(void)state;
	for (size_t i = 0; i < sizeof(vals) / sizeof(vals[0]); i++)
		for (int w = 0; w <= BKD_DEC_MAX; w++)
			check(vals[i], w);
	/* every value below 10^5 at the widths the callers use */
	for (uint64_t v = 0; v < 100000; v++) {
		check(v, 1);
		check(v, 6);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_against_printf),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
