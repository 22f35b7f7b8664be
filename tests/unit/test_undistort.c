/* SPDX-License-Identifier: MIT */
/*
 * test_undistort.c - the undistorted output stage (src/undistort.c) on
 * its own, for the paths the tracker's traces do not take: lengths no
 * pose of the geometry has, a smoothed pose that misses the lengths by
 * more than residual_limit, the fresh start after undistort_break(), and
 * the filter's start from the line through the history.
 * The tracker's side of a refusal (the flag, the break) is
 * test_tracker.c's test_unresolved_never_valid_off_limit.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/assembly.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"
#include "bucketd/undistort.h"
#include "support_trace.h"

#define RATE_HZ 200.0
#define NOISE_SD 0.0002 /* m */
#define WINDOW 16
#define ACCEL_PSD 3.0   /* the [tracker] motion_noise default */
#define LENGTH_NOISE 0.0002

static struct bkd_linkage m;
static struct bkd_undistort u;
static double q0[3], dv0[BKD_NDV], th0[BKD_NTH];

static int setup(void **state)
{
	const double f[3] = { 0.5, 0.25, 0.5 };
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&cfg);
	if (machine_from_config(&cfg, &m, err, sizeof(err)) != 0 ||
	    trace_pose_at_strokes(&m, f, q0) != 0 ||
	    assembly_inverse(&m, q0[0], q0[1], q0[2], dv0, NULL) != 0 ||
	    assembly_solve(&m, dv0, th0) != 0)
		return -1;
	return 0;
}

/* dv0 with Gaussian noise of NOISE_SD on each length. */
static void noisy(struct trace_rng *r, double dv[BKD_NDV])
{
	for (int k = 0; k < BKD_NDV; k++)
		dv[k] = dv0[k] + NOISE_SD * trace_rng_gauss(r);
}

/* The exact pose of the geometry for the lengths dv. */
static void exact_pose(const double dv[BKD_NDV], struct bkd_pose *pose)
{
	struct bkd_params p = m.nominal;
	double th[BKD_NTH];

	assert_int_equal(assembly_solve(&m, dv, th), 0);
	memcpy(p.dv, dv, sizeof(p.dv));
	linkage_pose(&m, &p, th, pose);
}

/* Lengths that are no pose at all (not finite; a bucket cylinder 5 m
 * longer than any pose has): refused, whatever the limit. */
static void test_refuses_lengths_of_no_pose(void **state)
{
	const double bad[][BKD_NDV] = {
		{ NAN, 0.0, 0.0 },
		{ 0.0, 0.0, 5.0 },
	};
	struct bkd_pose pose;

	(void)state;
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		double dv[BKD_NDV];

		for (int k = 0; k < BKD_NDV; k++)
			dv[k] = dv0[k] + bad[i][k];
		undistort_init(&u, WINDOW, 1.0 / RATE_HZ, ACCEL_PSD, LENGTH_NOISE);
		assert_int_equal(undistort_step(&u, &m, dv, th0, NULL, 1.0, &pose), -1);
	}
}

/*
 * The reported pose must explain the lengths to within residual_limit:
 * the same noisy samples in the closure are all resolved with a limit of
 * 1 mm (the smoothed pose is within a fraction of one), and refused
 * from the second sample on with 1e-7 m (the first is the sample's own
 * exact pose; every later one is smoothed away from its sample's).
 */
static void test_refuses_a_smoothed_pose_off_the_lengths(void **state)
{
	const double limits[2] = { 1e-3, 1e-7 };

	(void)state;
	for (int l = 0; l < 2; l++) {
		struct trace_rng r;
		int refused = 0;

		trace_rng_seed(&r, 23);
		undistort_init(&u, WINDOW, 1.0 / RATE_HZ, ACCEL_PSD, LENGTH_NOISE);
		for (int i = 0; i < 30; i++) {
			struct bkd_pose pose;
			double dv[BKD_NDV];
			int rc;

			noisy(&r, dv);
			rc = undistort_step(&u, &m, dv, th0, NULL, limits[l], &pose);
			assert_true(rc == 0 || rc == -1);
			if (i == 0)
				assert_int_equal(rc, 0);
			refused += rc != 0;
		}
		print_message("residual_limit %g m: %d of 30 refused\n", limits[l], refused);
		assert_int_equal(refused, l == 0 ? 0 : 29);
	}
}

/*
 * After undistort_break() the stage starts afresh: the next output is
 * that sample's own exact pose (a filter started from one sample), where
 * without the break the filter would carry on from the samples before it
 * and report a pose smoothed away from the sample's.
 */
static void test_break_starts_afresh(void **state)
{
	struct trace_rng r;
	struct bkd_pose pose, want;
	double dv[BKD_NDV], dev[2];

	(void)state;
	for (int brk = 0; brk < 2; brk++) {
		trace_rng_seed(&r, 29);
		undistort_init(&u, WINDOW, 1.0 / RATE_HZ, ACCEL_PSD, LENGTH_NOISE);
		for (int i = 0; i < 20; i++) {
			noisy(&r, dv);
			assert_int_equal(undistort_step(&u, &m, dv, th0, NULL, 1e-3, &pose), 0);
		}
		if (brk) {
			undistort_break(&u);
			assert_int_equal(u.n, 0);
			assert_false(u.filtering);
		}
		noisy(&r, dv);
		assert_int_equal(undistort_step(&u, &m, dv, th0, NULL, 1e-3, &pose), 0);
		exact_pose(dv, &want);
		dev[brk] = fmax(fabs(linkage_wrap(pose.boom_angle - want.boom_angle)),
				fmax(fabs(linkage_wrap(pose.stick_angle - want.stick_angle)),
				     fabs(linkage_wrap(pose.bucket_angle - want.bucket_angle))));
	}
	print_message("output - the sample's exact pose: %.2e rad carried on, %.2e rad after "
		      "a break\n", dev[0], dev[1]);
	assert_true(dev[1] < 1e-9);
	assert_true(dev[0] > 1e-5);
}

/*
 * The filter starts from the line through the history (filter_start()):
 * the angles and their rate. Exact samples of the bucket turning at a
 * steady rate (the angles linear in time), first as exact poses
 * (undistort_push_exact()), then through the stage: every output is the
 * sample's own pose, since the line, and the filter's prediction from
 * it, are exact on such a motion. A filter started without the line's
 * rate lags behind by a share of each sample's motion.
 */
static void test_filter_starts_with_the_lines_rate(void **state)
{
	const double rate = 0.2; /* rad/s of the bucket */
	double worst = 0.0;

	(void)state;
	undistort_init(&u, WINDOW, 1.0 / RATE_HZ, ACCEL_PSD, LENGTH_NOISE);
	for (int i = -WINDOW; i < 20; i++) {
		double q[3] = { q0[0], q0[1], q0[2] + rate * i / RATE_HZ }, dv[BKD_NDV];
		struct bkd_pose pose, want;

		assert_int_equal(assembly_inverse(&m, q[0], q[1], q[2], dv, NULL), 0);
		exact_pose(dv, &want);
		if (i < 0) {
			undistort_push_exact(&u, &want);
			continue;
		}
		assert_int_equal(undistort_step(&u, &m, dv, th0, NULL, 1e-3, &pose), 0);
		worst = fmax(worst, fabs(linkage_wrap(pose.bucket_angle - want.bucket_angle)));
	}
	print_message("steady turn: worst output - sample %.2e rad (one sample's motion "
		      "%.2e rad)\n", worst, rate / RATE_HZ);
	assert_true(worst < 1e-6 * rate / RATE_HZ);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_refuses_lengths_of_no_pose),
		cmocka_unit_test(test_refuses_a_smoothed_pose_off_the_lengths),
		cmocka_unit_test(test_break_starts_afresh),
		cmocka_unit_test(test_filter_starts_with_the_lines_rate),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
