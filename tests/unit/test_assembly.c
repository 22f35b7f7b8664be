/* SPDX-License-Identifier: MIT */
/*
 * test_assembly.c - exact assembly and the inverse kinematics: a round
 * trip over 1,000 random poses inside the strokes, lengths that cannot
 * assemble refused, the clamped solve at a toggle, and the stroke check.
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
#include "bucketd/machine.h"
#include "support_trace.h"

static struct bkd_linkage m;

static int setup(void **state)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&cfg);
	return machine_from_config(&cfg, &m, err, sizeof(err));
}

static void test_pin_pose(void **state)
{
	double th[BKD_NTH];

	(void)state;
	assert_int_equal(assembly_solve(&m, m.nominal.dv, th), 0);
	for (int i = 0; i < BKD_NTH; i++)
		assert_close(linkage_wrap(th[i] - m.theta_pin[i]), 0.0, 1e-12);
}

/*
 * Angles drawn uniformly over the box the stroke corners span; those the
 * inverse puts inside the strokes and the closure are kept until 1,000.
 * angles -> lengths -> assembly -> angles must agree to 1e-9 rad, every
 * tracked angle too, with |C| < 1e-10.
 */
static void test_round_trip(void **state)
{
	double lo[3] = { 1e9, 1e9, 1e9 }, hi[3] = { -1e9, -1e9, -1e9 };
	struct trace_rng r;
	int kept = 0, tries = 0;
	double worst = 0.0;

	(void)state;
	trace_rng_seed(&r, 11);
	/* the angle ranges: poses on a grid over the strokes */
	for (int a = 0; a <= 8; a++)
		for (int b = 0; b <= 8; b++)
			for (int c = 0; c <= 8; c++) {
				double f[3] = { a / 8.0, b / 8.0, c / 8.0 }, q[3];

				if (trace_pose_at_strokes(&m, f, q))
					continue;
				for (int i = 0; i < 3; i++) {
					lo[i] = fmin(lo[i], q[i]);
					hi[i] = fmax(hi[i], q[i]);
				}
			}
	while (kept < 1000) {
		double q[3], dv[3], th_inv[BKD_NTH], th[BKD_NTH];
		struct bkd_params p = m.nominal;
		struct bkd_pose pose;

		assert_true(++tries < 1000000);
		for (int i = 0; i < 3; i++)
			q[i] = lo[i] + trace_rng_uniform(&r) * (hi[i] - lo[i]);
		if (assembly_inverse(&m, q[0], q[1], q[2], dv, th_inv) ||
		    !assembly_in_stroke(&m, dv, 0.0))
			continue;
		kept++;
		if (assembly_solve(&m, dv, th))
			fail_msg("pose %.6f %.6f %.6f (lengths %.6f %.6f %.6f) did not assemble",
				 q[0], q[1], q[2], dv[0], dv[1], dv[2]);
		memcpy(p.dv, dv, sizeof(dv));
		assert_true(linkage_residual(&p, th) < BKD_ASSEMBLY_TOL);
		linkage_pose(&m, &p, th, &pose);
		assert_close(linkage_wrap(pose.boom_angle - q[0]), 0.0, 1e-9);
		assert_close(linkage_wrap(pose.stick_angle - q[1]), 0.0, 1e-9);
		assert_close(linkage_wrap(pose.bucket_angle - q[2]), 0.0, 1e-9);
		for (int i = 0; i < BKD_NTH; i++) {
			double e = fabs(linkage_wrap(th[i] - th_inv[i]));

			worst = fmax(worst, e);
			assert_close(e, 0.0, 1e-9);
		}
	}
	print_message("round trip: 1000 of %d draws inside the strokes, worst %.2e rad\n",
		      tries, worst);
}

/* Lengths the linkage cannot take: non-finite, non-positive, too long for
 * the boom, and a bucket cylinder short of its toggle. */
static void test_refused(void **state)
{
	double th[BKD_NTH], q[3], tog, dv[3], th_t[BKD_NTH];
	const double f[3] = { 0.5, 0.25, 0.5 };
	double bad[][3] = {
		{ NAN, 5.0, 4.5 },
		{ 7.0, INFINITY, 4.5 },
		{ 7.0, 5.0, -1.0 },
		{ 0.0, 5.0, 4.5 },
		{ 100.0, 5.0, 4.5 },
		{ 7.0, 100.0, 4.5 },
		{ 7.0, 5.0, 100.0 },
	};

	(void)state;
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		memset(th, 0, sizeof(th));
		assert_int_equal(assembly_solve(&m, bad[i], th), -1);
	}
	/* 1 mm short of the bucket toggle at a pose where it is in stroke */
	assert_int_equal(trace_pose_at_strokes(&m, f, q), 0);
	assert_int_equal(trace_bucket_toggle(&m, q[0], q[1], &tog), 0);
	/* At the toggle itself the closure's sign is a cross product of
	 * rounding noise (refused on x86-64, accepted on arm64): either
	 * answer is right there, but 1e-4 rad on the closure's side is a
	 * pose (try both sides) */
	{
		int rt = assembly_inverse(&m, q[0], q[1], tog, dv, NULL);

		assert_true(rt == 0 || rt == -1);
	}
	if (assembly_inverse(&m, q[0], q[1], tog - 1e-4, dv, th_t))
		assert_int_equal(assembly_inverse(&m, q[0], q[1], tog + 1e-4, dv, th_t), 0);
	assert_int_equal(assembly_solve(&m, dv, th), 0);
	{
		/* d15 at the toggle is an extremum: moving 1 mm past it either
		 * way, one side fails to assemble */
		double a[3] = { dv[0], dv[1], dv[2] - 1e-3 };
		double b[3] = { dv[0], dv[1], dv[2] + 1e-3 };
		int ra = assembly_solve(&m, a, th), rb = assembly_solve(&m, b, th);

		assert_true((ra == -1) != (rb == -1));
	}
}

/* Near the toggle: solve_near is exact where the loop closes and takes the
 * toggle pose (z14 parallel to z15) past it. */
static void test_solve_near(void **state)
{
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tog, dv[3], th[BKD_NTH], th2[BKD_NTH];
	struct bkd_params p = m.nominal;
	struct bkd_trig tr;
	int rc;

	(void)state;
	assert_int_equal(trace_pose_at_strokes(&m, f, q), 0);
	assert_int_equal(assembly_inverse(&m, q[0], q[1], q[2], dv, NULL), 0);
	assert_int_equal(assembly_solve(&m, dv, th), 0);
	assert_int_equal(assembly_solve_near(&m, dv, m.theta_pin, th2), 0);
	for (int i = 0; i < BKD_NTH; i++)
		assert_close(linkage_wrap(th[i] - th2[i]), 0.0, 1e-9);

	assert_int_equal(trace_bucket_toggle(&m, q[0], q[1], &tog), 0);
	for (int s = -1; s <= 1; s += 2) {
		if (assembly_inverse(&m, q[0], q[1], tog + s * 1e-4, dv, NULL) == 0)
			break;
	}
	assert_int_equal(assembly_solve(&m, dv, th), 0);
	/* the bucket cylinder 2 mm past the toggle, on the side that fails */
	for (int s = -1; s <= 1; s += 2) {
		double dd[3] = { dv[0], dv[1], dv[2] + s * 2e-3 };

		double th_x[BKD_NTH];

		if (assembly_solve(&m, dd, th_x) == 0)
			continue;
		rc = assembly_solve_near(&m, dd, m.theta_pin, th2);
		assert_int_equal(rc, 1);
		memcpy(p.dv, dd, sizeof(dd));
		linkage_trig(&p, th2, &tr);
		/* z14 parallel to z15 (the face shovel's vectors 13 and 14) */
		assert_close(tr.s[12] * tr.c[13] - tr.c[12] * tr.s[13], 0.0, 1e-9);
		/* boom and stick as the lengths say */
		for (int i = BKD_TH1; i <= BKD_TH10; i++)
			assert_close(linkage_wrap(th2[i] - th[i]), 0.0, 1e-9);
		return;
	}
	fail_msg("no side of the toggle fails to assemble");
}

/* solve_virtual past the toggle: the mirror image, outside the closure,
 * further past the further the length is past; exact where it closes. */
static void test_solve_virtual(void **state)
{
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tog, dv[3], th[BKD_NTH], tv[BKD_NTH], prev = 0.0;
	struct bkd_params p = m.nominal;
	int sign[BKD_LOOP_COUNT], side = 0;

	(void)state;
	assert_int_equal(trace_pose_at_strokes(&m, f, q), 0);
	assert_int_equal(trace_bucket_toggle(&m, q[0], q[1], &tog), 0);
	for (int s = -1; s <= 1 && !side; s += 2)
		if (assembly_inverse(&m, q[0], q[1], tog + s * 1e-4, dv, NULL) == 0)
			side = s;
	assert_int_not_equal(side, 0);
	assert_int_equal(assembly_solve(&m, dv, th), 0);
	assert_int_equal(assembly_solve_virtual(&m, dv, th, tv), 0);
	for (int i = 0; i < BKD_NTH; i++)
		assert_close(linkage_wrap(tv[i] - th[i]), 0.0, 1e-9);
	for (int s = -1; s <= 1; s += 2) {
		double dd[3] = { dv[0], dv[1], dv[2] + s * 1e-3 };

		if (assembly_solve(&m, dd, th) == 0)
			continue;
		for (int k = 1; k <= 4; k++) {
			double off;

			dd[2] = dv[2] + s * 1e-3 * k;
			assert_int_equal(assembly_solve_virtual(&m, dd, m.theta_pin, tv), 1);
			memcpy(p.dv, dd, sizeof(dd));
			linkage_closure(&p, tv, sign);
			assert_int_equal(sign[BKD_LOOP_BUCKET], -m.sign[BKD_LOOP_BUCKET]);
			assert_int_equal(sign[BKD_LOOP_STICK], m.sign[BKD_LOOP_STICK]);
			off = fabs(linkage_wrap(tv[BKD_TH14] + m.front.out[2].off - tog));
			assert_true(off > prev);
			prev = off;
		}
		return;
	}
	fail_msg("no side of the toggle fails to assemble");
}

/*
 * assembly_closure_margin() is positive exactly where assembly_inverse()
 * accepts, and there it is bit for bit the margin of the closure that
 * linkage_closure_cross_trig() gives for the state, over angles spread over a full turn each (both closures, off
 * the boom branch, the four-bar apart), and changes little between
 * nearby poses where it is a number (continuity, which the pull of the
 * undistorted stage interpolates on).
 */
static void test_closure_margin(void **state)
{
	struct trace_rng r;
	int in = 0, out = 0, inf = 0;

	(void)state;
	trace_rng_seed(&r, 13);
	for (int n = 0; n < 20000; n++) {
		double q[3], q2[3], dv[3], th[BKD_NTH], g, g2;

		for (int i = 0; i < 3; i++) {
			q[i] = (trace_rng_uniform(&r) - 0.5) * 2.0 * 3.14159;
			q2[i] = q[i] + 1e-7;
		}
		g = assembly_closure_margin(&m, q, NULL);
		if ((g > 0.0) != (assembly_inverse(&m, q[0], q[1], q[2], dv, th) == 0))
			fail_msg("(%g, %g, %g): margin %g, inverse disagrees", q[0], q[1], q[2], g);
		if (g > 0.0) {
			/* the same bits as the closure of the state's own trigonometry */
			struct bkd_params p = m.nominal;
			struct bkd_trig tr;
			double cross[BKD_LOOP_COUNT], gs = INFINITY;

			memcpy(p.dv, dv, sizeof(dv));
			linkage_trig(&p, th, &tr);
			linkage_closure_cross_trig(&tr, cross);
			for (int l = 0; l < m.front.nclosure; l++)
				gs = fmin(gs, m.sign[l] * cross[l]);
			assert_true(gs == g);
		}
		g2 = assembly_closure_margin(&m, q2, NULL);
		if (isfinite(g) && isfinite(g2))
			assert_true(fabs(g - g2) < 1e-5);
		in += g > 0.0;
		out += g <= 0.0 && isfinite(g);
		inf += !isfinite(g);
	}
	print_message("closure margin: %d inside, %d outside, %d not a number\n", in, out, inf);
	assert_true(in > 0 && out > 0 && inf > 0);
}

/*
 * assembly_length_slopes() against central differences of
 * assembly_inverse() (step 1e-4 rad: truncation ~1e-9 of the slopes, far
 * below the tolerances) at random poses of the closure; the dv it gives
 * are assembly_inverse()'s bit for bit, 0 is returned there and 1 at
 * poses of the other closure.
 */
static void test_length_slopes(void **state)
{
	const double h = 1e-4;
	struct trace_rng r;
	int in = 0, other = 0;

	(void)state;
	trace_rng_seed(&r, 17);
	for (int n = 0; n < 20000 && in < 500; n++) {
		double q[3], dv[3], sdv[3], dl[3], d2l[3];
		int rc;

		for (int i = 0; i < 3; i++)
			q[i] = (trace_rng_uniform(&r) - 0.5) * 2.0 * 3.14159;
		rc = assembly_length_slopes(&m, q, sdv, dl, d2l);
		if (assembly_inverse(&m, q[0], q[1], q[2], dv, NULL) != 0) {
			other += rc == 1;
			assert_true(rc != 0);
			continue;
		}
		assert_int_equal(rc, 0);
		assert_memory_equal(dv, sdv, sizeof(dv));
		for (int c = 0; c < 3; c++) {
			double qp[3], qm[3], lp[3], lm[3];

			memcpy(qp, q, sizeof(qp));
			memcpy(qm, q, sizeof(qm));
			qp[c] += h;
			qm[c] -= h;
			/* the stencil must stay in the closure */
			if (assembly_inverse(&m, qp[0], qp[1], qp[2], lp, NULL) != 0 ||
			    assembly_inverse(&m, qm[0], qm[1], qm[2], lm, NULL) != 0)
				break;
			assert_close(dl[c], (lp[c] - lm[c]) / (2.0 * h), 1e-6);
			assert_close(d2l[c], (lp[c] - 2.0 * dv[c] + lm[c]) / (h * h), 1e-3);
		}
		in++;
	}
	print_message("length slopes: %d poses of the closure, %d of the other\n", in, other);
	assert_int_equal(in, 500);
	assert_true(other > 0);
}

static void test_in_stroke(void **state)
{
	double dv[3] = { m.dv_min[0], m.dv_max[1], 0.5 * (m.dv_min[2] + m.dv_max[2]) };

	(void)state;
	assert_true(assembly_in_stroke(&m, dv, 0.0));
	dv[0] -= 1e-6;
	assert_false(assembly_in_stroke(&m, dv, 0.0));
	assert_true(assembly_in_stroke(&m, dv, 1e-5));
	dv[0] = m.dv_min[0];
	dv[1] += 1e-6;
	assert_false(assembly_in_stroke(&m, dv, 0.0));
	dv[1] = NAN;
	assert_false(assembly_in_stroke(&m, dv, 1.0));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_pin_pose),
		cmocka_unit_test(test_round_trip),
		cmocka_unit_test(test_refused),
		cmocka_unit_test(test_solve_near),
		cmocka_unit_test(test_solve_virtual),
		cmocka_unit_test(test_length_slopes),
		cmocka_unit_test(test_closure_margin),
		cmocka_unit_test(test_in_stroke),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
