/* SPDX-License-Identifier: MIT */
/*
 * tracker_robust.c - Algorithms 2 and 3 of Hall & McAree (2005)
 * (docs/model.md, "The tracker", step 3): the singularity-robust step.
 *
 * Algorithm 2 predicts sigma, the smallest singular value of J, after the
 * sample; if it would fall below sigma_t, Algorithm 3 deforms the
 * reference (Sdc, Sdv, Sphi: the vector t->sum, laid out as BKD_DEF_*) so
 * that it stays at sigma_t, or removes the deformation once the real
 * linkage has left the singular region. The invariant dv_ref =
 * dv_measured + Sdv holds after every step.
 */
#include <math.h>
#include <string.h>

#include "bucketd/linkage.h"
#include "bucketd/lu.h"
#include "tracker_impl.h"

/* The blocks of the parameter vector p, and which weight divides each in
 * the least-norm deformation (eqs. 15-19: 1 on dv, alpha on dc, beta on
 * phi_c). */
enum weight { W_ONE, W_ALPHA, W_BETA };

static const struct block {
	int off, n;
	enum weight w;
} blocks[] = {
	{ BKD_DEF_DC, BKD_NDC, W_ALPHA },
	{ BKD_DEF_DV, BKD_NDV, W_ONE },
	{ BKD_DEF_PHI, BKD_NPHI, W_BETA },
};
#define NBLOCKS (sizeof(blocks) / sizeof(blocks[0]))

/* The scratch of one step. */
struct step {
	double j[N * N], u[N], v[N], w[N], ddv[BKD_NDV], ds_th[N];
	double ds[BKD_NDEF];          /* dsigma/dp */
	double g[BKD_NC * BKD_NDEF];  /* dC/dp, column-major */
	double tot[BKD_NDEF];         /* dsigma+/dp, the dagger derivative */
	double del[BKD_NDEF];         /* this step's change of the deformation */
	double sigma_e;               /* predicted sigma after the sample */
	struct bkd_trig tr;
};

static double dot(const double *a, const double *b, int n)
{
	double s = 0.0;

	for (int i = 0; i < n; i++)
		s += a[i] * b[i];
	return s;
}

/* sum over the blocks of a . b / weight, wd: each block's weight (by
 * enum weight) */
static inline double wdot(const double *a, const double *b, const double wd[3])
{
	double s = 0.0;

	for (size_t i = 0; i < NBLOCKS; i++) {
		const struct block *bl = &blocks[i];

		s += dot(a + bl->off, b + bl->off, bl->n) / wd[bl->w];
	}
	return s;
}

static const double unweighted[3] = { 1.0, 1.0, 1.0 };

double tracker_deformation_size(const struct bkd_tracker *t)
{
	/* metres: the length perturbations, and the angle ones as arcs of 1 m */
	return sqrt(wdot(t->sum, t->sum, unweighted));
}

/*
 * The SVD can wait (docs/model.md, "When the SVD can wait"): sigma is not
 * asked for, the reference is not deformed, and a proven lower bound on
 * the sigma_e that predict() would compute lies above sigma_t by
 * BKD_SV_WAIT_MARGIN |J|_F, so Algorithm 3 would not run. *bound: that
 * bound. By Weyl's inequality sigma_min(J) >= sv_lo - |J - sv_j|_F; the
 * prediction moves sigma by at most linkage_dsigma_dv_bound().
 */
static bool sv_can_wait(const struct bkd_tracker *t, const struct step *s, double *bound)
{
	double dj = 0.0, jf = 0.0, lo;

	if (t->need_sigma || t->singular || !t->sv_bound)
		return false;
	for (int i = 0; i < N * N; i++) {
		double d = s->j[i] - t->sv_j[i];

		dj += d * d;
		jf += s->j[i] * s->j[i];
	}
	lo = t->sv_lo - sqrt(dj) * (1.0 + 1e-12);
	if (!(lo > 0.0))
		return false;
	*bound = lo - linkage_dsigma_dv_bound(s->j, s->g + BKD_NC * BKD_DEF_DV, s->ddv, lo);
	return *bound >= t->sigma_t + BKD_SV_WAIT_MARGIN * sqrt(jf);
}

/* Algorithm 2, steps 1 and 2: the change relative to the deformed
 * reference, sigma, u, v at the reference and the predicted sigma, or,
 * when the SVD can wait, the last sigma and a bound for the prediction. */
static int predict(struct bkd_tracker *t, const double dv[BKD_NDV], struct step *s,
		   double *sigma)
{
	bool have_lu;

	for (int k = 0; k < BKD_NDV; k++)
		s->ddv[k] = dv[k] + t->sum[BKD_DEF_DV + k] - t->ref.dv[k];
	/* the trigonometry of this state once, for J, dsigma and the Newton
	 * step; each dC/dp once, for the dagger derivatives
	 * (linkage_dsigma_total()), eq. 12 and the Newton step */
	have_lu = tracker_start(t, &s->tr, s->j, s->g + BKD_NC * BKD_DEF_DV);
	if (sv_can_wait(t, s, &s->sigma_e)) {
		*sigma = t->sigma_last;
		return have_lu ? 0 : lu_factor(&t->lu, s->j);
	}
	if (tracker_sigma(t, s->j, true, sigma, s->u, s->v))
		return -1;
	linkage_dsigma_trig(&s->tr, s->u, s->v, s->ds_th, s->ds + BKD_DEF_DV,
			    s->ds + BKD_DEF_DC, s->ds + BKD_DEF_PHI);
	memcpy(s->w, s->ds_th, sizeof(s->w));
	if ((!have_lu && lu_factor(&t->lu, s->j)) || lu_solve(&t->lu, 'T', s->w))
		return -1;
	linkage_dsigma_total_block(s->g + BKD_NC * BKD_DEF_DV, BKD_NDV, s->w,
				   s->ds + BKD_DEF_DV, s->tot + BKD_DEF_DV);
	s->sigma_e = *sigma + dot(s->tot + BKD_DEF_DV, s->ddv, BKD_NDV);
	return 0;
}

/* Algorithm 3, steps 3.1 and 3.2: the change of the deformation. */
static int deformation(struct bkd_tracker *t, struct step *s)
{
	const double wd[3] = { [W_ONE] = 1.0, [W_ALPHA] = t->alpha, [W_BETA] = t->beta };
	double sigma_p, wsum, f;

	linkage_dc_ddc_trig(&s->tr, s->g + BKD_NC * BKD_DEF_DC);
	linkage_dc_dphi_trig(&s->tr, s->g + BKD_NC * BKD_DEF_PHI);
	linkage_dsigma_total_block(s->g + BKD_NC * BKD_DEF_DC, BKD_NDC, s->w, s->ds + BKD_DEF_DC,
				   s->tot + BKD_DEF_DC);
	linkage_dsigma_total_block(s->g + BKD_NC * BKD_DEF_PHI, BKD_NPHI, s->w,
				   s->ds + BKD_DEF_PHI, s->tot + BKD_DEF_PHI);
	/* 3.1: the part of sigma the present deformation supplies */
	sigma_p = wdot(s->tot, t->sum, unweighted);
	if (!(s->sigma_e - sigma_p < t->sigma_t)) {
		/* out of the singular region: remove the deformation */
		for (int k = 0; k < BKD_NDEF; k++)
			s->del[k] = -t->sum[k];
		memset(t->sum, 0, sizeof(t->sum));
		t->singular = false;
		return 0;
	}
	/* 3.2: the real linkage is singular. The least-norm deformation
	 * (weighted by blocks[]) that lifts the linearised sigma to sigma_t. */
	wsum = wdot(s->tot, s->tot, wd);
	if (!(wsum > 0.0) || !isfinite(wsum))
		return -1;
	f = (t->sigma_t - s->sigma_e) / wsum;
	for (size_t i = 0; i < NBLOCKS; i++) {
		const struct block *bl = &blocks[i];

		for (int k = bl->off; k < bl->off + bl->n; k++)
			s->del[k] = s->tot[k] * f / wd[bl->w];
	}
	for (int k = 0; k < BKD_NDEF; k++)
		t->sum[k] += s->del[k];
	t->singular = true;
	return 0;
}

/* Algorithm 3, steps 3.3 and 3.4: deform the reference by del, keeping
 * C = 0 to first order (eq. 12, with dC/dp at the reference before this
 * deformation), then J anew for the Newton step. */
static int deform(struct bkd_tracker *t, struct step *s)
{
	double del_th[BKD_NC];

	for (int r = 0; r < BKD_NC; r++) {
		double acc = 0.0;

		for (int k = 0; k < BKD_NDEF; k++)
			acc += s->g[r + BKD_NC * k] * s->del[k];
		del_th[r] = -acc;
	}
	if (lu_solve(&t->lu, 'N', del_th))
		return -1;
	for (int k = 0; k < BKD_NDC; k++)
		t->ref.dc[k] += s->del[BKD_DEF_DC + k];
	for (int k = 0; k < BKD_NDV; k++)
		t->ref.dv[k] += s->del[BKD_DEF_DV + k];
	for (int k = 0; k < BKD_NPHI; k++)
		t->ref.phi[k] += s->del[BKD_DEF_PHI + k];
	for (int i = 0; i < N; i++)
		t->th[i] += del_th[i];
	if (!t->singular) {
		/* the sums are zero again: take the nominal values exactly, so
		 * no rounding drift builds up over months */
		memcpy(t->ref.dc, t->model.nominal.dc, sizeof(t->ref.dc));
		memcpy(t->ref.phi, t->model.nominal.phi, sizeof(t->ref.phi));
	}
	linkage_trig(&t->ref, t->th, &s->tr);
	linkage_jacobian_trig(&s->tr, s->j);
	return 0;
}

int tracker_step_robust(struct bkd_tracker *t, const double dv[BKD_NDV], double *sigma)
{
	struct step s;
	bool deformed = false;

	if (predict(t, dv, &s, sigma))
		return -1;
	/* step 3: Algorithm 3 */
	if (s.sigma_e < t->sigma_t || t->singular) {
		if (deformation(t, &s) || deform(t, &s))
			return -1;
		deformed = true;
	}
	/* step 4: the Newton step on the (possibly deformed) reference; the
	 * LU of step 2 still holds unless Algorithm 3 moved the reference */
	if (tracker_newton(t, &s.tr, s.j, !deformed, deformed ? NULL : s.g + BKD_NC * BKD_DEF_DV,
			   s.ddv))
		return -1;
	if (!t->singular)
		memcpy(t->ref.dv, dv, sizeof(t->ref.dv));
	return 0;
}
