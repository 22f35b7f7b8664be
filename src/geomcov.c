/* SPDX-License-Identifier: MIT */
/* geomcov.c - the geometry's covariance in TipSigma's six terms (geomcov.h). */
#include <math.h>
#include <string.h>

#include "bucketd/assembly.h"
#include "bucketd/errmsg.h"
#include "bucketd/geomcov.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"

/* Central-difference step, m: as the calibration's Jacobian. */
#define FD_STEP 1e-5
/* The mean is over the middle of the box, from this fraction of each
 * side to 1 - it: near the ends of a stroke the linkage comes close to
 * its toggles, where an angle's sensitivity to a pin grows without bound
 * and would swamp the mean of the envelope the machine works in. */
#define MARGIN 0.25
/* The tolerance's grid side. */
#define TOL_GRID 3
#define TWO_PI 6.283185307179586

enum { NG = BKD_GEOMCOV_GRID_MAX * BKD_GEOMCOV_GRID_MAX * BKD_GEOMCOV_GRID_MAX };

/* The six terms (output angles, segment lengths) of model m at strokes;
 * -1 if the pose does not assemble. */
static int terms(const struct bkd_config *cfg, const struct bkd_linkage *m,
		 const double stroke[BKD_CYL_COUNT], double v[BKD_GEOM_N])
{
	struct bkd_params p = m->nominal;
	struct bkd_pose pose;
	double th[BKD_NTH];

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		p.dv[c] = cfg->retracted[c] + stroke[c];
	if (assembly_solve(m, p.dv, th) != 0)
		return -1;
	linkage_pose(m, &p, th, &pose);
	v[0] = pose.boom_angle;
	v[1] = pose.stick_angle;
	v[2] = pose.bucket_angle;
	for (int o = 0; o < 3; o++)
		v[3 + o] = linkage_output_len(m, o);
	return 0;
}

/* d terms / d par at every grid point (d[g][term][par]); ok[g] false
 * where a perturbed model does not assemble. -1 if a model does not build. */
static int term_jacobian(const struct bkd_config *cfg, const double stroke[][BKD_CYL_COUNT],
			 int ng, bool ok[], double d[][BKD_GEOM_N][BKD_CAL_NPAR])
{
	double par[BKD_CAL_NPAR], p[BKD_CAL_NPAR], plus[NG][BKD_GEOM_N];

	calib_get(cfg, par);
	memcpy(p, par, sizeof(p));
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		for (int side = 0; side < 2; side++) {
			struct bkd_config c = *cfg;
			struct bkd_linkage m;

			p[j] = par[j] + (side ? -FD_STEP : FD_STEP);
			calib_put(&c, p);
			p[j] = par[j];
			if (machine_from_config(&c, &m, NULL, 0) != 0)
				return -1;
			for (int g = 0; g < ng; g++) {
				double v[BKD_GEOM_N];

				if (!ok[g] || terms(&c, &m, stroke[g], side ? v : plus[g]) != 0) {
					ok[g] = false;
					continue;
				}
				for (int k = 0; side && k < BKD_GEOM_N; k++)
					d[g][k][j] = (k < 3 ? remainder(plus[g][k] - v[k], TWO_PI) :
						      plus[g][k] - v[k]) / (2.0 * FD_STEP);
			}
		}
	}
	return 0;
}

int geomcov_of(const struct bkd_config *cfg, const double cov[BKD_CAL_NPAR * BKD_CAL_NPAR],
	       const double lo[BKD_CYL_COUNT], const double hi[BKD_CYL_COUNT], int n,
	       double out[BKD_GEOM_NCOV])
{
	double stroke[NG][BKD_CYL_COUNT], d[NG][BKD_GEOM_N][BKD_CAL_NPAR];
	double sum[BKD_GEOM_N][BKD_GEOM_N] = { { 0 } };
	bool ok[NG];
	int ng, cnt = 0;

	if (n < 1 || n > BKD_GEOMCOV_GRID_MAX)
		n = BKD_GEOMCOV_GRID_MAX;
	ng = n * n * n;
	for (int g = 0; g < ng; g++) {
		calib_grid_stroke(lo, hi, n, g, MARGIN, stroke[g]);
		ok[g] = true;
	}
	if (term_jacobian(cfg, stroke, ng, ok, d) != 0)
		return -1;
	for (int g = 0; g < ng; g++) {
		if (!ok[g])
			continue;
		cnt++;
		for (int a = 0; a < BKD_GEOM_N; a++) {
			double dc[BKD_CAL_NPAR];

			for (int k = 0; k < BKD_CAL_NPAR; k++) {
				dc[k] = 0.0;
				for (int j = 0; j < BKD_CAL_NPAR; j++)
					dc[k] += d[g][a][j] * cov[j + BKD_CAL_NPAR * k];
			}
			for (int b = a; b < BKD_GEOM_N; b++)
				for (int k = 0; k < BKD_CAL_NPAR; k++)
					sum[a][b] += dc[k] * d[g][b][k];
		}
	}
	if (!cnt)
		return -1;
	for (int a = 0, q = 0; a < BKD_GEOM_N; a++)
		for (int b = a; b < BKD_GEOM_N; b++)
			out[q++] = sum[a][b] / cnt;
	return cnt;
}

int geomcov_of_tolerance(const struct bkd_config *cfg, double tol, double out[BKD_GEOM_NCOV],
			 char *err, size_t errlen)
{
	double cov[BKD_CAL_NPAR * BKD_CAL_NPAR] = { 0 }, lo[BKD_CYL_COUNT] = { 0 };

	for (int j = 0; j < BKD_CAL_NPAR; j++)
		if (calib_par_used(cfg, j))
			cov[j + BKD_CAL_NPAR * j] = tol * tol;
	if (geomcov_of(cfg, cov, lo, cfg->stroke, TOL_GRID, out) < 0)
		return bkd_fail(err, errlen, "[machine] pin_tolerance: the geometry's covariance: "
				"no pose of the strokes' box assembles on the geometry moved by "
				"the tolerance");
	return 0;
}
