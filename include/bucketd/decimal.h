/* SPDX-License-Identifier: MIT */
/*
 * decimal.h - unsigned integers in decimal, without printf: the one
 * formatter of the replay's timestamps (candump.c) and the frame
 * renderings (frames.c). A leaf: no I/O, no state.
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

#endif
