/* SPDX-License-Identifier: MIT */
/*
 * test_linkage.c - the linkage model: geometry from the pins, and every
 * derivative (J, dC/ddv, dC/ddc, dC/dphi, dsigma/dp = u^T (dJ/dp) v and
 * the total derivative dsigma+/dp) against central finite differences at
 * poses spread over the strokes.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>
#include <lapacke.h>

#include "bucketd/assembly.h"
#include "bucketd/linkage.h"
#include "bucketd/lu.h"
#include "bucketd/machine.h"
#include "support_trace.h"

#define NPOSES 20
#define FD_H 1e-6

struct fixture {
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct bkd_params p[NPOSES];
	double th[NPOSES][BKD_NTH];
};

static struct fixture fx;

/* Poses at random stroke fractions of the reference machine (those that
 * assemble), each with its exact theta. */
static int setup(void **state)
{
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	int n = 0;

	(void)state;
	config_defaults(&fx.cfg);
	if (machine_from_config(&fx.cfg, &fx.m, err, sizeof(err)))
		return -1;
	trace_rng_seed(&r, 7);
	for (int tries = 0; n < NPOSES && tries < 10000; tries++) {
		double dv[3];

		for (int i = 0; i < 3; i++)
			dv[i] = fx.m.dv_min[i] + trace_rng_uniform(&r) * (fx.m.dv_max[i] - fx.m.dv_min[i]);
		if (assembly_solve(&fx.m, dv, fx.th[n]))
			continue;
		fx.p[n] = fx.m.nominal;
		memcpy(fx.p[n].dv, dv, sizeof(dv));
		n++;
	}
	return n == NPOSES ? 0 : -1;
}

/* Smallest singular value of J at (p, th), with its vectors. */
static double sigma_of(const struct bkd_params *p, const double th[BKD_NTH],
		       double u[BKD_NC], double v[BKD_NTH])
{
	double j[64], s[8], uu[64], vt[64], work[512];

	linkage_jacobian(p, th, j);
	assert_int_equal(LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'A', 'A', 8, 8, j, 8, s,
					     uu, 8, vt, 8, work, 512), 0);
	for (int i = 0; i < 8; i++) {
		if (u)
			u[i] = uu[i + 8 * 7];
		if (v)
			v[i] = vt[7 + 8 * i];
	}
	return s[7];
}

/* A pointer to parameter i of the kind: 0 theta, 1 dv, 2 dc, 3 phi. */
static double *param(struct bkd_params *p, double th[BKD_NTH], int kind, int i)
{
	switch (kind) {
	case 0: return &th[i];
	case 1: return &p->dv[i];
	case 2: return &p->dc[i];
	default: return &p->phi[i];
	}
}

static const int kind_count[4] = { BKD_NTH, BKD_NDV, BKD_NDC, BKD_NPHI };

/* Every column of every dC/dx against central differences of C. */
static void test_constraint_jacobians(void **state)
{
	double worst = 0.0;

	(void)state;
	for (int n = 0; n < NPOSES; n++) {
		double an[4][BKD_NC * BKD_NDC];

		linkage_jacobian(&fx.p[n], fx.th[n], an[0]);
		linkage_dc_ddv(&fx.p[n], fx.th[n], an[1]);
		linkage_dc_ddc(&fx.p[n], fx.th[n], an[2]);
		linkage_dc_dphi(&fx.p[n], fx.th[n], an[3]);
		for (int kind = 0; kind < 4; kind++) {
			for (int i = 0; i < kind_count[kind]; i++) {
				struct bkd_params p = fx.p[n];
				double th[BKD_NTH], cp[BKD_NC], cm[BKD_NC], *x, x0;

				memcpy(th, fx.th[n], sizeof(th));
				x = param(&p, th, kind, i);
				x0 = *x;
				*x = x0 + FD_H;
				linkage_constraints(&p, th, cp);
				*x = x0 - FD_H;
				linkage_constraints(&p, th, cm);
				for (int r = 0; r < BKD_NC; r++) {
					double fd = (cp[r] - cm[r]) / (2 * FD_H);
					double e = fabs(fd - an[kind][r + BKD_NC * i]);

					if (e > worst)
						worst = e;
					if (e > 1e-7)
						fail_msg("pose %d kind %d param %d row %d: analytic %.9g, fd %.9g",
							 n, kind, i, r, an[kind][r + BKD_NC * i], fd);
				}
			}
		}
	}
	print_message("dC/dx vs finite differences: worst %.2e\n", worst);
}

/* dsigma/dp = u^T (dJ/dp) v against central differences of sigma. */
static void test_dsigma_partial(void **state)
{
	double worst = 0.0;

	(void)state;
	for (int n = 0; n < NPOSES; n++) {
		double u[8], v[8], an[4][BKD_NDC];

		sigma_of(&fx.p[n], fx.th[n], u, v);
		linkage_dsigma(&fx.p[n], fx.th[n], u, v, an[0], an[1], an[2], an[3]);
		for (int kind = 0; kind < 4; kind++) {
			for (int i = 0; i < kind_count[kind]; i++) {
				struct bkd_params p = fx.p[n];
				double th[BKD_NTH], sp, sm, fd, *x, x0, e;

				memcpy(th, fx.th[n], sizeof(th));
				x = param(&p, th, kind, i);
				x0 = *x;
				*x = x0 + FD_H;
				sp = sigma_of(&p, th, NULL, NULL);
				*x = x0 - FD_H;
				sm = sigma_of(&p, th, NULL, NULL);
				fd = (sp - sm) / (2 * FD_H);
				e = fabs(fd - an[kind][i]);
				if (e > worst)
					worst = e;
				if (e > 1e-6)
					fail_msg("pose %d kind %d param %d: u'(dJ/dp)v %.9g, fd %.9g",
						 n, kind, i, an[kind][i], fd);
			}
		}
	}
	print_message("dsigma/dp vs finite differences: worst %.2e\n", worst);
}

/* Newton on C(p, theta) = 0 from th, to rounding. */
static void follow(const struct bkd_params *p, double th[BKD_NTH])
{
	for (int it = 0; it < 20; it++) {
		double c[8], j[64];
		struct bkd_lu f;

		linkage_constraints(p, th, c);
		linkage_jacobian(p, th, j);
		assert_int_equal(lu_factor(&f, j), 0);
		assert_int_equal(lu_solve(&f, 'N', c), 0);
		for (int i = 0; i < 8; i++)
			th[i] -= c[i];
	}
	assert_true(linkage_residual(p, th) < 1e-12);
}

/*
 * The dagger: moving p while theta_v stays on C = 0. Finite differences
 * of sigma after re-solving theta at p +- h.
 */
static void test_dsigma_total(void **state)
{
	double worst = 0.0;

	(void)state;
	for (int n = 0; n < NPOSES; n++) {
		double u[8], v[8], w[8], j[64], ds[4][BKD_NDC], tot[4][BKD_NDC];
		struct bkd_lu f;

		sigma_of(&fx.p[n], fx.th[n], u, v);
		linkage_dsigma(&fx.p[n], fx.th[n], u, v, ds[0], ds[1], ds[2], ds[3]);
		linkage_jacobian(&fx.p[n], fx.th[n], j);
		memcpy(w, ds[0], sizeof(w));
		/* w = J^-T dsigma/dtheta, through the transposed solve */
		assert_int_equal(lu_factor(&f, j), 0);
		assert_int_equal(lu_solve(&f, 'T', w), 0);
		linkage_dsigma_total(&fx.p[n], fx.th[n], w, ds[1], ds[2], ds[3],
				     tot[1], tot[2], tot[3]);
		for (int kind = 1; kind < 4; kind++) {
			for (int i = 0; i < kind_count[kind]; i++) {
				struct bkd_params pp = fx.p[n], pm = fx.p[n];
				double thp[8], thm[8], fd, e;

				memcpy(thp, fx.th[n], sizeof(thp));
				memcpy(thm, fx.th[n], sizeof(thm));
				*param(&pp, thp, kind, i) += FD_H;
				*param(&pm, thm, kind, i) -= FD_H;
				follow(&pp, thp);
				follow(&pm, thm);
				fd = (sigma_of(&pp, thp, NULL, NULL) - sigma_of(&pm, thm, NULL, NULL)) /
				     (2 * FD_H);
				e = fabs(fd - tot[kind][i]);
				if (e > worst)
					worst = e;
				if (e > 1e-5)
					fail_msg("pose %d kind %d param %d: dsigma+ %.9g, fd %.9g",
						 n, kind, i, tot[kind][i], fd);
			}
		}
	}
	print_message("dsigma+/dp vs finite differences: worst %.2e\n", worst);
}

/* A random unit vector of n components. */
static void unit_random(struct trace_rng *r, double *x, int n)
{
	double s = 0.0;

	for (int i = 0; i < n; i++) {
		x[i] = trace_rng_uniform(r) - 0.5;
		s += x[i] * x[i];
	}
	for (int i = 0; i < n; i++)
		x[i] /= sqrt(s);
}

/*
 * linkage_dsigma_dv_bound() bounds the predicted change of sigma for the
 * smallest singular pair and for random unit u, v, for ddv in random
 * directions and along t_dv itself (where the bound is least loose).
 */
static void test_dsigma_dv_bound(void **state)
{
	struct trace_rng r;
	double tightest = 0.0;

	(void)state;
	trace_rng_seed(&r, 11);
	for (int n = 0; n < NPOSES; n++) {
		double u[8], v[8], w[8], j[64], g[BKD_NC * BKD_NDV], ds[4][BKD_NDC];
		double tot[BKD_NDV], sg = sigma_of(&fx.p[n], fx.th[n], u, v);
		struct bkd_lu f;

		linkage_jacobian(&fx.p[n], fx.th[n], j);
		linkage_dc_ddv(&fx.p[n], fx.th[n], g);
		assert_int_equal(lu_factor(&f, j), 0);
		for (int pair = 0; pair < 20; pair++) {
			if (pair > 0) {
				unit_random(&r, u, 8);
				unit_random(&r, v, 8);
			}
			linkage_dsigma(&fx.p[n], fx.th[n], u, v, ds[0], ds[1], ds[2], ds[3]);
			memcpy(w, ds[0], sizeof(w));
			assert_int_equal(lu_solve(&f, 'T', w), 0);
			linkage_dsigma_total(&fx.p[n], fx.th[n], w, ds[1], NULL, NULL, tot, NULL,
					     NULL);
			for (int d = 0; d < 4; d++) {
				double ddv[3], change = 0.0, b;

				if (d == 0)
					memcpy(ddv, tot, sizeof(ddv));
				else
					unit_random(&r, ddv, 3);
				for (int k = 0; k < 3; k++) {
					ddv[k] *= 1e-3;
					change += tot[k] * ddv[k];
				}
				b = linkage_dsigma_dv_bound(j, g, ddv, sg);
				if (!(fabs(change) <= b))
					fail_msg("pose %d pair %d: |change| %.9g above the bound %.9g",
						 n, pair, fabs(change), b);
				if (fabs(change) / b > tightest)
					tightest = fabs(change) / b;
			}
		}
	}
	print_message("dsigma+ . ddv against its bound: at most %.3f of it\n", tightest);
}

/* The model reproduces the pins: the pin pose closes, its outputs are the
 * pins' own directions and t, and the closure signs are non-zero. */
static void test_geometry_from_pins(void **state)
{
	const double (*pin)[2] = (const double (*)[2])fx.cfg.pin;
	struct bkd_pose pose;

	(void)state;
	assert_true(linkage_residual(&fx.m.nominal, fx.m.theta_pin) < 1e-12);
	linkage_pose(&fx.m, &fx.m.nominal, fx.m.theta_pin, &pose);
	assert_close(pose.boom_angle, atan2(pin[BKD_PIN_I][1] - pin[BKD_PIN_A][1],
						  pin[BKD_PIN_I][0] - pin[BKD_PIN_A][0]), 1e-12);
	assert_close(pose.stick_angle, atan2(pin[BKD_PIN_K][1] - pin[BKD_PIN_I][1],
						   pin[BKD_PIN_K][0] - pin[BKD_PIN_I][0]), 1e-12);
	assert_close(pose.bucket_angle, atan2(pin[BKD_PIN_T][1] - pin[BKD_PIN_K][1],
						    pin[BKD_PIN_T][0] - pin[BKD_PIN_K][0]), 1e-12);
	assert_close(pose.tip_x, pin[BKD_PIN_T][0] - pin[BKD_PIN_A][0], 1e-12);
	assert_close(pose.tip_y, pin[BKD_PIN_T][1] - pin[BKD_PIN_A][1], 1e-12);
	assert_close(fx.m.nominal.dv[BKD_CYL_BOOM],
			   hypot(pin[BKD_PIN_E][0] - pin[BKD_PIN_C][0],
				 pin[BKD_PIN_E][1] - pin[BKD_PIN_C][1]), 1e-12);
	for (int l = 0; l < fx.m.front.nclosure; l++)
		assert_true(fx.m.sign[l] == 1 || fx.m.sign[l] == -1);
	assert_close(fx.m.dv_max[BKD_CYL_STICK],
			   fx.cfg.retracted[BKD_CYL_STICK] + fx.cfg.stroke[BKD_CYL_STICK], 1e-12);
	/* the boom branch holds the pin pose and the whole boom stroke */
	assert_true(fx.m.search_lo < fx.m.theta_pin[BKD_TH1]);
	assert_true(fx.m.search_hi > fx.m.theta_pin[BKD_TH1]);
	assert_true(fmin(fx.m.search_len_lo, fx.m.search_len_hi) < fx.m.dv_min[BKD_CYL_BOOM]);
	assert_true(fmax(fx.m.search_len_lo, fx.m.search_len_hi) > fx.m.dv_max[BKD_CYL_BOOM]);
}

/* The pose of the closure is the one of the pins: mirror pin l through the
 * line k-h and the model's bucket closure flips. */
static void test_closure_from_pins(void **state)
{
	struct bkd_config c = fx.cfg;
	struct bkd_linkage m2;
	char err[BKD_ERR_MAX];
	double kx = c.pin[BKD_PIN_K][0], ky = c.pin[BKD_PIN_K][1];
	double dx = c.pin[BKD_PIN_H][0] - kx, dy = c.pin[BKD_PIN_H][1] - ky;
	double lx = c.pin[BKD_PIN_L][0] - kx, ly = c.pin[BKD_PIN_L][1] - ky;
	double d2 = dx * dx + dy * dy, s = (lx * dx + ly * dy) / d2;

	(void)state;
	c.pin[BKD_PIN_L][0] = kx + 2 * s * dx - lx;
	c.pin[BKD_PIN_L][1] = ky + 2 * s * dy - ly;
	assert_int_equal(machine_from_config(&c, &m2, err, sizeof(err)), 0);
	assert_int_equal(m2.sign[BKD_LOOP_BUCKET], -fx.m.sign[BKD_LOOP_BUCKET]);
	assert_int_equal(m2.sign[BKD_LOOP_BOOM], fx.m.sign[BKD_LOOP_BOOM]);
}

static void test_bad_pins_refused(void **state)
{
	struct bkd_config c = fx.cfg;
	struct bkd_linkage m2;
	char err[BKD_ERR_MAX] = "";

	(void)state;
	c.pin[BKD_PIN_G][0] = c.pin[BKD_PIN_F][0];
	c.pin[BKD_PIN_G][1] = c.pin[BKD_PIN_F][1];
	assert_int_equal(machine_from_config(&c, &m2, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "coincide"));

	c = fx.cfg;
	c.pin[BKD_PIN_T][0] = NAN;
	assert_int_equal(machine_from_config(&c, &m2, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "t"));

	/* l on the line k-h: the bucket loop sits at its toggle */
	c = fx.cfg;
	c.pin[BKD_PIN_L][0] = 0.5 * (c.pin[BKD_PIN_K][0] + c.pin[BKD_PIN_H][0]);
	c.pin[BKD_PIN_L][1] = 0.5 * (c.pin[BKD_PIN_K][1] + c.pin[BKD_PIN_H][1]);
	assert_int_equal(machine_from_config(&c, &m2, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "toggle"));

	c = fx.cfg;
	c.stroke[BKD_CYL_BUCKET] = -1.0;
	assert_int_equal(machine_from_config(&c, &m2, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "bucket"));
}

/* The face shovel's numbering is the paper's (z12, which its eq. 2
 * eliminates, skipped): z1 rotates with theta1, z8 with theta1 + phi(8-1),
 * d5 and d15 are measured, and loop 4 closes through z12 = z8 - z1 - z16. */
static void test_vectors(void **state)
{
	struct bkd_trig tr;
	double c[BKD_NC], x12, y12;

	(void)state;
	linkage_trig(&fx.p[0], fx.th[0], &tr);
	assert_int_equal(fx.m.front.nvec, 15);
	assert_close(atan2(tr.s[0], tr.c[0]), linkage_wrap(fx.th[0][BKD_TH1]), 1e-15);
	assert_close(atan2(tr.s[7], tr.c[7]),
		     linkage_wrap(fx.th[0][BKD_TH1] + fx.p[0].phi[BKD_PHI8_1]), 1e-15);
	assert_close(tr.d[4], fx.p[0].dv[BKD_CYL_BOOM], 1e-15);
	assert_close(tr.d[13], fx.p[0].dv[BKD_CYL_BUCKET], 1e-15);
	x12 = tr.d[7] * tr.c[7] - tr.d[0] * tr.c[0] - tr.d[14] * tr.c[14];
	y12 = tr.d[7] * tr.s[7] - tr.d[0] * tr.s[0] - tr.d[14] * tr.s[14];
	assert_close(x12 + tr.d[11] * tr.c[11] + tr.d[12] * tr.c[12] + tr.d[13] * tr.c[13],
		     0.0, 1e-10);
	assert_close(y12 + tr.d[11] * tr.s[11] + tr.d[12] * tr.s[12] + tr.d[13] * tr.s[13],
		     0.0, 1e-10);
	linkage_constraints(&fx.p[0], fx.th[0], c);
	for (int r = 0; r < BKD_NC; r++)
		assert_close(c[r], 0.0, 1e-10);
}

/* linkage_pose_trig() from a state's trigonometry is linkage_pose() of
 * that state to the bit: at the random poses, and at states off them with
 * a deformed reference (as Algorithm 3 leaves it). */
static void test_pose_trig(void **state)
{
	struct trace_rng r;

	(void)state;
	trace_rng_seed(&r, 11);
	for (int n = 0; n < NPOSES; n++) {
		for (int off = 0; off < 2; off++) {
			struct bkd_params p = fx.p[n];
			struct bkd_pose a, b;
			struct bkd_trig tr;
			double th[BKD_NTH];

			memcpy(th, fx.th[n], sizeof(th));
			if (off) {
				for (int i = 0; i < BKD_NTH; i++)
					th[i] += 0.2 * (trace_rng_uniform(&r) - 0.5);
				for (int i = 0; i < BKD_NDC; i++)
					p.dc[i] *= 1.0 + 1e-3 * (trace_rng_uniform(&r) - 0.5);
				for (int i = 0; i < BKD_NPHI; i++)
					p.phi[i] += 1e-3 * (trace_rng_uniform(&r) - 0.5);
			}
			linkage_pose(&fx.m, &p, th, &a);
			linkage_trig(&p, th, &tr);
			linkage_pose_trig(&fx.m, &p, th, &tr, &b);
			assert_memory_equal(&a, &b, sizeof(a));
		}
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_geometry_from_pins),
		cmocka_unit_test(test_closure_from_pins),
		cmocka_unit_test(test_bad_pins_refused),
		cmocka_unit_test(test_vectors),
		cmocka_unit_test(test_pose_trig),
		cmocka_unit_test(test_constraint_jacobians),
		cmocka_unit_test(test_dsigma_partial),
		cmocka_unit_test(test_dsigma_total),
		cmocka_unit_test(test_dsigma_dv_bound),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
