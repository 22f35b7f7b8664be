/* SPDX-License-Identifier: MIT */
/*
 * config_inputs.c - the [inputs] section of the configuration: its keys
 * checked together once the file is read (config_parse() calls
 * config_check_inputs_keys()), and its signals resolved against the
 * integrator's DBC (config_resolve_inputs(), config.h): copied out of the
 * parsed database, with their units, health values and pages checked.
 *
 * Pure: the DBC comes parsed (config_load() reads it). Every refusal names
 * the line of the key it is about.
 */
#include <stdio.h>
#include <string.h>

#include "bucketd/config.h"
#include "bucketd/errmsg.h"
#include "config_impl.h"

/* The keys of one input, as "line N: [inputs] boom_zero: " for messages. */
static const char *const input_key_suffix[BKD_IKEY_COUNT] = {
	[BKD_IKEY_SIGNAL] = "", [BKD_IKEY_STATUS] = "_status", [BKD_IKEY_STATUS_OK] = "_status_ok",
	[BKD_IKEY_ZERO] = "_zero", [BKD_IKEY_SCALE] = "_scale", [BKD_IKEY_MATCH] = "_match",
	[BKD_IKEY_CANOPEN_NODE] = "_canopen_node",
};

static int input_fail(const struct bkd_input_map *m, int i, enum bkd_input_key k, char *err,
		      size_t errlen, const char *fmt, const char *arg)
{
	char at[32] = "";
	char why[BKD_ERR_MAX];

	if (m->line[k])
		snprintf(at, sizeof(at), "line %d: ", m->line[k]);
	snprintf(why, sizeof(why), fmt, arg);
	return bkd_fail(err, errlen, "%s[inputs] %s%s: %s", at, bkd_input_to_string((enum bkd_input)i),
			input_key_suffix[k], why);
}

/* The keys of [inputs] together: the cylinders and the file are needed,
 * an input's other keys need the input, a status list its status signal,
 * and the tilt needs pitch, roll and the swing of the 3-D tip. */
int config_check_inputs_keys(const struct bkd_inputs *in, char *err, size_t errlen)
{
	if (!in->dbc[0])
		return bkd_fail(err, errlen, "[inputs] dbc: missing");
	for (int i = 0; i < BKD_INPUT_COUNT; i++) {
		const struct bkd_input_map *m = &in->in[i];
		const char *name = bkd_input_to_string((enum bkd_input)i);

		if (!m->ref[0] && i < BKD_CYL_COUNT)
			return input_fail(m, i, BKD_IKEY_SIGNAL, err, errlen, "missing", NULL);
		for (int k = 1; k < BKD_IKEY_COUNT && !m->ref[0]; k++)
			if (m->line[k])
				return input_fail(m, i, (enum bkd_input_key)k, err, errlen,
						  "not mapped: no '%s = MESSAGE.SIGNAL'", name);
		if (m->line[BKD_IKEY_STATUS_OK] && !m->status_ref[0])
			return input_fail(m, i, BKD_IKEY_STATUS_OK, err, errlen,
					  "needs %s_status, the signal it is a value of", name);
	}
	if (!in->in[BKD_INPUT_PITCH].ref[0] != !in->in[BKD_INPUT_ROLL].ref[0]) {
		int i = in->in[BKD_INPUT_PITCH].ref[0] ? BKD_INPUT_PITCH : BKD_INPUT_ROLL;

		return input_fail(&in->in[i], i, BKD_IKEY_SIGNAL, err, errlen,
				  "pitch and roll go together: map %s too",
				  i == BKD_INPUT_PITCH ? "roll" : "pitch");
	}
	if (in->in[BKD_INPUT_PITCH].ref[0] && !in->in[BKD_INPUT_SWING].ref[0])
		return input_fail(&in->in[BKD_INPUT_PITCH], BKD_INPUT_PITCH, BKD_IKEY_SIGNAL, err,
				  errlen, "%s", "the tilt rotates the 3-D tip: map swing too");
	return 0;
}

/* The radians of one degree, for angle inputs in "deg". */
#define RAD_PER_DEG (3.14159265358979323846 / 180.0)

/* Radians per unit of an angle unit: "rad" 1, "deg" or "°" pi/180; 0 for
 * any other. */
static double unit_radians(const char *unit)
{
	if (strcmp(unit, "rad") == 0)
		return 1.0;
	if (strcmp(unit, "deg") == 0 || strcmp(unit, "\xc2\xb0") == 0)
		return RAD_PER_DEG;
	return 0.0;
}

/* A signal that shares bits with another of its message: the DBC is
 * wrong about one of them, and which one is the sensor's value it does
 * not say. */
static int check_overlap(const struct bkd_input_map *m, int i, const struct bkd_dbc *db,
			 const struct bkd_dbc_signal *s, enum bkd_input_key k, char *err,
			 size_t errlen)
{
	const struct bkd_dbc_signal *o = dbc_overlap(db, s);
	const char *mname = dbc_signal_message(db, s)->name;
	char why[BKD_ERR_MAX + 4 * BKD_DBC_NAME_MAX];

	if (!o)
		return 0;
	snprintf(why, sizeof(why), "%s.%s (%s:%d) shares bits with %s.%s (%s:%d): correct the DBC",
		 mname, s->name, db->file, s->line, mname, o->name, db->file, o->line);
	return input_fail(m, i, k, err, errlen, "%s", why);
}

/* The *_status_ok values (physical, none given: 0) as the status
 * signal's raw bits, each one a raw value gives. */
static int status_ok_to_raw(struct bkd_input_map *m, int i, char *err, size_t errlen)
{
	static const struct bkd_real_list none = { { 0.0 }, 1 };
	const struct bkd_real_list *ok = m->status_ok.n ? &m->status_ok : &none;
	char why[BKD_ERR_MAX];

	m->n_status_ok_raw = 0;
	if (!m->has_status)
		return 0;
	for (int k = 0; k < ok->n; k++) {
		if (dbc_raw_of(&m->status, ok->v[k], &m->status_ok_raw[k]))
			continue;
		snprintf(why, sizeof(why), "%.15g is no value of %s (raw x %.15g + %.15g, %u bits%s)%s",
			 ok->v[k], m->status_ref, m->status.factor, m->status.offset,
			 m->status.length, m->status.is_signed ? " signed" : "",
			 m->status_ok.n ? "" : ": give the healthy values");
		return input_fail(m, i, m->status_ok.n ? BKD_IKEY_STATUS_OK : BKD_IKEY_STATUS, err,
				  errlen, "%s", why);
	}
	m->n_status_ok_raw = ok->n;
	return 0;
}

/* A multiplexed health signal must be in every frame of the value: on
 * its page. (Both are mappable: a multiplexed one has its multiplexor.) */
static int check_status_page(const struct bkd_input_map *m, int i, const struct bkd_dbc *db,
			     const struct bkd_dbc_signal *sig, const struct bkd_dbc_signal *st,
			     char *err, size_t errlen)
{
	char why[BKD_ERR_MAX];

	if (st->mux != BKD_DBC_MULTIPLEXED ||
	    (sig->mux == BKD_DBC_MULTIPLEXED && st->mux_value == sig->mux_value))
		return 0;
	snprintf(why, sizeof(why), "%s is sent only when %s.%s is %u: it must be in every frame "
		 "the value is in", m->status_ref, m->msg.name,
		 dbc_multiplexor(db, dbc_signal_message(db, st))->name, (unsigned)st->mux_value);
	return input_fail(m, i, BKD_IKEY_STATUS, err, errlen, "%s", why);
}

/* Copy input i's signals out of db and settle its scale. */
static int resolve_input(struct bkd_input_map *m, int i, const struct bkd_dbc *db, char *err,
			 size_t errlen)
{
	char why[BKD_ERR_MAX];
	const struct bkd_dbc_signal *sig = dbc_find(db, m->ref, why, sizeof(why));
	const struct bkd_dbc_signal *st = NULL;

	if (!sig || dbc_mappable(db, sig, why, sizeof(why)))
		return input_fail(m, i, BKD_IKEY_SIGNAL, err, errlen, "%s", why);
	m->sig = *sig;
	m->msg = *dbc_signal_message(db, sig);
	if (sig->mux == BKD_DBC_MULTIPLEXED)
		m->mux = *dbc_multiplexor(db, dbc_signal_message(db, sig));
	m->has_status = m->status_ref[0] != '\0';
	if (m->has_status) {
		st = dbc_find(db, m->status_ref, why, sizeof(why));
		if (!st || dbc_mappable(db, st, why, sizeof(why)))
			return input_fail(m, i, BKD_IKEY_STATUS, err, errlen, "%s", why);
		if (dbc_signal_message(db, st) != dbc_signal_message(db, sig))
			return input_fail(m, i, BKD_IKEY_STATUS, err, errlen,
					  "must be a signal of %s, the message of the value",
					  m->msg.name);
		if (check_status_page(m, i, db, sig, st, err, errlen))
			return -1;
		m->status = *st;
	}
	if (check_overlap(m, i, db, sig, BKD_IKEY_SIGNAL, err, errlen) ||
	    (m->has_status && check_overlap(m, i, db, st, BKD_IKEY_STATUS, err, errlen)) ||
	    status_ok_to_raw(m, i, err, errlen))
		return -1;
	if (m->match != BKD_DBC_MATCH_ID && !m->msg.extended) {
		snprintf(why, sizeof(why), "%s needs a 29-bit identifier; %s has an 11-bit one",
			 bkd_dbc_match_to_string(m->match), m->msg.name);
		return input_fail(m, i, BKD_IKEY_MATCH, err, errlen, "%s", why);
	}
	m->unit_scale = m->scale;
	if (m->unit_scale == 0.0)
		m->unit_scale = i < BKD_CYL_COUNT ? dbc_unit_metres(sig->unit) : unit_radians(sig->unit);
	if (m->unit_scale == 0.0) {
		snprintf(why, sizeof(why), "unit '%s' of %s is not %s: give %s_scale", sig->unit, m->ref,
			 i < BKD_CYL_COUNT ? "a length (m, cm, mm, um)" : "an angle (rad, deg)",
			 bkd_input_to_string((enum bkd_input)i));
		return input_fail(m, i, BKD_IKEY_SIGNAL, err, errlen, "%s", why);
	}
	return 0;
}

/* No signal is the value of two inputs: one sensor cannot be two
 * cylinders (a health signal may serve several). */
static int check_one_input_per_signal(const struct bkd_inputs *in, char *err, size_t errlen)
{
	char why[BKD_ERR_MAX];

	for (int i = 0; i < BKD_INPUT_COUNT; i++) {
		const struct bkd_input_map *a = &in->in[i];

		for (int j = 0; j < i && a->ref[0]; j++) {
			const struct bkd_input_map *b = &in->in[j];

			if (!b->ref[0] || strcmp(a->ref, b->ref) != 0)
				continue;
			snprintf(why, sizeof(why), "%s is already %s's signal (line %d): one signal "
				 "cannot be two inputs", a->ref, bkd_input_to_string((enum bkd_input)j),
				 b->line[BKD_IKEY_SIGNAL]);
			return input_fail(a, i, BKD_IKEY_SIGNAL, err, errlen, "%s", why);
		}
	}
	return 0;
}

int config_resolve_inputs(struct bkd_config *cfg, const struct bkd_dbc *db, char *err,
			  size_t errlen)
{
	struct bkd_inputs *in = &cfg->inputs;
	char one[BKD_ERR_MAX];
	size_t pos = 0;

	in->resolved = false;
	if (!in->present)
		return 0;
	/* every input's problems, not only the first one's */
	for (int i = 0; i <= BKD_INPUT_COUNT; i++) {
		int rc = i < BKD_INPUT_COUNT ? (in->in[i].ref[0] &&
			 resolve_input(&in->in[i], i, db, one, sizeof(one)))
					     : check_one_input_per_signal(in, one, sizeof(one));

		if (rc && pos + 1 < errlen)
			pos += (size_t)snprintf(err + pos, errlen - pos, "%s%s", pos ? "; " : "", one);
		if (pos >= errlen)
			pos = errlen - 1;
	}
	if (pos)
		return -1;
	in->resolved = true;
	return 0;
}
