/* SPDX-License-Identifier: MIT */
/*
 * tracker_shared.c - what both algorithms of the tracker use, below them
 * (tracker_impl.h): the Newton-Raphson step on C = 0 (Algorithm 1, and
 * step 4 of Algorithm 2) and sigma of J with its certificate. tracker.c
 * calls the algorithms (tracker_newton.c, tracker_robust.c), they call
 * this file, and this file calls neither.
 */
#include <string.h>

#include "bucketd/linkage.h"
#include "bucketd/lu.h"
#include "bucketd/smallest_sv.h"
#include "tracker_impl.h"

int tracker_newton(struct bkd_tracker *t, const struct bkd_trig *tr, const double j[N * N],
		   bool have_lu, const double *gdv, const double ddv[BKD_NDV])
{
	double c[BKD_NC], g[BKD_NC * BKD_NDV], jj[N * N];
	struct bkd_trig tri;

	linkage_constraints_trig(tr, c);
	if (!gdv) {
		linkage_dc_ddv_trig(tr, g);
		gdv = g;
	}
	for (int r = 0; r < BKD_NC; r++)
		for (int k = 0; k < BKD_NDV; k++)
			c[r] += gdv[r + BKD_NC * k] * ddv[k];
	if ((!have_lu && lu_factor(&t->lu, j)) || lu_solve(&t->lu, 'N', c))
		return -1;
	for (int i = 0; i < N; i++)
		t->th[i] -= c[i];
	for (int k = 0; k < BKD_NDV; k++)
		t->ref.dv[k] += ddv[k];
	for (int it = 1; it < t->newton_iterations; it++) {
		linkage_trig(&t->ref, t->th, &tri);
		linkage_constraints_trig(&tri, c);
		linkage_jacobian_trig(&tri, jj);
		if (lu_factor(&t->lu, jj) || lu_solve(&t->lu, 'N', c))
			return -1;
		for (int i = 0; i < N; i++)
			t->th[i] -= c[i];
	}
	return 0;
}

int tracker_sigma(struct bkd_tracker *t, const double j[N * N], bool vectors, double *sigma,
		  double u[N], double v[N])
{
	if (smallest_sv_warm(&t->sv, j, vectors, sigma, u, v)) {
		t->sv_bound = false;
		return -1;
	}
	t->sigma_last = *sigma;
	t->sv_bound = t->sv.cert_lo > 0.0;
	if (t->sv_bound) {
		t->sv_lo = t->sv.cert_lo;
		memcpy(t->sv_j, j, sizeof(t->sv_j));
	}
	return 0;
}
