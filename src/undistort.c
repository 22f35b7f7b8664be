/* SPDX-License-Identifier: MIT */
/*
 * undistort.c - the undistorted output stage (undistort.h).
 *
 * Near a toggle a length barely changes with the angle, so noise moves the
 * per-sample solution a lot, and past the toggle length there is no
 * solution at all. Clamping those samples to the toggle would bias every
 * average away from it; instead each sample past the toggle enters the
 * history as its mirror image (assembly_solve_virtual()), and only the
 * smoothed pose is brought back into the configured closure (pull_into_closure()).
 * The smoothing is a filter per angle that trusts each sample as much as
 * the geometry says one sample fixes the angle there (resolution()), or,
 * with the filter off, a straight line over the last window samples.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/assembly.h"
#include "bucketd/undistort.h"

void undistort_init(struct bkd_undistort *u, int window, double dt, double accel_psd,
		    double length_noise)
{
	memset(u, 0, sizeof(*u));
	u->window = window;
	u->dt = dt;
	u->accel_psd = accel_psd;
	u->length_noise = length_noise;
}

void undistort_forget(struct bkd_undistort *u)
{
	u->valid = false;
	u->n = 0;
	u->head = 0;
	u->filtering = false;
}

void undistort_break(struct bkd_undistort *u)
{
	u->n = 0;
	u->filtering = false;
}

static void pose_angles(const struct bkd_pose *p, double q[3])
{
	q[0] = p->boom_angle;
	q[1] = p->stick_angle;
	q[2] = p->bucket_angle;
}

static void hist_push(struct bkd_undistort *u, const struct bkd_pose *p)
{
	pose_angles(p, u->q[u->head]);
	u->head = (u->head + 1) % BKD_TRACKER_HIST;
	if (u->n < BKD_TRACKER_HIST)
		u->n++;
}

void undistort_push_exact(struct bkd_undistort *u, const struct bkd_pose *pose)
{
	hist_push(u, pose);
	u->valid = false;
	u->filtering = false;
}

/*
 * How well one sample fixes each angle where its cylinder's length has
 * the slopes dl, d2l in it (assembly_length_slopes()): the change d of
 * the angle whose change of length, |L' d + L'' d^2 / 2|, is the length
 * noise sigma, squared, into var[c] (rad^2). Away from a toggle
 * d = sigma / |L'|; at a toggle (L' = 0) d = sqrt(2 sigma / |L''|).
 */
static void resolution(const double dl[BKD_NDV], const double d2l[BKD_NDV], double sigma,
		       double var[3])
{
	for (int c = 0; c < 3; c++) {
		double d1 = fabs(dl[c]), d2 = fabs(d2l[c]);
		/* the positive root of d2/2 d^2 + d1 d = sigma, in the form
		 * that does not cancel where d2 is small */
		double d = 2.0 * sigma / (d1 + sqrt(d1 * d1 + 2.0 * d2 * sigma));

		var[c] = d * d;
	}
}

/* The resolution at the pose q (resolution()) into u->var: 0, or -1 if
 * q is no pose or the slopes are not finite. */
static int resolution_at(struct bkd_undistort *u, const struct bkd_linkage *m, const double q[3])
{
	double dl[BKD_NDV], d2l[BKD_NDV], var[3];

	if (assembly_length_slopes(m, q, NULL, dl, d2l) < 0)
		return -1;
	resolution(dl, d2l, u->length_noise, var);
	for (int c = 0; c < 3; c++)
		if (!isfinite(var[c]))
			return -1;
	memcpy(u->var, var, sizeof(var));
	return 0;
}

/*
 * Least-squares straight line through the newest n (>= 3) angles of the
 * history, x = -i for the sample i before the newest: per angle its value
 * at[c] at the newest sample (x = 0) and its slope[c] per sample. Returns
 * the sum of squares of x about its mean, -(n - 1) / 2. Angles are taken
 * relative to the newest one, so a wrap inside the window does no harm.
 */
static double hist_line(const struct bkd_undistort *u, int n, double at[3], double slope[3])
{
	int newest = (u->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST;
	const double *q0 = u->q[newest];
	double mx = -0.5 * (double)(n - 1), sxx = 0.0, my[3] = { 0 }, sxy[3] = { 0 };

	for (int i = 0; i < n; i++) {
		const double *qi = u->q[(newest - i + BKD_TRACKER_HIST) % BKD_TRACKER_HIST];

		for (int c = 0; c < 3; c++)
			my[c] += linkage_wrap(qi[c] - q0[c]);
	}
	for (int c = 0; c < 3; c++)
		my[c] /= n;
	for (int i = 0; i < n; i++) {
		const double *qi = u->q[(newest - i + BKD_TRACKER_HIST) % BKD_TRACKER_HIST];
		double dx = -(double)i - mx;

		sxx += dx * dx;
		for (int c = 0; c < 3; c++)
			sxy[c] += dx * (linkage_wrap(qi[c] - q0[c]) - my[c]);
	}
	for (int c = 0; c < 3; c++) {
		slope[c] = sxy[c] / sxx;
		at[c] = linkage_wrap(q0[c] + my[c] - slope[c] * mx);
	}
	return sxx;
}

/*
 * Start the filter from the line through the newest window samples of
 * the history (hist_line()), each with the variance var: its value and
 * slope at the newest sample and their covariance. Fewer than 3 samples:
 * the newest, with a rate of 0 and an uncertain one.
 */
static void filter_start(struct bkd_undistort *u, const double var[3])
{
	int n = u->n < u->window ? u->n : u->window;
	int newest = (u->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST;
	double mx = 0.5 * (double)(n - 1), at[3], b[3], sxx;

	u->filtering = true;
	for (int c = 0; c < 3; c++) {
		u->x[c][0] = u->q[newest][c];
		u->x[c][1] = 0.0;
		u->p[c][0] = var[c];
		u->p[c][1] = 0.0;
		u->p[c][2] = var[c] / (u->dt * u->dt);
	}
	if (n < 3)
		return;
	sxx = hist_line(u, n, at, b);
	for (int c = 0; c < 3; c++) {
		u->x[c][0] = at[c];
		u->x[c][1] = b[c] / u->dt;
		u->p[c][0] = var[c] * (1.0 / n + mx * mx / sxx);
		u->p[c][1] = var[c] * mx / sxx / u->dt;
		u->p[c][2] = var[c] / sxx / (u->dt * u->dt);
	}
}

/*
 * One sample of the filter, angle by angle: predict one sample on
 * (constant rate, the rate driven by white angular acceleration of
 * density accel_psd), then update with this sample's angle z, of
 * variance var.
 */
static void filter_sample(struct bkd_undistort *u, const double z[3], const double var[3])
{
	double dt = u->dt, q = u->accel_psd;

	for (int c = 0; c < 3; c++) {
		double *x = u->x[c], *p = u->p[c], s, k0, k1, e;

		/* the prediction is wrapped with the update below (e is) */
		x[0] += dt * x[1];
		p[0] += dt * (2.0 * p[1] + dt * p[2]) + q * dt * dt * dt / 3.0;
		p[1] += dt * p[2] + q * dt * dt / 2.0;
		p[2] += q * dt;
		s = p[0] + var[c];
		k0 = p[0] / s;
		k1 = p[1] / s;
		e = linkage_wrap(z[c] - x[0]);
		x[0] = linkage_wrap(x[0] + k0 * e);
		x[1] += k1 * e;
		p[2] -= k1 * p[1];
		p[1] -= k0 * p[1];
		p[0] -= k0 * p[0];
	}
}

/* Is the filter on (motion_noise and length_noise both > 0)? */
static bool filter_on(const struct bkd_undistort *u)
{
	return u->accel_psd > 0.0 && u->length_noise > 0.0;
}

/*
 * The filtered angles q after this sample (ps, already in the history),
 * with the resolution undistort_step() judged at the last output; a new
 * start judges it at the newest pose of the history. false if there is
 * no resolution: the caller falls back to the line (hist_smooth()).
 */
static bool filter_step(struct bkd_undistort *u, const struct bkd_linkage *m,
			const struct bkd_pose *ps, double q[3])
{
	double z[3];

	pose_angles(ps, z);
	if (u->filtering) {
		filter_sample(u, z, u->var);
	} else {
		int newest = (u->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST;

		if (resolution_at(u, m, u->q[newest]) != 0)
			return false;
		filter_start(u, u->var);
	}
	for (int c = 0; c < 3; c++)
		q[c] = u->x[c][0];
	return true;
}

/*
 * Without the filter (undistort_angle_var() reads the filter's own
 * variances), the variances of the output angles q into u->out_var: those of
 * the line's value at the newest of n samples (var (1/n +
 * mx^2/sxx), hist_line()) of the resolution at q (the newest sample
 * alone for n < 3; infinite where q has no resolution).
 */
static void output_var(struct bkd_undistort *u, const struct bkd_linkage *m, const double q[3])
{
	int n = u->n < u->window ? u->n : u->window;
	double mx = 0.5 * (double)(n - 1), f = 1.0, sxx = n * ((double)n * n - 1.0) / 12.0;

	if (resolution_at(u, m, q) != 0) {
		u->out_var[0] = u->out_var[1] = u->out_var[2] = INFINITY;
		return;
	}
	if (n >= 3)
		f = 1.0 / n + mx * mx / sxx;
	for (int c = 0; c < 3; c++)
		u->out_var[c] = u->var[c] * f;
}

void undistort_angle_var(const struct bkd_undistort *u, double var[3])
{
	if (!u->filtering) {
		memcpy(var, u->out_var, sizeof(u->out_var));
		return;
	}
	var[0] = u->p[0][0];
	var[1] = u->p[1][0];
	var[2] = u->p[2][0];
}

/*
 * The least-squares line through the newest window angles at the newest
 * sample (hist_line()): averages the noise without the lag of a plain
 * mean while the bucket moves at a steady rate. Fewer than 3 samples: the
 * newest itself.
 */
static void hist_smooth(const struct bkd_undistort *u, double q[3])
{
	int n = u->n < u->window ? u->n : u->window;
	double slope[3];

	if (n >= 3) {
		hist_line(u, n, q, slope);
		return;
	}
	for (int c = 0; c < 3; c++)
		q[c] = u->q[(u->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST][c];
}

/* A pose (angles q) of the model's closure, with its closure margin
 * (assembly_closure_margin(), > 0) and its lengths dv. */
struct probe {
	double q[3], g, dv[BKD_NDV];
};

/* p for angles q: true if q is a pose of the closure. */
static bool probe_at(const struct bkd_linkage *m, const double q[3], struct probe *p)
{
	memcpy(p->q, q, sizeof(p->q));
	p->g = assembly_closure_margin(m, q, p->dv);
	return p->g > 0.0;
}

/*
 * How far the lengths dv are from those of the pose with angles q (the
 * largest difference, metres): 0 and *mismatch, or -1 if q is not a pose
 * of the model's closure.
 */
static double mismatch_of(const double ldv[BKD_NDV], const double dv[BKD_NDV])
{
	double mismatch = 0.0;

	for (int k = 0; k < BKD_NDV; k++)
		mismatch = fmax(mismatch, fabs(ldv[k] - dv[k]));
	return mismatch;
}

static int mismatch_at(const struct bkd_linkage *m, const double q[3], const double dv[BKD_NDV],
		       double *mismatch)
{
	double ldv[BKD_NDV];

	if (assembly_inverse(m, q[0], q[1], q[2], ldv, NULL) != 0)
		return -1;
	*mismatch = mismatch_of(ldv, dv);
	return 0;
}

/* The pose at parameter x of the line inside + x dq (angles, into qx),
 * and its closure margin (assembly_closure_margin(); where > 0, its
 * lengths into ldv). */
static double margin_on_line(const struct bkd_linkage *m, const double inside[3],
			     const double dq[3], double x, double qx[3], double ldv[BKD_NDV])
{
	for (int c = 0; c < 3; c++)
		qx[c] = inside[c] + x * dq[c];
	return assembly_closure_margin(m, qx, ldv);
}

/* The bracket's width, as a share of the line, at which the pull stops
 * (2^-40, about 1e-12), and the most margins it computes. */
#define PULL_WIDTH 0x1p-40
#define PULL_ITERS 60

/*
 * The last point of the straight line (in angles) from in, a pose of the
 * closure, to q, a pose outside it, that is still in the closure. A bracket [lo, hi] of the line's parameter, lo inside and hi
 * outside, narrows to PULL_WIDTH: at the root of the closure margin's
 * secant through the two ends (regula falsi, the Illinois variant: an end
 * kept twice has its margin halved), or by bisection where a margin is
 * not a number or an end has been kept three times. in: the inside pose,
 * its margin (> 0) and lengths; out: the same of lo. 0, or -1 if the line
 * is not finite.
 */
static int pull_into_closure(const struct bkd_linkage *m, const struct probe *in,
			     const double q[3], struct probe *out)
{
	double dq[3], qx[3], lo = 0.0, hi = 1.0, glo = in->g, ghi;
	int kept = 0; /* > 0: lo moved the last kept times, < 0: hi */

	*out = *in;
	for (int c = 0; c < 3; c++) {
		dq[c] = linkage_wrap(q[c] - in->q[c]);
		if (!isfinite(dq[c]))
			return -1;
	}
	ghi = margin_on_line(m, in->q, dq, 1.0, qx, NULL);
	for (int it = 0; it < PULL_ITERS && hi - lo > PULL_WIDTH; it++) {
		double x = 0.5 * (lo + hi), g;

		if (isfinite(glo) && isfinite(ghi) && glo > ghi && abs(kept) < 3) {
			double xs = lo + (hi - lo) * glo / (glo - ghi);

			if (xs > lo && xs < hi)
				x = xs;
		}
		g = margin_on_line(m, in->q, dq, x, qx, out->dv);
		if (g > 0.0) {
			lo = x;
			glo = out->g = g;
			kept = kept > 0 ? kept + 1 : 1;
			if (kept > 1)
				ghi *= 0.5;
		} else {
			hi = x;
			ghi = g;
			kept = kept < 0 ? kept - 1 : -1;
			if (kept < -1)
				glo *= 0.5;
		}
	}
	for (int c = 0; c < 3; c++)
		out->q[c] = in->q[c] + lo * dq[c];
	return 0;
}

/*
 * This sample on the true geometry into the history (ps: its pose, or its
 * mirror image past a toggle). Returns 0 (in the closure), 1 (past a
 * toggle: qc is the nearest pose the machine can take) or -1 (further than
 * residual_limit from it, or no solution).
 */
static int sample(struct bkd_undistort *u, const struct bkd_linkage *m, const double dv[BKD_NDV],
		  const double guess[BKD_NTH], double residual_limit, struct bkd_pose *ps,
		  double qc[3])
{
	struct bkd_params p = m->nominal;
	double th[BKD_NTH], thc[BKD_NTH], mismatch;
	int rc;

	rc = assembly_solve_virtual(m, dv, u->valid ? u->th : guess, th);
	if (rc < 0)
		return -1;
	memcpy(p.dv, dv, sizeof(p.dv));
	if (rc > 0) {
		/* past a toggle: how far the lengths are from the nearest
		 * pose the machine can take (qc) */
		if (assembly_solve_near(m, dv, th, thc) < 0)
			return -1;
		linkage_pose(m, &p, thc, ps);
		pose_angles(ps, qc);
		if (mismatch_at(m, qc, dv, &mismatch) != 0)
			/* exactly at the toggle the inverse may refuse the
			 * clamped pose by rounding: then the gap its loops
			 * leave with the measured lengths is the distance */
			mismatch = linkage_residual(&p, thc);
		if (!(mismatch <= residual_limit))
			return -1;
		memcpy(u->th, thc, sizeof(thc));
	} else {
		memcpy(u->th, th, sizeof(th));
	}
	u->valid = true;
	linkage_pose(m, &p, th, ps);
	hist_push(u, ps);
	return rc;
}

/*
 * A pose of the closure to pull the smoothed pose towards: this sample's
 * own pose, which moves with the boom and stick; past a toggle the
 * sample's mirror image (ps) reflected back through the nearest pose the
 * machine can take (qc), as far inside the closure as the sample is past
 * it (not the nearest pose itself: that lies on the toggle, where rounding
 * decides whether the closure takes it). Where neither is in the closure,
 * the nearest to it on the way from the last output; without a last
 * output, nothing sound to pull towards (-1).
 */
static int pull_target(const struct bkd_linkage *m, const struct bkd_pose *ps, int past,
		       const double qc[3], const struct bkd_pose *last, struct probe *qa)
{
	struct probe lp;
	double qs[3];

	pose_angles(ps, qs);
	if (past)
		for (int c = 0; c < 3; c++)
			qs[c] = linkage_wrap(qc[c] + linkage_wrap(qc[c] - qs[c]));
	if (probe_at(m, qs, qa))
		return 0;
	if (!last)
		return -1;
	pose_angles(last, lp.q);
	if (!probe_at(m, lp.q, &lp))
		return -1;
	return pull_into_closure(m, &lp, qs, qa);
}

/*
 * mismatch_at() for the pose q the stage is about to report; while the
 * filter runs, the same pass judges the next sample's resolution there
 * (q moves by a sample's motion until then).
 */
static int lengths_at(struct bkd_undistort *u, const struct bkd_linkage *m, const double q[3],
		      const double dv[BKD_NDV], double *mismatch)
{
	double ldv[BKD_NDV], dl[BKD_NDV], d2l[BKD_NDV], var[3];
	int rc;

	if (!u->filtering)
		return mismatch_at(m, q, dv, mismatch);
	rc = assembly_length_slopes(m, q, ldv, dl, d2l);
	if (rc < 0)
		return -1;
	/* the slope where the angle may be: |L'| less what L'' makes of
	 * the filter's own uncertainty */
	for (int c = 0; c < 3; c++)
		dl[c] = fmax(fabs(dl[c]) - fabs(d2l[c]) * sqrt(u->p[c][0]), 0.0);
	resolution(dl, d2l, u->length_noise, var);
	if (isfinite(var[0]) && isfinite(var[1]) && isfinite(var[2]))
		memcpy(u->var, var, sizeof(var));
	if (rc > 0)
		return -1;
	*mismatch = mismatch_of(ldv, dv);
	return 0;
}

int undistort_step(struct bkd_undistort *u, const struct bkd_linkage *m,
		   const double dv[BKD_NDV], const double guess[BKD_NTH],
		   const struct bkd_pose *last, double residual_limit, struct bkd_pose *pose)
{
	double q[3], qc[3], mismatch;
	struct bkd_pose ps;
	struct probe qa, qp;
	int rc;

	rc = sample(u, m, dv, guess, residual_limit, &ps, qc);
	if (rc < 0)
		return -1;
	if (!(filter_on(u) && filter_step(u, m, &ps, q)))
		hist_smooth(u, q);
	if (lengths_at(u, m, q, dv, &mismatch) != 0) {
		if (pull_target(m, &ps, rc > 0, qc, last, &qa) || pull_into_closure(m, &qa, q, &qp))
			return -1;
		/* the lengths of the pose the pull ends at, as assembly_inverse()
		 * gives them */
		memcpy(q, qp.q, sizeof(q));
		mismatch = mismatch_of(qp.dv, dv);
		/* the machine is in the closure: so is the filter's angle
		 * (its rate stays, for the samples to turn) */
		if (u->filtering)
			for (int c = 0; c < 3; c++)
				u->x[c][0] = q[c];
	}
	/* the pose reported must itself explain the lengths to within
	 * residual_limit: smoothing and the pull add their own few mm */
	if (!(mismatch <= residual_limit))
		return -1;
	linkage_pose_from_angles(m, q, pose);
	if (!u->filtering)
		output_var(u, m, q);
	return 0;
}
