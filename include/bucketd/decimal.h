/* SPDX-License-Identifier: MIT */
/*
 * decimal.h - unsigned integers in decimal, without printf: the one
 * formatter of the replay's timestamps (candump.c), the frame renderings
 * (frames.c) and the tick tables (ticktable.c). A leaf: no I/O, no state.
 */
#ifndef BUCKETD_DECIMAL_H
#define BUCKETD_DECIMAL_H

#include <stddef.h>
#include <stdint.h>

/* The most characters bkd_put_dec() writes: 20 digits of UINT64_MAX. */
#define BKD_DEC_MAX 20

/*
 * Write v in decimal at p, at least min_digits wide with leading zeros (at
 * most BKD_DEC_MAX), no terminating NUL; returns the characters written.
 * Example: bkd_put_dec(p, 42, 6) writes "000042" and returns 6.
 */
size_t bkd_put_dec(char *p, uint64_t v, int min_digits);

/* A line being built, with snprintf semantics: n counts what would have
 * been written, buf (len bytes, len > 0) always ends in a NUL. */
struct bkd_line {
	char *buf;
	size_t len;
	size_t n;
};

void bkd_line_ch(struct bkd_line *l, char c);
void bkd_line_str(struct bkd_line *l, const char *s);
/* v in decimal, at least min_digits wide with leading zeros. */
void bkd_line_u64(struct bkd_line *l, uint64_t v, int min_digits);
/* v rounded to decimals (0..9) places, as "-12.0340"; v must be finite
 * and |v| * 10^decimals within 2^63. */
void bkd_line_fixed(struct bkd_line *l, double v, int decimals);

#endif
