/* SPDX-License-Identifier: MIT */
/*
 * test_smallest_sv.c - sigma, u and v of J from the smallest eigenpair of
 * J^T J (smallest_sv()) against the full SVD (dgesvd, smallest_sv_full()),
 * on the reference machine's real Jacobians: across the whole bucket
 * stroke and on a sweep into the bucket toggle, where sigma passes the
 * sigma_t of 0.15 on its way to 0 and the squaring in J^T J would hurt
 * first; and on a J made singular by hand, where the full SVD must take
 * over.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/assembly.h"
#include "bucketd/linkage.h"
#include "bucketd/smallest_sv.h"
#include "support_trace.h"

#define N BKD_NTH

/*
 * Bounds on the differences from dgesvd. Both routes are backward stable
 * to about eps |J| (|J| is about 6 here), so sigma agrees to a few 1e-15
 * absolute. v is as well determined as the gap between the two smallest
 * singular values allows, and u = J v / sigma adds |J| / sigma to that:
 * reference LAPACK gives up to about 1e-12 rad at sigma 0.04. The bounds
 * are far below anything the tracker's linearisation can notice, and far
 * below the 1e-8 relative that sqrt of J^T J's eigenvalue would cost
 * sigma near 0.01.
 */
#define SIGMA_ABS_TOL 1e-13
#define ANGLE_TOL 1e-10

/* The angle between two unit vectors, sign-blind: 2 asin(|a -+ b| / 2),
 * which unlike acos(|a.b|) resolves angles below 1e-8. */
static double angle(const double a[N], const double b[N])
{
	double dot = 0.0, d2 = 0.0;

	for (int i = 0; i < N; i++)
		dot += a[i] * b[i];
	for (int i = 0; i < N; i++) {
		double d = a[i] - (dot < 0.0 ? -b[i] : b[i]);

		d2 += d * d;
	}
	return 2.0 * asin(fmin(1.0, sqrt(d2) / 2.0));
}

struct worst {
	double sigma_err, u_ang, v_ang, resid, min_sigma;
	int n;
};

/* Compare both routes on J; keep the worst differences. */
static void compare(struct bkd_smallest_sv *sv, const double j[N * N], struct worst *w)
{
	double s1, u1[N], v1[N], s2, u2[N], v2[N], s3, r2 = 0.0;

	assert_int_equal(smallest_sv(sv, j, true, &s1, u1, v1), 0);
	assert_int_equal(smallest_sv_full(sv, j, true, &s2, u2, v2), 0);
	/* values only gives the same sigma as with vectors (bit for bit,
	 * except where the full SVD takes over: dgesvd without vectors
	 * rounds differently) */
	assert_int_equal(smallest_sv(sv, j, false, &s3, NULL, NULL), 0);
	assert_true(fabs(s3 - s1) <= SIGMA_ABS_TOL);
	/* J v = sigma u */
	for (int r = 0; r < N; r++) {
		double acc = -s1 * u1[r];

		for (int c = 0; c < N; c++)
			acc += j[r + N * c] * v1[c];
		r2 += acc * acc;
	}
	w->sigma_err = fmax(w->sigma_err, fabs(s1 - s2));
	w->u_ang = fmax(w->u_ang, angle(u1, u2));
	w->v_ang = fmax(w->v_ang, angle(v1, v2));
	w->resid = fmax(w->resid, sqrt(r2));
	w->min_sigma = fmin(w->min_sigma, s2);
	w->n++;
}

static void check(const char *what, const struct worst *w)
{
	print_message("%s: %d Jacobians, min sigma %.3g: |dsigma| %.1e, angle u %.1e, "
		      "angle v %.1e, |J v - sigma u| %.1e\n", what, w->n, w->min_sigma,
		      w->sigma_err, w->u_ang, w->v_ang, w->resid);
	assert_true(w->sigma_err <= SIGMA_ABS_TOL);
	assert_true(w->u_ang <= ANGLE_TOL);
	assert_true(w->v_ang <= ANGLE_TOL);
	assert_true(w->resid <= SIGMA_ABS_TOL);
}

static void setup_model(struct bkd_linkage *m, struct bkd_smallest_sv *sv)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	config_defaults(&cfg);
	assert_int_equal(linkage_from_config(&cfg, m, err, sizeof(err)), 0);
	assert_int_equal(assembly_prepare(m, err, sizeof(err)), 0);
	assert_int_equal(smallest_sv_init(sv, err, sizeof(err)), 0);
}

/* The whole bucket stroke at three boom and stick positions. */
static void test_over_the_strokes(void **state)
{
	static struct bkd_smallest_sv sv;
	struct bkd_linkage m;
	struct worst w = { 0, 0, 0, 0, 1e9, 0 };

	(void)state;
	setup_model(&m, &sv);
	for (int b = 0; b < 3; b++)
		for (int s = 0; s < 3; s++)
			for (int i = 0; i <= 100; i++) {
				struct bkd_params p = m.nominal;
				double th[N], j[N * N];

				for (int c = 0; c < 2; c++)
					p.dv[c] = m.dv_min[c] + (m.dv_max[c] - m.dv_min[c]) *
						  (0.1 + 0.4 * (c ? s : b)) ;
				p.dv[2] = m.dv_min[2] + (m.dv_max[2] - m.dv_min[2]) * i / 100.0;
				if (assembly_solve(&m, p.dv, th))
					continue;
				linkage_jacobian(&p, th, j);
				compare(&sv, j, &w);
			}
	check("over the strokes", &w);
	assert_true(w.n > 300);
}

/* Into the bucket toggle: the bucket angle stepped towards the toggle
 * angle the geometry gives, down to 1e-6 rad from it, so sigma sweeps
 * through sigma_t (0.15) to well under 0.01. */
static void test_into_the_toggle(void **state)
{
	static struct bkd_smallest_sv sv;
	struct bkd_linkage m;
	struct worst w = { 0, 0, 0, 0, 1e9, 0 };
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tg;
	int side = 0, passed_sigma_t = 0;

	(void)state;
	setup_model(&m, &sv);
	assert_int_equal(trace_pose_at_strokes(&m, f, q), 0);
	assert_int_equal(trace_bucket_toggle(&m, q[0], q[1], &tg), 0);
	/* the side of the toggle the closure lives on */
	for (int s = -1; s <= 1 && !side; s += 2) {
		double dv[BKD_NDV];

		if (assembly_inverse(&m, q[0], q[1], tg + s * 1e-4, dv, NULL) == 0)
			side = s;
	}
	assert_true(side != 0);
	for (int i = 0; i <= 60; i++) {
		/* 0.5 rad from the toggle down to 1e-6 rad, geometrically */
		double off = 0.5 * pow(1e-6 / 0.5, i / 60.0);
		struct bkd_params p = m.nominal;
		double th[N], j[N * N], s;

		if (assembly_inverse(&m, q[0], q[1], tg + side * off, p.dv, NULL))
			continue;
		if (assembly_solve(&m, p.dv, th))
			continue;
		linkage_jacobian(&p, th, j);
		compare(&sv, j, &w);
		assert_int_equal(smallest_sv_full(&sv, j, false, &s, NULL, NULL), 0);
		if (s < 0.15)
			passed_sigma_t++;
	}
	check("into the bucket toggle", &w);
	/* the sweep must cover the region where Algorithm 3 works */
	assert_true(passed_sigma_t >= 10);
	assert_true(w.min_sigma < 0.01);
}

/*
 * J with its smallest singular value replaced by tiny values, down to 0:
 * below the floor smallest_sv() must hand over to the full SVD, so it
 * agrees with dgesvd exactly, and it never fails or returns non-finite
 * numbers.
 */
static void test_near_zero_sigma(void **state)
{
	static struct bkd_smallest_sv sv;
	struct bkd_linkage m;
	double j[N * N], s0, u0[N], v0[N];
	const double target[] = { 1e-2, 1e-3, 1e-5, 1e-8, 1e-12, 0.0 };

	(void)state;
	setup_model(&m, &sv);
	linkage_jacobian(&m.nominal, m.theta_pin, j);
	assert_int_equal(smallest_sv_full(&sv, j, true, &s0, u0, v0), 0);
	for (size_t k = 0; k < sizeof(target) / sizeof(target[0]); k++) {
		double jk[N * N], s1, u1[N], v1[N], s2, u2[N], v2[N];

		/* J + (target - sigma) u v^T has sigma = target, same u, v */
		for (int c = 0; c < N; c++)
			for (int r = 0; r < N; r++)
				jk[r + N * c] = j[r + N * c] + (target[k] - s0) * u0[r] * v0[c];
		assert_int_equal(smallest_sv(&sv, jk, true, &s1, u1, v1), 0);
		assert_int_equal(smallest_sv_full(&sv, jk, true, &s2, u2, v2), 0);
		assert_true(isfinite(s1) && s1 >= 0.0);
		assert_true(fabs(s1 - s2) <= SIGMA_ABS_TOL);
		assert_true(angle(v1, v2) <= ANGLE_TOL);
		if (target[k] >= 1e-3) {
			assert_true(angle(u1, u2) <= ANGLE_TOL);
		} else {
			/* the full SVD's own answer, bit for bit */
			assert_true(s1 == s2);
			assert_memory_equal(u1, u2, sizeof(u1));
			assert_memory_equal(v1, v2, sizeof(v1));
		}
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_over_the_strokes),
		cmocka_unit_test(test_into_the_toggle),
		cmocka_unit_test(test_near_zero_sigma),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
