/* SPDX-License-Identifier: MIT */
/*
 * support_trace.h - deterministic synthetic traces for the core tests and
 * the benchmark: smooth angle keyframes -> cylinder lengths through the
 * inverse kinematics of a "truth" machine, seeded Gaussian noise and
 * quantisation, and a truth whose pins differ from the configuration.
 */
#ifndef BUCKETD_SUPPORT_TRACE_H
#define BUCKETD_SUPPORT_TRACE_H

#include <stddef.h>
#include <stdint.h>

#include "bucketd/assembly.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"

/* A seeded PRNG (splitmix64), so every run draws the same numbers. */
struct trace_rng {
	uint64_t s;
	int have_spare;
	double spare;
};

void trace_rng_seed(struct trace_rng *r, uint64_t seed);
double trace_rng_uniform(struct trace_rng *r);  /* [0, 1) */
double trace_rng_gauss(struct trace_rng *r);    /* N(0, 1) */

/* Round to a multiple of step (step <= 0: unchanged). */
double trace_quantise(double x, double step);

/* A keyframe: at time t (s) the boom, stick and bucket angles (rad). */
struct trace_key {
	double t;
	double q[3];
};

/*
 * Angles of the pose at stroke fractions f (0 = retracted, 1 = extended)
 * of machine m, by exact assembly. Returns 0, or -1 if it cannot assemble.
 */
int trace_pose_at_strokes(const struct bkd_linkage *m, const double f[3], double q[3]);

/*
 * The angles at time t: keyframes joined by quintic smoothstep segments
 * (zero velocity and acceleration at each key), held past the ends.
 */
void trace_angles_at(const struct trace_key *k, size_t n, double t, double q[3]);

/* One sample of a trace. */
struct trace_sample {
	double q[3];        /* true boom, stick, bucket angles */
	double tip[2];      /* true tooth tip */
	double dv_true[3];  /* true pin-to-pin lengths */
	double dv[3];       /* measured: with noise, quantised */
	double sigma;       /* sigma of the truth's J at the true pose */
};

/*
 * The sample at time t on machine truth: noise_sd (m, Gaussian, drawn from
 * r) then quantisation to quant (m) on every length. Returns 0, or -1 if
 * the pose does not assemble on the truth.
 */
int trace_sample_at(const struct bkd_linkage *truth, const struct trace_key *k,
		    size_t n, double t, double noise_sd, double quant,
		    struct trace_rng *r, struct trace_sample *s);

/* Smallest singular value of J of machine m at lengths dv (exact
 * assembly), or -1 if it cannot assemble. */
double trace_sigma(const struct bkd_linkage *m, const double dv[3]);

/* Move every pin but a (the frame origin) by a random vector of length at
 * most max_m, drawn from r. */
void trace_perturb_pins(struct bkd_config *cfg, double max_m, struct trace_rng *r);

/*
 * The bucket toggle (z14 parallel to z15) of machine m at the given boom
 * and stick angles, found from the geometry: the bucket angle at which l
 * lies on the line k-h on the boundary of the configured closure, with the
 * bucket cylinder inside its stroke. Returns 0, or -1 if there is none.
 */
int trace_bucket_toggle(const struct bkd_linkage *m, double boom, double stick,
			double *bucket);

/* A standard dig cycle of machine m, keys at stroke fractions well inside
 * the strokes and away from the toggles. Returns the key count (<= max). */
size_t trace_dig_cycle(const struct bkd_linkage *m, struct trace_key *k, size_t max);

/*
 * cmocka's assert_float_equal() compares floats; this compares doubles.
 * For test files that include cmocka.h.
 */
#define assert_close(a, b, tol)                                                  \
	do {                                                                     \
		double a_ = (a), b_ = (b);                                       \
		if (!(fabs(a_ - b_) <= (tol)))                                   \
			fail_msg("%s = %.17g, %s = %.17g, |diff| %.3g > %g", #a, \
				 a_, #b, b_, fabs(a_ - b_), (double)(tol));      \
	} while (0)

#endif
