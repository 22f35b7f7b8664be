/* SPDX-License-Identifier: MIT */
/*
 * tracker_impl.h - what the tracker's modules share, private to them:
 * tracker.c (the step, seeding, recovery and the table of algorithms)
 * calls tracker_newton.c (Algorithm 1) and tracker_robust.c (Algorithms
 * 2+3); both call tracker_shared.c (the Newton step, sigma) and
 * tracker_start() here, which call neither.
 */
#ifndef BUCKETD_TRACKER_IMPL_H
#define BUCKETD_TRACKER_IMPL_H

#include <stdbool.h>
#include <string.h>

#include "bucketd/linkage.h"
#include "bucketd/tracker.h"

#define N BKD_NTH /* J is N x N */

/*
 * How far above sigma_t, relative to |J|_F, the proven bound on the
 * predicted sigma must lie for the SVD to wait (tracker_robust.c): far
 * above what rounding can move the computed sigma_e by (sigma within the
 * certificate's 1e-10 |J|_F, the prediction's terms within a few eps
 * times cond(J) of their values), so the comparison with sigma_t that
 * the full step would make is certain.
 */
#define BKD_SV_WAIT_MARGIN 1e-6

/* One algorithm of [tracker] algorithm: a step from the tracked state to
 * the lengths dv, with sigma of J at the state it started from. */
struct bkd_tracker_algorithm {
	enum bkd_algorithm id;
	int (*step)(struct bkd_tracker *t, const double dv[BKD_NDV], double *sigma);
};

/*
 * The state the step starts from: the trigonometry, J and dC/ddv (j, gdv)
 * of (ref, th), those tracker_keep_start() kept if (ref, th) have not
 * moved since. Returns whether t->lu holds the LU of j.
 */
static inline bool tracker_start(struct bkd_tracker *t, struct bkd_trig *tr, double j[N * N],
				 double gdv[BKD_NC * BKD_NDV])
{
	bool have_lu = t->start_valid && t->start_lu;

	if (t->start_valid) {
		*tr = t->trig;
		memcpy(j, t->start_j, sizeof(t->start_j));
		memcpy(gdv, t->start_gdv, sizeof(t->start_gdv));
	} else {
		linkage_trig(&t->ref, t->th, tr);
		linkage_jacobian_trig(tr, j);
		linkage_dc_ddv_trig(tr, gdv);
	}
	t->start_valid = false;
	return have_lu;
}

/*
 * The Newton-Raphson step on C = 0 at the reference (Algorithm 1, and step
 * 4 of Algorithm 2): theta -= J^-1 (C + dC/ddv ddv), then dv_ref += ddv,
 * then newton_iterations - 1 further steps theta -= J^-1 C. tr and j: the
 * state (ref, th) as the step finds it; have_lu: t->lu holds the LU of j;
 * gdv, if not NULL, its dC/ddv.
 */
int tracker_newton(struct bkd_tracker *t, const struct bkd_trig *tr, const double j[N * N],
		   bool have_lu, const double *gdv, const double ddv[BKD_NDV]);

/* sigma (and with vectors u, v) of j by smallest_sv_warm(), kept as
 * t->sigma_last, and its certificate, if any, as t->sv_lo, t->sv_j. */
int tracker_sigma(struct bkd_tracker *t, const double j[N * N], bool vectors, double *sigma,
		  double u[N], double v[N]);

/* Size of the present deformation: the norm of (Sdc, Sdv) in m together
 * with Sphi in rad (tracker_robust.c). */
double tracker_deformation_size(const struct bkd_tracker *t);

/* Algorithm 1 (tracker_newton.c) and Algorithms 2+3 (tracker_robust.c). */
int tracker_step_newton(struct bkd_tracker *t, const double dv[BKD_NDV], double *sigma);
int tracker_step_robust(struct bkd_tracker *t, const double dv[BKD_NDV], double *sigma);

#endif
