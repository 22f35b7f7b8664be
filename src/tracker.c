/* SPDX-License-Identifier: MIT */
/*
 * tracker.c - the bucket tracker's step (tracker.h): checks, seeding by
 * exact assembly, the algorithm of [tracker] algorithm from a table (the
 * algorithms are tracker_newton.c and tracker_robust.c), recovery, and the
 * undistorted output stage (undistort.c) when asked for.
 *
 * The reference is the state (d, phi_c, theta_v) the tracker linearises
 * about. Algorithm 1 keeps it on the nominal geometry; Algorithms 2+3 may
 * deform it so that sigma stays at least sigma_t.
 *
 * All linear algebra is fixed 8x8 through LAPACK on buffers inside struct
 * bkd_tracker: no allocation after tracker_init().
 */
#include <math.h>
#include <string.h>

#include "bucketd/assembly.h"
#include "bucketd/errmsg.h"
#include "bucketd/geomcov.h"
#include "bucketd/machine.h"
#include "bucketd/tipsigma.h"
#include "tracker_impl.h"

/* Kinds of tip_map (tracker_state.h). */
enum { TIP_MAP_NONE, TIP_MAP_LENGTHS, TIP_MAP_ANGLES };

/*
 * TipSigma near a singularity: the undistorted stage's sigma through the
 * tip's map, times this (its variances times the square; the geometry's
 * own term, tip_sigma_of(), is added unscaled). Those variances are the
 * filter's linear model's (white acceleration, each sample's resolution);
 * at a toggle the lengths fix the angle through a quadratic, and the
 * filter restarts where the samples break its line, so its error has
 * heavier tails than the model's Gaussian and outlives the variance as it
 * shrinks. Set on the randomized family's tuning seeds
 * (docs/evaluation.md, "How sure: TipSigma"): the least that keeps every
 * output without Distorted within 3 x tip_sigma_limit with a margin.
 */
#define UNDISTORTED_SIGMA_SCALE 1.5

static const struct bkd_tracker_algorithm algorithms[] = {
	{ BKD_ALG_NEWTON, tracker_step_newton },
	{ BKD_ALG_ROBUST, tracker_step_robust },
};

static const struct bkd_tracker_algorithm *algorithm(enum bkd_algorithm id)
{
	for (size_t i = 0; i < sizeof(algorithms) / sizeof(algorithms[0]); i++)
		if (algorithms[i].id == id)
			return &algorithms[i];
	return NULL;
}

/* The [tracker] settings the tracker checks itself. */
static int check_settings(const struct bkd_config *cfg, char *err, size_t errlen)
{
	if (!algorithm(cfg->algorithm))
		return bkd_fail(err, errlen, "[tracker] algorithm: unknown");
	if (cfg->newton_iterations < 1 || cfg->newton_iterations > BKD_NEWTON_ITER_MAX)
		return bkd_fail(err, errlen, "[tracker] newton_iterations: must be 1..%d",
				BKD_NEWTON_ITER_MAX);
	if (!(cfg->sigma_threshold > 0.0) || !(cfg->alpha > 0.0) || !(cfg->beta > 0.0) ||
	    !isfinite(cfg->sigma_threshold) || !isfinite(cfg->alpha) || !isfinite(cfg->beta))
		return bkd_fail(err, errlen, "[tracker] sigma_threshold, alpha, beta: must be "
				"finite and > 0");
	if (!(cfg->residual_limit > 0.0) || !isfinite(cfg->residual_limit))
		return bkd_fail(err, errlen, "[tracker] residual_limit: must be finite and > 0");
	/* the history holds 1 s at the highest rate_hz; more is refused,
	 * never cut short in silence */
	if (!(cfg->smoothing_window >= 0.0 && cfg->smoothing_window <= 1.0) ||
	    !(cfg->rate_hz > 0.0 && cfg->rate_hz <= BKD_RATE_HZ_MAX) ||
	    lround(cfg->smoothing_window * cfg->rate_hz) > BKD_TRACKER_HIST)
		return bkd_fail(err, errlen, "[tracker] smoothing_window: must be 0..1 s, and "
				"rate_hz above 0 and at most %g Hz", BKD_RATE_HZ_MAX);
	return 0;
}

/* The output angles' rows of the map from a change of the tracked angles
 * (linkage_angle_rates() of each unit vector), and the lengths of the
 * segments the tip is the sum of (linkage_output_len()). */
static void output_map(struct bkd_tracker *t)
{
	for (int j = 0; j < N; j++) {
		double e[N] = { 0 }, r[3];

		e[j] = 1.0;
		linkage_angle_rates(&t->model.front, e, r);
		for (int i = 0; i < 3; i++)
			t->out_sel[i][j] = r[i];
	}
	for (int o = 0; o < 3; o++)
		t->seg_len[o] = linkage_output_len(&t->model, o);
}

/* The geometry's own uncertainty: the file's geometry_cov, else its
 * pin_tolerance's (none at 0: the geometry taken as exact). */
static int geometry_init(struct bkd_tracker *t, const struct bkd_config *cfg, char *err,
			 size_t errlen)
{
	t->geom = cfg->geometry_cov.set || cfg->pin_tolerance > 0.0;
	if (cfg->geometry_cov.set)
		memcpy(t->geom_cov, cfg->geometry_cov.v, sizeof(t->geom_cov));
	else if (t->geom)
		return geomcov_of_tolerance(cfg, cfg->pin_tolerance, t->geom_cov, err, errlen);
	return 0;
}

int tracker_init(struct bkd_tracker *t, const struct bkd_config *cfg, char *err, size_t errlen)
{
	int window;

	memset(t, 0, sizeof(*t));
	if (check_settings(cfg, err, errlen))
		return -1;
	if (machine_from_config(cfg, &t->model, err, errlen))
		return -1;
	t->alg = algorithm(cfg->algorithm);
	t->output = cfg->output;
	t->newton_iterations = cfg->newton_iterations;
	t->sigma_t = cfg->sigma_threshold;
	t->alpha = cfg->alpha;
	t->beta = cfg->beta;
	t->residual_limit = cfg->residual_limit;
	t->end_stop_tolerance = cfg->end_stop_tolerance;
	t->ref = t->model.nominal;
	t->need_sigma = true;
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		t->len_var[c] = cfg->length_noise * cfg->length_noise;
	output_map(t);
	if (geometry_init(t, cfg, err, errlen))
		return -1;

	if (smallest_sv_init(&t->sv, err, errlen))
		return -1;
	/* the smoother's span in samples; fewer than 3 is no smoothing */
	window = (int)lround(cfg->smoothing_window * cfg->rate_hz);
	undistort_init(&t->und, window < 1 ? 1 : window, 1.0 / cfg->rate_hz, cfg->motion_noise,
		       cfg->length_noise);
	return 0;
}

void tracker_need_sigma(struct bkd_tracker *t, bool need)
{
	t->need_sigma = need;
}

void tracker_length_var(struct bkd_tracker *t, const double var[BKD_CYL_COUNT])
{
	memcpy(t->len_var, var, sizeof(t->len_var));
}

void tracker_reset(struct bkd_tracker *t)
{
	t->seeded = false;
	t->singular = false;
	undistort_forget(&t->und);
}

/* Exact assembly on the nominal geometry; clears every deformation. */
static int seed(struct bkd_tracker *t, const double dv[BKD_NDV])
{
	double th[N];

	if (assembly_solve(&t->model, dv, th))
		return -1;
	t->ref = t->model.nominal;
	memcpy(t->ref.dv, dv, sizeof(t->ref.dv));
	memcpy(t->th, th, sizeof(th));
	memset(t->sum, 0, sizeof(t->sum));
	t->singular = false;
	t->seeded = true;
	t->start_valid = false;
	t->tip_map = TIP_MAP_NONE;
	/* a re-seeded state owes nothing to the one that was lost: neither
	 * the warm start of the SVD nor the history */
	smallest_sv_forget(&t->sv);
	undistort_forget(&t->und);
	return 0;
}

static bool closure_kept(const struct bkd_tracker *t, const struct bkd_trig *tr)
{
	int sign[BKD_LOOP_COUNT];

	linkage_closure_trig(tr, sign);
	for (int l = 0; l < t->model.front.nclosure; l++)
		if (sign[l] != t->model.sign[l])
			return false;
	return true;
}

static bool all_finite(const double *x, int n)
{
	for (int i = 0; i < n; i++)
		if (!isfinite(x[i]))
			return false;
	return true;
}

static void pose_to_estimate(const struct bkd_pose *p, struct bkd_estimate *out)
{
	out->boom_angle = p->boom_angle;
	out->stick_angle = p->stick_angle;
	out->bucket_angle = p->bucket_angle;
	out->tip_x = p->tip_x;
	out->tip_y = p->tip_y;
}

/* Hold the last valid pose (or zeros) without VALID. */
static void hold(const struct bkd_tracker *t, struct bkd_estimate *out)
{
	if (t->have_last)
		pose_to_estimate(&t->last, out);
	out->flags &= ~BKD_EST_VALID;
	out->tip_sigma = INFINITY;
}

static void emit(struct bkd_tracker *t, const struct bkd_pose *pose, struct bkd_estimate *out)
{
	pose_to_estimate(pose, out);
	out->flags |= BKD_EST_VALID;
	t->last = *pose;
	t->have_last = true;
}

/* A sample with no tracked state: assemble it exactly. -1: it cannot. */
static int reseed(struct bkd_tracker *t, const double length[BKD_NDV], double *sigma)
{
	double j[N * N];

	if (seed(t, length))
		return -1;
	linkage_jacobian(&t->ref, t->th, j);
	if (tracker_sigma(t, j, false, sigma, NULL, NULL))
		*sigma = t->sigma_last = 0.0;
	return 0;
}

/* J, dC/ddv and the LU of J at the state the step leaves, from its
 * trigonometry: every next step starts with them, and tracker_rates()
 * uses them in between. A factor that fails (a zero pivot) is left to the
 * next step to find again. */
static void tracker_keep_start(struct bkd_tracker *t)
{
	linkage_jacobian_trig(&t->trig, t->start_j);
	linkage_dc_ddv_trig(&t->trig, t->start_gdv);
	t->start_lu = lu_factor(&t->lu, t->start_j) == 0;
}

/* One step of the algorithm, then the checks of the new state: its |C|
 * and closure, from one trigonometry kept for the next step. -1: lost. */
static int track(struct bkd_tracker *t, const double length[BKD_NDV], double *sigma,
		 struct bkd_estimate *out)
{
	int rc = t->alg->step(t, length, sigma);

	linkage_trig(&t->ref, t->th, &t->trig);
	out->residual = linkage_residual_trig(&t->trig);
	if (rc || !all_finite(t->th, N) || !(out->residual <= t->residual_limit) ||
	    !closure_kept(t, &t->trig)) {
		/* never report it; assemble afresh next step */
		out->residual = isfinite(out->residual) ? out->residual : 0.0;
		out->sigma = isfinite(*sigma) ? *sigma : 0.0;
		t->seeded = false;
		t->start_valid = false;
		return -1;
	}
	return 0;
}

/* Wrap the angles; |C| anew only if one moved by a turn (or on a re-seed,
 * where none was taken): otherwise it is the one just checked, and its
 * trigonometry is where the next step starts. */
static void wrap_state(struct bkd_tracker *t, struct bkd_estimate *out)
{
	bool wrapped = false;
	bool reseeded = out->flags & BKD_EST_RESEEDED;

	for (int i = 0; i < N; i++) {
		double w = linkage_wrap(t->th[i]);

		wrapped |= w != t->th[i];
		t->th[i] = w;
	}
	if (wrapped || reseeded)
		out->residual = linkage_residual(&t->ref, t->th);
	t->start_valid = !wrapped && !reseeded;
	if (t->start_valid)
		tracker_keep_start(t);
}

/* Does the pose explain the lengths on the true geometry to within
 * residual_limit? */
static bool explains(const struct bkd_tracker *t, const struct bkd_pose *p,
		     const double length[BKD_NDV])
{
	double dv[BKD_NDV];

	if (assembly_inverse(&t->model, p->boom_angle, p->stick_angle, p->bucket_angle, dv, NULL))
		return false;
	for (int k = 0; k < BKD_NDV; k++)
		if (!(fabs(dv[k] - length[k]) <= t->residual_limit))
			return false;
	return true;
}

/*
 * J's LU and dC/ddv at the tracker's state: those the step kept for the
 * next step's start, or, after a wrap or a re-seed (whose kept
 * trigonometry is of the state before), fresh ones into lu and gdv. -1
 * when J is singular.
 */
static int state_lu(const struct bkd_tracker *t, struct bkd_lu *lu, double gdv[BKD_NC * BKD_NDV],
		    const struct bkd_lu **f, const double **g)
{
	double j[N * N];
	struct bkd_trig tr;

	if (t->start_valid) {
		*f = &t->lu;
		*g = t->start_gdv;
		return t->start_lu ? 0 : -1;
	}
	linkage_trig(&t->ref, t->th, &tr);
	linkage_jacobian_trig(&tr, j);
	linkage_dc_ddv_trig(&tr, gdv);
	if (lu_factor(lu, j))
		return -1;
	*f = lu;
	*g = gdv;
	return 0;
}

/*
 * d tip / d length at the exact pose of the reference (the true
 * geometry): -Jq S J^-1 dC/ddv (Jq: tipsigma_jacobian(), S: the output
 * angles' rows), its two rows by transposed solves with the LU the step
 * left (or a fresh one after a wrap or a re-seed). -1 when J is singular.
 */
static int length_map(struct bkd_tracker *t, const double q[3], double m[2][3])
{
	const struct bkd_lu *f;
	const double *g;
	double gdv[BKD_NC * BKD_NDV], jq[2][3];
	struct bkd_lu lu;

	if (state_lu(t, &lu, gdv, &f, &g))
		return -1;
	tipsigma_jacobian(t->seg_len, q, jq);
	for (int r = 0; r < 2; r++) {
		double y[N];

		for (int k = 0; k < N; k++)
			y[k] = jq[r][0] * t->out_sel[0][k] + jq[r][1] * t->out_sel[1][k] +
			       jq[r][2] * t->out_sel[2][k];
		if (lu_solve(f, 'T', y))
			return -1;
		for (int c = 0; c < BKD_NDV; c++) {
			m[r][c] = 0.0;
			for (int k = 0; k < BKD_NC; k++)
				m[r][c] -= g[k + BKD_NC * c] * y[k];
		}
	}
	return 0;
}

/*
 * The tip's sigma for independent inputs of variances var through the
 * tip's map of this kind: d tip / d length at the exact pose
 * (TIP_MAP_LENGTHS, var the lengths', tracker_length_var()), or d tip /
 * d output angle (TIP_MAP_ANGLES, var the undistorted stage's). The map
 * changes slowly with the pose and costs solves and trigonometry, so it
 * is refreshed on the steps that compute sigma (tracker_need_sigma()) and
 * whenever the kind changes, as is the geometry's tip covariance at its
 * pose; the variances are this step's. INFINITY without a map.
 */
static double tip_sigma_of(struct bkd_tracker *t, int kind, const struct bkd_pose *pose,
			   const double var[3])
{
	double c2[3];

	if (t->tip_map != kind || t->need_sigma) {
		const double q[3] = { pose->boom_angle, pose->stick_angle, pose->bucket_angle };

		t->tip_map = TIP_MAP_NONE;
		if (kind == TIP_MAP_ANGLES)
			tipsigma_jacobian(t->seg_len, q, t->tip_m);
		else if (length_map(t, q, t->tip_m))
			return INFINITY;
		if (t->geom)
			tipsigma_geometry(t->seg_len, q, t->geom_cov, t->geom_c2);
		t->tip_map = kind;
	}
	tipsigma_cov_diag(t->tip_m, var, c2);
	for (int i = 0; t->geom && i < 3; i++)
		c2[i] += t->geom_c2[i];
	return tipsigma_major(c2);
}

/* The pose to report: the reference's, or the undistorted stage's; false
 * when the stage could not resolve and the deformed pose misses the
 * lengths by more than residual_limit (nothing sound to report). */
static bool output_pose(struct bkd_tracker *t, const double length[BKD_NDV],
			struct bkd_estimate *out, struct bkd_pose *pose)
{
	struct bkd_pose und;

	/* the kept trigonometry is of this state unless a wrap or a re-seed
	 * moved it (wrap_state()) */
	if (t->start_valid)
		linkage_pose_trig(&t->model, &t->ref, t->th, &t->trig, pose);
	else
		linkage_pose(&t->model, &t->ref, t->th, pose);
	out->tip_sigma = INFINITY;
	if (out->deformation > 0.0) {
		if (t->output != BKD_OUTPUT_UNDISTORTED) {
			out->flags |= BKD_EST_DISTORTED;
			t->tip_map = TIP_MAP_NONE;
		} else if (undistort_step(&t->und, &t->model, length, t->th,
					  t->have_last ? &t->last : NULL, t->residual_limit,
					  &und) == 0) {
			double var[3];

			*pose = und;
			undistort_angle_var(&t->und, var);
			for (int i = 0; i < 3; i++)
				var[i] *= UNDISTORTED_SIGMA_SCALE * UNDISTORTED_SIGMA_SCALE;
			out->tip_sigma = tip_sigma_of(t, TIP_MAP_ANGLES, pose, var);
		} else {
			out->flags |= BKD_EST_DISTORTED | BKD_EST_UNRESOLVED;
			t->tip_map = TIP_MAP_NONE;
			undistort_break(&t->und);
			return explains(t, pose, length);
		}
	} else {
		out->tip_sigma = tip_sigma_of(t, TIP_MAP_LENGTHS, pose, t->len_var);
		if (t->output == BKD_OUTPUT_UNDISTORTED)
			undistort_push_exact(&t->und, pose);
	}
	return true;
}

void tracker_step(struct bkd_tracker *t, const double length[BKD_CYL_COUNT], struct bkd_estimate *out)
{
	struct bkd_pose pose;
	double sigma = 0.0;

	memset(out, 0, sizeof(*out));
	if (!assembly_in_stroke(&t->model, length, t->end_stop_tolerance)) {
		/* nothing sound to track: forget, and re-seed when it returns */
		out->flags |= BKD_EST_OUT_OF_STROKE;
		t->seeded = false;
		hold(t, out);
		return;
	}
	if (!t->seeded) {
		if (reseed(t, length, &sigma)) {
			out->flags |= BKD_EST_NO_ASSEMBLY;
			hold(t, out);
			return;
		}
		out->flags |= BKD_EST_RESEEDED;
	} else if (track(t, length, &sigma, out)) {
		out->flags |= BKD_EST_LOST;
		hold(t, out);
		return;
	}
	wrap_state(t, out);
	out->sigma = sigma;
	out->deformation = tracker_deformation_size(t);
	if (t->singular)
		out->flags |= BKD_EST_SINGULAR;
	if (!output_pose(t, length, out, &pose)) {
		hold(t, out);
		return;
	}
	emit(t, &pose, out);
}

int tracker_rates(const struct bkd_tracker *t, const double dlen[BKD_NDV], double rate[3])
{
	double gdv[BKD_NC * BKD_NDV], x[BKD_NC];
	const double *g;
	const struct bkd_lu *f;
	struct bkd_lu lu;

	rate[0] = rate[1] = rate[2] = 0.0;
	if (!t->seeded || state_lu(t, &lu, gdv, &f, &g))
		return -1;
	for (int i = 0; i < BKD_NC; i++) {
		x[i] = 0.0;
		for (int k = 0; k < BKD_NDV; k++)
			x[i] -= g[i + BKD_NC * k] * dlen[k];
	}
	if (lu_solve(f, 'N', x))
		return -1;
	linkage_angle_rates(&t->model.front, x, rate);
	return 0;
}
