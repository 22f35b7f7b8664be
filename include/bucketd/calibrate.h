/* SPDX-License-Identifier: MIT */
/*
 * calibrate.h - fit a machine's pins and cylinder sensor zeros (retracted
 * lengths) to surveyed positions of the tooth tip (and optionally of pins)
 * at still poses whose strokes were recorded (bucketd-calibrate(1),
 * docs/calibration.md).
 *
 * Pure: fixed-size arrays, no I/O, no globals. The model is the daemon's
 * own: machine_from_config() for the geometry of a parameter set and
 * assembly_solve() for the pose at the measured strokes. The fit is a
 * Gauss-Newton least squares (LAPACKE dgels for each step, dgesvd for the
 * covariance) of the survey residuals, each in units of the survey's
 * standard deviation, and of the parameters' distance from the nominal
 * configuration, in units of a stated tolerance (the prior).
 *
 * Pin a is not fitted: it is the origin of the [pins] frame, in which the
 * survey is given, and the daemon reports the tip relative to it.
 */
#ifndef BUCKETD_CALIBRATE_H
#define BUCKETD_CALIBRATE_H

#include <stdbool.h>
#include <stddef.h>

#include "bucketd/config.h"

#define BKD_CAL_MAX_POSES 100
#define BKD_CAL_MAX_POINTS 400
/* Fitted: pins b..l and t (x, y each), then the three retracted lengths. */
#define BKD_CAL_NPIN_PAR (2 * (BKD_PIN_COUNT - 1))
#define BKD_CAL_NPAR (BKD_CAL_NPIN_PAR + BKD_CYL_COUNT)
/* A parameter whose posterior standard deviation is above this fraction
 * of its prior's is reported as not determined by the survey. */
#define BKD_CAL_UNDETERMINED 0.9

/* One surveyed point: which pose, which pin (BKD_PIN_T for the tip), where. */
struct bkd_cal_point {
	int pose;
	enum bkd_pin pin;
	double x, y; /* m, frame of [pins] */
};

struct bkd_cal_problem {
	struct bkd_config nominal;  /* the starting point and the prior's centre */
	int npose;
	double stroke[BKD_CAL_MAX_POSES][BKD_CYL_COUNT]; /* m, sensor strokes of each pose */
	int npoint;
	struct bkd_cal_point point[BKD_CAL_MAX_POINTS];
	double survey_sd;           /* m, standard deviation of a surveyed coordinate */
	double pin_tol;             /* m, prior standard deviation of a pin coordinate */
	double zero_tol;            /* m, prior standard deviation of a retracted length */
	int min_poses;              /* fewer poses are refused */
	double min_spread;          /* each cylinder's poses must span this fraction of its stroke */
};

struct bkd_cal_result {
	struct bkd_config fitted;
	double par[BKD_CAL_NPAR];       /* fitted values */
	double nominal[BKD_CAL_NPAR];   /* the nominal values */
	double sd[BKD_CAL_NPAR];        /* posterior standard deviations, m */
	double prior_sd[BKD_CAL_NPAR];  /* the prior's, m */
	double cov[BKD_CAL_NPAR * BKD_CAL_NPAR]; /* posterior covariance, m^2, column-major */
	double resid[BKD_CAL_MAX_POINTS][2];     /* model - survey, m */
	double std_resid[BKD_CAL_MAX_POINTS];    /* largest standardised residual of each point */
	double rms;                     /* RMS of the point residuals' lengths, m */
	double variance_factor;         /* weighted cost / redundancy; ~1 when survey_sd is right */
	int worst;                      /* point with the largest std_resid */
	int iterations;
	int bad_pose;                   /* after a failed fit, the pose it refused, else -1 */
};

/* The pins' letters in enum bkd_pin order, as [pins] names them. */
#define BKD_CAL_PIN_LETTERS "abcdefghijklt"

/* A cylinder's name as the configuration's keys begin: "boom". */
const char *calib_cyl_name(enum bkd_cyl c);

/* Is parameter par one of cfg's front (a pin it uses, or a zero)? The
 * others (a pin the front does not use) are kept at nominal by their
 * prior, and not reported. */
bool calib_par_used(const struct bkd_config *cfg, int par);

/* Index of a parameter: pin p (BKD_PIN_B..BKD_PIN_T), coordinate 0 (x) or 1 (y). */
int calib_pin_par(enum bkd_pin p, int coord);
/* Index of cylinder c's retracted length. */
int calib_zero_par(enum bkd_cyl c);
/* A parameter's name: "e.x", or its configuration key "boom_retracted". */
const char *calib_par_name(int par, char *buf, size_t len);

/* The fitted parameters of cfg, and cfg with parameters par put in. */
void calib_get(const struct bkd_config *cfg, double par[BKD_CAL_NPAR]);
void calib_put(struct bkd_config *cfg, const double par[BKD_CAL_NPAR]);

/*
 * Every pin of machine cfg (a..l and t, frame of [pins]) at sensor
 * strokes stroke[3]: the lengths retracted + stroke, solved by exact
 * assembly in the configuration's closure. Returns 0, or -1 with a reason
 * (the geometry does not build, or the pose does not assemble).
 */
int calib_pins_at(const struct bkd_config *cfg, const double stroke[BKD_CYL_COUNT],
		  double pins[BKD_PIN_COUNT][2], char *err, size_t errlen);

/*
 * The checks before a fit: enough poses, spread over each cylinder's
 * stroke, points that refer to existing poses, positive tolerances.
 * Returns 0, or -1 with the reason in err.
 */
int calib_check(const struct bkd_cal_problem *pb, char *err, size_t errlen);

/*
 * Fit (calib_check() first). Returns 0 with res filled, or -1 with a
 * reason (a check failed, the least squares failed, or a pose assembles
 * neither on the nominal geometry nor on the one fitted to the other
 * poses: then res->bad_pose names it, and err says why without naming
 * it). Blunders are not refused here: the caller judges res->std_resid.
 * Its work arrays (the Jacobian, U of its SVD, LAPACK's workspace) take
 * about 0.5 MiB of stack.
 */
int calib_fit(const struct bkd_cal_problem *pb, struct bkd_cal_result *res,
	      char *err, size_t errlen);

/*
 * Point g (0 .. n^3 - 1) of an n^3 grid of strokes over the box lo..hi
 * (per cylinder), its sides from margin of the box's width inside each
 * face (0: the faces themselves); n = 1 is the box's centre. Into stroke.
 */
void calib_grid_stroke(const double lo[BKD_CYL_COUNT], const double hi[BKD_CYL_COUNT], int n,
		       int g, double margin, double stroke[BKD_CYL_COUNT]);

/*
 * The standard deviation of the tip (radial, m) that the fitted
 * parameters' covariance gives on a grid of n^3 strokes over the box
 * lo..hi (per cylinder): its RMS and maximum over the grid points that
 * assemble, and how many did. Returns 0, or -1 if none did.
 */
int calib_predict(const struct bkd_cal_result *res, const double lo[BKD_CYL_COUNT],
		  const double hi[BKD_CYL_COUNT], int n, double *rms, double *max,
		  int *used);

#endif
