/* SPDX-License-Identifier: MIT */
/*
 * inputs.c - sensor frames of the integrator's DBC as bucketd's inputs:
 * matching, extraction through the DBC reader's functions (dbcfile.h),
 * J1939's non-values and the health signal.
 */
#include <math.h>

#include "bucketd/dbcfile.h"
#include "bucketd/frames.h"
#include "bucketd/inputs.h"

/* J1939-21 identifier fields (dbcfile.h): priority in bits 26-28, the PS
 * byte (a PDU1 destination address) in bits 8-15. */
#define J1939_NO_PRIORITY_MASK 0x03FFFFFFu
#define J1939_PS_MASK 0x0000FF00u
#define J1939_SA_MASK 0x000000FFu
#define J1939_PDU1_PF_LIMIT 240u
#define EFF_MASK 0x1FFFFFFFu
#define SFF_MASK 0x7FFu

bool inputs_matches(const struct bkd_input_map *m, const struct bkd_frame *f)
{
	return m->ref[0] && dbc_frame_matches(&m->msg, m->match, f) &&
	       dbc_frame_has(&m->sig, &m->mux, f);
}

/* Whether the health signal says the sensor works. */
static bool healthy(const struct bkd_input_map *m, const struct bkd_frame *f)
{
	uint64_t raw;

	if (!m->has_status)
		return true;
	if (!dbc_raw(&m->status, f->data, f->len, &raw))
		return false;
	for (int i = 0; i < m->n_status_ok_raw; i++)
		if (raw == m->status_ok_raw[i])
			return true;
	return false;
}

int inputs_read(const struct bkd_input_map *m, const struct bkd_frame *f, double *value)
{
	uint64_t raw;

	if (f->len < m->msg.dlc || !dbc_raw(&m->sig, f->data, f->len, &raw))
		return BKD_REJECT_BAD_DLC;
	if (m->msg.j1939 && dbc_j1939_fault(&m->sig, raw))
		return BKD_REJECT_SENSOR_FAULT;
	if (!healthy(m, f))
		return BKD_REJECT_SENSOR_FAULT;
	*value = (dbc_physical(&m->sig, raw) - m->zero) * m->unit_scale;
	return -1;
}

double inputs_half_step(const struct bkd_input_map *m)
{
	if (m->sig.value_type != BKD_DBC_INTEGER)
		return 0.0; /* a float signal has no step of its own */
	return 0.5 * fabs(m->sig.factor * m->unit_scale);
}

bool inputs_stroke_in_range(double stroke, double stroke_max, double tol)
{
	return stroke >= -tol && stroke <= stroke_max + tol;
}

int inputs_read_stroke(const struct bkd_config *cfg, enum bkd_cyl c, const struct bkd_frame *f,
		       double *stroke)
{
	const struct bkd_input_map *m = &cfg->inputs.in[c];
	double v;
	int why = inputs_read(m, f, &v);

	if (why >= 0)
		return why;
	if (!inputs_stroke_in_range(v, cfg->stroke[c], cfg->end_stop_tolerance))
		return BKD_REJECT_OUT_OF_RANGE;
	*stroke = v;
	return -1;
}

struct bkd_filter inputs_filter(const struct bkd_input_map *m)
{
	struct bkd_filter f = { m->msg.id, m->msg.extended ? EFF_MASK : SFF_MASK, m->msg.extended };

	if (m->match != BKD_DBC_MATCH_ID && m->msg.extended) {
		f.mask = J1939_NO_PRIORITY_MASK;
		if (((m->msg.id >> 16) & 0xFFu) < J1939_PDU1_PF_LIMIT)
			f.mask &= ~J1939_PS_MASK;
		if (m->match == BKD_DBC_MATCH_PGN)
			f.mask &= ~J1939_SA_MASK;
	}
	return f;
}
