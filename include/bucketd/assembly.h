/* SPDX-License-Identifier: MIT */
/*
 * assembly.h - exact assembly (three cylinder lengths -> the eight tracked
 * angles in the configured closure) and the inverse (boom, stick and
 * bucket angles -> cylinder lengths).
 *
 * Pure, no allocation.
 */
#ifndef BUCKETD_ASSEMBLY_H
#define BUCKETD_ASSEMBLY_H

#include <stdbool.h>
#include <stddef.h>

#include "bucketd/linkage.h"

/* Residual that assembly_solve() reaches, m. */
#define BKD_ASSEMBLY_TOL 1e-10

/*
 * Solve C(nominal dc, phi_c, dv, theta) = 0 for theta_v in the closure of
 * m, loop by loop (circle intersections; a bisection on the boom branch),
 * then polish with Newton. dv are pin-to-pin lengths (boom, stick, bucket).
 * Returns 0 with |C| < BKD_ASSEMBLY_TOL, or -1: cannot assemble (non-finite
 * input, a loop that does not close, or outside the boom branch).
 * Lengths outside the strokes are solved if the geometry allows.
 */
int assembly_solve(const struct bkd_linkage *m, const double dv[BKD_NDV],
		   double th[BKD_NTH]);

/*
 * The nearest the true geometry comes to the lengths dv, for the
 * undistorted output stage: the boom angle by safeguarded Newton from the
 * guess th (on the boom branch), then the stick and bucket circle
 * intersections in the configured closure. Where a loop cannot close
 * (noise past a toggle) it takes the toggle pose of that loop instead, and
 * where d5 lies past the boom branch the branch end. No polish: at a
 * toggle J is singular. Returns 0 (exact), 1 (a loop was clamped to its
 * toggle or branch end) or -1 (non-finite input).
 */
int assembly_solve_near(const struct bkd_linkage *m, const double dv[BKD_NDV],
			const double guess[BKD_NTH], double th[BKD_NTH]);

/*
 * As assembly_solve_near(), but past a toggle the loop takes the mirror
 * image of the pose it would have on the near side: the length reflected
 * about the toggle length, the angle reflected through the toggle angle.
 * The result then lies OUTSIDE the closure, as far past the toggle as the
 * length says, so averaging noisy samples near a toggle is not biased
 * away from it. The caller must bring averages back into the closure.
 * Returns as assembly_solve_near().
 */
int assembly_solve_virtual(const struct bkd_linkage *m, const double dv[BKD_NDV],
			   const double guess[BKD_NTH], double th[BKD_NTH]);

/*
 * The inverse: boom angle (a->i), stick angle (i->k) and bucket angle
 * (k->t) to the three pin-to-pin cylinder lengths dv, and the tracked
 * angles th (may be NULL). Returns 0, or -1 if the pose does not assemble
 * in the configured closure. Does not check the strokes.
 */
int assembly_inverse(const struct bkd_linkage *m, double boom_angle,
		     double stick_angle, double bucket_angle,
		     double dv[BKD_NDV], double th[BKD_NTH]);

/*
 * How each cylinder's length changes with its own angle at the pose with
 * angles q = (boom, stick, bucket), the other two held: the first and
 * second derivatives dl, d2l (m/rad, m/rad^2; the boom's second by a
 * difference of its first). Zero dl is a toggle. Returns 0 if q is a
 * pose of the configured closure (dv, if not NULL: its lengths, as
 * assembly_inverse() gives them), 1 if it is a pose of the other closure
 * (dl, d2l only), -1 if it is no pose (as assembly_inverse()).
 */
int assembly_length_slopes(const struct bkd_linkage *m, const double q[3], double dv[BKD_NDV],
			   double dl[BKD_NDV], double d2l[BKD_NDV]);

/*
 * How far the pose with angles q = (boom, stick, bucket) lies inside the
 * configured closure: the smallest of the loops' cross products, each
 * signed by its closure (linkage_closure_cross_trig(), m^2). > 0 exactly where
 * assembly_inverse() accepts q; continuous in q on the boom branch where
 * the four-bar assembles; -INFINITY where it cannot be computed (off the
 * branch, the four-bar apart, an angle not finite). Where it is > 0 and
 * dv is not NULL, dv gets the lengths assembly_inverse() gives.
 */
double assembly_closure_margin(const struct bkd_linkage *m, const double q[3],
			       double dv[BKD_NDV]);

/* The house pins and the boom branch of m (called by machine_from_config()). */
int assembly_prepare(struct bkd_linkage *m, char *err, size_t errlen);

/* True if every length is finite and within [retracted, retracted + stroke]
 * (with tol metres of slack). */
bool assembly_in_stroke(const struct bkd_linkage *m, const double dv[BKD_NDV],
			double tol);

#endif
