/* SPDX-License-Identifier: MIT */
/*
 * assembly.c - exact assembly and the inverse kinematics.
 *
 * The loops are solved in the order the bodies hang off each other: the
 * boom angle theta1 from d5 (boom four-bar plus boom cylinder, one
 * unknown, solved by safeguarded Newton on the monotone branch of the pin
 * pose, boom_angle()),
 * then the stick (circle intersection for j), then the bucket (circle
 * intersection for l). Each intersection takes the side of the configured
 * closure. Newton on the full C = 0 polishes what rounding left.
 */
#include <math.h>
#include <string.h>
#include <stdio.h>

#include "bucketd/assembly.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "bucketd/lu.h"

#define BOOM_SCAN_STEP 1e-3 /* rad, step of the boom branch scan */
#define BISECT_ITERS 64 /* most steps of boom_angle() */
#define POLISH_ITERS 8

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

static int circles_clamped(double px, double py, double r1, double qx, double qy,
			   double r2, int s, bool clamp, double *x, double *y)
{
	return circles_past(px, py, r1, qx, qy, r2, s, clamp ? PAST_CLAMP : PAST_FAIL, x, y);
}

static int circles(double px, double py, double r1, double qx, double qy,
		   double r2, int s, double *x, double *y)
{
	return circles_clamped(px, py, r1, qx, qy, r2, s, false, x, y);
}

/* The boom four-bar and boom cylinder at boom angle th1: theta2, theta3,
 * theta5 and the boom cylinder length d5, and, if rate is not NULL, the
 * derivative dd5/dtheta1 (the four-bar's velocity loop: f turns about b
 * while |f - g| stays d2). p's dc and phi_c are the nominal ones, whose
 * house pins b and c m keeps. */
static int boom_loop_rate(const struct bkd_linkage *m, const struct bkd_params *p,
			  double th1, double th[BKD_NTH], double *d5, double *rate)
{
	const double *dc = p->dc, *ph = p->phi;
	double gx = dc[BKD_D1] * cos(th1), gy = dc[BKD_D1] * sin(th1);
	double bx = m->house[BKD_PIN_B][0], by = m->house[BKD_PIN_B][1], cx = m->house[BKD_PIN_C][0], cy = m->house[BKD_PIN_C][1];
	double fx, fy, ex, ey, a6, rx, ry, w3, dfx, dfy, dth2, dex, dey;

	if (circles(gx, gy, dc[BKD_D2], bx, by, dc[BKD_D3],
		    m->sign[BKD_LOOP_BOOM], &fx, &fy))
		return -1;
	th[BKD_TH1] = th1;
	th[BKD_TH2] = atan2(fy - gy, fx - gx);
	th[BKD_TH3] = atan2(by - fy, bx - fx);
	a6 = th[BKD_TH2] + ph[BKD_PHI6_2];
	ex = fx - dc[BKD_D6] * cos(a6);
	ey = fy - dc[BKD_D6] * sin(a6);
	th[BKD_TH5] = atan2(ey - cy, ex - cx);
	*d5 = hypot(ex - cx, ey - cy);
	if (!rate)
		return 0;
	/* dg = (-gy, gx); df = w3 R90 (f - b) with (f - g) . (df - dg) = 0 */
	rx = -(fy - by);
	ry = fx - bx;
	w3 = ((fx - gx) * -gy + (fy - gy) * gx) / ((fx - gx) * rx + (fy - gy) * ry);
	dfx = w3 * rx;
	dfy = w3 * ry;
	dth2 = ((fx - gx) * (dfy - gx) - (fy - gy) * (dfx + gy)) /
	       (dc[BKD_D2] * dc[BKD_D2]);
	dex = dfx + dc[BKD_D6] * sin(a6) * dth2;
	dey = dfy - dc[BKD_D6] * cos(a6) * dth2;
	*rate = ((ex - cx) * dex + (ey - cy) * dey) / *d5;
	return 0;
}

static int boom_loop(const struct bkd_linkage *m, const struct bkd_params *p,
		     double th1, double th[BKD_NTH], double *d5)
{
	return boom_loop_rate(m, p, th1, th, d5, NULL);
}

/* Stick loop given theta1 and d10: theta9, theta10. */
static int stick_loop_c(const struct bkd_linkage *m, const struct bkd_params *p,
			double d10, enum past past, double th[BKD_NTH])
{
	const double *dc = p->dc, *ph = p->phi;
	double a8 = th[BKD_TH1] + ph[BKD_PHI8_1], a11 = th[BKD_TH1] + ph[BKD_PHI11_1];
	double ix = dc[BKD_D8] * cos(a8), iy = dc[BKD_D8] * sin(a8);
	double dx = -dc[BKD_D11] * cos(a11), dy = -dc[BKD_D11] * sin(a11);
	double jx, jy;
	int rc = circles_past(ix, iy, dc[BKD_D9], dx, dy, d10, m->sign[BKD_LOOP_STICK],
			      past, &jx, &jy);

	if (rc < 0)
		return -1;
	th[BKD_TH9] = atan2(jy - iy, jx - ix);
	th[BKD_TH10] = atan2(dy - jy, dx - jx);
	return rc;
}

static int stick_loop(const struct bkd_linkage *m, const struct bkd_params *p,
		      double d10, double th[BKD_NTH])
{
	return stick_loop_c(m, p, d10, PAST_FAIL, th);
}

/* Pins k and h given theta1, theta2, theta9. */
static void pins_kh(const struct bkd_params *p, const double th[BKD_NTH],
		    double *kx, double *ky, double *hx, double *hy)
{
	const double *dc = p->dc, *ph = p->phi;
	double a8 = th[BKD_TH1] + ph[BKD_PHI8_1], a13 = th[BKD_TH9] + ph[BKD_PHI13_9];
	double a16 = th[BKD_TH2] + ph[BKD_PHI16_2];

	*kx = dc[BKD_D8] * cos(a8) + dc[BKD_D13] * cos(a13);
	*ky = dc[BKD_D8] * sin(a8) + dc[BKD_D13] * sin(a13);
	*hx = dc[BKD_D1] * cos(th[BKD_TH1]) + dc[BKD_D16] * cos(a16);
	*hy = dc[BKD_D1] * sin(th[BKD_TH1]) + dc[BKD_D16] * sin(a16);
}

/* Bucket loop given theta1, theta2, theta9 and d15: theta14, theta15. */
static int bucket_loop_c(const struct bkd_linkage *m, const struct bkd_params *p,
			 double d15, enum past past, double th[BKD_NTH])
{
	double kx, ky, hx, hy, lx, ly;
	int rc;

	pins_kh(p, th, &kx, &ky, &hx, &hy);
	rc = circles_past(kx, ky, p->dc[BKD_D14], hx, hy, d15, m->sign[BKD_LOOP_BUCKET],
			  past, &lx, &ly);
	if (rc < 0)
		return -1;
	th[BKD_TH14] = atan2(ly - ky, lx - kx);
	th[BKD_TH15] = atan2(hy - ly, hx - lx);
	return rc;
}

static int bucket_loop(const struct bkd_linkage *m, const struct bkd_params *p,
		       double d15, double th[BKD_NTH])
{
	return bucket_loop_c(m, p, d15, PAST_FAIL, th);
}

int assembly_prepare(struct bkd_linkage *m, char *err, size_t errlen)
{
	const struct bkd_params *p = &m->nominal;
	double th[BKD_NTH], th1 = m->theta_pin[BKD_TH1], d5, dlo, dhi, dir;
	double ends[2], dends[2];

	m->house[BKD_PIN_B][0] = -p->dc[BKD_D4] * cos(p->phi[BKD_PHI4]);
	m->house[BKD_PIN_B][1] = -p->dc[BKD_D4] * sin(p->phi[BKD_PHI4]);
	m->house[BKD_PIN_C][0] = m->house[BKD_PIN_B][0] + p->dc[BKD_D7] * cos(p->phi[BKD_PHI7]);
	m->house[BKD_PIN_C][1] = m->house[BKD_PIN_B][1] + p->dc[BKD_D7] * sin(p->phi[BKD_PHI7]);
	if (boom_loop(m, p, th1 - BOOM_SCAN_STEP, th, &dlo) ||
	    boom_loop(m, p, th1 + BOOM_SCAN_STEP, th, &dhi)) {
		snprintf(err, errlen, "[pins]: the boom four-bar is at its limit at the pin pose");
		return -1;
	}
	dir = dhi > dlo ? 1.0 : -1.0;
	/*
	 * Walk away from the pin pose in both directions while the four-bar
	 * assembles and d5 stays monotone: beyond either end the boom
	 * cylinder cannot tell the boom angle apart in this closure.
	 */
	for (int side = 0; side < 2; side++) {
		double step = side ? BOOM_SCAN_STEP : -BOOM_SCAN_STEP;
		double x = th1, prev;

		boom_loop(m, p, x, th, &prev);
		for (int n = 0; n < (int)(3.1 / BOOM_SCAN_STEP); n++) {
			if (boom_loop(m, p, x + step, th, &d5))
				break;
			if ((d5 - prev) * dir * (step > 0 ? 1.0 : -1.0) <= 0.0)
				break;
			x += step;
			prev = d5;
		}
		ends[side] = x;
		dends[side] = prev;
	}
	m->search_lo = ends[0];
	m->search_hi = ends[1];
	m->search_len_lo = dends[0];
	m->search_len_hi = dends[1];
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
 * The boom equation d5(theta1) = d5 on the boom branch of m: safeguarded
 * Newton from the guess (theta1 unwrapped next to the pin pose; the
 * middle of the branch if outside it), keeping a bracket and bisecting
 * when a step leaves it. Returns 0 with *th1 the root, 1 with *th1 the
 * branch end when d5 lies past it, or -1 if the four-bar cannot assemble.
 */
static int boom_angle(const struct bkd_linkage *m, const struct bkd_params *p, double d5,
		      double guess, double *th1)
{
	double lo = m->search_lo, hi = m->search_hi, dlo = m->search_len_lo;
	double dir = m->search_len_hi > dlo ? 1.0 : -1.0;
	double th[BKD_NTH], x, f, df;

	if ((d5 - dlo) * dir < 0.0) {
		*th1 = lo;
		return 1;
	}
	if ((d5 - m->search_len_hi) * dir > 0.0) {
		*th1 = hi;
		return 1;
	}
	x = m->theta_pin[BKD_TH1] + linkage_wrap(guess - m->theta_pin[BKD_TH1]);
	if (!(x > lo && x < hi))
		x = 0.5 * (lo + hi);
	for (int it = 0; it < BISECT_ITERS; it++) {
		double xn;

		if (boom_loop_rate(m, p, x, th, &f, &df))
			return -1;
		f -= d5;
		if (fabs(f) < 1e-13)
			break;
		if (f * dir > 0.0)
			hi = x;
		else
			lo = x;
		xn = x - f / df;
		if (!(xn > lo && xn < hi))
			xn = 0.5 * (lo + hi);
		if (fabs(xn - x) < 1e-15)
			break;
		x = xn;
	}
	*th1 = x;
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

int assembly_solve(const struct bkd_linkage *m, const double dv[BKD_NDV],
		   double th[BKD_NTH])
{
	struct bkd_params p;
	double out[BKD_NTH], th1, d5;

	if (set_lengths(m, dv, &p) || boom_angle(m, &p, dv[BKD_D5], m->theta_pin[BKD_TH1], &th1))
		return -1;
	if (boom_loop(m, &p, th1, out, &d5))
		return -1;
	if (stick_loop(m, &p, dv[BKD_D10], out) || bucket_loop(m, &p, dv[BKD_D15], out))
		return -1;
	if (polish(m, &p, out))
		return -1;
	memcpy(th, out, sizeof(out));
	return 0;
}

static int solve_past(const struct bkd_linkage *m, const double dv[BKD_NDV],
		      const double guess[BKD_NTH], enum past past, double th[BKD_NTH])
{
	struct bkd_params p;
	double out[BKD_NTH], th1, d5;
	int clamped, rc;

	if (set_lengths(m, dv, &p))
		return -1;
	clamped = boom_angle(m, &p, dv[BKD_D5], guess[BKD_TH1], &th1);
	if (clamped < 0 || boom_loop(m, &p, th1, out, &d5))
		return -1;
	rc = stick_loop_c(m, &p, dv[BKD_D10], past, out);
	if (rc < 0)
		return -1;
	clamped |= rc;
	rc = bucket_loop_c(m, &p, dv[BKD_D15], past, out);
	if (rc < 0)
		return -1;
	clamped |= rc;
	memcpy(th, out, sizeof(out));
	return clamped;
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

/*
 * The pose with the given angles on the boom branch of m: its lengths dv,
 * tracked angles t and each loop's cross product (linkage_closure_cross_pins()).
 * 0, or -1 if an angle is not finite, the boom angle lies off the branch or
 * the four-bar does not assemble.
 */
static int inverse_cross(const struct bkd_linkage *m, double boom_angle, double stick_angle,
			 double bucket_angle, double dv[BKD_NDV], double t[BKD_NTH],
			 double cross[BKD_LOOP_COUNT], double out[BKD_NPINS][2])
{
	const struct bkd_params *p = &m->nominal;
	const double *dc = p->dc, *ph = p->phi;
	double d5, kx, ky, hx, hy, lx, ly;
	double a8, a11, ix, iy, dx, dy, jx, jy;
	double pins[BKD_NPINS][2];

	if (!isfinite(boom_angle) || !isfinite(stick_angle) || !isfinite(bucket_angle))
		return -1;
	/* theta1 unwrapped next to the pin pose, and on the boom branch */
	a8 = m->theta_pin[BKD_TH1] +
	     linkage_wrap(boom_angle - ph[BKD_PHI8_1] - m->theta_pin[BKD_TH1]);
	if (a8 < m->search_lo || a8 > m->search_hi)
		return -1;
	if (boom_loop(m, p, a8, t, &d5))
		return -1;
	/* stick: j rides on the stick, so d10 is the distance j-d */
	t[BKD_TH9] = linkage_wrap(stick_angle - ph[BKD_PHI13_9]);
	a8 = t[BKD_TH1] + ph[BKD_PHI8_1];
	a11 = t[BKD_TH1] + ph[BKD_PHI11_1];
	ix = dc[BKD_D8] * cos(a8);
	iy = dc[BKD_D8] * sin(a8);
	dx = -dc[BKD_D11] * cos(a11);
	dy = -dc[BKD_D11] * sin(a11);
	jx = ix + dc[BKD_D9] * cos(t[BKD_TH9]);
	jy = iy + dc[BKD_D9] * sin(t[BKD_TH9]);
	t[BKD_TH10] = atan2(dy - jy, dx - jx);
	/* bucket: l rides on the bucket, d15 is the distance l-h */
	t[BKD_TH14] = linkage_wrap(bucket_angle - m->front.out[2].off);
	pins_kh(p, t, &kx, &ky, &hx, &hy);
	lx = kx + dc[BKD_D14] * cos(t[BKD_TH14]);
	ly = ky + dc[BKD_D14] * sin(t[BKD_TH14]);
	t[BKD_TH15] = atan2(hy - ly, hx - lx);

	dv[BKD_D5] = d5;
	dv[BKD_D10] = hypot(dx - jx, dy - jy);
	dv[BKD_D15] = hypot(hx - lx, hy - ly);
	/* the closure from these pins, and f from theta2 as the trigonometry
	 * of the state has it (linkage_closure_cross_trig(): the same bits) */
	pins[BKD_PIN_G][0] = dc[BKD_D1] * cos(t[BKD_TH1]);
	pins[BKD_PIN_G][1] = dc[BKD_D1] * sin(t[BKD_TH1]);
	pins[BKD_PIN_F][0] = pins[BKD_PIN_G][0] + dc[BKD_D2] * cos(t[BKD_TH2]);
	pins[BKD_PIN_F][1] = pins[BKD_PIN_G][1] + dc[BKD_D2] * sin(t[BKD_TH2]);
	memcpy(pins[BKD_PIN_B], m->house[BKD_PIN_B], sizeof(pins[0]));
	pins[BKD_PIN_I][0] = ix, pins[BKD_PIN_I][1] = iy, pins[BKD_PIN_J][0] = jx, pins[BKD_PIN_J][1] = jy;
	pins[BKD_PIN_D][0] = dx, pins[BKD_PIN_D][1] = dy, pins[BKD_PIN_K][0] = kx, pins[BKD_PIN_K][1] = ky;
	pins[BKD_PIN_L][0] = lx, pins[BKD_PIN_L][1] = ly, pins[BKD_PIN_H][0] = hx, pins[BKD_PIN_H][1] = hy;
	linkage_closure_cross_pins(&m->front, (const double (*)[2])pins, cross);
	if (out)
		memcpy(out, pins, sizeof(pins));
	return 0;
}

int assembly_inverse(const struct bkd_linkage *m, double boom_angle,
		     double stick_angle, double bucket_angle,
		     double dv[BKD_NDV], double th[BKD_NTH])
{
	double t[BKD_NTH], ldv[BKD_NDV], cross[BKD_LOOP_COUNT];

	if (inverse_cross(m, boom_angle, stick_angle, bucket_angle, ldv, t, cross, NULL))
		return -1;
	for (int l = 0; l < m->front.nclosure; l++)
		if ((cross[l] > 0.0 ? 1 : cross[l] < 0.0 ? -1 : 0) != m->sign[l])
			return -1;
	memcpy(dv, ldv, sizeof(ldv));
	if (th)
		memcpy(th, t, sizeof(t));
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

/* The step of the boom's forward difference of L', rad. */
#define BOOM_RATE_STEP 1e-4

int assembly_length_slopes(const struct bkd_linkage *m, const double q[3], double dv[BKD_NDV],
			   double dl[BKD_NDV], double d2l[BKD_NDV])
{
	double t[BKD_NTH], tt[BKD_NTH], ldv[BKD_NDV], cross[BKD_LOOP_COUNT], d5, r;
	double pins[BKD_NPINS][2];
	int outside = 0;

	if (inverse_cross(m, q[0], q[1], q[2], ldv, t, cross, pins))
		return -1;
	for (int l = 0; l < m->front.nclosure; l++)
		if ((cross[l] > 0.0 ? 1 : cross[l] < 0.0 ? -1 : 0) != m->sign[l])
			outside = 1;
	if (!outside && dv)
		memcpy(dv, ldv, sizeof(ldv));
	/* the boom: dd5/dtheta1 of the four-bar's velocity loop, and its
	 * forward difference (the boom's L'' matters only where its L' is
	 * near 0, and a step's O(h) error is far below what resolution()
	 * needs there) */
	if (boom_loop_rate(m, &m->nominal, t[BKD_TH1], tt, &d5, &dl[BKD_D5]) ||
	    boom_loop_rate(m, &m->nominal, t[BKD_TH1] + BOOM_RATE_STEP, tt, &d5, &r))
		return -1;
	d2l[BKD_D5] = (r - dl[BKD_D5]) / BOOM_RATE_STEP;
	/* the stick cylinder d-j, j turning about i; the bucket cylinder
	 * h-l, l turning about k */
	turning_length(pins[BKD_PIN_D], pins[BKD_PIN_I], pins[BKD_PIN_J], &dl[BKD_D10], &d2l[BKD_D10]);
	turning_length(pins[BKD_PIN_H], pins[BKD_PIN_K], pins[BKD_PIN_L], &dl[BKD_D15], &d2l[BKD_D15]);
	return outside;
}

double assembly_closure_margin(const struct bkd_linkage *m, const double q[3],
			       double dv[BKD_NDV])
{
	double t[BKD_NTH], ldv[BKD_NDV], cross[BKD_LOOP_COUNT], g = INFINITY;

	if (inverse_cross(m, q[0], q[1], q[2], ldv, t, cross, NULL))
		return -INFINITY;
	for (int l = 0; l < m->front.nclosure; l++)
		g = fmin(g, m->sign[l] * cross[l]);
	if (dv && g > 0.0)
		memcpy(dv, ldv, sizeof(ldv));
	return g;
}
