/* SPDX-License-Identifier: MIT */
/*
 * tracker_newton.c - Algorithm 1 of Hall & McAree (2005): one
 * Newton-Raphson step per sample on the nominal geometry (docs/model.md,
 * "The tracker", step 3), by the Newton step of tracker_shared.c.
 */
#include "bucketd/linkage.h"
#include "bucketd/lu.h"
#include "tracker_impl.h"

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
