/* SPDX-License-Identifier: MIT */
/*
 * smallest_sv.c - the smallest singular value of J and its singular
 * vectors, from the smallest eigenpair of J^T J (see smallest_sv.h for
 * why that route and where it hands over to the full SVD).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <lapacke.h>

#include "bucketd/smallest_sv.h"

#define N BKD_NTH /* J is N x N */

static int fit(struct bkd_smallest_sv *s, double q, lapack_int iq)
{
	if (q > BKD_SV_LWORK || iq > BKD_SV_LIWORK)
		return -1;
	if ((int)q > s->lwork)
		s->lwork = (int)q;
	if ((int)iq > s->liwork)
		s->liwork = (int)iq;
	return 0;
}

int smallest_sv_init(struct bkd_smallest_sv *s, char *err, size_t errlen)
{
	double q[2];
	lapack_int iq = 0, m, info;

	memset(s, 0, sizeof(*s));
	/* one query per variant used: dsyevr with the vector, dgesvd with
	 * all vectors and with none */
	info = LAPACKE_dsyevr_work(LAPACK_COL_MAJOR, 'V', 'I', 'U', N, s->a, N, 0.0, 0.0, 1, 1,
				   0.0, &m, s->w, s->z, N, s->isuppz, q, -1, &iq, -1);
	if (info != 0 || fit(s, q[0], iq)) {
		snprintf(err, errlen, "smallest_sv: LAPACK dsyevr workspace query failed "
			 "or wants more than %d + %d (%d)", BKD_SV_LWORK, BKD_SV_LIWORK, (int)info);
		return -1;
	}
	for (int k = 0; k < 2; k++) {
		char job = k ? 'A' : 'N';

		info = LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, job, job, N, N, s->a, N, s->s, s->u,
					   N, s->vt, N, q, -1);
		if (info != 0 || fit(s, q[0], 0)) {
			snprintf(err, errlen, "smallest_sv: LAPACK dgesvd workspace query failed "
				 "or wants more than %d (%d)", BKD_SV_LWORK, (int)info);
			return -1;
		}
	}
	return 0;
}

int smallest_sv_full(struct bkd_smallest_sv *s, const double j[N * N], bool vectors,
		     double *sigma, double u[N], double v[N])
{
	lapack_int info;

	memcpy(s->a, j, sizeof(s->a));
	info = LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, vectors ? 'A' : 'N', vectors ? 'A' : 'N',
				   N, N, s->a, N, s->s, s->u, N, s->vt, N, s->work, s->lwork);
	if (info != 0 || !isfinite(s->s[N - 1]))
		return -1;
	*sigma = s->s[N - 1];
	if (vectors) {
		for (int i = 0; i < N; i++) {
			u[i] = s->u[i + N * (N - 1)];  /* last column of U */
			v[i] = s->vt[(N - 1) + N * i]; /* last row of V^T */
		}
	}
	return 0;
}

int smallest_sv(struct bkd_smallest_sv *s, const double j[N * N], bool vectors,
		double *sigma, double u[N], double v[N])
{
	double jv[N], trace = 0.0, n2 = 0.0;
	lapack_int m = 0, info;

	/* the upper triangle of J^T J; its trace is |J|_F^2 */
	for (int c = 0; c < N; c++) {
		for (int r = 0; r <= c; r++) {
			double acc = 0.0;

			for (int k = 0; k < N; k++)
				acc += j[k + N * r] * j[k + N * c];
			s->a[r + N * c] = acc;
		}
		trace += s->a[c + N * c];
	}
	/* always with the vector: sigma is |J v| (see smallest_sv.h) */
	info = LAPACKE_dsyevr_work(LAPACK_COL_MAJOR, 'V', 'I', 'U', N, s->a, N, 0.0, 0.0, 1, 1,
				   0.0, &m, s->w, s->z, N, s->isuppz, s->work, s->lwork,
				   s->iwork, s->liwork);
	if (info != 0 || m != 1 || !isfinite(s->w[0]) || !isfinite(trace))
		return -1;
	if (s->w[0] < BKD_SV_EIG_FLOOR * trace)
		return smallest_sv_full(s, j, vectors, sigma, u, v);
	for (int r = 0; r < N; r++) {
		double acc = 0.0;

		for (int c = 0; c < N; c++)
			acc += j[r + N * c] * s->z[c];
		jv[r] = acc;
		n2 += acc * acc;
	}
	n2 = sqrt(n2);
	if (!(n2 > 0.0) || !isfinite(n2))
		return -1;
	*sigma = n2;
	if (vectors) {
		for (int i = 0; i < N; i++) {
			u[i] = jv[i] / n2;
			v[i] = s->z[i];
		}
	}
	return 0;
}
