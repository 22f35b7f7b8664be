/* SPDX-License-Identifier: MIT */
/*
 * fuzz_check.h - what every fuzz target asserts. A broken property aborts,
 * so libFuzzer keeps the input as a crash and it becomes a regression
 * input under tests/fuzz/regressions/.
 */
#ifndef BUCKETD_FUZZ_CHECK_H
#define BUCKETD_FUZZ_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bucketd/tracker.h"

#define FUZZ_FAIL(...) do { \
	fprintf(stderr, "%s:%d: property broken: ", __FILE__, __LINE__); \
	fprintf(stderr, __VA_ARGS__); \
	fputc('\n', stderr); \
	abort(); \
} while (0)

#define FUZZ_CHECK(cond, ...) do { if (!(cond)) FUZZ_FAIL(__VA_ARGS__); } while (0)

/* tracker.h: "Always fills out with finite numbers". */
static inline void fuzz_check_estimate(const struct bkd_estimate *e, const char *where)
{
	const double v[] = { e->boom_angle, e->stick_angle, e->bucket_angle, e->tip_x,
			     e->tip_y, e->sigma, e->residual, e->deformation };
	const char *name[] = { "boom_angle", "stick_angle", "bucket_angle", "tip_x",
			       "tip_y", "sigma", "residual", "deformation" };

	for (size_t i = 0; i < sizeof(v) / sizeof(v[0]); i++)
		FUZZ_CHECK(isfinite(v[i]), "%s: estimate %s = %g (flags 0x%x)", where, name[i],
			   v[i], (unsigned)e->flags);
}

#endif
