/* SPDX-License-Identifier: MIT */
/*
 * support_trace.c - synthetic traces for the core tests (support_trace.h).
 */
#include <math.h>
#include <string.h>

#include <lapacke.h>

#include "support_trace.h"

#define PI 3.14159265358979323846

void trace_rng_seed(struct trace_rng *r, uint64_t seed)
{
	r->s = seed;
	r->have_spare = 0;
	r->spare = 0.0;
}

static uint64_t splitmix64(struct trace_rng *r)
{
	uint64_t z = (r->s += 0x9e3779b97f4a7c15ULL);

	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
	return z ^ (z >> 31);
}

double trace_rng_uniform(struct trace_rng *r)
{
	return (double)(splitmix64(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Box-Muller: two normals from two uniforms, the second kept. */
double trace_rng_gauss(struct trace_rng *r)
{
	double u1, u2, rad;

	if (r->have_spare) {
		r->have_spare = 0;
		return r->spare;
	}
	do
		u1 = trace_rng_uniform(r);
	while (u1 <= 0.0);
	u2 = trace_rng_uniform(r);
	rad = sqrt(-2.0 * log(u1));
	r->spare = rad * sin(2.0 * PI * u2);
	r->have_spare = 1;
	return rad * cos(2.0 * PI * u2);
}

double trace_quantise(double x, double step)
{
	if (!(step > 0.0))
		return x;
	return step * floor(x / step + 0.5);
}

int trace_pose_at_strokes(const struct bkd_linkage *m, const double f[3], double q[3])
{
	double dv[3], th[BKD_NTH];
	struct bkd_params p = m->nominal;
	struct bkd_pose pose;

	for (int i = 0; i < 3; i++)
		dv[i] = m->dv_min[i] + f[i] * (m->dv_max[i] - m->dv_min[i]);
	if (assembly_solve(m, dv, th))
		return -1;
	memcpy(p.dv, dv, sizeof(dv));
	linkage_pose(m, &p, th, &pose);
	q[0] = pose.boom_angle;
	q[1] = pose.stick_angle;
	q[2] = pose.bucket_angle;
	return 0;
}

void trace_angles_at(const struct trace_key *k, size_t n, double t, double q[3])
{
	size_t i;
	double s;

	if (t <= k[0].t) {
		memcpy(q, k[0].q, sizeof(k[0].q));
		return;
	}
	for (i = 0; i + 1 < n && t > k[i + 1].t; i++)
		;
	if (i + 1 >= n) {
		memcpy(q, k[n - 1].q, sizeof(k[n - 1].q));
		return;
	}
	s = (t - k[i].t) / (k[i + 1].t - k[i].t);
	s = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
	for (int c = 0; c < 3; c++) {
		/* the short way round, so a key pair across +-pi stays smooth */
		double d = linkage_wrap(k[i + 1].q[c] - k[i].q[c]);

		q[c] = linkage_wrap(k[i].q[c] + s * d);
	}
}

double trace_sigma(const struct bkd_linkage *m, const double dv[3])
{
	double th[BKD_NTH], j[BKD_NC * BKD_NTH], s[BKD_NTH], u[1], vt[1];
	double work[512];
	struct bkd_params p = m->nominal;

	if (assembly_solve(m, dv, th))
		return -1.0;
	memcpy(p.dv, dv, sizeof(p.dv));
	linkage_jacobian(&p, th, j);
	if (LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'N', 'N', 8, 8, j, 8, s, u, 1, vt, 1,
				work, 512))
		return -1.0;
	return s[7];
}

int trace_sample_at(const struct bkd_linkage *truth, const struct trace_key *k,
		    size_t n, double t, double noise_sd, double quant,
		    struct trace_rng *r, struct trace_sample *s)
{
	double th[BKD_NTH], j[BKD_NC * BKD_NTH], sv[BKD_NTH], u[1], vt[1], work[512];
	struct bkd_params p = truth->nominal;
	struct bkd_pose pose;

	trace_angles_at(k, n, t, s->q);
	if (assembly_inverse(truth, s->q[0], s->q[1], s->q[2], s->dv_true, th))
		return -1;
	memcpy(p.dv, s->dv_true, sizeof(p.dv));
	linkage_pose(truth, &p, th, &pose);
	s->tip[0] = pose.tip_x;
	s->tip[1] = pose.tip_y;
	for (int i = 0; i < 3; i++) {
		double x = s->dv_true[i];

		if (noise_sd > 0.0)
			x += noise_sd * trace_rng_gauss(r);
		s->dv[i] = trace_quantise(x, quant);
	}
	linkage_jacobian(&p, th, j);
	s->sigma = -1.0;
	if (LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'N', 'N', 8, 8, j, 8, sv, u, 1, vt, 1,
				work, 512) == 0)
		s->sigma = sv[7];
	return 0;
}

void trace_perturb_pins(struct bkd_config *cfg, double max_m, struct trace_rng *r)
{
	for (int i = BKD_PIN_B; i < BKD_PIN_COUNT; i++) {
		double a = 2.0 * PI * trace_rng_uniform(r);
		double l = max_m * trace_rng_uniform(r);

		cfg->pin[i][0] += l * cos(a);
		cfg->pin[i][1] += l * sin(a);
	}
}

int trace_bucket_toggle(const struct bkd_linkage *m, double boom, double stick,
			double *bucket)
{
	const double *dc = m->nominal.dc, *ph = m->nominal.phi;
	double dv[3], th[BKD_NTH], kx, ky, hx, hy, a8, a13, a16, kh, ang;

	/* the boom and stick part of the pose: any bucket angle will do */
	if (assembly_inverse(m, boom, stick, 0.0, dv, th) &&
	    assembly_inverse(m, boom, stick, PI / 2, dv, th) &&
	    assembly_inverse(m, boom, stick, -PI / 2, dv, th) &&
	    assembly_inverse(m, boom, stick, PI, dv, th))
		return -1;
	a8 = th[BKD_TH1] + ph[BKD_PHI8_1];
	a13 = th[BKD_TH9] + ph[BKD_PHI13_9];
	a16 = th[BKD_TH2] + ph[BKD_PHI16_2];
	kx = dc[BKD_D8] * cos(a8) + dc[BKD_D13] * cos(a13);
	ky = dc[BKD_D8] * sin(a8) + dc[BKD_D13] * sin(a13);
	hx = dc[BKD_D1] * cos(th[BKD_TH1]) + dc[BKD_D16] * cos(a16);
	hy = dc[BKD_D1] * sin(th[BKD_TH1]) + dc[BKD_D16] * sin(a16);
	kh = hypot(hx - kx, hy - ky);
	/* l on the line k-h: towards h (d15 = kh - d14) or away (kh + d14) */
	for (int side = 0; side < 2; side++) {
		double d15 = side ? kh + dc[BKD_D14] : kh - dc[BKD_D14];

		if (d15 < m->dv_min[2] || d15 > m->dv_max[2])
			continue;
		ang = atan2(hy - ky, hx - kx) + (side ? PI : 0.0);
		*bucket = linkage_wrap(ang + m->front.out[2].off);
		return 0;
	}
	return -1;
}

size_t trace_dig_cycle(const struct bkd_linkage *m, struct trace_key *k, size_t max)
{
	/* stroke fractions (boom, stick, bucket) and times of a dig cycle:
	 * tuck, dig out, crowd, lift, dump, return. */
	static const double keys[][4] = {
		{ 0.0, 0.40, 0.50, 0.50 },
		{ 2.0, 0.25, 0.70, 0.40 },
		{ 4.5, 0.45, 0.40, 0.60 },
		{ 7.0, 0.70, 0.35, 0.55 },
		{ 9.0, 0.65, 0.55, 0.35 },
		{ 11.0, 0.40, 0.50, 0.50 },
	};
	size_t n = 0;

	for (size_t i = 0; i < sizeof(keys) / sizeof(keys[0]) && n < max; i++) {
		if (trace_pose_at_strokes(m, &keys[i][1], k[n].q))
			continue;
		k[n].t = keys[i][0];
		n++;
	}
	return n;
}
