/* SPDX-License-Identifier: MIT */
/*
 * lu.c - the 8x8 LU of lu.h.
 *
 * The factor is LAPACK's unblocked dgetf2 (dgetrf's partial-pivoting LU
 * without the blocking, which at n = 8 costs more than the work itself);
 * a solve is what dgetrs does for one right-hand side (row swaps, two
 * triangular solves), through BLAS dtrsv rather than dtrsm
 * (docs/performance.md, section 1c).
 */
#include <assert.h>
#include <math.h>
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

int lu_solve(const struct bkd_lu *f, char trans, double b[N])
{
	lapack_int one = 1, n = N, back = -1;

	if (trans == 'N') {
		LAPACK_dlaswp(&one, b, &n, &one, &n, f->ipiv, &one);
		cblas_dtrsv(CblasColMajor, CblasLower, CblasNoTrans, CblasUnit, N, f->lu, N, b, 1);
		cblas_dtrsv(CblasColMajor, CblasUpper, CblasNoTrans, CblasNonUnit, N, f->lu, N,
			    b, 1);
	} else {
		cblas_dtrsv(CblasColMajor, CblasUpper, CblasTrans, CblasNonUnit, N, f->lu, N, b, 1);
		cblas_dtrsv(CblasColMajor, CblasLower, CblasTrans, CblasUnit, N, f->lu, N, b, 1);
		LAPACK_dlaswp(&one, b, &n, &one, &n, f->ipiv, &back);
	}
	for (int i = 0; i < N; i++)
		if (!isfinite(b[i]))
			return -1;
	return 0;
}
