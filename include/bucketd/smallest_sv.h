/* SPDX-License-Identifier: MIT */
/*
 * smallest_sv.h - the smallest singular value sigma of the 8x8 Jacobian J
 * and, on request, its singular vectors u (left) and v (right), as
 * Algorithms 2+3 need them: J v = sigma u.
 *
 * Through LAPACKE's _work calls on the fixed buffers of struct
 * bkd_smallest_sv: no allocation after smallest_sv_init(). Pure and
 * deterministic.
 */
#ifndef BUCKETD_SMALLEST_SV_H
#define BUCKETD_SMALLEST_SV_H

#include <stdbool.h>
#include <stddef.h>

#include "bucketd/linkage.h"

/* Doubles of LAPACK workspace kept; smallest_sv_init() refuses if LAPACK
 * wants more. */
#define BKD_SV_LWORK 1024
#define BKD_SV_LIWORK (10 * BKD_NTH)

/* Workspaces; fields are private to smallest_sv.c. */
struct bkd_smallest_sv {
	int lwork, liwork;
	double work[BKD_SV_LWORK];
	int iwork[BKD_SV_LIWORK];
	int isuppz[2 * BKD_NTH];
	double a[BKD_NC * BKD_NTH];   /* J^T J, or a copy of J for dgesvd */
	double z[BKD_NTH];            /* eigenvector of J^T J */
	double w[BKD_NTH];            /* eigenvalues of J^T J */
	double s[BKD_NTH];            /* singular values (dgesvd) */
	double u[BKD_NC * BKD_NC];    /* U (dgesvd) */
	double vt[BKD_NTH * BKD_NTH]; /* V^T (dgesvd) */
};

/*
 * sigma^2 below this share of |J|_F^2 takes the full SVD instead of the
 * eigenpair of J^T J (see smallest_sv()): there the squaring would cost
 * more than 1e-8 of sigma's relative accuracy.
 */
#define BKD_SV_EIG_FLOOR 1e-8

/* Query and check LAPACK's workspace sizes. Returns 0, or -1 with a message. */
int smallest_sv_init(struct bkd_smallest_sv *s, char *err, size_t errlen);

/*
 * sigma = the smallest singular value of J (column-major 8x8); with
 * vectors, also u and v (unit length, J v = sigma u; their common sign is
 * LAPACK's). The route is the smallest eigenpair of J^T J
 * (LAPACKE_dsyevr_work, range 'I', one pair), about half the work of
 * dgesvd with all vectors: v is its eigenvector, sigma = |J v| and
 * u = J v / sigma. Taking sigma as |J v| rather than sqrt(lambda) keeps
 * the squaring out of it: v is as accurate as dgesvd's (its error is set
 * by the gap to the next eigenvalue, not by sigma), and |J v| has the
 * absolute error of one product with J, where sqrt(lambda) would have
 * about eps |J|^2 / (2 sigma). When lambda < BKD_SV_EIG_FLOOR |J|_F^2
 * (sigma near 0, where u = J v / sigma would amplify v's error),
 * LAPACKE_dgesvd_work gives the answer instead. Returns 0, or -1 if
 * LAPACK fails or a result is not finite.
 */
int smallest_sv(struct bkd_smallest_sv *s, const double j[BKD_NC * BKD_NTH], bool vectors,
		double *sigma, double u[BKD_NC], double v[BKD_NTH]);

/* The same through LAPACKE_dgesvd_work always ('A','A' with vectors): the
 * reference smallest_sv() is tested against. */
int smallest_sv_full(struct bkd_smallest_sv *s, const double j[BKD_NC * BKD_NTH], bool vectors,
		     double *sigma, double u[BKD_NC], double v[BKD_NTH]);

#endif
