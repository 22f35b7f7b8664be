/* SPDX-License-Identifier: MIT */
/*
 * lu.c - the 8x8 LU of lu.h.
 *
 * The factor is LAPACK's unblocked dgetf2 (dgetrf's partial-pivoting LU
 * without the blocking, which at n = 8 costs more than the work itself);
 * a solve is what dgetrs does for one right-hand side (row swaps, two
 * triangular solves), through BLAS dtrsv rather than dtrsm
 * (docs/performance.md, section 1c). The row swaps are dlaswp's on one
 * column, exchanges only, so they are the same bits done here in a loop
 * without dlaswp's blocking and its call (section 1d).
 */
#include <assert.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include <cblas.h>
#include <lapack.h>

#include "bucketd/lu.h"

#define N BKD_NTH /* J is N x N */

static_assert(BKD_NC == BKD_NTH, "J is square");
static_assert(sizeof(lapack_int) == sizeof(int), "ipiv is LAPACK's pivot vector");

int lu_factor(struct bkd_lu *f, const double j[N * N])
{
	lapack_int n = N, info = 0;

	memcpy(f->lu, j, sizeof(f->lu));
	LAPACK_dgetf2(&n, &n, f->lu, &n, f->ipiv, &info);
	return info == 0 ? 0 : -1;
}

/* Exchange b[i] and b[ipiv[i] - 1] (LAPACK's 1-based pivots) for i
 * upwards (forward) or downwards, as dlaswp with incx 1 or -1. */
static void swap_rows(const int ipiv[N], bool forward, double b[N])
{
	for (int k = 0; k < N; k++) {
		const int i = forward ? k : N - 1 - k, p = ipiv[i] - 1;

		if (p != i) {
			double x = b[i];

			b[i] = b[p];
			b[p] = x;
		}
	}
}

int lu_solve(const struct bkd_lu *f, char trans, double b[N])
{
	if (trans == 'N') {
		swap_rows(f->ipiv, true, b);
		cblas_dtrsv(CblasColMajor, CblasLower, CblasNoTrans, CblasUnit, N, f->lu, N, b, 1);
		cblas_dtrsv(CblasColMajor, CblasUpper, CblasNoTrans, CblasNonUnit, N, f->lu, N,
			    b, 1);
	} else {
		cblas_dtrsv(CblasColMajor, CblasUpper, CblasTrans, CblasNonUnit, N, f->lu, N, b, 1);
		cblas_dtrsv(CblasColMajor, CblasLower, CblasTrans, CblasUnit, N, f->lu, N, b, 1);
		swap_rows(f->ipiv, false, b);
	}
	for (int i = 0; i < N; i++)
		if (!isfinite(b[i]))
			return -1;
	return 0;
}
