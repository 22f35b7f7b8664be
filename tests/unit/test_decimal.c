/* SPDX-License-Identifier: MIT */
/*
 * test_decimal.c - bkd_put_dec() against snprintf("%0*llu") over the
 * boundaries of its two-digit steps and the width padding; the line
 * builder's fixed-point numbers against snprintf("%.*f") and its
 * truncation.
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

/* Values that are k * 10^-d, as the decoders' are, print as %.*f does. */
static void test_fixed_against_printf(void **state)
{
	uint64_t x = 88172645463325252ull; /* xorshift64, fixed seed */

	(void)state;
	for (int i = 0; i < 20000; i++) {
		int d = i % 10;
		long long k;
		double v;
		char got[64], want[64];
		struct bkd_line l = { got, sizeof(got), 0 };

		x ^= x << 13;
		x ^= x >> 7;
		x ^= x << 17;
		k = (long long)(x % 2000000001ull) - 1000000000;
		v = (double)k / (double[]){ 1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9 }[d];
		bkd_line_fixed(&l, v, d);
		snprintf(want, sizeof(want), "%.*f", d, v);
		if (strcmp(want, "-0") == 0 || strncmp(want, "-0.", 3) == 0) {
			/* printf keeps the sign of a negative value that rounds to
			 * zero; the builder writes a plain zero */
			if (strspn(want + 1, "0.") == strlen(want + 1))
				memmove(want, want + 1, strlen(want));
		}
		assert_string_equal(got, want);
		assert_int_equal(l.n, strlen(want));
	}
}

static void test_line_truncates_like_snprintf(void **state)
{
	char buf[5];
	struct bkd_line l = { buf, sizeof(buf), 0 };

	(void)state;
	bkd_line_str(&l, "abc");
	bkd_line_fixed(&l, -1.25, 2);
	assert_string_equal(buf, "abc-");
	assert_int_equal(l.n, 8);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_against_printf),
		cmocka_unit_test(test_fixed_against_printf),
		cmocka_unit_test(test_line_truncates_like_snprintf),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
