// SPDX-License-Identifier: MIT
/*
 * fuzz_dbcfile.c - dbc_parse() on arbitrary text, and extraction from
 * arbitrary frames of whatever it accepts.
 *
 * The integrator's DBC is a file a person (or a vendor's tool) wrote:
 * whatever the text, dbc_parse() returns 0 or -1, leaves a terminated
 * "FILE:LINE: reason" in err, and a database it accepts keeps its own
 * promises: counts within the tables, every signal dbc_mappable() accepts
 * inside its message's (classic, at most 8-byte) DLC, found again by
 * dbc_find("MESSAGE.SIGNAL"), present in a frame exactly when its
 * multiplexor says so, with dbc_raw() equal to a bit-by-bit walk of the
 * DBC's numbering (Intel upwards, Motorola along the sawtooth) over frame
 * bytes taken from the input; what it refuses to map is refused with
 * FILE:LINE.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/dbcfile.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct bkd_dbc db;

/* The reference: one bit at a time, as the DBC format describes it. */
static uint64_t slow_raw(const struct bkd_dbc_signal *s, const uint8_t *d)
{
	unsigned pos = s->start;
	uint64_t raw = 0;

	for (unsigned i = 0; i < s->length; i++) {
		uint64_t bit = (d[pos / 8] >> (pos % 8)) & 1u;

		if (s->big_endian) {
			raw = (raw << 1) | bit;
			pos = pos % 8 == 0 ? pos + 15 : pos - 1;
		} else {
			raw |= bit << i;
			pos++;
		}
	}
	return raw;
}

/* A signal keeps the reader's promises: what dbc_mappable() accepts is
 * inside its (classic) frame, found by its name, read as the bit walk
 * reads it, and in its frame exactly when its multiplexor says so. */
static void check_signal(const struct bkd_dbc_message *m, const struct bkd_dbc_signal *s,
			 const struct bkd_dbc_signal *mux, size_t i, const uint8_t *frame,
			 char *err, size_t errlen)
{
	char ref[2 * BKD_DBC_NAME_MAX + 2];
	struct bkd_frame f = { .id = m->id, .extended = m->extended, .len = (uint8_t)m->dlc };
	uint64_t raw, slow, sel = 0;

	FUZZ_CHECK(s->message == i, "%s: signal of message %u", s->name, s->message);
	FUZZ_CHECK(memchr(s->name, '\0', sizeof(s->name)) != NULL, "name not terminated");
	if (dbc_mappable(&db, s, err, errlen) != 0) {
		FUZZ_CHECK(strncmp(err, "fuzz.dbc:", 9) == 0, "problem without FILE:LINE: %s", err);
		return;
	}
	FUZZ_CHECK(s->length >= 1 && s->length <= 64, "%s: %u|%u", s->name, s->start, s->length);
	FUZZ_CHECK(dbc_signal_bytes(s) <= m->dlc && m->dlc <= 8, "%s: needs %u of %u bytes",
		   s->name, dbc_signal_bytes(s), m->dlc);
	snprintf(ref, sizeof(ref), "%s.%s", m->name, s->name);
	FUZZ_CHECK(dbc_find(&db, ref, err, errlen) == s, "%s not found: %s", ref, err);
	FUZZ_CHECK(dbc_raw(s, frame, m->dlc, &raw), "%s: refused a full frame", ref);
	slow = slow_raw(s, frame);
	FUZZ_CHECK(raw == slow, "%s: dbc_raw 0x%llx, bit walk 0x%llx", ref,
		   (unsigned long long)raw, (unsigned long long)slow);
	if (dbc_signal_bytes(s) > 0)
		FUZZ_CHECK(!dbc_raw(s, frame, dbc_signal_bytes(s) - 1, &raw),
			   "%s: accepted a short frame", ref);
	memcpy(f.data, frame, 8);
	if (s->mux == BKD_DBC_MULTIPLEXED) {
		FUZZ_CHECK(mux != NULL, "%s: multiplexed, mappable, no multiplexor", ref);
		FUZZ_CHECK(dbc_raw(mux, frame, m->dlc, &sel) || !dbc_frame_has(s, mux, &f),
			   "%s: in a frame without its multiplexor", ref);
		FUZZ_CHECK(dbc_frame_has(s, mux, &f) == (sel == s->mux_value),
			   "%s: multiplexor %llu, value %u", ref, (unsigned long long)sel,
			   (unsigned)s->mux_value);
	}
	(void)dbc_physical(s, slow);
	(void)dbc_j1939_range(s, slow);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char *text = malloc(size + 1);
	char err[2048];
	uint8_t frame[8] = { 0 };
	int rc;

	if (!text)
		return 0;
	memcpy(text, data, size);
	text[size] = '\0';
	/* frame bytes from the input's tail: varied, and reproducible */
	for (size_t i = 0; i < 8 && i < size; i++)
		frame[i] = data[size - 1 - i];

	memset(err, 'x', sizeof(err));
	rc = dbc_parse(text, "fuzz.dbc", &db, err, sizeof(err));
	FUZZ_CHECK(rc == 0 || rc == -1, "dbc_parse returned %d", rc);
	FUZZ_CHECK(memchr(err, '\0', sizeof(err)) != NULL || rc == 0, "err not terminated");
	if (rc != 0) {
		FUZZ_CHECK(strncmp(err, "fuzz.dbc:", 9) == 0, "refusal without FILE:LINE: %s", err);
		free(text);
		return 0;
	}

	for (size_t i = 0; i < db.n_msg; i++) {
		const struct bkd_dbc_message *m = &db.msg[i];
		const struct bkd_dbc_signal *mux = dbc_multiplexor(&db, m);

		FUZZ_CHECK(memchr(m->name, '\0', sizeof(m->name)) != NULL, "name not terminated");
		FUZZ_CHECK((m->problems & BKD_DBC_P_LONG_FRAME) || m->dlc <= 8, "%s: dlc %u",
			   m->name, m->dlc);
		FUZZ_CHECK((m->problems & BKD_DBC_P_BAD_ID) ||
			   (m->extended ? m->id <= 0x1FFFFFFFu : m->id <= 0x7FFu), "%s: id 0x%x",
			   m->name, (unsigned)m->id);
		FUZZ_CHECK(!m->j1939 || m->extended, "%s: J1939 with an 11-bit id", m->name);
		FUZZ_CHECK((size_t)m->first_signal + m->signal_count <= db.n_sig,
			   "%s: signals %u+%u of %zu", m->name, m->first_signal, m->signal_count,
			   db.n_sig);
		for (unsigned k = 0; k < m->signal_count; k++)
			check_signal(m, &db.sig[m->first_signal + k], mux, i, frame, err, sizeof(err));
	}
	free(text);
	return 0;
}
