/* SPDX-License-Identifier: MIT */
/*
 * tipsigma.h - the tooth tip's uncertainty from its inputs' variances
 * (BucketTip.TipSigma, docs/bus.md).
 *
 * The tip is the sum of segments along the output angles (boom a->i,
 * stick i->k, bucket k->t: struct bkd_pose), so its Jacobian with
 * respect to those angles needs only the segments' lengths and angles,
 * whatever linkage moves them. Pure: no state, no allocation; the 2x2
 * algebra is inline, for every tick.
 */
#ifndef BUCKETD_TIPSIGMA_H
#define BUCKETD_TIPSIGMA_H

#include <math.h>

#include "bucketd/config.h"

/* d tip / d q for segments of lengths len along the angles q: column i is
 * len[i] (-sin q[i], cos q[i]); jq[row x or y][angle]. */
void tipsigma_jacobian(const double len[3], const double q[3], double jq[2][3]);

/* The tip's covariance (xx, xy, yy) through the map m (2 x 3) of three
 * independent inputs whose variances are var: m diag(var) m^T. */
static inline void tipsigma_cov_diag(const double m[2][3], const double var[3], double c2[3])
{
	c2[0] = m[0][0] * m[0][0] * var[0] + m[0][1] * m[0][1] * var[1] + m[0][2] * m[0][2] * var[2];
	c2[1] = m[0][0] * m[1][0] * var[0] + m[0][1] * m[1][1] * var[1] + m[0][2] * m[1][2] * var[2];
	c2[2] = m[1][0] * m[1][0] * var[0] + m[1][1] * m[1][1] * var[1] + m[1][2] * m[1][2] * var[2];
}

/*
 * The tip's covariance (xx, xy, yy) from the geometry's own uncertainty:
 * cov, the six terms' covariance of [machine] geometry_cov (geomcov.h:
 * the output angles' offsets, then the segments' lengths), through the
 * tip's map in them at the angles q: d tip / d q (tipsigma_jacobian())
 * and d tip / d len[i] = (cos q[i], sin q[i]). To add to the inputs'
 * covariance before tipsigma_major().
 */
void tipsigma_geometry(const double len[3], const double q[3], const double cov[BKD_GEOM_NCOV],
		       double c2[3]);

/* The 1-sigma along the least certain direction of a 2x2 covariance
 * (xx, xy, yy): the square root of its larger eigenvalue, the larger root
 * of l^2 - (xx + yy) l + (xx yy - xy^2) (NaN in, NaN out). */
static inline double tipsigma_major(const double c2[3])
{
	double h = 0.5 * (c2[0] - c2[2]);

	return sqrt(0.5 * (c2[0] + c2[2]) + sqrt(h * h + c2[1] * c2[1]));
}

#endif
