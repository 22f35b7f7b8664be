/* SPDX-License-Identifier: MIT */
/*
 * assembly.c - exact assembly and the inverse kinematics of any front,
 * by the plans front.c derives from its description (struct bkd_plan).
 *
 * Assembly places the bodies in the order they hang off each other: a
 * pin that follows rigidly from a placed one (PLACE), a pin where two
 * circles meet (DYAD, on the side of the configured closure), a cylinder
 * whose pins are placed (CLOSE). Where the measured lengths drive a body
 * that no intersection places (the face shovel's boom, which its cylinder
 * turns through the rocker and the link), its angle is searched:
 * safeguarded Newton on the monotone branch of the pin pose
 * (search_angle()), the plan's first steps evaluated at each guess, the
 * rate of the closing cylinder's length from the same steps' velocities.
 * Newton on the full C = 0 polishes what rounding left. The inverse runs
 * the inverse plan from the three output bodies' angles.
 */
#include <math.h>
#include <string.h>
#include <stdio.h>

#include "bucketd/assembly.h"
#include "bucketd/linkage.h"
#include "bucketd/lu.h"

#define SEARCH_SCAN_STEP 1e-3 /* rad, step of the search branch scan */
#define SEARCH_ITERS 64 /* most steps of search_angle() */
#define POLISH_ITERS 8
/* The step of a chain's forward difference of L', rad. */
#define RATE_STEP 1e-4

/* What a loop does when its circles do not meet. */
enum past { PAST_FAIL, PAST_CLAMP, PAST_MIRROR };

/*
 * Intersection of the circles (p, r1) and (q, r2) on the side s of the line
 * p->q: the point x with sign((q - p) x (x - p)) = s. When the circles do
 * not meet (r2 past the toggle length, where x lies on the line p-q):
 * PAST_FAIL returns -1; PAST_CLAMP returns 1 with the toggle point;
 * PAST_MIRROR returns 1 with the reflection, through the toggle, of the
 * pose that r2 reflected about the toggle length gives: the point as far
 * past the toggle (on the circle around p) as the length is past it.
 */
static int circles_past(double px, double py, double r1, double qx, double qy,
			double r2, int s, enum past past, double *x, double *y)
{
	double dx = qx - px, dy = qy - py;
	double l = hypot(dx, dy), a, h2, h, ux, uy;
	double dtog, r2m, xm, ym, at, am;

	if (!(l > 1e-12))
		return -1;
	a = (r1 * r1 - r2 * r2 + l * l) / (2.0 * l);
	h2 = r1 * r1 - a * a;
	if (h2 >= 0.0) {
		h = sqrt(h2);
		*x = px + (a * dx - s * h * dy) / l;
		*y = py + (a * dy + s * h * dx) / l;
		return 0;
	}
	if (past == PAST_FAIL || !isfinite(h2))
		return -1;
	/* the toggle point: on the line p-q, at the end of circle 1 nearest
	 * circle 2 (towards q if circle 2 is too short, away if too long) */
	ux = dx / l;
	uy = dy / l;
	a = a > 0.0 ? r1 : -r1;
	*x = px + a * ux;
	*y = py + a * uy;
	if (past == PAST_CLAMP)
		return 1;
	dtog = hypot(qx - *x, qy - *y);
	r2m = 2.0 * dtog - r2;
	if (circles_past(px, py, r1, qx, qy, r2m, s, PAST_FAIL, &xm, &ym))
		return 1; /* too far past to mirror: the toggle point */
	at = atan2(*y - py, *x - px);
	am = atan2(ym - py, xm - px);
	am = at - linkage_wrap(am - at);
	*x = px + r1 * cos(am);
	*y = py + r1 * sin(am);
	return 1;
}

/*
 * A pose being built by a plan: the pins (relative to a) and theta_v;
 * with rates, the pins' velocities and the angles' rates for a unit rate
 * of one angle (the searched one, or one output's).
 */
struct build {
	double x[BKD_NPINS][2];
	double th[BKD_NTH];
	double dv[BKD_NDV];
	bool lean;             /* only the pins and lengths: angles no step needs left out */
	bool rates;
	double v[BKD_NPINS][2];
	double w[BKD_NTH];
	double rate;           /* of the last cylinder closed, m/rad */
};

/* An empty build: the house pins placed, at rest; rates of column col
 * (-1: no rates). */
static void build_start(const struct bkd_linkage *m, struct build *b, int col)
{
	const struct bkd_front *f = &m->front;

	for (int i = 0; i < f->nhouse; i++) {
		int h = f->house_pin[i];

		b->x[h][0] = m->house[h][0];
		b->x[h][1] = m->house[h][1];
	}
	b->lean = false;
	b->rates = col >= 0;
	if (b->rates) {
		/* the plans write every other pin's velocity before reading it */
		for (int i = 0; i < f->nhouse; i++)
			b->v[f->house_pin[i]][0] = b->v[f->house_pin[i]][1] = 0.0;
		memset(b->w, 0, sizeof(b->w));
		b->w[col] = 1.0;
	}
}

/* PLACE: a pin along a fixed vector (or chord) of a body whose angle is
 * known; its velocity turns with that body. */
static void step_place(const struct bkd_linkage *m, const struct bkd_params *p,
		       const struct bkd_step *st, struct build *b)
{
	const struct bkd_front *f = &m->front;
	int from, to, col;
	double d, a, c, s, w;

	if (st->chord) {
		const struct bkd_output *ch = &f->chord[st->vec];

		from = ch->from, to = ch->to, col = ch->col, d = ch->len;
		a = b->th[col] + ch->off;
	} else {
		const struct bkd_vec *v = &f->vec[st->vec];

		from = v->from, to = v->to, col = v->col;
		d = linkage_vec_len(p, v);
		a = linkage_vec_angle(p, b->th, v);
	}
	c = cos(a);
	s = sin(a);
	w = b->rates ? b->w[col] : 0.0;
	if (st->back) {
		b->x[from][0] = b->x[to][0] - d * c;
		b->x[from][1] = b->x[to][1] - d * s;
		if (b->rates) {
			b->v[from][0] = b->v[to][0] + d * s * w;
			b->v[from][1] = b->v[to][1] - d * c * w;
		}
	} else {
		b->x[to][0] = b->x[from][0] + d * c;
		b->x[to][1] = b->x[from][1] + d * s;
		if (b->rates) {
			b->v[to][0] = b->v[from][0] - d * s * w;
			b->v[to][1] = b->v[from][1] + d * c * w;
		}
	}
}

/* The angle of vector v, which joins pin x to pin o, from their places:
 * its body's (or cylinder's) angle. */
static double vec_body_angle(const struct bkd_params *p, const struct bkd_vec *v, int o,
			     const double x[2], const double po[2])
{
	double a = v->from == o ? atan2(x[1] - po[1], x[0] - po[0])
				: atan2(po[1] - x[1], po[0] - x[0]);

	return v->phi >= 0 ? a - p->phi[v->phi] : a;
}

/* The rate of the vector from po to x, moving at vo and vx. */
static double vec_rate(const double po[2], const double vo[2], const double x[2],
		       const double vx[2], double len)
{
	return ((x[0] - po[0]) * (vx[1] - vo[1]) - (x[1] - po[1]) * (vx[0] - vo[0])) /
	       (len * len);
}

/* DYAD i: its pin where the circles about p and q meet, the angles of
 * both vectors' bodies, and (with rates) the velocity loop: x moves with
 * q plus a turn about it that keeps |x - p|. 0, 1 (past, as past says)
 * or -1. */
static int step_dyad(const struct bkd_linkage *m, const struct bkd_params *p, int i,
		     bool vq_used, enum past past, struct build *b)
{
	const struct bkd_front *f = &m->front;
	const struct bkd_dyad *dy = &f->dyad[i];
	const struct bkd_vec *vp = &f->vec[dy->vp], *vq = &f->vec[dy->vq];
	const double *P = b->x[dy->p], *Q = b->x[dy->q];
	double r1 = linkage_vec_len(p, vp), r2 = linkage_vec_len(p, vq), *X = b->x[dy->x];
	int rc = circles_past(P[0], P[1], r1, Q[0], Q[1], r2, m->sign[i], past, &X[0], &X[1]);

	if (rc < 0)
		return -1;
	b->th[vp->col] = vec_body_angle(p, vp, dy->p, X, P);
	if (!b->lean || vq_used)
		b->th[vq->col] = vec_body_angle(p, vq, dy->q, X, Q);
	if (b->rates) {
		const double *vP = b->v[dy->p], *vQ = b->v[dy->q];
		double *vX = b->v[dy->x];
		double rx = -(X[1] - Q[1]), ry = X[0] - Q[0];
		double w = ((X[0] - P[0]) * (vP[0] - vQ[0]) + (X[1] - P[1]) * (vP[1] - vQ[1])) /
			   ((X[0] - P[0]) * rx + (X[1] - P[1]) * ry);

		vX[0] = vQ[0] + w * rx;
		vX[1] = vQ[1] + w * ry;
		b->w[vp->col] = vec_rate(P, vP, X, vX, r1);
		b->w[vq->col] = vec_rate(Q, vQ, X, vX, r2);
	}
	return rc;
}

/* CLOSE cylinder c: its angle and length from its pins (and its rate). */
static void step_close(const struct bkd_linkage *m, int c, struct build *b)
{
	const struct bkd_vec *v = &m->front.vec[m->front.cyl_vec[c]];
	double dx = b->x[v->to][0] - b->x[v->from][0], dy = b->x[v->to][1] - b->x[v->from][1];

	if (!b->lean)
		b->th[v->col] = atan2(dy, dx);
	b->dv[c] = hypot(dx, dy);
	if (b->rates)
		b->rate = (dx * (b->v[v->to][0] - b->v[v->from][0]) +
			   dy * (b->v[v->to][1] - b->v[v->from][1])) / b->dv[c];
}

/* Steps [from, to) of plan pl (those of mask, if not 0): 0, 1 if a dyad
 * went past (as past says), -1 if one cannot close. */
static int run_steps(const struct bkd_linkage *m, const struct bkd_params *p,
		     const struct bkd_plan *pl, int from, int to, unsigned mask, enum past past,
		     struct build *b)
{
	int clamped = 0;

	for (int i = from; i < to; i++) {
		const struct bkd_step *st = &pl->step[i];
		int rc = 0;

		if (mask && !(mask & (1u << i)))
			continue;
		if (st->kind == BKD_STEP_PLACE)
			step_place(m, p, st, b);
		else if (st->kind == BKD_STEP_DYAD)
			rc = step_dyad(m, p, st->i, st->vq_used, past, b);
		else
			step_close(m, st->i, b);
		if (rc < 0)
			return -1;
		clamped |= rc;
	}
	return clamped;
}

/* The searched angle at x: the steps it implies, the closing cylinder's
 * length *len and, if rate is not NULL, its rate. */
static int search_at(const struct bkd_linkage *m, const struct bkd_params *p, double x,
		     struct build *b, double *len, double *rate)
{
	const struct bkd_plan *pl = &m->front.plan;

	build_start(m, b, rate ? pl->search : -1);
	/* a step of the search wants the length and its rate, no angles */
	b->lean = rate != NULL;
	b->th[pl->search] = x;
	if (run_steps(m, p, pl, 0, pl->search_end, 0, PAST_FAIL, b))
		return -1;
	*len = b->dv[pl->search_cyl];
	if (rate)
		*rate = b->rate;
	return 0;
}

bool assembly_in_stroke(const struct bkd_linkage *m, const double dv[BKD_NDV],
			double tol)
{
	for (int i = 0; i < BKD_NDV; i++)
		if (!isfinite(dv[i]) || dv[i] < m->dv_min[i] - tol ||
		    dv[i] > m->dv_max[i] + tol)
			return false;
	return true;
}

/* The search branch: walk away from the pin pose in both directions
 * while the searched steps assemble and the closing length stays
 * monotone; beyond either end that cylinder cannot tell the angle apart
 * in this closure. */
static int search_branch(struct bkd_linkage *m, char *err, size_t errlen)
{
	const struct bkd_params *p = &m->nominal;
	int col = m->front.plan.search;
	double x0 = m->theta_pin[col], len, lo, hi, dir, ends[2], lends[2];
	struct build b;

	if (search_at(m, p, x0 - SEARCH_SCAN_STEP, &b, &lo, NULL) ||
	    search_at(m, p, x0 + SEARCH_SCAN_STEP, &b, &hi, NULL)) {
		snprintf(err, errlen, "[pins]: the searched loop is at its limit at the pin pose");
		return -1;
	}
	dir = hi > lo ? 1.0 : -1.0;
	for (int side = 0; side < 2; side++) {
		double step = side ? SEARCH_SCAN_STEP : -SEARCH_SCAN_STEP;
		double x = x0, prev = 0.0;

		search_at(m, p, x, &b, &prev, NULL);
		for (int n = 0; n < (int)(3.1 / SEARCH_SCAN_STEP); n++) {
			if (search_at(m, p, x + step, &b, &len, NULL))
				break;
			if ((len - prev) * dir * (step > 0 ? 1.0 : -1.0) <= 0.0)
				break;
			x += step;
			prev = len;
		}
		ends[side] = x;
		lends[side] = prev;
	}
	m->search_lo = ends[0];
	m->search_hi = ends[1];
	m->search_len_lo = lends[0];
	m->search_len_hi = lends[1];
	return 0;
}

static unsigned slope_mask(const struct bkd_front *f, int c);

/* The steps of the inverse plan that place the pins of cylinder c, as a
 * mask; and whether the cylinder turns rigidly with its output (one end
 * placed on that output's body from a pivot, neither of them moved by
 * it): then its slopes are turning_length()'s. */
static void slope_plan(struct bkd_linkage *m, int c)
{
	const struct bkd_front *f = &m->front;
	const struct bkd_plan *pl = &f->inverse;
	const struct bkd_vec *cv = &f->vec[f->cyl_vec[c]];
	bool moved[BKD_NPINS] = { false }, turns[BKD_NTH] = { false };
	int placed_by[BKD_NPINS];
	struct bkd_slope *sl = &m->slope[c];

	memset(placed_by, -1, sizeof(placed_by));
	turns[f->out[c].col] = true;
	for (int i = 0; i < pl->nstep; i++) {
		const struct bkd_step *st = &pl->step[i];

		if (st->kind == BKD_STEP_PLACE) {
			const struct bkd_output *ch = st->chord ? &f->chord[st->vec] : NULL;
			int from = ch ? ch->from : f->vec[st->vec].from;
			int to = ch ? ch->to : f->vec[st->vec].to;
			int col = ch ? ch->col : f->vec[st->vec].col;
			int src = st->back ? to : from, dst = st->back ? from : to;

			moved[dst] = moved[src] || turns[col];
			placed_by[dst] = i;
		} else if (st->kind == BKD_STEP_DYAD) {
			const struct bkd_dyad *dy = &f->dyad[st->i];

			placed_by[dy->x] = i;
			if (moved[dy->p] || moved[dy->q]) {
				moved[dy->x] = true;
				turns[f->vec[dy->vp].col] = turns[f->vec[dy->vq].col] = true;
			}
		}
	}
	sl->turn = false;
	for (int e = 0; e < 2; e++) {
		int x = e ? cv->to : cv->from, o = e ? cv->from : cv->to, i = placed_by[x];
		const struct bkd_step *st = i >= 0 ? &pl->step[i] : NULL;

		if (!st || st->kind != BKD_STEP_PLACE || moved[o])
			continue;
		int col = st->chord ? f->chord[st->vec].col : f->vec[st->vec].col;
		int from = st->chord ? f->chord[st->vec].from : f->vec[st->vec].from;
		int to = st->chord ? f->chord[st->vec].to : f->vec[st->vec].to;
		int pivot = st->back ? to : from;

		if (col == f->out[c].col && !moved[pivot]) {
			sl->turn = true;
			sl->fixed = o, sl->pivot = pivot, sl->moving = x;
		}
	}
	sl->mask = slope_mask(f, c);
}

/* The steps of the inverse plan the pins of cylinder c need, backwards
 * from its CLOSE, as a mask. */
static unsigned slope_mask(const struct bkd_front *f, int c)
{
	const struct bkd_plan *pl = &f->inverse;
	const struct bkd_vec *cv = &f->vec[f->cyl_vec[c]];
	bool want[BKD_NPINS] = { false };
	unsigned mask = 0;

	want[cv->from] = want[cv->to] = true;
	for (int i = pl->nstep - 1; i >= 0; i--) {
		const struct bkd_step *st = &pl->step[i];
		int need[2] = { -1, -1 }, out = -1;

		if (st->kind == BKD_STEP_CLOSE) {
			if (st->i == c)
				mask |= 1u << i;
			continue;
		}
		if (st->kind == BKD_STEP_PLACE) {
			int from = st->chord ? f->chord[st->vec].from : f->vec[st->vec].from;
			int to = st->chord ? f->chord[st->vec].to : f->vec[st->vec].to;

			out = st->back ? from : to;
			need[0] = st->back ? to : from;
		} else {
			out = f->dyad[st->i].x;
			need[0] = f->dyad[st->i].p;
			need[1] = f->dyad[st->i].q;
		}
		if (!want[out])
			continue;
		mask |= 1u << i;
		for (int k = 0; k < 2; k++)
			if (need[k] >= 0)
				want[need[k]] = true;
	}
	return mask;
}

int assembly_prepare(struct bkd_linkage *m, char *err, size_t errlen)
{
	const struct bkd_front *f = &m->front;
	double pins[BKD_NPINS][2];
	struct bkd_trig tr;

	/* the house pins as the state places them (linkage_pins_trig()) */
	memset(pins, 0, sizeof(pins));
	linkage_trig(&m->nominal, m->theta_pin, &tr);
	linkage_pins_trig(&tr, pins);
	memset(m->house, 0, sizeof(m->house));
	for (const char *h = f->desc->house; *h; h++)
		memcpy(m->house[front_pin_index(*h)], pins[front_pin_index(*h)], sizeof(pins[0]));
	for (int c = 0; c < BKD_NDV; c++)
		slope_plan(m, c);
	if (f->plan.search < 0)
		return 0;
	return search_branch(m, err, errlen);
}

/* Newton on C(nominal, dv, theta) = 0 from th; keeps the closure. */
static int polish(const struct bkd_linkage *m, const struct bkd_params *p,
		  double th[BKD_NTH])
{
	double c[BKD_NC], j[BKD_NC * BKD_NTH];
	int sign[BKD_LOOP_COUNT];
	struct bkd_trig tr;
	struct bkd_lu f;

	for (int it = 0; it < POLISH_ITERS; it++) {
		/* |C|, C and J of one state from one trigonometry */
		linkage_trig(p, th, &tr);
		if (linkage_residual_trig(&tr) < 1e-13)
			break;
		linkage_constraints_trig(&tr, c);
		linkage_jacobian_trig(&tr, j);
		if (lu_factor(&f, j) || lu_solve(&f, 'N', c))
			return -1;
		for (int i = 0; i < BKD_NTH; i++)
			th[i] -= c[i];
	}
	for (int i = 0; i < BKD_NTH; i++)
		th[i] = linkage_wrap(th[i]);
	linkage_trig(p, th, &tr);
	if (!(linkage_residual_trig(&tr) < BKD_ASSEMBLY_TOL))
		return -1;
	linkage_closure_trig(&tr, sign);
	for (int l = 0; l < m->front.nclosure; l++)
		if (sign[l] != m->sign[l])
			return -1;
	return 0;
}

/*
 * The searched angle whose closing cylinder has length len, on the
 * search branch of m: safeguarded Newton from the guess (unwrapped next
 * to the pin pose; the middle of the branch if outside it), keeping a
 * bracket and bisecting when a step leaves it. Returns 0 with *x the
 * root, 1 with *x the branch end when len lies past it, or -1 if the
 * searched steps cannot assemble.
 */
static int search_angle(const struct bkd_linkage *m, const struct bkd_params *p, double len,
			double guess, double *root)
{
	int col = m->front.plan.search;
	double lo = m->search_lo, hi = m->search_hi, dlo = m->search_len_lo;
	double dir = m->search_len_hi > dlo ? 1.0 : -1.0;
	double x, fx, df;
	struct build b;

	if ((len - dlo) * dir < 0.0) {
		*root = lo;
		return 1;
	}
	if ((len - m->search_len_hi) * dir > 0.0) {
		*root = hi;
		return 1;
	}
	x = m->theta_pin[col] + linkage_wrap(guess - m->theta_pin[col]);
	if (!(x > lo && x < hi))
		x = 0.5 * (lo + hi);
	for (int it = 0; it < SEARCH_ITERS; it++) {
		double xn;

		if (search_at(m, p, x, &b, &fx, &df))
			return -1;
		fx -= len;
		if (fabs(fx) < 1e-13)
			break;
		if (fx * dir > 0.0)
			hi = x;
		else
			lo = x;
		xn = x - fx / df;
		if (!(xn > lo && xn < hi))
			xn = 0.5 * (lo + hi);
		if (fabs(xn - x) < 1e-15)
			break;
		x = xn;
	}
	*root = x;
	return 0;
}

/* The lengths of dv into p (the nominal geometry): -1 if one is not a
 * finite positive length. */
static int set_lengths(const struct bkd_linkage *m, const double dv[BKD_NDV],
		       struct bkd_params *p)
{
	*p = m->nominal;
	for (int i = 0; i < BKD_NDV; i++) {
		if (!isfinite(dv[i]) || dv[i] <= 0.0)
			return -1;
		p->dv[i] = dv[i];
	}
	return 0;
}

/* The assembly plan for the lengths of p: theta_v into b->th. The
 * searched angle from guess (1 past its branch is -1 unless clamp). 0, 1
 * (a dyad or the search clamped or mirrored, as past says) or -1. */
static int solve_plan(const struct bkd_linkage *m, const struct bkd_params *p, double guess,
		      enum past past, struct build *b)
{
	const struct bkd_plan *pl = &m->front.plan;
	int clamped = 0, rc, start = 0;

	if (pl->search >= 0) {
		double x, len;

		clamped = search_angle(m, p, p->dv[pl->search_cyl], guess, &x);
		if (clamped < 0 || (clamped && past == PAST_FAIL) || search_at(m, p, x, b, &len, NULL))
			return -1;
		start = pl->search_end;
	} else {
		build_start(m, b, -1);
	}
	rc = run_steps(m, p, pl, start, pl->nstep, 0, past, b);
	return rc < 0 ? -1 : (clamped | rc);
}

int assembly_solve(const struct bkd_linkage *m, const double dv[BKD_NDV],
		   double th[BKD_NTH])
{
	const struct bkd_plan *pl = &m->front.plan;
	struct bkd_params p;
	struct build b;

	if (set_lengths(m, dv, &p) ||
	    solve_plan(m, &p, pl->search >= 0 ? m->theta_pin[pl->search] : 0.0, PAST_FAIL, &b))
		return -1;
	if (polish(m, &p, b.th))
		return -1;
	memcpy(th, b.th, sizeof(b.th));
	return 0;
}

static int solve_past(const struct bkd_linkage *m, const double dv[BKD_NDV],
		      const double guess[BKD_NTH], enum past past, double th[BKD_NTH])
{
	const struct bkd_plan *pl = &m->front.plan;
	struct bkd_params p;
	struct build b;
	int rc;

	if (set_lengths(m, dv, &p))
		return -1;
	rc = solve_plan(m, &p, pl->search >= 0 ? guess[pl->search] : 0.0, past, &b);
	if (rc < 0)
		return -1;
	memcpy(th, b.th, sizeof(b.th));
	return rc;
}

int assembly_solve_near(const struct bkd_linkage *m, const double dv[BKD_NDV],
			const double guess[BKD_NTH], double th[BKD_NTH])
{
	return solve_past(m, dv, guess, PAST_CLAMP, th);
}

int assembly_solve_virtual(const struct bkd_linkage *m, const double dv[BKD_NDV],
			   const double guess[BKD_NTH], double th[BKD_NTH])
{
	return solve_past(m, dv, guess, PAST_MIRROR, th);
}

/* The angles of the output bodies for the output angles q into b->th:
 * -1 if one is not finite or the searched one lies off its branch. */
static int output_bodies(const struct bkd_linkage *m, const double q[3], struct build *b)
{
	const struct bkd_front *f = &m->front;

	for (int o = 0; o < 3; o++) {
		const struct bkd_output *out = &f->out[o];
		int col = out->col, ph = out->vec >= 0 ? f->vec[out->vec].phi : -1;
		double off = out->vec >= 0 ? (ph >= 0 ? m->nominal.phi[ph] : 0.0) : out->off;

		if (!isfinite(q[o]))
			return -1;
		if (col == f->plan.search) {
			/* unwrapped next to the pin pose, and on the branch */
			b->th[col] = m->theta_pin[col] + linkage_wrap(q[o] - off - m->theta_pin[col]);
			if (b->th[col] < m->search_lo || b->th[col] > m->search_hi)
				return -1;
		} else {
			b->th[col] = linkage_wrap(q[o] - off);
		}
	}
	return 0;
}

/*
 * The pose with output angles q, built into b (its lengths b->dv, tracked
 * angles b->th, pins b->x), and each closure dyad's cross product
 * (linkage_closure_cross_pins(), with each intersection's pin placed from
 * its first pin along its vector, as the trigonometry of the state has
 * it). lean: the angles of cylinders and of bodies no later step needs
 * are left out (b->th is then incomplete). 0, or -1 if an angle is not
 * finite, the searched angle lies off its branch or a loop does not
 * assemble.
 */
static int inverse_cross(const struct bkd_linkage *m, const double q[3], bool lean,
			 double cross[BKD_LOOP_COUNT], struct build *b)
{
	const struct bkd_front *f = &m->front;
	const struct bkd_plan *pl = &f->inverse;
	const struct bkd_params *p = &m->nominal;
	double keep[BKD_NSTEP][2];
	int nkeep = 0;

	build_start(m, b, -1);
	b->lean = lean;
	if (output_bodies(m, q, b) || run_steps(m, p, pl, 0, pl->nstep, 0, PAST_FAIL, b))
		return -1;
	for (int i = 0; i < pl->nstep; i++) {
		const struct bkd_dyad *dy = &f->dyad[pl->step[i].i];
		const struct bkd_vec *vp = &f->vec[dy->vp];
		double d, a, *x = b->x[dy->x];

		if (pl->step[i].kind != BKD_STEP_DYAD)
			continue;
		d = linkage_vec_len(p, vp);
		a = linkage_vec_angle(p, b->th, vp);
		keep[nkeep][0] = x[0];
		keep[nkeep++][1] = x[1];
		if (vp->from == dy->p) {
			x[0] = b->x[dy->p][0] + d * cos(a);
			x[1] = b->x[dy->p][1] + d * sin(a);
		} else {
			x[0] = b->x[dy->p][0] - d * cos(a);
			x[1] = b->x[dy->p][1] - d * sin(a);
		}
	}
	linkage_closure_cross_pins(f, (const double (*)[2])b->x, cross);
	/* the pins as the plan placed them again */
	for (int i = pl->nstep - 1; i >= 0; i--) {
		double *x = b->x[f->dyad[pl->step[i].i].x];

		if (pl->step[i].kind != BKD_STEP_DYAD)
			continue;
		nkeep--;
		x[0] = keep[nkeep][0];
		x[1] = keep[nkeep][1];
	}
	return 0;
}

/* Does every closure dyad of cross keep the side of m? */
static bool in_closure(const struct bkd_linkage *m, const double cross[BKD_LOOP_COUNT])
{
	for (int l = 0; l < m->front.nclosure; l++)
		if ((cross[l] > 0.0 ? 1 : cross[l] < 0.0 ? -1 : 0) != m->sign[l])
			return false;
	return true;
}

int assembly_inverse(const struct bkd_linkage *m, double boom_angle,
		     double stick_angle, double bucket_angle,
		     double dv[BKD_NDV], double th[BKD_NTH])
{
	const double q[3] = { boom_angle, stick_angle, bucket_angle };
	double cross[BKD_LOOP_COUNT];
	struct build b;

	if (inverse_cross(m, q, th == NULL, cross, &b) || !in_closure(m, cross))
		return -1;
	memcpy(dv, b.dv, sizeof(b.dv));
	if (th)
		memcpy(th, b.th, sizeof(b.th));
	return 0;
}

/*
 * A cylinder of length L from a fixed pin to a pin x that turns about the
 * pivot o with the angle: dL and d2L, its first and second derivatives
 * in the angle (x' = R90 (x - o), x'' = -(x - o)).
 */
static void turning_length(const double fixed[2], const double o[2], const double x[2],
			   double *dl, double *d2l)
{
	double ux = x[0] - fixed[0], uy = x[1] - fixed[1], rx = x[0] - o[0], ry = x[1] - o[1];
	double len = hypot(ux, uy), du = ux * -ry + uy * rx;

	*dl = du / len;
	*d2l = (rx * rx + ry * ry - (ux * rx + uy * ry) - *dl * *dl) / len;
}


/* The slopes of a cylinder its output drives through a chain of loops
 * (the face shovel's boom): L' from the chain's velocities at the angle
 * of the pose, L'' as the forward difference of L' (L'' matters only
 * where L' is near 0, and a step's O(h) error is far below what the
 * undistorted stage's resolution needs there). */
static int chain_slopes(const struct bkd_linkage *m, int c, const double t[BKD_NTH],
			double *dl, double *d2l)
{
	const struct bkd_plan *pl = &m->front.inverse;
	int col = m->front.out[c].col;
	struct build b;
	double r;

	for (int k = 0; k < 2; k++) {
		build_start(m, &b, col);
		b.lean = true;
		memcpy(b.th, t, sizeof(b.th));
		if (k)
			b.th[col] = t[col] + RATE_STEP;
		if (run_steps(m, &m->nominal, pl, 0, pl->nstep, m->slope[c].mask, PAST_FAIL, &b))
			return -1;
		if (k)
			r = b.rate;
		else
			*dl = b.rate;
	}
	*d2l = (r - *dl) / RATE_STEP;
	return 0;
}

int assembly_length_slopes(const struct bkd_linkage *m, const double q[3], double dv[BKD_NDV],
			   double dl[BKD_NDV], double d2l[BKD_NDV])
{
	double cross[BKD_LOOP_COUNT];
	struct build b;
	int outside;

	/* the chains recompute every angle they need from the output bodies' */
	if (inverse_cross(m, q, true, cross, &b))
		return -1;
	outside = !in_closure(m, cross);
	if (!outside && dv)
		memcpy(dv, b.dv, sizeof(b.dv));
	for (int c = 0; c < BKD_NDV; c++) {
		const struct bkd_slope *sl = &m->slope[c];

		if (sl->turn)
			turning_length(b.x[sl->fixed], b.x[sl->pivot], b.x[sl->moving], &dl[c],
				       &d2l[c]);
		else if (chain_slopes(m, c, b.th, &dl[c], &d2l[c]))
			return -1;
	}
	return outside;
}

double assembly_closure_margin(const struct bkd_linkage *m, const double q[3],
			       double dv[BKD_NDV])
{
	double cross[BKD_LOOP_COUNT], g = INFINITY;
	struct build b;

	if (inverse_cross(m, q, true, cross, &b))
		return -INFINITY;
	for (int l = 0; l < m->front.nclosure; l++)
		g = fmin(g, m->sign[l] * cross[l]);
	if (dv && g > 0.0)
		memcpy(dv, b.dv, sizeof(b.dv));
	return g;
}
