/* SPDX-License-Identifier: MIT */
/*
 * ticktable.c - output ticks as table rows (ticktable.h): the columns are
 * the signals the compiled-in DBC gives the tick's messages.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/decimal.h"
#include "bucketd/errmsg.h"
#include "bucketd/ticktable.h"

static const char *const format_table[] = {
	[BKD_TICK_CSV] = "csv",
	[BKD_TICK_JSONL] = "jsonl",
};

BKD_DEFINE_STRING_TABLE(bkd_tick_format, enum bkd_tick_format, format_table)

/* The messages of a row, in column order. */
static const enum bkd_msg tick_msgs[BKD_TICK_MSGS] = {
	BKD_MSG_BUCKET_ANGLES, BKD_MSG_BUCKET_RATES, BKD_MSG_BUCKET_TIP,
	BKD_MSG_BUCKET_TIP_3D, BKD_MSG_TRACKER_STATUS,
};

/* Every tick message carries the tick index mod 16 here (frames.h). */
#define COUNTER_SHIFT 60

static int tick_msg_index(enum bkd_msg m)
{
	for (int i = 0; i < BKD_TICK_MSGS; i++)
		if (tick_msgs[i] == m)
			return i;
	return -1;
}

/* The DBC's unit in SI: lengths in m, times in s, the rest as it is. */
static double si_unit(const char *unit, char *si, size_t len)
{
	double metres = dbc_unit_metres(unit);

	if (metres > 0.0) {
		snprintf(si, len, "m");
		return metres;
	}
	if (strcmp(unit, "ms") == 0 || strcmp(unit, "us") == 0) {
		snprintf(si, len, "s");
		return unit[0] == 'm' ? 1e-3 : 1e-6;
	}
	snprintf(si, len, "%s", unit);
	return 1.0;
}

/* Decimals a value of resolution step needs: the fewest that make it a
 * whole number (1e-4 -> 4, 0.25 -> 2, 1 -> 0), at most 9. */
static int step_decimals(double step)
{
	double v = fabs(step);
	int d = 0;

	while (d < 9 && fabs(v - round(v)) > 1e-9 * (v > 1.0 ? v : 1.0)) {
		v *= 10.0;
		d++;
	}
	return d;
}

/* How many of the tick messages have a signal of this name. */
static int name_uses(const struct bkd_dbc *db, const int *msg_of, const char *name)
{
	int n = 0;

	for (int i = 0; i < BKD_TICK_MSGS; i++) {
		const struct bkd_dbc_message *m = &db->msg[msg_of[i]];

		for (unsigned k = 0; k < m->signal_count; k++)
			if (strcmp(db->sig[m->first_signal + k].name, name) == 0)
				n++;
	}
	return n;
}

static int add_columns(struct bkd_tick_table *t, const struct bkd_dbc *db, const int *msg_of,
		       char *err, size_t errlen)
{
	for (int i = 0; i < BKD_TICK_MSGS; i++) {
		const struct bkd_dbc_message *m = &db->msg[msg_of[i]];

		for (unsigned k = 0; k < m->signal_count; k++) {
			const struct bkd_dbc_signal *s = &db->sig[m->first_signal + k];
			struct bkd_tick_column *c = &t->col[t->n_col];

			if (t->n_col == BKD_TICK_COLUMNS_MAX)
				return bkd_fail(err, errlen, "more than %d signals in the tick messages",
						BKD_TICK_COLUMNS_MAX);
			if (name_uses(db, msg_of, s->name) > 1)
				snprintf(c->name, sizeof(c->name), "%s.%s", m->name, s->name);
			else
				snprintf(c->name, sizeof(c->name), "%s", s->name);
			c->sig = *s;
			c->msg = i;
			c->scale = si_unit(s->unit, c->unit, sizeof(c->unit));
			c->decimals = step_decimals(s->factor * c->scale);
			t->n_col++;
		}
	}
	return 0;
}

int tick_table_init(struct bkd_tick_table *t, struct bkd_dbc *scratch, char *err, size_t errlen)
{
	int msg_of[BKD_TICK_MSGS];

	memset(t, 0, sizeof(*t));
	if (dbc_parse(bkd_bucketd_dbc_text, "bucketd.dbc", scratch, err, errlen))
		return -1;
	for (int i = 0; i < BKD_TICK_MSGS; i++) {
		const char *name = frames_name(tick_msgs[i]);

		msg_of[i] = -1;
		for (size_t m = 0; m < scratch->n_msg; m++)
			if (strcmp(scratch->msg[m].name, name) == 0)
				msg_of[i] = (int)m;
		if (msg_of[i] < 0)
			return bkd_fail(err, errlen, "bucketd.dbc has no message %s", name);
	}
	return add_columns(t, scratch, msg_of, err, errlen);
}

bool tick_table_feed(struct bkd_tick_table *t, const struct bkd_stamped_frame *sf,
		     struct bkd_tick_row *done)
{
	const struct bkd_frame *f = &sf->f;
	int i;
	uint8_t counter;
	bool began = false;

	if (f->error || f->rtr || f->len != BKD_FRAME_DLC)
		return false;
	i = tick_msg_index(frames_lookup(f->id, f->extended));
	if (i < 0)
		return false;
	counter = (uint8_t)(f->data[COUNTER_SHIFT / 8] >> (COUNTER_SHIFT % 8)) & BKD_COUNTER_MASK;
	if (t->pending && (t->row.have[i] || t->row.counter != counter)) {
		*done = t->row;
		began = true;
		t->pending = false;
	}
	if (!t->pending) {
		memset(&t->row, 0, sizeof(t->row));
		t->row.t_us = sf->t_us;
		t->row.counter = counter;
		t->pending = true;
	}
	t->row.have[i] = true;
	memcpy(t->row.data[i], f->data, BKD_FRAME_DLC);
	return began;
}

bool tick_table_flush(struct bkd_tick_table *t, struct bkd_tick_row *done)
{
	if (!t->pending)
		return false;
	*done = t->row;
	t->pending = false;
	return true;
}

static void put_json_string(struct bkd_line *l, const char *s)
{
	/* DBC names are identifiers and dots: nothing to escape. */
	bkd_line_ch(l, '"');
	bkd_line_str(l, s);
	bkd_line_ch(l, '"');
}

int tick_table_header(const struct bkd_tick_table *t, enum bkd_tick_format fmt, char *buf,
		      size_t len)
{
	struct bkd_line l = { buf, len, 0 };

	if (len)
		buf[0] = '\0';
	if (fmt != BKD_TICK_CSV)
		return 0;
	bkd_line_str(&l, "Time");
	for (size_t c = 0; c < t->n_col; c++) {
		bkd_line_ch(&l, ',');
		bkd_line_str(&l, t->col[c].name);
	}
	bkd_line_ch(&l, '\n');
	return (int)l.n;
}

static void put_value(struct bkd_line *l, const struct bkd_tick_column *c,
		      const struct bkd_tick_row *r, enum bkd_tick_format fmt)
{
	uint64_t raw;

	if (!r->have[c->msg] || !dbc_raw(&c->sig, r->data[c->msg], BKD_FRAME_DLC, &raw)) {
		if (fmt == BKD_TICK_JSONL)
			bkd_line_str(l, "null");
		return;
	}
	bkd_line_fixed(l, dbc_physical(&c->sig, raw) * c->scale, c->decimals);
}

int tick_table_format(const struct bkd_tick_table *t, const struct bkd_tick_row *r,
		      enum bkd_tick_format fmt, char *buf, size_t len)
{
	struct bkd_line l = { buf, len, 0 };
	bool json = fmt == BKD_TICK_JSONL;

	if (len)
		buf[0] = '\0';
	bkd_line_str(&l, json ? "{\"Time\":" : "");
	bkd_line_u64(&l, r->t_us / 1000000u, 1);
	bkd_line_ch(&l, '.');
	bkd_line_u64(&l, r->t_us % 1000000u, 6);
	for (size_t c = 0; c < t->n_col; c++) {
		bkd_line_ch(&l, ',');
		if (json) {
			put_json_string(&l, t->col[c].name);
			bkd_line_ch(&l, ':');
		}
		put_value(&l, &t->col[c], r, fmt);
	}
	bkd_line_str(&l, json ? "}\n" : "\n");
	return (int)l.n;
}

int tick_table_schema(const struct bkd_tick_table *t, char *buf, size_t len)
{
	struct bkd_line l = { buf, len, 0 };

	if (len)
		buf[0] = '\0';
	bkd_line_str(&l, "name,unit,type\nTime,s,real\n");
	for (size_t c = 0; c < t->n_col; c++) {
		bkd_line_str(&l, t->col[c].name);
		bkd_line_ch(&l, ',');
		bkd_line_str(&l, t->col[c].unit);
		bkd_line_str(&l, t->col[c].decimals ? ",real\n" : ",integer\n");
	}
	return (int)l.n;
}
