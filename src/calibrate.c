/* SPDX-License-Identifier: MIT */
/*
 * calibrate.c - the calibration fit of calibrate.h: Gauss-Newton on the
 * survey residuals and the prior, with a Jacobian by central differences
 * of the daemon's own model (machine_from_config() and assembly_solve()
 * for every parameter set tried).
 *
 * The model is defined only where every surveyed pose assembles. A step
 * whose geometry leaves that domain is rejected and shortened (the line
 * search); a difference step across its edge is taken one-sided, on the
 * side that assembles. Where a pose does not assemble on the nominal
 * geometry itself (its strokes near a dead point or a stroke end that the
 * nominal file places a few millimetres differently from the machine),
 * the fit starts on the poses that do, and takes the others in as soon
 * as the geometry fitted to those assembles them; the final fit has every
 * pose.
 *
 * Pure: fixed-size arrays on the caller's or this module's stack, LAPACKE
 * _work calls with fixed workspaces (no allocation), no I/O, no globals.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <lapacke.h>

#include "bucketd/assembly.h"
#include "bucketd/calibrate.h"
#include "bucketd/errmsg.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"

/* Rows of the least squares: two per point, one per parameter (the prior). */
#define MAX_ROWS (2 * BKD_CAL_MAX_POINTS + BKD_CAL_NPAR)
/* Central-difference step, m: far above the assembly's 1e-10 m, far below mm. */
#define FD_STEP 1e-5
#define MAX_ITERS 30
/* Converged when no parameter moves more than this in a step, m. */
#define STEP_TOL 1e-10
#define LINE_SEARCH_HALVINGS 12
#define LWORK 16384
/* Largest grid side calib_predict() takes. */
#define GRID_MAX 7

static const char pin_names[] = BKD_CAL_PIN_LETTERS;
static const char *const cyl_names[BKD_CYL_COUNT] = { "boom", "stick", "bucket" };

const char *calib_cyl_name(enum bkd_cyl c)
{
	return (int)c >= 0 && c < BKD_CYL_COUNT ? cyl_names[c] : "?";
}

int calib_pin_par(enum bkd_pin p, int coord)
{
	return 2 * ((int)p - 1) + coord;
}

int calib_zero_par(enum bkd_cyl c)
{
	return BKD_CAL_NPIN_PAR + (int)c;
}

bool calib_par_used(const struct bkd_config *cfg, int par)
{
	return par >= BKD_CAL_NPIN_PAR ||
	       (par >= 0 && config_pin_used(cfg, (enum bkd_pin)(par / 2 + 1)));
}

const char *calib_par_name(int par, char *buf, size_t len)
{
	if (par < 0 || par >= BKD_CAL_NPAR)
		snprintf(buf, len, "?");
	else if (par < BKD_CAL_NPIN_PAR)
		snprintf(buf, len, "%c.%c", pin_names[par / 2 + 1], par % 2 ? 'y' : 'x');
	else
		snprintf(buf, len, "%s_retracted", cyl_names[par - BKD_CAL_NPIN_PAR]);
	return buf;
}

void calib_get(const struct bkd_config *cfg, double par[BKD_CAL_NPAR])
{
	for (int p = BKD_PIN_B; p < BKD_PIN_COUNT; p++)
		for (int k = 0; k < 2; k++)
			par[calib_pin_par((enum bkd_pin)p, k)] = cfg->pin[p][k];
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		par[calib_zero_par((enum bkd_cyl)c)] = cfg->retracted[c];
}

void calib_put(struct bkd_config *cfg, const double par[BKD_CAL_NPAR])
{
	for (int p = BKD_PIN_B; p < BKD_PIN_COUNT; p++)
		for (int k = 0; k < 2; k++)
			cfg->pin[p][k] = par[calib_pin_par((enum bkd_pin)p, k)];
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		cfg->retracted[c] = par[calib_zero_par((enum bkd_cyl)c)];
}

/*
 * The daemon's model of machine cfg: the one call into the module that
 * builds it, so that a move of that function is a change of one line.
 */
static int build_model(const struct bkd_config *cfg, struct bkd_linkage *m,
		       char *err, size_t errlen)
{
	return machine_from_config(cfg, m, err, errlen);
}

/* The pins of model m (built from cfg) at strokes; -1 if it does not assemble. */
static int pins_on(const struct bkd_config *cfg, const struct bkd_linkage *m,
		   const double stroke[BKD_CYL_COUNT], double pins[BKD_PIN_COUNT][2])
{
	struct bkd_params p = m->nominal;
	double th[BKD_NTH], rel[BKD_NPINS][2];
	struct bkd_pose pose;
	struct bkd_trig tr;
	const double *a = cfg->pin[BKD_PIN_A];

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		p.dv[c] = cfg->retracted[c] + stroke[c];
	if (assembly_solve(m, p.dv, th) != 0)
		return -1;
	/* the pins as the state places them (linkage_pins_trig()), the tip
	 * at the end of the outputs; a pin the front does not use is a */
	memset(rel, 0, sizeof(rel));
	linkage_trig(&p, th, &tr);
	linkage_pins_trig(&tr, rel);
	linkage_pose(m, &p, th, &pose);
	rel[BKD_PIN_T][0] = pose.tip_x;
	rel[BKD_PIN_T][1] = pose.tip_y;
	for (int k = 0; k < BKD_PIN_COUNT; k++)
		for (int x = 0; x < 2; x++)
			pins[k][x] = a[x] + rel[k][x];
	/* the house pins as configured */
	for (int k = 0; k < BKD_PIN_COUNT; k++)
		if (strchr(m->front.desc->house, bkd_pin_to_string((enum bkd_pin)k)[0]))
			memcpy(pins[k], cfg->pin[k], sizeof(pins[k]));
	return 0;
}

int calib_pins_at(const struct bkd_config *cfg, const double stroke[BKD_CYL_COUNT],
		  double pins[BKD_PIN_COUNT][2], char *err, size_t errlen)
{
	struct bkd_linkage m;

	if (build_model(cfg, &m, err, errlen) != 0)
		return -1;
	if (pins_on(cfg, &m, stroke, pins) != 0)
		return bkd_fail(err, errlen, "strokes %.4f, %.4f, %.4f m do not assemble",
				stroke[0], stroke[1], stroke[2]);
	return 0;
}

int calib_check(const struct bkd_cal_problem *pb, char *err, size_t errlen)
{
	if (!(pb->survey_sd > 0.0) || !(pb->pin_tol > 0.0) || !(pb->zero_tol > 0.0))
		return bkd_fail(err, errlen, "the survey's standard deviation and the "
				"tolerances must be above 0");
	if (pb->npose > BKD_CAL_MAX_POSES || pb->npoint > BKD_CAL_MAX_POINTS)
		return bkd_fail(err, errlen, "too many poses or points (at most %d and %d)",
				BKD_CAL_MAX_POSES, BKD_CAL_MAX_POINTS);
	if (pb->npose < pb->min_poses || pb->npose < 1)
		return bkd_fail(err, errlen, "too few poses: %d, at least %d are needed",
				pb->npose, pb->min_poses > 1 ? pb->min_poses : 1);
	for (int i = 0; i < pb->npoint; i++) {
		const struct bkd_cal_point *q = &pb->point[i];

		if (q->pose < 0 || q->pose >= pb->npose)
			return bkd_fail(err, errlen, "point %d: no pose %d", i, q->pose);
		if (q->pin <= BKD_PIN_A || q->pin >= BKD_PIN_COUNT)
			return bkd_fail(err, errlen, "point %d: pin a is the frame's origin, "
					"not a survey point", i);
		if (!config_pin_used(&pb->nominal, q->pin))
			return bkd_fail(err, errlen, "point %d: pin %s is not a pin of this "
					"front", i, bkd_pin_to_string(q->pin));
		if (!isfinite(q->x) || !isfinite(q->y))
			return bkd_fail(err, errlen, "point %d: not finite", i);
	}
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		double lo = HUGE_VAL, hi = -HUGE_VAL, span;

		for (int i = 0; i < pb->npose; i++) {
			if (!isfinite(pb->stroke[i][c]))
				return bkd_fail(err, errlen, "pose %d: %s stroke not finite", i,
						cyl_names[c]);
			lo = fmin(lo, pb->stroke[i][c]);
			hi = fmax(hi, pb->stroke[i][c]);
		}
		span = hi - lo;
		if (span < pb->min_spread * pb->nominal.stroke[c])
			return bkd_fail(err, errlen,
					"poses bunched in one place: the %s cylinder's poses span "
					"%.3f m of its %.3f m stroke (%.0f %%), at least %.0f %% "
					"are needed", cyl_names[c], span, pb->nominal.stroke[c],
					100.0 * span / pb->nominal.stroke[c], 100.0 * pb->min_spread);
	}
	return 0;
}

/* What the fit works on: the problem, the prior (centre and standard
 * deviations), the number of rows, and the poses taken in (NULL: all;
 * a pose left out gives rows of 0). */
struct fit {
	const struct bkd_cal_problem *pb;
	const double *nom, *tol;
	int rows;
	const bool *active;
};

/*
 * The weighted residuals at par: 2 per point ((model - survey) / sd),
 * then one per parameter ((par - nominal) / tol). raw (may be NULL) gets
 * model - survey in metres. Returns 0, or -1 naming the failure (*bad,
 * if not NULL, the pose that does not assemble, else -1).
 */
static int residuals(const struct fit *fs, const double par[BKD_CAL_NPAR], double *r,
		     double (*raw)[2], int *bad, char *err, size_t errlen)
{
	const struct bkd_cal_problem *pb = fs->pb;
	struct bkd_config cfg = pb->nominal;
	struct bkd_linkage m;
	char why[BKD_ERR_MAX];
	int pose = -1;
	double pins[BKD_PIN_COUNT][2], d[2];

	if (bad)
		*bad = -1;
	calib_put(&cfg, par);
	if (build_model(&cfg, &m, why, sizeof(why)) != 0)
		return bkd_fail(err, errlen, "a geometry tried does not build: %s", why);
	for (int i = 0; i < pb->npoint; i++) {
		const struct bkd_cal_point *q = &pb->point[i];
		bool in = !fs->active || fs->active[q->pose];

		if (in && q->pose != pose) {
			pose = q->pose;
			if (pins_on(&cfg, &m, pb->stroke[pose], pins) != 0) {
				if (bad)
					*bad = pose;
				return bkd_fail(err, errlen, "pose %d does not assemble on a "
						"geometry tried", pose);
			}
		}
		for (int k = 0; k < 2; k++) {
			d[k] = in ? pins[q->pin][k] - (k ? q->y : q->x) : 0.0;
			r[2 * i + k] = d[k] / pb->survey_sd;
			if (raw)
				raw[i][k] = d[k];
		}
	}
	for (int j = 0; j < BKD_CAL_NPAR; j++)
		r[2 * pb->npoint + j] = (par[j] - fs->nom[j]) / fs->tol[j];
	return 0;
}

static double sumsq(const double *r, int n)
{
	double s = 0.0;

	for (int i = 0; i < n; i++)
		s += r[i] * r[i];
	return s;
}

/*
 * The weighted Jacobian (rows x NPAR, column-major) at par, whose
 * residuals are r, by central differences; one-sided where one side of a
 * parameter leaves the assembly domain (par is inside it: its residuals
 * are defined).
 */
static int jacobian(const struct fit *fs, const double par[BKD_CAL_NPAR], const double *r,
		    double *a, char *err, size_t errlen)
{
	double p[BKD_CAL_NPAR], rp[MAX_ROWS], rm[MAX_ROWS];
	int rows = fs->rows;

	memcpy(p, par, sizeof(p));
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		const double *hi = rp, *lo = rm;
		double h = 2.0 * FD_STEP;

		p[j] = par[j] + FD_STEP;
		if (residuals(fs, p, rp, NULL, NULL, NULL, 0) != 0) {
			hi = r;
			h = FD_STEP;
		}
		p[j] = par[j] - FD_STEP;
		if (residuals(fs, p, rm, NULL, NULL, NULL, 0) != 0) {
			lo = r;
			h = hi == r ? 0.0 : FD_STEP;
		}
		p[j] = par[j];
		if (h == 0.0)
			return bkd_fail(err, errlen, "%s moved by %.0e m either way leaves the "
					"geometries on which every pose assembles",
					calib_par_name(j, (char[32]){ 0 }, 32), FD_STEP);
		for (int i = 0; i < rows; i++)
			a[i + rows * j] = (hi[i] - lo[i]) / h;
	}
	return 0;
}

/* Gauss-Newton from par, each step halved until the cost goes down (a
 * trial geometry on which a pose does not assemble counts as no descent);
 * par and r (the residuals, rows of them) are updated in place. The
 * number of iterations, or -1 with err. a is the caller's Jacobian buffer. */
static int gauss_newton(const struct fit *fs, double *par, double *r, double *a,
			char *err, size_t errlen)
{
	static const int n = BKD_CAL_NPAR;
	double rt[MAX_ROWS], b[MAX_ROWS], work[LWORK], trial[BKD_CAL_NPAR];
	int rows = fs->rows;
	double cost = sumsq(r, rows);
	lapack_int info;
	int it;

	for (it = 0; it < MAX_ITERS; it++) {
		double step = 0.0, t = 1.0, c2 = HUGE_VAL;
		int h;

		if (jacobian(fs, par, r, a, err, errlen) != 0)
			return -1;
		for (int i = 0; i < rows; i++)
			b[i] = -r[i];
		info = LAPACKE_dgels_work(LAPACK_COL_MAJOR, 'N', rows, n, 1, a, rows, b, rows,
					  work, LWORK);
		if (info != 0)
			return bkd_fail(err, errlen, "least squares failed (dgels info %d)", (int)info);
		for (int j = 0; j < n; j++)
			step = fmax(step, fabs(b[j]));
		for (h = 0; h < LINE_SEARCH_HALVINGS; h++, t *= 0.5) {
			for (int j = 0; j < n; j++)
				trial[j] = par[j] + t * b[j];
			if (residuals(fs, trial, rt, NULL, NULL, NULL, 0) == 0 &&
			    (c2 = sumsq(rt, rows)) <= cost)
				break;
		}
		if (h == LINE_SEARCH_HALVINGS)
			break; /* no descent left: at the minimum to rounding */
		memcpy(par, trial, sizeof(trial));
		memcpy(r, rt, sizeof(double) * (size_t)rows);
		cost = c2;
		if (t * step < STEP_TOL)
			break;
	}
	return it + 1;
}

/* The covariance (A^T A)^-1 = V S^-2 V^T of the fit at par into res, and
 * U (rows x n) for the hat matrix U U^T. */
static int covariance(const struct fit *fs, const double *par, const double *r, double *a,
		      double *u, struct bkd_cal_result *res, char *err, size_t errlen)
{
	static const int n = BKD_CAL_NPAR;
	double s[BKD_CAL_NPAR], vt[BKD_CAL_NPAR * BKD_CAL_NPAR], work[LWORK];
	int rows = fs->rows;
	lapack_int info;

	if (jacobian(fs, par, r, a, err, errlen) != 0)
		return -1;
	info = LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'S', 'S', rows, n, a, rows, s, u, rows,
				   vt, n, work, LWORK);
	if (info != 0)
		return bkd_fail(err, errlen, "covariance: dgesvd info %d", (int)info);
	for (int j = 0; j < n; j++) {
		for (int k = 0; k < n; k++) {
			double sum = 0.0;

			for (int q = 0; q < n; q++)
				sum += vt[q + n * j] * vt[q + n * k] / (s[q] * s[q]);
			res->cov[j + n * k] = sum;
		}
		res->sd[j] = sqrt(res->cov[j + n * j]);
	}
	return 0;
}

/* Each point's standardised residual (by its leverage, the hat matrix's
 * diagonal from u), the worst point, the RMS and the variance factor. */
static void point_stats(const struct bkd_cal_problem *pb, const double *r, const double *u,
			int rows, struct bkd_cal_result *res)
{
	static const int n = BKD_CAL_NPAR;
	double sum = 0.0;

	res->worst = 0;
	for (int i = 0; i < pb->npoint; i++) {
		res->std_resid[i] = 0.0;
		for (int k = 0; k < 2; k++) {
			int row = 2 * i + k;
			double hii = 0.0, z;

			for (int q = 0; q < n; q++)
				hii += u[row + rows * q] * u[row + rows * q];
			z = fabs(r[row]) / sqrt(fmax(1.0 - hii, 1e-12));
			res->std_resid[i] = fmax(res->std_resid[i], z);
		}
		if (res->std_resid[i] > res->std_resid[res->worst])
			res->worst = i;
		sum += res->resid[i][0] * res->resid[i][0] + res->resid[i][1] * res->resid[i][1];
	}
	res->rms = pb->npoint ? sqrt(sum / pb->npoint) : 0.0;
	res->variance_factor = pb->npoint ? sumsq(r, rows) / (2.0 * pb->npoint) : 0.0;
}

/* Which poses assemble on the geometry par (into in); how many. */
static int assembling(const struct bkd_cal_problem *pb, const double par[BKD_CAL_NPAR],
		      bool in[BKD_CAL_MAX_POSES])
{
	struct bkd_config cfg = pb->nominal;
	struct bkd_linkage m;
	double pins[BKD_PIN_COUNT][2];
	int n = 0;

	calib_put(&cfg, par);
	if (build_model(&cfg, &m, NULL, 0) != 0)
		return 0;
	for (int i = 0; i < pb->npose; i++)
		n += in[i] = pins_on(&cfg, &m, pb->stroke[i], pins) == 0;
	return n;
}

/*
 * The fit from the nominal parameters in par: when a pose does not
 * assemble on them, first on the poses that do, taking the others in as
 * the fitted geometry assembles them; then on all. par and r (all
 * poses' residuals) updated; the iterations, or -1 with err and
 * res->bad_pose (a pose that no geometry of the fit assembles).
 */
static int fit_all_poses(struct fit *fs, double *par, double *r, double *a,
			 struct bkd_cal_result *res, char *err, size_t errlen)
{
	const struct bkd_cal_problem *pb = fs->pb;
	bool in[BKD_CAL_MAX_POSES];
	int n = assembling(pb, par, in), total = 0, it;

	while (n < pb->npose) {
		int more = 0, bad = 0;

		fs->active = in;
		if (n > 0) {
			if (residuals(fs, par, r, NULL, NULL, err, errlen) != 0)
				return -1;
			it = gauss_newton(fs, par, r, a, err, errlen);
			if (it < 0)
				return -1;
			total += it;
			more = assembling(pb, par, in);
		}
		if (more <= n) {
			while (in[bad])
				bad++;
			res->bad_pose = bad;
			return bkd_fail(err, errlen, "does not assemble on the nominal geometry "
					"nor on the one fitted to the other poses: strokes boom "
					"%.3f, stick %.3f, bucket %.3f m lie beyond the linkage's "
					"reach (check the pose's window and the sensor zeros)",
					pb->stroke[bad][0], pb->stroke[bad][1], pb->stroke[bad][2]);
		}
		n = more;
	}
	fs->active = NULL;
	if (residuals(fs, par, r, NULL, &res->bad_pose, err, errlen) != 0)
		return -1;
	it = gauss_newton(fs, par, r, a, err, errlen);
	return it < 0 ? -1 : total + it;
}

int calib_fit(const struct bkd_cal_problem *pb, struct bkd_cal_result *res,
	      char *err, size_t errlen)
{
	static const int n = BKD_CAL_NPAR;
	double a[MAX_ROWS * BKD_CAL_NPAR], u[MAX_ROWS * BKD_CAL_NPAR];
	double r[MAX_ROWS], tol[BKD_CAL_NPAR], par[BKD_CAL_NPAR];
	struct fit fs = { pb, res->nominal, tol, 2 * pb->npoint + n, NULL };

	memset(res, 0, sizeof(*res));
	res->bad_pose = -1;
	if (calib_check(pb, err, errlen) != 0)
		return -1;
	calib_get(&pb->nominal, res->nominal);
	for (int j = 0; j < n; j++)
		tol[j] = res->prior_sd[j] = j < BKD_CAL_NPIN_PAR ? pb->pin_tol : pb->zero_tol;
	memcpy(par, res->nominal, sizeof(par));
	res->iterations = fit_all_poses(&fs, par, r, a, res, err, errlen);
	if (res->iterations < 0 || covariance(&fs, par, r, a, u, res, err, errlen) != 0)
		return -1;
	if (residuals(&fs, par, r, res->resid, NULL, err, errlen) != 0)
		return -1;
	point_stats(pb, r, u, fs.rows, res);
	memcpy(res->par, par, sizeof(par));
	res->fitted = pb->nominal;
	calib_put(&res->fitted, par);
	return 0;
}

void calib_grid_stroke(const double lo[BKD_CYL_COUNT], const double hi[BKD_CYL_COUNT], int n,
		       int g, double margin, double stroke[BKD_CYL_COUNT])
{
	const int idx[BKD_CYL_COUNT] = { g % n, (g / n) % n, g / (n * n) };

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		stroke[c] = n == 1 ? 0.5 * (lo[c] + hi[c]) :
			    lo[c] + (hi[c] - lo[c]) * (margin + (1.0 - 2.0 * margin) * idx[c] / (n - 1));
}

int calib_predict(const struct bkd_cal_result *res, const double lo[BKD_CYL_COUNT],
		  const double hi[BKD_CYL_COUNT], int n, double *rms, double *max,
		  int *used)
{
	enum { NG = GRID_MAX * GRID_MAX * GRID_MAX };
	double jt[NG][2][BKD_CAL_NPAR], tp[NG][2], p[BKD_CAL_NPAR];
	double stroke[NG][BKD_CYL_COUNT], pins[BKD_PIN_COUNT][2];
	bool ok[NG];
	int ng, cnt = 0;
	double sum = 0.0, worst = 0.0;

	if (n < 1 || n > GRID_MAX)
		n = GRID_MAX;
	ng = n * n * n;
	for (int g = 0; g < ng; g++) {
		calib_grid_stroke(lo, hi, n, g, 0.0, stroke[g]);
		ok[g] = true;
	}
	memcpy(p, res->par, sizeof(p));
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		for (int side = 0; side < 2; side++) {
			struct bkd_config cfg = res->fitted;
			struct bkd_linkage m;

			p[j] = res->par[j] + (side ? -FD_STEP : FD_STEP);
			calib_put(&cfg, p);
			p[j] = res->par[j];
			if (build_model(&cfg, &m, NULL, 0) != 0)
				return -1;
			for (int g = 0; g < ng; g++) {
				if (!ok[g] || pins_on(&cfg, &m, stroke[g], pins) != 0) {
					ok[g] = false;
					continue;
				}
				if (side == 0) {
					tp[g][0] = pins[BKD_PIN_T][0];
					tp[g][1] = pins[BKD_PIN_T][1];
				} else {
					jt[g][0][j] = (tp[g][0] - pins[BKD_PIN_T][0]) / (2.0 * FD_STEP);
					jt[g][1][j] = (tp[g][1] - pins[BKD_PIN_T][1]) / (2.0 * FD_STEP);
				}
			}
		}
	}
	for (int g = 0; g < ng; g++) {
		double var = 0.0;

		if (!ok[g])
			continue;
		for (int x = 0; x < 2; x++)
			for (int j = 0; j < BKD_CAL_NPAR; j++)
				for (int k = 0; k < BKD_CAL_NPAR; k++)
					var += jt[g][x][j] * res->cov[j + BKD_CAL_NPAR * k] *
					       jt[g][x][k];
		sum += var;
		worst = fmax(worst, sqrt(var));
		cnt++;
	}
	*used = cnt;
	if (!cnt)
		return -1;
	*rms = sqrt(sum / cnt);
	*max = worst;
	return 0;
}
