/* SPDX-License-Identifier: MIT */
/*
 * geomcov.h - the geometry's own uncertainty in the terms TipSigma adds
 * it in ([machine] geometry_cov, tipsigma_geometry()).
 *
 * The tip is the sum of three segments along the output angles
 * (tipsigma.h). An error of the pins or of a sensor zero moves it by
 * changing, at the measured cylinder lengths, the three output angles
 * and the three segments' lengths: six terms. Their covariance follows
 * from the parameters' (calibrate.h's 27, its layout) through the
 * daemon's own model (machine_from_config(), assembly_solve()) by
 * central differences; it changes with the pose only through the angles'
 * sensitivities, so one mean over a box of strokes stands for the box,
 * and the pose's own lever arms come in at run time.
 *
 * Pure: no I/O, no globals, no allocation; the work arrays (the terms'
 * Jacobian at every grid point, about 170 KiB) are on the stack.
 */
#ifndef BUCKETD_GEOMCOV_H
#define BUCKETD_GEOMCOV_H

#include "bucketd/calibrate.h"
#include "bucketd/config.h"

/* Largest grid side geomcov_of() takes. */
#define BKD_GEOMCOV_GRID_MAX 5

/*
 * The six terms' covariance, mean over an n^3 grid of strokes over the
 * middle half of the box lo..hi (per cylinder: from a quarter of each
 * side to three quarters; near the box's faces the toggles would swamp
 * the mean of the envelope the machine works in), of machine cfg whose parameters (calib_get()'s
 * layout) have the covariance cov (column-major, m^2): out is its upper
 * triangle row by row (struct bkd_geom_cov). The number of grid points
 * that assemble, or -1 if none did or cfg does not build.
 */
int geomcov_of(const struct bkd_config *cfg, const double cov[BKD_CAL_NPAR * BKD_CAL_NPAR],
	       const double lo[BKD_CYL_COUNT], const double hi[BKD_CYL_COUNT], int n,
	       double out[BKD_GEOM_NCOV]);

/*
 * The same for independent parameters of standard deviation tol each
 * (every pin coordinate of the front and every retracted length: [machine]
 * pin_tolerance) over cfg's whole strokes. 0, or -1 with a reason.
 */
int geomcov_of_tolerance(const struct bkd_config *cfg, double tol, double out[BKD_GEOM_NCOV],
			 char *err, size_t errlen);

#endif
