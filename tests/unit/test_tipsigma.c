/* SPDX-License-Identifier: MIT */
/*
 * test_tipsigma.c - the tip's uncertainty (tipsigma.h) against a direct
 * computation: the Jacobian against finite differences of the tip of
 * linkage_pose_from_angles(), the larger eigenvalue against the
 * characteristic polynomial and a scan over directions, and the tracker's
 * TipSigma on an exact pose against a Monte Carlo of length noise.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/assembly.h"
#include "bucketd/calibrate.h"
#include "bucketd/config.h"
#include "bucketd/geomcov.h"
#include "bucketd/machine.h"
#include "bucketd/tipsigma.h"
#include "bucketd/tracker.h"

#define PI_ 3.14159265358979323846

static void test_jacobian_is_the_tip_derivative(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	char err[BKD_ERR_MAX];
	const double q[3] = { 0.6, -0.4, -1.9 }, h = 1e-6;
	double len[3], jq[2][3];

	(void)state;
	config_defaults(&cfg);
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), 0);
	for (int o = 0; o < 3; o++)
		len[o] = linkage_output_len(&m, o);
	tipsigma_jacobian(len, q, jq);
	for (int i = 0; i < 3; i++) {
		double qp[3], qm[3];
		struct bkd_pose pp, pm;

		memcpy(qp, q, sizeof(qp));
		memcpy(qm, q, sizeof(qm));
		qp[i] += h;
		qm[i] -= h;
		linkage_pose_from_angles(&m, qp, &pp);
		linkage_pose_from_angles(&m, qm, &pm);
		assert_true(fabs((pp.tip_x - pm.tip_x) / (2 * h) - jq[0][i]) < 1e-6);
		assert_true(fabs((pp.tip_y - pm.tip_y) / (2 * h) - jq[1][i]) < 1e-6);
	}
}

/* The largest of v^T C v over unit v, by a fine scan of directions. */
static double scan_major(const double c2[3])
{
	double best = 0.0;

	for (int k = 0; k < 20000; k++) {
		double a = PI_ * k / 20000.0, x = cos(a), y = sin(a);

		best = fmax(best, c2[0] * x * x + 2.0 * c2[1] * x * y + c2[2] * y * y);
	}
	return sqrt(best);
}

static void test_major(void **state)
{
	const double m[2][3] = { { 1.0, -2.0, 0.5 }, { 0.3, 4.0, -1.0 } };
	const double var[3][3] = { { 1.0, 1.0, 1.0 }, { 4.0, 0.0, 1e-6 }, { 0.0, 0.0, 9.0 } };

	(void)state;
	for (int k = 0; k < 3; k++) {
		double c2[3], s;

		tipsigma_cov_diag(m, var[k], c2);
		s = tipsigma_major(c2);
		assert_true(fabs(s - scan_major(c2)) < 1e-4 * s);
		/* a root of the characteristic polynomial */
		assert_true(fabs(s * s * s * s - (c2[0] + c2[2]) * s * s + c2[0] * c2[2] - c2[1] * c2[1]) <
			    1e-9 * s * s * s * s);
	}
	{
		const double c2[3] = { 4.0, 0.0, 1.0 }, z[3] = { 0.0, 0.0, 0.0 }, n[3] = { NAN, 0.0, 1.0 };

		assert_true(fabs(tipsigma_major(c2) - 2.0) < 1e-12);
		assert_true(tipsigma_major(z) == 0.0);
		assert_true(isnan(tipsigma_major(n)));
	}
}

/* A small uniform generator (xorshift64*), and a standard normal from it. */
static double uniform(uint64_t *s)
{
	*s ^= *s >> 12;
	*s ^= *s << 25;
	*s ^= *s >> 27;
	return (double)((*s * 2685821657736338717ULL) >> 11) * 0x1p-53;
}

static double normal(uint64_t *s)
{
	double u = uniform(s), v = uniform(s);

	return sqrt(-2.0 * log(u > 0.0 ? u : 1e-300)) * cos(2.0 * PI_ * v);
}

/*
 * On an exact pose (normal tracking), TipSigma is length_noise through
 * the lengths-to-tip map: the exact assembly of lengths with that noise
 * spreads the tip by TipSigma along its widest direction (within 5 %
 * for 4000 draws).
 */
static void test_exact_pose_sigma(void **state)
{
	static struct bkd_tracker t;
	struct bkd_config cfg;
	struct bkd_estimate e;
	char err[BKD_ERR_MAX];
	const double dv[3] = { 7.0, 5.2, 4.4 };
	double mean[2] = { 0, 0 }, c2[3] = { 0, 0, 0 }, tip[4000][2];
	uint64_t seed = 0x9e3779b97f4a7c15ULL;
	int n = 0;

	(void)state;
	config_defaults(&cfg);
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	tracker_step(&t, dv, &e);
	tracker_step(&t, dv, &e);
	assert_true(e.flags & BKD_EST_VALID);
	assert_true(e.tip_sigma > 0.0 && e.tip_sigma < 0.01);
	for (int k = 0; k < 4000; k++) {
		double d[3], th[BKD_NTH];
		struct bkd_pose p;

		for (int c = 0; c < 3; c++)
			d[c] = dv[c] + cfg.length_noise * normal(&seed);
		if (assembly_solve(&t.model, d, th))
			continue;
		{
			struct bkd_params par = t.model.nominal;

			memcpy(par.dv, d, sizeof(par.dv));
			linkage_pose(&t.model, &par, th, &p);
		}
		tip[n][0] = p.tip_x;
		tip[n][1] = p.tip_y;
		mean[0] += p.tip_x;
		mean[1] += p.tip_y;
		n++;
	}
	assert_true(n > 3900);
	mean[0] /= n;
	mean[1] /= n;
	for (int k = 0; k < n; k++) {
		double x = tip[k][0] - mean[0], y = tip[k][1] - mean[1];

		c2[0] += x * x / n;
		c2[1] += x * y / n;
		c2[2] += y * y / n;
	}
	print_message("TipSigma %.3f mm, Monte Carlo %.3f mm\n", e.tip_sigma * 1e3,
		      tipsigma_major(c2) * 1e3);
	assert_true(fabs(tipsigma_major(c2) - e.tip_sigma) < 0.05 * e.tip_sigma);
}

/*
 * The geometry's term at one pose (a grid of one point, where the six
 * terms' covariance is that pose's own) against the tip's covariance
 * straight from the parameters: J C J^T, J the tip's derivative in the
 * 27 parameters by central differences of calib_pins_at(). Then the
 * tracker adds it: TipSigma with a pin_tolerance is the inputs' and the
 * geometry's in quadrature, and larger than the inputs' alone.
 */
static void test_geometry_term(void **state)
{
	static struct bkd_tracker t;
	static double cov[BKD_CAL_NPAR * BKD_CAL_NPAR];
	struct bkd_config cfg, c;
	struct bkd_estimate e;
	char err[BKD_ERR_MAX];
	const double stroke[3] = { 1.1, 1.6, 1.2 }, tol = 0.002, h = 1e-5;
	double g[BKD_GEOM_NCOV], par[BKD_CAL_NPAR], jt[2][BKD_CAL_NPAR], c2[3], want[3] = { 0 };
	double len[3], q[3], sigma0, dv[3];
	struct bkd_linkage m;
	struct bkd_pose pose;

	(void)state;
	config_defaults(&cfg);
	for (int j = 0; j < BKD_CAL_NPAR; j++)
		cov[j + BKD_CAL_NPAR * j] = calib_par_used(&cfg, j) ? tol * tol : 0.0;
	assert_int_equal(geomcov_of(&cfg, cov, stroke, stroke, 1, g), 1);
	calib_get(&cfg, par);
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		double pins[2][BKD_PIN_COUNT][2];

		for (int side = 0; side < 2; side++) {
			c = cfg;
			par[j] += side ? -h : h;
			calib_put(&c, par);
			par[j] -= side ? -h : h;
			assert_int_equal(calib_pins_at(&c, stroke, pins[side], err, sizeof(err)), 0);
		}
		for (int x = 0; x < 2; x++)
			jt[x][j] = (pins[0][BKD_PIN_T][x] - pins[1][BKD_PIN_T][x]) / (2 * h);
	}
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		want[0] += jt[0][j] * jt[0][j] * cov[j + BKD_CAL_NPAR * j];
		want[1] += jt[0][j] * jt[1][j] * cov[j + BKD_CAL_NPAR * j];
		want[2] += jt[1][j] * jt[1][j] * cov[j + BKD_CAL_NPAR * j];
	}
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), 0);
	for (int o = 0; o < 3; o++)
		len[o] = linkage_output_len(&m, o);
	{
		struct bkd_params p = m.nominal;
		double th[BKD_NTH];

		for (int k = 0; k < 3; k++)
			dv[k] = p.dv[k] = cfg.retracted[k] + stroke[k];
		assert_int_equal(assembly_solve(&m, p.dv, th), 0);
		linkage_pose(&m, &p, th, &pose);
	}
	q[0] = pose.boom_angle;
	q[1] = pose.stick_angle;
	q[2] = pose.bucket_angle;
	tipsigma_geometry(len, q, g, c2);
	print_message("geometry: major %.2f mm, direct %.2f mm\n", 1e3 * tipsigma_major(c2),
		      1e3 * tipsigma_major(want));
	for (int k = 0; k < 3; k++)
		assert_true(fabs(c2[k] - want[k]) < 1e-4 * (want[0] + want[2]));

	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	tracker_step(&t, dv, &e);
	tracker_step(&t, dv, &e);
	sigma0 = e.tip_sigma;
	cfg.pin_tolerance = tol;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	tracker_step(&t, dv, &e);
	tracker_step(&t, dv, &e);
	assert_true(e.flags & BKD_EST_VALID);
	print_message("TipSigma %.2f mm, with pin_tolerance %.0f mm: %.2f mm\n", 1e3 * sigma0,
		      1e3 * tol, 1e3 * e.tip_sigma);
	assert_true(e.tip_sigma >= tipsigma_major(t.geom_c2) && e.tip_sigma > 3.0 * sigma0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_jacobian_is_the_tip_derivative),
		cmocka_unit_test(test_major),
		cmocka_unit_test(test_exact_pose_sigma),
		cmocka_unit_test(test_geometry_term),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
