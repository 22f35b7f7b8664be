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

#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"
#include "support_trace.h"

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

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_shovel_oracle),
		cmocka_unit_test(test_bad_descriptions),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
