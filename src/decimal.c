/* SPDX-License-Identifier: MIT */
/*
 * decimal.c - unsigned decimal formatting, two digits per division (the
 * replay writes a timestamp per tick; a 64-bit division is the cost).
 */
#include <math.h>
#include <string.h>

#include "bucketd/decimal.h"

/* The two decimal digits of 0..99, v at dec_pairs[2 * v]. */
#define DEC_ROW(d) #d "0" #d "1" #d "2" #d "3" #d "4" #d "5" #d "6" #d "7" #d "8" #d "9"
static const char dec_pairs[] = DEC_ROW(0) DEC_ROW(1) DEC_ROW(2) DEC_ROW(3) DEC_ROW(4)
	DEC_ROW(5) DEC_ROW(6) DEC_ROW(7) DEC_ROW(8) DEC_ROW(9);

size_t bkd_put_dec(char *p, uint64_t v, int min_digits)
{
	char tmp[BKD_DEC_MAX];
	int n = BKD_DEC_MAX;

	while (v >= 100) {
		n -= 2;
		memcpy(tmp + n, dec_pairs + 2 * (v % 100), 2);
		v /= 100;
	}
	if (v >= 10) {
		n -= 2;
		memcpy(tmp + n, dec_pairs + 2 * v, 2);
	} else {
		tmp[--n] = (char)('0' + v);
	}
	while (BKD_DEC_MAX - n < min_digits && n > 0)
		tmp[--n] = '0';
	memcpy(p, tmp + n, (size_t)(BKD_DEC_MAX - n));
	return (size_t)(BKD_DEC_MAX - n);
}

void bkd_line_ch(struct bkd_line *l, char c)
{
	if (l->n + 1 < l->len) {
		l->buf[l->n] = c;
		l->buf[l->n + 1] = '\0';
	}
	l->n++;
}

void bkd_line_str(struct bkd_line *l, const char *s)
{
	while (*s)
		bkd_line_ch(l, *s++);
}

void bkd_line_u64(struct bkd_line *l, uint64_t v, int min_digits)
{
	char tmp[BKD_DEC_MAX];
	size_t n = bkd_put_dec(tmp, v, min_digits);

	for (size_t i = 0; i < n; i++)
		bkd_line_ch(l, tmp[i]);
}

/* A value that is raw * 10^-d prints exactly as the scaled integer with a
 * decimal point, and far faster than printf's %f. */
void bkd_line_fixed(struct bkd_line *l, double v, int decimals)
{
	static const double p10[] = { 1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9 };
	long long scaled = llround(v * p10[decimals]);
	uint64_t a = scaled < 0 ? (uint64_t)0 - (uint64_t)scaled : (uint64_t)scaled;
	uint64_t p = (uint64_t)p10[decimals];

	if (scaled < 0)
		bkd_line_ch(l, '-');
	bkd_line_u64(l, a / p, 1);
	if (decimals) {
		bkd_line_ch(l, '.');
		bkd_line_u64(l, a % p, decimals);
	}
}
