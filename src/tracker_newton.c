/* SPDX-License-Identifier: MIT */
/*
 * tracker_newton.c - Algorithm 1 of Hall & McAree (2005): one
 * Newton-Raphson step per sample on the nominal geometry (docs/model.md,
 * "The tracker", step 3), and the Newton step Algorithm 2 shares.
 */
#include "bucketd/linkage.h"
#include "bucketd/lu.h"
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

int tracker_step_newton(struct bkd_tracker *t, const double dv[BKD_NDV], double *sigma)
{
	double j[N * N], gdv[BKD_NC * BKD_NDV], ddv[BKD_NDV];
	struct bkd_trig tr;
	bool have_lu = tracker_start(t, &tr, j, gdv);

	/* sigma only for the output, when asked for: Algorithm 1 does not
	 * use it, but keeps the warm start of smallest_sv_warm() the same way */
	if (!t->need_sigma)
		*sigma = t->sigma_last;
	else if (tracker_sigma(t, j, false, sigma, NULL, NULL))
		return -1;
	for (int k = 0; k < BKD_NDV; k++)
		ddv[k] = dv[k] - t->ref.dv[k];
	return tracker_newton(t, &tr, j, have_lu, gdv, ddv);
}
