/* SPDX-License-Identifier: MIT */
/*
 * test_calibrate.c - the calibration fit: the pins at given strokes, an
 * exact recovery from a survey without noise, the prior's behaviour for
 * what a survey cannot see, the standardised residual against a leverage
 * measured without the hat matrix, and the refusals of calib_check().
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/calibrate.h"
#include "support_trace.h"

static struct bkd_cal_problem pb;
static struct bkd_cal_result res;

/* The reference machine with every pin but a moved by up to err (a random
 * direction, 0.5..1 of err) and every retracted length by +-(0.5..1) err. */
static void perturb(struct bkd_config *cfg, double err, uint64_t seed)
{
	struct trace_rng r;

	trace_rng_seed(&r, seed);
	for (int p = BKD_PIN_B; p < BKD_PIN_COUNT; p++) {
		double a = 2.0 * 3.14159265358979323846 * trace_rng_uniform(&r);
		double d = err * (0.5 + 0.5 * trace_rng_uniform(&r));

		cfg->pin[p][0] += d * cos(a);
		cfg->pin[p][1] += d * sin(a);
	}
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		cfg->retracted[c] += (trace_rng_uniform(&r) < 0.5 ? -1 : 1) * err *
				     (0.5 + 0.5 * trace_rng_uniform(&r));
}

/* Random strokes within lo..lo + span of each stroke at which truth
 * assembles. */
static void draw_box(const struct bkd_config *truth, struct trace_rng *r, double lo,
		     double span, double s[BKD_CYL_COUNT])
{
	double pins[BKD_PIN_COUNT][2];

	do {
		for (int c = 0; c < BKD_CYL_COUNT; c++)
			s[c] = truth->stroke[c] * (lo + span * trace_rng_uniform(r));
	} while (calib_pins_at(truth, s, pins, NULL, 0) != 0);
}

/* Random strokes within 5..95 % of each stroke at which truth assembles. */
static void draw_strokes(const struct bkd_config *truth, struct trace_rng *r,
			 double s[BKD_CYL_COUNT])
{
	draw_box(truth, r, 0.05, 0.9, s);
}

/* A survey of truth: npose random poses, the points in `which` at each,
 * without noise. */
static void survey(const struct bkd_config *nominal, const struct bkd_config *truth,
		   int npose, const char *which, uint64_t seed)
{
	static const char names[] = "abcdefghijklt";
	struct trace_rng r;
	double pins[BKD_PIN_COUNT][2];

	memset(&pb, 0, sizeof(pb));
	pb.nominal = *nominal;
	pb.survey_sd = 0.002;
	pb.pin_tol = 0.005;
	pb.zero_tol = 0.005;
	pb.min_poses = 8;
	pb.min_spread = 0.5;
	trace_rng_seed(&r, seed);
	for (int i = 0; i < npose; i++) {
		draw_strokes(truth, &r, pb.stroke[i]);
		assert_int_equal(calib_pins_at(truth, pb.stroke[i], pins, NULL, 0), 0);
		for (const char *w = which; *w; w++) {
			struct bkd_cal_point *q = &pb.point[pb.npoint++];

			q->pose = i;
			q->pin = (enum bkd_pin)(strchr(names, *w) - names);
			q->x = pins[q->pin][0];
			q->y = pins[q->pin][1];
		}
	}
	pb.npose = npose;
}

/* Largest distance between each pin of a and of b over n fresh poses
 * (one pass for every pin: each pose builds both models once). */
static void worst_pins_n(const struct bkd_config *a, const struct bkd_config *b,
			 uint64_t seed, int n_poses, double worst[BKD_PIN_COUNT])
{
	struct trace_rng r;
	double s[BKD_CYL_COUNT], pa[BKD_PIN_COUNT][2], pbn[BKD_PIN_COUNT][2];

	trace_rng_seed(&r, seed);
	for (int p = 0; p < BKD_PIN_COUNT; p++)
		worst[p] = 0.0;
	for (int n = 0; n < n_poses; n++) {
		draw_strokes(b, &r, s);
		if (calib_pins_at(a, s, pa, NULL, 0) != 0)
			continue;
		assert_int_equal(calib_pins_at(b, s, pbn, NULL, 0), 0);
		for (int p = 0; p < BKD_PIN_COUNT; p++)
			worst[p] = fmax(worst[p], hypot(pa[p][0] - pbn[p][0], pa[p][1] - pbn[p][1]));
	}
}

static void worst_pins(const struct bkd_config *a, const struct bkd_config *b,
		       uint64_t seed, double worst[BKD_PIN_COUNT])
{
	worst_pins_n(a, b, seed, 200, worst);
}

static void test_pins_at_pin_pose(void **state)
{
	struct bkd_config cfg;
	double s[BKD_CYL_COUNT], pins[BKD_PIN_COUNT][2];
	static const int ends[BKD_CYL_COUNT][2] = {
		{ BKD_PIN_C, BKD_PIN_E }, { BKD_PIN_D, BKD_PIN_J }, { BKD_PIN_H, BKD_PIN_L } };

	(void)state;
	config_defaults(&cfg);
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		s[c] = hypot(cfg.pin[ends[c][1]][0] - cfg.pin[ends[c][0]][0],
			     cfg.pin[ends[c][1]][1] - cfg.pin[ends[c][0]][1]) - cfg.retracted[c];
	assert_int_equal(calib_pins_at(&cfg, s, pins, NULL, 0), 0);
	for (int p = 0; p < BKD_PIN_COUNT; p++) {
		assert_close(pins[p][0], cfg.pin[p][0], 1e-9);
		assert_close(pins[p][1], cfg.pin[p][1], 1e-9);
	}
}

/*
 * Every pin surveyed at 12 poses of a machine 5 mm off, without noise:
 * the fit reproduces every pin at 200 poses it never saw to a micrometre
 * and the three sensor zeros exactly (a cylinder's end pins give its
 * length). The pins of the pin pose themselves are not compared: any pose
 * of the same machine describes it (see the next test).
 */
static void test_exact_recovery_all_pins(void **state)
{
	struct bkd_config nominal, truth;
	char err[BKD_ERR_MAX];
	double worst[BKD_PIN_COUNT];

	(void)state;
	config_defaults(&nominal);
	truth = nominal;
	perturb(&truth, 0.005, 1);
	survey(&nominal, &truth, 12, "bcdefghijklt", 2);
	pb.survey_sd = 1e-6;
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
	assert_true(res.rms < 1e-8);
	worst_pins(&res.fitted, &truth, 3, worst);
	for (int p = BKD_PIN_B; p < BKD_PIN_COUNT; p++)
		assert_true(worst[p] < 1e-6);
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		assert_close(res.fitted.retracted[c], truth.retracted[c], 1e-7);
		assert_true(fabs(truth.retracted[c] - nominal.retracted[c]) > 2e-3);
	}
}

/* The tip alone at 20 poses, without noise: the tip everywhere in the
 * poses' range comes back to a fraction of a millimetre, where the
 * nominal file is centimetres off. */
static void test_exact_recovery_tip(void **state)
{
	struct bkd_config nominal, truth;
	char err[BKD_ERR_MAX];
	double worst[BKD_PIN_COUNT];

	(void)state;
	config_defaults(&nominal);
	truth = nominal;
	perturb(&truth, 0.005, 4);
	survey(&nominal, &truth, 20, "t", 5);
	pb.survey_sd = 1e-5;
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
	assert_true(res.rms < 1e-5);
	/* the nominal file's centimetres show at a few poses */
	worst_pins_n(&nominal, &truth, 6, 20, worst);
	assert_true(worst[BKD_PIN_T] > 0.01);
	worst_pins(&res.fitted, &truth, 6, worst);
	assert_true(worst[BKD_PIN_T] < 3e-4);
}

/*
 * What a survey cannot see, the prior keeps. The same machine described
 * at another pose (its pins moved by centimetres along the linkage's own
 * motion) gives exactly the nominal machine's survey: the fit must stay at
 * the nominal values, and the directions it cannot see keep the prior's
 * standard deviation, so they scale with the tolerance; a parameter the
 * survey does fix (fixed, if not -1: the shovel's bucket zero) does not.
 */
static void prior_keeps_the_unseen(const struct bkd_config *front,
				   const double s[BKD_CYL_COUNT], int fixed)
{
	struct bkd_config nominal = *front, moved;
	double pins[BKD_PIN_COUNT][2];
	double sd5[BKD_CAL_NPAR], moved_by = 0.0;
	char err[BKD_ERR_MAX];
	int und = 0;

	moved = nominal;
	assert_int_equal(calib_pins_at(&nominal, s, pins, NULL, 0), 0);
	memcpy(moved.pin, pins, sizeof(pins));
	for (int p = 0; p < BKD_PIN_COUNT; p++)
		if (config_pin_used(&nominal, (enum bkd_pin)p))
			moved_by = fmax(moved_by, hypot(pins[p][0] - nominal.pin[p][0],
							pins[p][1] - nominal.pin[p][1]));
	assert_true(moved_by > 0.1);
	survey(&nominal, &moved, 20, "t", 7);
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		assert_close(res.par[j], res.nominal[j], 1e-6);
		assert_true(res.sd[j] <= res.prior_sd[j] * (1.0 + 1e-9));
		sd5[j] = res.sd[j];
		und += calib_par_used(&nominal, j) &&
		       res.sd[j] > BKD_CAL_UNDETERMINED * res.prior_sd[j];
	}
	print_message("%d parameters not determined\n", und);
	assert_true(und >= 1);
	pb.pin_tol = pb.zero_tol = 0.05;
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		assert_close(res.par[j], res.nominal[j], 1e-6);
		if (sd5[j] > BKD_CAL_UNDETERMINED * 0.005)
			assert_true(res.sd[j] > 5.0 * sd5[j]);
	}
	if (fixed >= 0)
		assert_true(res.sd[fixed] < 2.0 * sd5[fixed]);
}

static void test_prior_keeps_the_unseen(void **state)
{
	struct bkd_config nominal;
	const double s[BKD_CYL_COUNT] = { 0.6, 1.9, 0.9 };

	(void)state;
	config_defaults(&nominal);
	prior_keeps_the_unseen(&nominal, s, calib_zero_par(BKD_CYL_BUCKET));
}

/* The same for the backhoe: what it reports as not determined is what
 * its survey cannot see. Its tip alone fixes no parameter by itself:
 * with the prior loosened tenfold every sd grows (b.y least, 2.8 to
 * 8.7 mm), so none is held to its value. */
static void test_backhoe_prior_keeps_the_unseen(void **state)
{
	struct bkd_config nominal;
	const double s[BKD_CYL_COUNT] = { 1.5, 0.5, 1.2 };
	char err[BKD_ERR_MAX];

	(void)state;
	assert_int_equal(config_load("etc/reference-backhoe.ini", &nominal, err, sizeof(err)), 0);
	prior_keeps_the_unseen(&nominal, s, -1);
}

/* The backhoe (etc/reference-backhoe.ini): every pin it uses surveyed at
 * 12 poses of a machine 5 mm off, without noise, comes back as for the
 * shovel; its pin l is no parameter (kept, not reported), and a survey
 * point at l is refused. */
static void test_backhoe_recovery(void **state)
{
	struct bkd_config nominal, truth;
	char err[BKD_ERR_MAX];
	double worst[BKD_PIN_COUNT];

	(void)state;
	assert_int_equal(config_load("etc/reference-backhoe.ini", &nominal, err, sizeof(err)), 0);
	truth = nominal;
	perturb(&truth, 0.005, 11);
	survey(&nominal, &truth, 12, "bcdefghijkt", 12);
	pb.survey_sd = 1e-6;
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
	print_message("backhoe: rms %.2e m after %d iterations\n", res.rms, res.iterations);
	assert_true(res.rms < 1e-8);
	worst_pins(&res.fitted, &truth, 13, worst);
	for (int p = BKD_PIN_B; p < BKD_PIN_COUNT; p++)
		if (config_pin_used(&nominal, (enum bkd_pin)p))
			assert_true(worst[p] < 1e-6);
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		assert_close(res.fitted.retracted[c], truth.retracted[c], 1e-7);
	assert_false(calib_par_used(&nominal, calib_pin_par(BKD_PIN_L, 0)));
	assert_true(calib_par_used(&nominal, calib_pin_par(BKD_PIN_K, 1)));
	pb.point[0].pin = BKD_PIN_L;
	assert_int_equal(calib_check(&pb, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "not a pin of this front"));
}

/*
 * A survey the surveyor spreads over the whole stroke box (every stroke
 * end) of a backhoe 5 mm off, the tip with 2 mm noise, 20 poses: at the
 * box's corners the linkage's reach (a dead point of the bucket's
 * four-bar, a triangle at its stretch) is where the machine puts it, and
 * a few millimetres of pin error move it, so some surveys have a pose
 * that assembles on the machine but not on its nominal file. The first
 * two such surveys of a seeded family must calibrate (the fit starts on
 * the poses that assemble and takes that one in), to the tip accuracy
 * of those whose poses all assemble; a pose no geometry near the
 * nominal one assembles is refused, and named.
 */
static void box_survey(const struct bkd_config *nominal, const struct bkd_config *truth,
		       uint64_t seed)
{
	struct trace_rng r;
	double pins[BKD_PIN_COUNT][2];

	memset(&pb, 0, sizeof(pb));
	pb.nominal = *nominal;
	pb.survey_sd = 0.002;
	pb.pin_tol = pb.zero_tol = 0.005;
	pb.min_poses = 10;
	pb.min_spread = 0.4;
	trace_rng_seed(&r, seed);
	for (int i = 0; i < 20; i++) {
		struct bkd_cal_point *q = &pb.point[pb.npoint++];

		draw_box(truth, &r, 0.0, 1.0, pb.stroke[i]);
		assert_int_equal(calib_pins_at(truth, pb.stroke[i], pins, NULL, 0), 0);
		q->pose = i;
		q->pin = BKD_PIN_T;
		q->x = pins[BKD_PIN_T][0] + pb.survey_sd * trace_rng_gauss(&r);
		q->y = pins[BKD_PIN_T][1] + pb.survey_sd * trace_rng_gauss(&r);
	}
	pb.npose = 20;
}

/* The poses of pb that do not assemble on cfg. */
static int off_domain(const struct bkd_config *cfg, int *which)
{
	double pins[BKD_PIN_COUNT][2];
	int n = 0;

	for (int i = 0; i < pb.npose; i++)
		if (calib_pins_at(cfg, pb.stroke[i], pins, NULL, 0) != 0) {
			*which = i;
			n++;
		}
	return n;
}

static void test_backhoe_pose_off_the_nominal_domain(void **state)
{
	struct bkd_config nominal, truth;
	char err[BKD_ERR_MAX];
	double worst[BKD_PIN_COUNT];
	int found = 0, seed, which = -1;

	(void)state;
	assert_int_equal(config_load("etc/reference-backhoe.ini", &nominal, err, sizeof(err)), 0);
	for (seed = 1; seed <= 200 && found < 2; seed++) {
		truth = nominal;
		perturb(&truth, 0.005, 2400 + (uint64_t)seed);
		box_survey(&nominal, &truth, 2600 + (uint64_t)seed);
		if (off_domain(&nominal, &which) == 0)
			continue;
		found++;
		if (calib_fit(&pb, &res, err, sizeof(err)) != 0)
			fail_msg("seed %d: pose %d off the nominal domain: %s", seed, which, err);
		assert_int_equal(off_domain(&res.fitted, &which), 0);
		worst_pins(&res.fitted, &truth, 2800 + (uint64_t)seed, worst);
		print_message("seed %d: rms %.2f mm, variance factor %.2f, %d iterations; tip "
			      "off by %.2f mm at most in 5..95 %% of the strokes\n", seed,
			      1e3 * res.rms, res.variance_factor, res.iterations,
			      1e3 * worst[BKD_PIN_T]);
		assert_true(res.variance_factor < 1.5);
		assert_true(worst[BKD_PIN_T] < 0.005);
	}
	assert_int_equal(found, 2);
	/* beyond any reach: twice the bucket's stroke */
	pb.stroke[5][BKD_CYL_BUCKET] = 2.0 * nominal.stroke[BKD_CYL_BUCKET];
	assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), -1);
	assert_int_equal(res.bad_pose, 5);
	assert_non_null(strstr(err, "does not assemble on the nominal geometry nor"));
}

static void test_check_refuses(void **state)
{
	struct bkd_config nominal;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&nominal);
	survey(&nominal, &nominal, 10, "t", 8);
	assert_int_equal(calib_check(&pb, err, sizeof(err)), 0);
	pb.npose = 5;
	pb.npoint = 5;
	assert_int_equal(calib_check(&pb, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "too few poses: 5"));
	survey(&nominal, &nominal, 10, "t", 8);
	for (int i = 1; i < pb.npose; i++)
		memcpy(pb.stroke[i], pb.stroke[0], sizeof(pb.stroke[0]));
	pb.stroke[1][BKD_CYL_STICK] += 0.05;
	assert_int_equal(calib_check(&pb, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "poses bunched in one place: the boom cylinder"));
	survey(&nominal, &nominal, 10, "t", 8);
	pb.point[3].pin = BKD_PIN_A;
	assert_int_equal(calib_check(&pb, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "pin a is the frame's origin"));
}

/*
 * The standardised residual is the residual over its own standard
 * deviation, sd * sqrt(1 - h) with h the point's leverage. The leverage is
 * measured here without the fit's hat matrix: on an exact survey, moving
 * one surveyed coordinate by delta leaves (1 - h) delta of it in its own
 * residual (and h_xy delta in the other coordinate's). Pose 0's tip moved
 * in x, then in y, gives both rows' 1 - h; the fit's std_resid must be
 * the larger of the two rows' |r| / (sd sqrt(1 - h)).
 */
static void test_standardised_residual_by_leverage(void **state)
{
	const double delta = 0.0005;
	struct bkd_config nominal;
	char err[BKD_ERR_MAX];
	double rx[2], ry[2], one_minus_h[2], want, got;

	(void)state;
	config_defaults(&nominal);
	for (int k = 0; k < 2; k++) {
		survey(&nominal, &nominal, 10, "t", 9);
		if (k == 0)
			pb.point[0].x += delta;
		else
			pb.point[0].y += delta;
		assert_int_equal(calib_fit(&pb, &res, err, sizeof(err)), 0);
		rx[k] = res.resid[0][0];
		ry[k] = res.resid[0][1];
		if (k == 0)
			got = res.std_resid[0];
	}
	one_minus_h[0] = -rx[0] / delta;
	one_minus_h[1] = -ry[1] / delta;
	print_message("pose 0's tip: 1 - h = %.3f (x), %.3f (y)\n", one_minus_h[0], one_minus_h[1]);
	/* the leverage is far from 0 (else the term would not matter) and
	 * from 1 (else the residual would tell nothing) */
	for (int k = 0; k < 2; k++)
		assert_true(one_minus_h[k] > 0.05 && one_minus_h[k] < 0.8);
	want = fmax(fabs(rx[0]) / sqrt(one_minus_h[0]), fabs(ry[0]) / sqrt(one_minus_h[1])) /
	       pb.survey_sd;
	if (!(fabs(got - want) < 0.01 * want))
		fail_msg("std_resid %.4f, the residuals and leverages give %.4f", got, want);
}

static void test_names(void **state)
{
	char buf[32];

	(void)state;
	assert_string_equal(calib_par_name(calib_pin_par(BKD_PIN_B, 0), buf, sizeof(buf)), "b.x");
	assert_string_equal(calib_par_name(calib_pin_par(BKD_PIN_T, 1), buf, sizeof(buf)), "t.y");
	assert_string_equal(calib_par_name(calib_zero_par(BKD_CYL_STICK), buf, sizeof(buf)),
			    "stick_retracted");
	assert_int_equal(calib_zero_par(BKD_CYL_BUCKET), BKD_CAL_NPAR - 1);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_pins_at_pin_pose),
		cmocka_unit_test(test_exact_recovery_all_pins),
		cmocka_unit_test(test_exact_recovery_tip),
		cmocka_unit_test(test_prior_keeps_the_unseen),
		cmocka_unit_test(test_check_refuses),
		cmocka_unit_test(test_backhoe_recovery),
		cmocka_unit_test(test_backhoe_pose_off_the_nominal_domain),
		cmocka_unit_test(test_backhoe_prior_keeps_the_unseen),
		cmocka_unit_test(test_standardised_residual_by_leverage),
		cmocka_unit_test(test_names),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
