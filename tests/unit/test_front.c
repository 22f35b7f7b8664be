/* SPDX-License-Identifier: MIT */
/*
 * test_front.c - the fronts as data (front.c): the face shovel's tables
 * derived from its description against Hall & McAree's sixteen vectors
 * written out by hand (the oracle: C and every derivative bit for bit),
 * and descriptions that do not describe a front refused.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/assembly.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"
#include "bucketd/tracker.h"
#include "support_trace.h"

#define BACKHOE_INI "etc/reference-backhoe.ini"
#define RATE_HZ 200.0
#define PI 3.14159265358979323846

#define NSTATES 50

/*
 * The oracle: the face shovel's vectors by hand, as the paper numbers
 * them (vector k at index k-1; 12 eliminated by eq. 2): length source and
 * index, tracked angle, fixed angle; and the loops 1+2+3+4, 5+6+3+7,
 * 8+9+10+11, 8-1-16+13+14+15.
 */
enum { DC, DV };
static const struct { int src, len, body, phi; } hv[16] = {
	{ DC, BKD_D1, BKD_TH1, -1 }, { DC, BKD_D2, BKD_TH2, -1 },
	{ DC, BKD_D3, BKD_TH3, -1 }, { DC, BKD_D4, -1, BKD_PHI4 },
	{ DV, BKD_D5, BKD_TH5, -1 }, { DC, BKD_D6, BKD_TH2, BKD_PHI6_2 },
	{ DC, BKD_D7, -1, BKD_PHI7 }, { DC, BKD_D8, BKD_TH1, BKD_PHI8_1 },
	{ DC, BKD_D9, BKD_TH9, -1 }, { DV, BKD_D10, BKD_TH10, -1 },
	{ DC, BKD_D11, BKD_TH1, BKD_PHI11_1 }, { DC, -1, -1, -1 },
	{ DC, BKD_D13, BKD_TH9, BKD_PHI13_9 }, { DC, BKD_D14, BKD_TH14, -1 },
	{ DV, BKD_D15, BKD_TH15, -1 }, { DC, BKD_D16, BKD_TH2, BKD_PHI16_2 },
};
static const int hterm[][3] = { /* vector (1-based), loop, sign */
	{ 1, 0, 1 }, { 2, 0, 1 }, { 3, 0, 1 }, { 4, 0, 1 },
	{ 5, 1, 1 }, { 6, 1, 1 }, { 3, 1, 1 }, { 7, 1, 1 },
	{ 8, 2, 1 }, { 9, 2, 1 }, { 10, 2, 1 }, { 11, 2, 1 },
	{ 8, 3, 1 }, { 1, 3, -1 }, { 16, 3, -1 }, { 13, 3, 1 }, { 14, 3, 1 }, { 15, 3, 1 },
};
#define NHTERM (sizeof(hterm) / sizeof(hterm[0]))

/* C, J, dC/ddv, dC/ddc and dC/dphi by hand (eqs. 1-9), term by term. */
static void by_hand(const struct bkd_params *p, const double th[BKD_NTH], double c[BKD_NC],
		    double j[64], double gdv[24], double gdc[96], double gphi[56])
{
	memset(c, 0, sizeof(double) * BKD_NC);
	memset(j, 0, sizeof(double) * 64);
	memset(gdv, 0, sizeof(double) * 24);
	memset(gdc, 0, sizeof(double) * 96);
	memset(gphi, 0, sizeof(double) * 56);
	for (size_t n = 0; n < NHTERM; n++) {
		int k = hterm[n][0] - 1, r = 2 * hterm[n][1], sg = hterm[n][2];
		double d = hv[k].src == DV ? p->dv[hv[k].len] : p->dc[hv[k].len];
		double a = 0.0, ca, sa;

		if (hv[k].body >= 0)
			a += th[hv[k].body];
		if (hv[k].phi >= 0)
			a += p->phi[hv[k].phi];
		ca = cos(a);
		sa = sin(a);
		c[r] += sg * d * ca;
		c[r + 1] += sg * d * sa;
		if (hv[k].body >= 0) {
			j[r + 8 * hv[k].body] += -sg * d * sa;
			j[r + 1 + 8 * hv[k].body] += sg * d * ca;
		}
		if (hv[k].phi >= 0) {
			gphi[r + 8 * hv[k].phi] += -sg * d * sa;
			gphi[r + 1 + 8 * hv[k].phi] += sg * d * ca;
		}
		double *g = hv[k].src == DV ? gdv : gdc;

		g[r + 8 * hv[k].len] += sg * ca;
		g[r + 1 + 8 * hv[k].len] += sg * sa;
	}
}

static void assert_same(const double *a, const double *b, int n, const char *what)
{
	for (int i = 0; i < n; i++)
		if (memcmp(&a[i], &b[i], sizeof(double)) != 0)
			fail_msg("%s[%d]: generic %.17g, by hand %.17g", what, i, a[i], b[i]);
}

/* The generic tables give the hand-written model's numbers bit for bit,
 * at states spread around the pin pose with deformed parameters. */
static void test_shovel_oracle(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct trace_rng r;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&cfg);
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), 0);
	assert_int_equal(m.front.nvec, 15);
	assert_int_equal(m.front.nterm, (int)NHTERM);
	trace_rng_seed(&r, 24);
	for (int n = 0; n < NSTATES; n++) {
		struct bkd_params p = m.nominal;
		double th[BKD_NTH], c[8], j[64], gdv[24], gdc[96], gphi[56];
		double c2[8], j2[64], gdv2[24], gdc2[96], gphi2[56];

		for (int i = 0; i < BKD_NTH; i++)
			th[i] = m.theta_pin[i] + 0.6 * (trace_rng_uniform(&r) - 0.5);
		for (int i = 0; i < BKD_NDC; i++)
			p.dc[i] *= 1.0 + 0.01 * (trace_rng_uniform(&r) - 0.5);
		for (int i = 0; i < BKD_NPHI; i++)
			p.phi[i] += 0.01 * (trace_rng_uniform(&r) - 0.5);
		by_hand(&p, th, c, j, gdv, gdc, gphi);
		linkage_constraints(&p, th, c2);
		linkage_jacobian(&p, th, j2);
		linkage_dc_ddv(&p, th, gdv2);
		linkage_dc_ddc(&p, th, gdc2);
		linkage_dc_dphi(&p, th, gphi2);
		assert_same(c2, c, 8, "C");
		assert_same(j2, j, 64, "J");
		assert_same(gdv2, gdv, 24, "dC/ddv");
		assert_same(gdc2, gdc, 96, "dC/ddc");
		assert_same(gphi2, gphi, 56, "dC/dphi");
	}
}

/* Descriptions that are no front are refused with the reason. */
static void test_bad_descriptions(void **state)
{
	struct bkd_front f;
	char err[BKD_ERR_MAX];
	struct bkd_front_desc d = *front_desc(BKD_FRONT_BACKHOE);

	(void)state;
	d.vectors = "ab bc ca de ef fd gj jh hg jk ki ih ak";
	assert_int_equal(front_derive(&d, &f, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "no one body"));

	d = *front_desc(BKD_FRONT_BACKHOE);
	d.loop[3] = "-jh jk ki";
	assert_int_equal(front_derive(&d, &f, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "does not close"));

	d = *front_desc(BKD_FRONT_BACKHOE);
	d.loop[3] = "-jh jk ki zz";
	assert_int_equal(front_derive(&d, &f, err, sizeof(err)), -1);

	/* both fronts derive, square: 8 constraints in 8 angles */
	for (int id = 0; front_desc(id); id++) {
		assert_int_equal(front_derive(front_desc(id), &f, err, sizeof(err)), 0);
		assert_int_equal(f.nth, BKD_NTH);
	}
	assert_null(front_desc(2));
}


static void backhoe(struct bkd_config *cfg, struct bkd_linkage *m)
{
	char err[BKD_ERR_MAX];

	if (config_load(BACKHOE_INI, cfg, err, sizeof(err)) ||
	    machine_from_config(cfg, m, err, sizeof(err)))
		fail_msg("%s: %s", BACKHOE_INI, err);
}

/* J and every dC/dp of the backhoe against central differences of C,
 * at states spread around the pin pose (C is defined off C = 0 too). */
static void test_backhoe_derivatives(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct trace_rng r;
	const double h = 1e-6;
	double worst = 0.0;

	(void)state;
	backhoe(&cfg, &m);
	assert_int_equal(m.front.ndc, 9);
	assert_int_equal(m.front.nphi, 4);
	trace_rng_seed(&r, 31);
	for (int n = 0; n < NSTATES; n++) {
		struct bkd_params p = m.nominal;
		double th[BKD_NTH], an[4][BKD_NC * BKD_NDC];
		const int count[4] = { BKD_NTH, BKD_NDV, BKD_NDC, BKD_NPHI };

		for (int i = 0; i < BKD_NTH; i++)
			th[i] = m.theta_pin[i] + (trace_rng_uniform(&r) - 0.5);
		linkage_jacobian(&p, th, an[0]);
		linkage_dc_ddv(&p, th, an[1]);
		linkage_dc_ddc(&p, th, an[2]);
		linkage_dc_dphi(&p, th, an[3]);
		for (int kind = 0; kind < 4; kind++)
			for (int i = 0; i < count[kind]; i++) {
				struct bkd_params q = p;
				double t2[BKD_NTH], cp[BKD_NC], cm[BKD_NC], *x, x0;

				memcpy(t2, th, sizeof(t2));
				x = kind == 0 ? &t2[i] : kind == 1 ? &q.dv[i] : kind == 2 ? &q.dc[i]
											  : &q.phi[i];
				x0 = *x;
				*x = x0 + h;
				linkage_constraints(&q, t2, cp);
				*x = x0 - h;
				linkage_constraints(&q, t2, cm);
				for (int row = 0; row < BKD_NC; row++) {
					double e = fabs((cp[row] - cm[row]) / (2 * h) -
							an[kind][row + BKD_NC * i]);

					worst = fmax(worst, e);
					if (e > 1e-7)
						fail_msg("state %d kind %d param %d row %d: off by %g", n,
							 kind, i, row, e);
				}
			}
	}
	print_message("backhoe dC/dx vs finite differences: worst %.2e\n", worst);
}

/* Exact assembly at random lengths within the strokes: C = 0 in the
 * closure of the pins, and the inverse gives the lengths back; at the
 * pin pose it gives the pins themselves. */
static void test_backhoe_assembly(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct trace_rng r;
	double th[BKD_NTH], pins[BKD_NPINS][2] = { { 0 } }, worst = 0.0;
	struct bkd_trig tr;
	int ok = 0, tries = 500;

	(void)state;
	backhoe(&cfg, &m);
	assert_int_equal(assembly_solve(&m, m.nominal.dv, th), 0);
	linkage_trig(&m.nominal, th, &tr);
	linkage_pins_trig(&tr, pins);
	for (int k = 0; k < BKD_NPINS; k++)
		if (config_pin_used(&cfg, (enum bkd_pin)k) && k != BKD_PIN_T)
			for (int x = 0; x < 2; x++)
				assert_true(fabs(pins[k][x] - cfg.pin[k][x]) < 1e-9);
	trace_rng_seed(&r, 32);
	for (int n = 0; n < tries; n++) {
		struct bkd_params p = m.nominal;
		struct bkd_pose pose;
		double dv[3], back[3];
		int sign[BKD_LOOP_COUNT];

		for (int c = 0; c < 3; c++)
			dv[c] = m.dv_min[c] + trace_rng_uniform(&r) * (m.dv_max[c] - m.dv_min[c]);
		if (assembly_solve(&m, dv, th))
			continue;
		ok++;
		memcpy(p.dv, dv, sizeof(dv));
		assert_true(linkage_residual(&p, th) < BKD_ASSEMBLY_TOL);
		linkage_closure(&p, th, sign);
		for (int l = 0; l < m.front.nclosure; l++)
			assert_int_equal(sign[l], m.sign[l]);
		linkage_pose(&m, &p, th, &pose);
		assert_int_equal(assembly_inverse(&m, pose.boom_angle, pose.stick_angle,
						  pose.bucket_angle, back, NULL), 0);
		for (int c = 0; c < 3; c++)
			worst = fmax(worst, fabs(back[c] - dv[c]));
	}
	print_message("backhoe: %d of %d random lengths assemble; inverse within %.2e m\n", ok,
		      tries, worst);
	/* only the bucket's last 82 mm, past the dead point, cannot */
	assert_true(ok > tries * 8 / 10);
	assert_true(worst < 1e-9);
}

/* The shortest bucket length that assembles at the pin pose's boom and
 * stick lengths (the four-bar's dead point), by bisection. */
static double dead_point(const struct bkd_linkage *m)
{
	double lo = m->dv_min[2] - 0.5, hi = m->nominal.dv[2], th[BKD_NTH];

	for (int it = 0; it < 60; it++) {
		double mid = 0.5 * (lo + hi), dv[3] = { m->nominal.dv[0], m->nominal.dv[1], mid };

		if (assembly_solve(m, dv, th) == 0)
			hi = mid;
		else
			lo = mid;
	}
	return hi;
}

/*
 * A smooth motion tracked: the lengths along a path, the tracker's tip
 * against exact assembly of the same lengths. newton: Algorithm 1 away
 * from the dead point; robust: Algorithms 2+3 down to 1 mm of it and back.
 */
static void track_motion(enum bkd_algorithm alg, double bucket_lo, double bucket_hi,
			 double tol, double *worst, int *singular)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct bkd_tracker t;
	char err[BKD_ERR_MAX];
	int n = (int)(4.0 * RATE_HZ);

	backhoe(&cfg, &m);
	cfg.algorithm = alg;
	cfg.output = BKD_OUTPUT_UNDISTORTED;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	*worst = 0.0;
	*singular = 0;
	for (int i = 0; i < n; i++) {
		double s = 0.5 - 0.5 * cos(2.0 * PI * i / n), dv[3], th[BKD_NTH];
		struct bkd_params p = m.nominal;
		struct bkd_estimate e;
		struct bkd_pose pose;

		dv[0] = m.nominal.dv[0] + 0.3 * s;
		dv[1] = m.nominal.dv[1] - 0.3 * s;
		dv[2] = bucket_hi + (bucket_lo - bucket_hi) * s;
		tracker_step(&t, dv, &e);
		assert_false(e.flags & (BKD_EST_LOST | BKD_EST_NO_ASSEMBLY));
		assert_true(e.flags & BKD_EST_VALID);
		*singular += !!(e.flags & BKD_EST_SINGULAR);
		assert_int_equal(assembly_solve(&m, dv, th), 0);
		memcpy(p.dv, dv, sizeof(dv));
		linkage_pose(&m, &p, th, &pose);
		*worst = fmax(*worst, hypot(e.tip_x - pose.tip_x, e.tip_y - pose.tip_y));
	}
	if (*worst > tol)
		fail_msg("tip off by %.3g m (limit %.3g)", *worst, tol);
}

static void test_backhoe_newton(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	double worst;
	int singular;

	(void)state;
	backhoe(&cfg, &m);
	track_motion(BKD_ALG_NEWTON, m.dv_min[2] + 0.5, m.dv_max[2] - 0.2, 4e-5, &worst,
		     &singular);
	print_message("backhoe, Newton, smooth motion: tip within %.2e m of exact assembly\n",
		      worst);
}

static void test_backhoe_dead_point(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	double worst, dead;
	int singular;

	(void)state;
	backhoe(&cfg, &m);
	dead = dead_point(&m);
	assert_true(dead > m.dv_min[2] && dead < m.dv_min[2] + 0.2);
	track_motion(BKD_ALG_ROBUST, dead + 1e-3, m.nominal.dv[2], 7e-3, &worst, &singular);
	print_message("backhoe, robust, to 1 mm of the dead point (%.4f m): %d singular steps, "
		      "tip within %.2e m\n", dead, singular, worst);
	assert_true(singular > 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_shovel_oracle),
		cmocka_unit_test(test_bad_descriptions),
		cmocka_unit_test(test_backhoe_derivatives),
		cmocka_unit_test(test_backhoe_assembly),
		cmocka_unit_test(test_backhoe_newton),
		cmocka_unit_test(test_backhoe_dead_point),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
