/* SPDX-License-Identifier: MIT */
/*
 * machine.c - the machine model from a configuration (machine.h).
 */
#include <assert.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "bucketd/assembly.h"
#include "bucketd/errmsg.h"
#include "bucketd/machine.h"

/* Slack on the pin pose's cylinder lengths against the strokes, m. */
#define STROKE_TOL 1e-9
/* Bucket lengths tried across the stroke at each boom/stick corner. */
#define BUCKET_PROBES 17
/* Shortest vector between two pins, m. */
#define MIN_LEN 1e-3

static_assert((int)BKD_CYL_BOOM == (int)BKD_D5 && (int)BKD_CYL_STICK == (int)BKD_D10 &&
	      (int)BKD_CYL_BUCKET == (int)BKD_D15 && BKD_CYL_COUNT == BKD_NDV,
	      "dv is indexed by cylinder");

static_assert(BKD_PIN_COUNT == BKD_NPINS, "linkage.h sizes the pins of config.h");

/* The pins front f uses must be finite; a pin it does not use must not
 * be given (cfg->pin_given). */
static int check_pins(const struct bkd_config *cfg, const struct bkd_front_desc *d,
		      char *err, size_t errlen)
{
	for (int i = 0; i < BKD_PIN_COUNT; i++) {
		const char *name = bkd_pin_to_string((enum bkd_pin)i);
		bool used = strchr(d->pins, name[0]) != NULL;

		if (used && (!isfinite(cfg->pin[i][0]) || !isfinite(cfg->pin[i][1])))
			return bkd_fail(err, errlen, "[pins] %s: not finite", name);
	}
	return 0;
}

/* Length and direction of every vector of f at the pin pose. */
static int pin_vectors(const struct bkd_config *cfg, const struct bkd_front *f,
		       double d[BKD_NVEC], double a[BKD_NVEC], char *err, size_t errlen)
{
	for (int k = 0; k < f->nvec; k++) {
		const struct bkd_vec *v = &f->vec[k];
		double x = cfg->pin[v->to][0] - cfg->pin[v->from][0];
		double y = cfg->pin[v->to][1] - cfg->pin[v->from][1];

		d[k] = hypot(x, y);
		a[k] = atan2(y, x);
		if (d[k] < MIN_LEN)
			return bkd_fail(err, errlen, "[pins] %s and %s coincide",
					bkd_pin_to_string((enum bkd_pin)v->from),
					bkd_pin_to_string((enum bkd_pin)v->to));
	}
	return 0;
}

/* dc, dv and phi_c of the pin pose, and theta_v there: a body's fixed
 * angles are relative to its reference vector, the house's absolute. */
static void pin_params(const struct bkd_front *f, const double d[BKD_NVEC],
		       const double a[BKD_NVEC], struct bkd_linkage *m)
{
	struct bkd_params *p = &m->nominal;

	for (int k = 0; k < f->nvec; k++) {
		const struct bkd_vec *v = &f->vec[k];

		if (v->src == BKD_LEN_DV)
			p->dv[v->len] = d[k];
		else
			p->dc[v->len] = d[k];
		if (v->phi < 0)
			m->theta_pin[v->col] = a[k];
		else if (v->col < 0)
			p->phi[v->phi] = a[k];
		else
			p->phi[v->phi] = linkage_wrap(a[k] - a[f->th_vec[v->col]]);
	}
}

/* The outputs that are no vector, and the chords: their lengths and
 * offsets; the strokes. */
static int outputs_and_strokes(const struct bkd_config *cfg, const double a[BKD_NVEC],
			       struct bkd_linkage *m, char *err, size_t errlen)
{
	struct bkd_front *f = &m->front;

	for (int o = 0; o < 3 + f->nchord; o++) {
		struct bkd_output *out = o < 3 ? &f->out[o] : &f->chord[o - 3];
		double x = cfg->pin[out->to][0] - cfg->pin[out->from][0];
		double y = cfg->pin[out->to][1] - cfg->pin[out->from][1];

		if (out->vec >= 0)
			continue;
		out->len = hypot(x, y);
		out->off = linkage_wrap(atan2(y, x) - a[f->th_vec[out->col]]);
		out->coff = cos(out->off);
		out->soff = sin(out->off);
		if (out->len < MIN_LEN)
			return bkd_fail(err, errlen, "[pins] %s and %s coincide",
					bkd_pin_to_string((enum bkd_pin)out->from),
					bkd_pin_to_string((enum bkd_pin)out->to));
	}
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		if (!isfinite(cfg->retracted[c]) || !isfinite(cfg->stroke[c]) ||
		    cfg->retracted[c] <= 0.0 || cfg->stroke[c] <= 0.0)
			return bkd_fail(err, errlen,
					"[cylinders] %s: retracted and stroke must be finite and > 0",
					bkd_cyl_to_string((enum bkd_cyl)c));
		m->dv_min[c] = cfg->retracted[c];
		m->dv_max[c] = cfg->retracted[c] + cfg->stroke[c];
	}
	return 0;
}

/* The side of every dyad (assembly's and the inverse's) at the pin pose. */
static int pin_signs(const struct bkd_config *cfg, struct bkd_linkage *m, char *err,
		     size_t errlen)
{
	const struct bkd_front *f = &m->front;

	for (int l = 0; l < f->ndyad; l++) {
		const struct bkd_dyad *dy = &f->dyad[l];
		const double *p = cfg->pin[dy->p], *q = cfg->pin[dy->q], *x = cfg->pin[dy->x];
		double c = (q[0] - p[0]) * (x[1] - p[1]) - (q[1] - p[1]) * (x[0] - p[0]);

		m->sign[l] = c > 0.0 ? 1 : c < 0.0 ? -1 : 0;
		if (m->sign[l] == 0)
			return bkd_fail(err, errlen, "[pins]: %s, %s and %s are in line at the "
					"pin pose (a toggle)", bkd_pin_to_string((enum bkd_pin)dy->p),
					bkd_pin_to_string((enum bkd_pin)dy->x),
					bkd_pin_to_string((enum bkd_pin)dy->q));
	}
	return 0;
}

int machine_from_config(const struct bkd_config *cfg, struct bkd_linkage *m,
			char *err, size_t errlen)
{
	const struct bkd_front_desc *desc = front_desc((int)cfg->front);
	double d[BKD_NVEC], a[BKD_NVEC];
	int sign[BKD_LOOP_COUNT];

	memset(m, 0, sizeof(*m));
	if (!desc)
		return bkd_fail(err, errlen, "[machine] front: unknown");
	if (front_derive(desc, &m->front, err, errlen))
		return -1;
	m->nominal.front = &m->front;
	if (check_pins(cfg, desc, err, errlen) || pin_vectors(cfg, &m->front, d, a, err, errlen))
		return -1;
	pin_params(&m->front, d, a, m);
	if (outputs_and_strokes(cfg, a, m, err, errlen))
		return -1;
	if (linkage_residual(&m->nominal, m->theta_pin) > 1e-9)
		return bkd_fail(err, errlen, "[pins]: the pin pose does not close");
	if (pin_signs(cfg, m, err, errlen))
		return -1;
	/* the closure of the state as the tracker judges it agrees with the
	 * pins' own (it is the same geometry, placed from a) */
	linkage_closure(&m->nominal, m->theta_pin, sign);
	for (int l = 0; l < m->front.nclosure; l++)
		if (sign[l] != m->sign[l])
			return bkd_fail(err, errlen, "[pins]: the pin pose is at a toggle");
	return assembly_prepare(m, err, errlen);
}

/* Some bucket length within its stroke closes the bucket loop with the
 * boom and stick lengths of dv (the pin pose's bucket length first: it
 * closes on most machines). */
static bool corner_closes(const struct bkd_linkage *m, double dv[BKD_NDV])
{
	double th[BKD_NTH], lo = m->dv_min[BKD_D15], hi = m->dv_max[BKD_D15];

	dv[BKD_D15] = m->nominal.dv[BKD_D15];
	if (assembly_solve(m, dv, th) == 0)
		return true;
	for (int p = 0; p < BUCKET_PROBES; p++) {
		dv[BKD_D15] = lo + (hi - lo) * p / (BUCKET_PROBES - 1);
		if (assembly_solve(m, dv, th) == 0)
			return true;
	}
	return false;
}

/*
 * The bucket stroke ends themselves are not required: on a face shovel the
 * bucket toggle lies inside the stroke (docs/model.md, "Singular poses"),
 * so the bucket loop cannot close at its ends at every boom/stick pose;
 * the tracker flags those samples instead.
 */
int machine_validate(const struct bkd_config *cfg, char *err, size_t errlen)
{
	struct bkd_linkage m;
	char why[BKD_ERR_MAX];
	double th[BKD_NTH];

	if (machine_from_config(cfg, &m, why, sizeof(why)))
		return bkd_fail(err, errlen, "[pins]: the linkage cannot assemble: %s", why);
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		double len = m.nominal.dv[c];

		if (!(len >= m.dv_min[c] - STROKE_TOL && len <= m.dv_max[c] + STROKE_TOL))
			return bkd_fail(err, errlen, "[pins]: the linkage cannot assemble: %s "
					"cylinder %.4f m at the pin pose, outside its stroke "
					"%.4f..%.4f m", bkd_cyl_to_string((enum bkd_cyl)c), len,
					m.dv_min[c], m.dv_max[c]);
	}
	if (assembly_solve(&m, m.nominal.dv, th))
		return bkd_fail(err, errlen, "[pins]: the linkage cannot assemble at the pin pose");
	for (int bi = 0; bi < 2; bi++) {
		for (int si = 0; si < 2; si++) {
			double dv[BKD_NDV];

			dv[BKD_D5] = bi ? m.dv_max[BKD_D5] : m.dv_min[BKD_D5];
			dv[BKD_D10] = si ? m.dv_max[BKD_D10] : m.dv_min[BKD_D10];
			if (!corner_closes(&m, dv))
				return bkd_fail(err, errlen, "[cylinders]: the linkage cannot "
						"assemble with the boom %s (%.4f m) and the stick "
						"%s (%.4f m)", bi ? "extended" : "retracted",
						dv[BKD_D5], si ? "extended" : "retracted", dv[BKD_D10]);
		}
	}
	return 0;
}
