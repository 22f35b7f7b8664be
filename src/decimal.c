/* SPDX-License-Identifier: MIT */
/*
 * decimal.c - unsigned decimal formatting, two digits per division (the
 * replay writes a timestamp per tick; a 64-bit division is the cost).
 */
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
