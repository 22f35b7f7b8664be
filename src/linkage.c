/* SPDX-License-Identifier: MIT */
/*
 * linkage.c - the sixteen-vector model of Hall & McAree (2005): the loop
 * constraints (their eqs. 1-5), the Jacobians (eqs. 6-9) and the
 * derivative of the smallest singular value (eq. 13), as docs/model.md
 * ("The linkage") restates them.
 *
 * Everything is driven by two tables of the front (front.c derives them
 * from its description): which length and which angle each vector has
 * (struct bkd_vec), and which loops each vector appears in with which
 * sign (struct bkd_term). C, J and every derivative are one loop over
 * the terms, so they cannot disagree with each other, and know nothing
 * of which front they run.
 */
#include <math.h>
#include <string.h>

#include "bucketd/linkage.h"

#define PI 3.14159265358979323846

double linkage_wrap(double a)
{
	/* most angles are in range already: fmod would return them
	 * unchanged (it is exact), so skip it (NaN takes the long way) */
	if (a > -PI && a <= PI)
		return a;
	a = fmod(a, 2.0 * PI);
	if (a > PI)
		a -= 2.0 * PI;
	else if (a <= -PI)
		a += 2.0 * PI;
	return a;
}

#define vec_len linkage_vec_len
#define vec_ang linkage_vec_angle

/*
 * The length, cosine and sine of every vector, once: C, J, dC/ddv and
 * dsigma at one state all take them from here, and give the same bits
 * as evaluating cos and sin term by term (the same angle each time).
 */
void linkage_trig(const struct bkd_params *p, const double th[BKD_NTH], struct bkd_trig *tr)
{
	const struct bkd_front *f = p->front;

	tr->front = f;
	for (int k = 0; k < f->nvec; k++) {
		double a = vec_ang(p, th, &f->vec[k]);

		tr->d[k] = vec_len(p, &f->vec[k]);
		tr->c[k] = cos(a);
		tr->s[k] = sin(a);
	}
}

void linkage_constraints_trig(const struct bkd_trig *tr, double c[BKD_NC])
{
	const struct bkd_front *f = tr->front;

	memset(c, 0, sizeof(double) * BKD_NC);
	for (int n = 0; n < f->nterm; n++) {
		const struct bkd_term *t = &f->term[n];
		double d = tr->d[t->vec];

		c[t->row] += t->sign * d * tr->c[t->vec];
		c[t->row + 1] += t->sign * d * tr->s[t->vec];
	}
}

void linkage_constraints(const struct bkd_params *p, const double th[BKD_NTH],
			 double c[BKD_NC])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_constraints_trig(&tr, c);
}

double linkage_residual_trig(const struct bkd_trig *tr)
{
	double c[BKD_NC], s = 0.0;

	linkage_constraints_trig(tr, c);
	for (int i = 0; i < BKD_NC; i++)
		s += c[i] * c[i];
	return sqrt(s);
}

double linkage_residual(const struct bkd_params *p, const double th[BKD_NTH])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	return linkage_residual_trig(&tr);
}

/*
 * J (eq. 6): column n collects, for each vector rotating with theta_v[n],
 * d_k (-sin theta_k, cos theta_k) with the vector's sign in its loop.
 */
void linkage_jacobian_trig(const struct bkd_trig *tr, double j[BKD_NC * BKD_NTH])
{
	const struct bkd_front *f = tr->front;

	memset(j, 0, sizeof(double) * BKD_NC * BKD_NTH);
	for (int n = 0; n < f->tbody.n; n++) {
		const struct bkd_term *t = &f->term[f->tbody.i[n]];
		double d = tr->d[t->vec];
		double *jc = j + t->row + BKD_NC * t->col;

		jc[0] += -t->sign * d * tr->s[t->vec];
		jc[1] += t->sign * d * tr->c[t->vec];
	}
}

void linkage_jacobian(const struct bkd_params *p, const double th[BKD_NTH],
		      double j[BKD_NC * BKD_NTH])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_jacobian_trig(&tr, j);
}

/*
 * dC/dd_k = sign (cos theta_k, sin theta_k) for the lengths of one source:
 * the measured lengths (eq. 7) or the design lengths (eq. 8); ncols of them.
 */
static void dc_dlen_trig(const struct bkd_trig *tr, const struct bkd_term_list *ts, int ncols,
			 double *out)
{
	const struct bkd_front *f = tr->front;

	memset(out, 0, sizeof(double) * BKD_NC * ncols);
	for (int n = 0; n < ts->n; n++) {
		const struct bkd_term *t = &f->term[ts->i[n]];
		double *oc = out + t->row + BKD_NC * t->len;

		oc[0] += t->sign * tr->c[t->vec];
		oc[1] += t->sign * tr->s[t->vec];
	}
}

void linkage_dc_ddv_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NDV])
{
	dc_dlen_trig(tr, &tr->front->tdv, BKD_NDV, out);
}

void linkage_dc_ddc_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NDC])
{
	dc_dlen_trig(tr, &tr->front->tdc, BKD_NDC, out);
}

void linkage_dc_ddv(const struct bkd_params *p, const double th[BKD_NTH],
		    double out[BKD_NC * BKD_NDV])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_dc_ddv_trig(&tr, out);
}

void linkage_dc_ddc(const struct bkd_params *p, const double th[BKD_NTH],
		    double out[BKD_NC * BKD_NDC])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_dc_ddc_trig(&tr, out);
}

void linkage_dc_dphi_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NPHI])
{
	const struct bkd_front *f = tr->front;

	memset(out, 0, sizeof(double) * BKD_NC * BKD_NPHI);
	for (int n = 0; n < f->tphi.n; n++) {
		const struct bkd_term *t = &f->term[f->tphi.i[n]];
		double d = tr->d[t->vec];
		double *oc = out + t->row + BKD_NC * t->phi;

		oc[0] += -t->sign * d * tr->s[t->vec];
		oc[1] += t->sign * d * tr->c[t->vec];
	}
}

/*
 * dC/dphi_c (eq. 9): a design angle turns its vector like a body angle,
 * including the house vectors 4 and 7, whose angles are phi_c themselves.
 */
void linkage_dc_dphi(const struct bkd_params *p, const double th[BKD_NTH],
		     double out[BKD_NC * BKD_NPHI])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_dc_dphi_trig(&tr, out);
}

/*
 * d sigma / d p = u^T (dJ/dp) v (eq. 13). J's column n depends only on the
 * vectors of body n, so each term contributes v[n] times u^T of the
 * derivative of its own entry:
 *   d/dtheta_n and d/dphi of d (-sin, cos) = d (-cos, -sin)
 *   d/dd_k of d (-sin, cos) = (-sin, cos)
 * The house vectors are not in J, so they contribute nothing.
 */
void linkage_dsigma(const struct bkd_params *p, const double th[BKD_NTH],
		    const double u[BKD_NC], const double v[BKD_NTH],
		    double ds_dth[BKD_NTH], double ds_ddv[BKD_NDV],
		    double ds_ddc[BKD_NDC], double ds_dphi[BKD_NPHI])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_dsigma_trig(&tr, u, v, ds_dth, ds_ddv, ds_ddc, ds_dphi);
}

void linkage_dsigma_trig(const struct bkd_trig *tr, const double u[BKD_NC],
			 const double v[BKD_NTH], double ds_dth[BKD_NTH],
			 double ds_ddv[BKD_NDV], double ds_ddc[BKD_NDC],
			 double ds_dphi[BKD_NPHI])
{
	const struct bkd_front *f = tr->front;

	memset(ds_dth, 0, sizeof(double) * BKD_NTH);
	memset(ds_ddv, 0, sizeof(double) * BKD_NDV);
	memset(ds_ddc, 0, sizeof(double) * BKD_NDC);
	memset(ds_dphi, 0, sizeof(double) * BKD_NPHI);
	for (int n = 0; n < f->tbody.n; n++) {
		const struct bkd_term *t = &f->term[f->tbody.i[n]];
		double d = tr->d[t->vec], ca = tr->c[t->vec], sa = tr->s[t->vec];
		double ur = u[t->row], ui = u[t->row + 1];
		double rot, len;

		rot = t->sign * d * (-ur * ca - ui * sa) * v[t->col];
		len = t->sign * (-ur * sa + ui * ca) * v[t->col];
		ds_dth[t->col] += rot;
		if (t->phi >= 0)
			ds_dphi[t->phi] += rot;
		if (t->src == BKD_LEN_DV)
			ds_ddv[t->len] += len;
		else
			ds_ddc[t->len] += len;
	}
}

void linkage_dsigma_total_block(const double *dcdp, int np, const double w[BKD_NC],
				const double *ds_dp, double *out)
{
	for (int i = 0; i < np; i++) {
		double s = 0.0;

		for (int r = 0; r < BKD_NC; r++)
			s += dcdp[r + BKD_NC * i] * w[r];
		out[i] = ds_dp[i] - s;
	}
}

double linkage_dsigma_dv_bound(const double j[BKD_NC * BKD_NTH],
			       const double gdv[BKD_NC * BKD_NDV], const double ddv[BKD_NDV],
			       double lo)
{
	double col2 = 0.0, g2 = 0.0, d2 = 0.0;

	for (int c = 0; c < BKD_NTH; c++) {
		double s = 0.0;

		for (int r = 0; r < BKD_NC; r++)
			s += j[r + BKD_NC * c] * j[r + BKD_NC * c];
		col2 = s > col2 ? s : col2;
	}
	for (int r = 0; r < BKD_NC; r++) {
		double s = 0.0;

		for (int k = 0; k < BKD_NDV; k++)
			s += gdv[r + BKD_NC * k] * ddv[k];
		g2 += s * s;
	}
	for (int k = 0; k < BKD_NDV; k++)
		d2 += ddv[k] * ddv[k];
	/* a few rounding errors of relative size eps at most: 1e-12 covers them */
	return (sqrt(d2) + sqrt(col2) * sqrt(g2) / lo) * (1.0 + 1e-12);
}

void linkage_dsigma_total(const struct bkd_params *p, const double th[BKD_NTH],
			  const double w[BKD_NC], const double ds_ddv[BKD_NDV],
			  const double ds_ddc[BKD_NDC], const double ds_dphi[BKD_NPHI],
			  double t_dv[BKD_NDV], double t_dc[BKD_NDC],
			  double t_phi[BKD_NPHI])
{
	double g[BKD_NC * BKD_NDC];
	struct bkd_trig tr;

	/* through the _trig parts the tracker calls, so the finite-difference
	 * tests of this function check those */
	linkage_trig(p, th, &tr);
	if (t_dv) {
		linkage_dc_ddv_trig(&tr, g);
		linkage_dsigma_total_block(g, BKD_NDV, w, ds_ddv, t_dv);
	}
	if (t_dc) {
		linkage_dc_ddc_trig(&tr, g);
		linkage_dsigma_total_block(g, BKD_NDC, w, ds_ddc, t_dc);
	}
	if (t_phi) {
		linkage_dc_dphi_trig(&tr, g);
		linkage_dsigma_total_block(g, BKD_NPHI, w, ds_dphi, t_phi);
	}
}

void linkage_angle_rates(const struct bkd_front *f, const double thdot[BKD_NTH], double rate[3])
{
	for (int i = 0; i < 3; i++)
		rate[i] = thdot[f->out[i].col];
}

/* The length and angle of output o of the state (p, th). */
static void output_vec(const struct bkd_front *f, const struct bkd_params *p,
		       const double th[BKD_NTH], int o, double *len, double *ang)
{
	const struct bkd_output *out = &f->out[o];

	if (out->vec >= 0) {
		*len = vec_len(p, &f->vec[out->vec]);
		*ang = vec_ang(p, th, &f->vec[out->vec]);
	} else {
		*len = out->len;
		*ang = th[out->col] + out->off;
	}
}

/* The pose of (p, th); with tr (the trigonometry of that state), an
 * output along a vector takes its cosine and sine from tr, the same bits
 * cos() and sin() of its angle give. */
static void pose_of(const struct bkd_linkage *m, const struct bkd_params *p,
		    const double th[BKD_NTH], const struct bkd_trig *tr, struct bkd_pose *out)
{
	double d[3], a[3], c[3], s[3];

	for (int o = 0; o < 3; o++) {
		const int k = m->front.out[o].vec;

		output_vec(&m->front, p, th, o, &d[o], &a[o]);
		if (tr && k >= 0) {
			c[o] = tr->c[k];
			s[o] = tr->s[k];
		} else {
			c[o] = cos(a[o]);
			s[o] = sin(a[o]);
		}
	}
	out->boom_angle = linkage_wrap(a[0]);
	out->stick_angle = linkage_wrap(a[1]);
	out->bucket_angle = linkage_wrap(a[2]);
	/* the tip: a + the three outputs, a at the origin */
	out->tip_x = d[0] * c[0] + d[1] * c[1] + d[2] * c[2];
	out->tip_y = d[0] * s[0] + d[1] * s[1] + d[2] * s[2];
}

void linkage_pose(const struct bkd_linkage *m, const struct bkd_params *p,
		  const double th[BKD_NTH], struct bkd_pose *out)
{
	pose_of(m, p, th, NULL, out);
}

void linkage_pose_trig(const struct bkd_linkage *m, const struct bkd_params *p,
		       const double th[BKD_NTH], const struct bkd_trig *tr,
		       struct bkd_pose *out)
{
	pose_of(m, p, th, tr, out);
}

double linkage_output_len(const struct bkd_linkage *m, int o)
{
	const struct bkd_output *out = &m->front.out[o];

	return out->vec >= 0 ? vec_len(&m->nominal, &m->front.vec[out->vec]) : out->len;
}

void linkage_pose_from_angles(const struct bkd_linkage *m, const double q[3],
			      struct bkd_pose *out)
{
	double d0 = linkage_output_len(m, 0), d1 = linkage_output_len(m, 1);
	double d2 = linkage_output_len(m, 2);

	out->boom_angle = linkage_wrap(q[0]);
	out->stick_angle = linkage_wrap(q[1]);
	out->bucket_angle = linkage_wrap(q[2]);
	out->tip_x = d0 * cos(q[0]) + d1 * cos(q[1]) + d2 * cos(q[2]);
	out->tip_y = d0 * sin(q[0]) + d1 * sin(q[1]) + d2 * sin(q[2]);
}

static int sign_of(double x)
{
	return x > 0.0 ? 1 : (x < 0.0 ? -1 : 0);
}

/* z-component of (q - p) x (x - p) */
static double cross3(const double p[2], const double q[2], const double x[2])
{
	return (q[0] - p[0]) * (x[1] - p[1]) - (q[1] - p[1]) * (x[0] - p[0]);
}

/*
 * The closure of each dyad of assembly: on which side of the line between
 * its two known pins the third pin lies (the face shovel: f relative to
 * g->b, j relative to i->d, l relative to k->h).
 */
void linkage_closure(const struct bkd_params *p, const double th[BKD_NTH],
		     int sign[BKD_LOOP_COUNT])
{
	struct bkd_trig tr;

	linkage_trig(p, th, &tr);
	linkage_closure_trig(&tr, sign);
}

void linkage_closure_trig(const struct bkd_trig *tr, int sign[BKD_LOOP_COUNT])
{
	double cross[BKD_LOOP_COUNT];

	linkage_closure_cross_trig(tr, cross);
	for (int l = 0; l < BKD_LOOP_COUNT; l++)
		sign[l] = l < tr->front->nclosure ? sign_of(cross[l]) : 0;
}

void linkage_pins_trig(const struct bkd_trig *tr, double pins[BKD_NPINS][2])
{
	const struct bkd_front *f = tr->front;

	pins[0][0] = pins[0][1] = 0.0; /* a */
	for (int n = 0; n < f->nplace; n++) {
		int k = f->place[n].vec, from, to;
		double d, c, s;

		if (f->place[n].chord) {
			/* the chord's direction: its body's reference turned by off */
			const struct bkd_output *ch = &f->chord[k];
			int r = f->th_vec[ch->col];

			from = ch->from, to = ch->to, d = ch->len;
			c = tr->c[r] * ch->coff - tr->s[r] * ch->soff;
			s = tr->s[r] * ch->coff + tr->c[r] * ch->soff;
		} else {
			from = f->vec[k].from, to = f->vec[k].to, d = tr->d[k];
			c = tr->c[k], s = tr->s[k];
		}
		if (f->place[n].back) {
			pins[from][0] = pins[to][0] - d * c;
			pins[from][1] = pins[to][1] - d * s;
		} else {
			pins[to][0] = pins[from][0] + d * c;
			pins[to][1] = pins[from][1] + d * s;
		}
	}
}

void linkage_closure_cross_trig(const struct bkd_trig *tr, double cross[BKD_LOOP_COUNT])
{
	double pins[BKD_NPINS][2];

	linkage_pins_trig(tr, pins);
	linkage_closure_cross_pins(tr->front, pins, cross);
}

void linkage_closure_cross_pins(const struct bkd_front *f, const double pins[BKD_NPINS][2],
				double cross[BKD_LOOP_COUNT])
{
	for (int l = 0; l < BKD_LOOP_COUNT; l++) {
		const struct bkd_dyad *dy = &f->dyad[l];

		cross[l] = l < f->nclosure ? cross3(pins[dy->p], pins[dy->q], pins[dy->x]) : 0.0;
	}
}
