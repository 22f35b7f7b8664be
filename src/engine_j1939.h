/* SPDX-License-Identifier: MIT */
/*
 * engine_j1939.h - the engine's J1939 wiring, private to the engine: the
 * address claim and the diagnostics set up (engine_j1939.c), the claims
 * and requests among the received frames handed to them, the claim's
 * notes kept for the shell (rate-limited per event), [bus] priority on
 * bucketd's own frames, and the active trouble codes (engine_j1939.c).
 * What runs for every frame and tick is inline here: out of line it
 * would add calls to those paths (make bench-check).
 */
#ifndef BUCKETD_ENGINE_J1939_H
#define BUCKETD_ENGINE_J1939_H

#include <stdbool.h>
#include <stdint.h>

#include "bucketd/engine.h"
#include "bucketd/j1939.h"

/* The address claim and the diagnostics of e->cfg (engine_init()). */
int engine_j1939_init(struct bkd_engine *e, char *err, size_t errlen);

/* Address claims and requests (J1939) are the claim procedure's and the
 * diagnostics', not inputs: whether f is of their PDU formats. Inline:
 * every frame is asked. */
static inline bool engine_is_j1939(const struct bkd_frame *f)
{
	const uint32_t pf = (f->id >> 16) & 0xFFu;

	/* most frames are sensors': only these two PDU formats matter here */
	return f->extended && !f->fd && !f->rtr &&
	       (pf == (J1939_PGN_ADDRESS_CLAIM >> 8) || pf == (J1939_PGN_REQUEST >> 8));
}

/* A claim's change for the shell (engine_take_j1939_note()): shown now
 * if none of its event was shown in the last BKD_J1939_NOTE_WINDOW_US,
 * else held and counted. */
static inline void engine_keep_note(struct bkd_engine *e, const struct j1939_ac_note *n, uint64_t t_us)
{
	struct bkd_note_slot *s;

	if (n->event == J1939_AC_EV_NONE)
		return;
	s = &e->notes[n->event];
	s->last.ac = *n;
	s->last.t_us = t_us;
	if (s->shown && t_us >= s->shown_us && t_us - s->shown_us < BKD_J1939_NOTE_WINDOW_US) {
		s->held++;
		e->notes_held = true;
		return;
	}
	s->out = s->last;
	s->out.count = s->held + 1;
	s->out.since_us = s->shown_us;
	s->held = 0;
	s->shown = true;
	s->shown_us = t_us;
	s->due = true;
	e->notes_due = true;
}

/* The held notes whose window is over at t (all: every one) are due,
 * the last of each with its count. */
static inline void engine_flush_notes(struct bkd_engine *e, uint64_t t, bool all)
{
	bool held = false;

	if (!e->notes_held)
		return;
	for (unsigned i = 0; i < J1939_AC_EV_COUNT; i++) {
		struct bkd_note_slot *s = &e->notes[i];

		if (s->held && (all || t < s->shown_us ||
				t - s->shown_us >= BKD_J1939_NOTE_WINDOW_US)) {
			s->out = s->last;
			s->out.count = s->held;
			s->out.since_us = s->shown_us;
			s->held = 0;
			s->shown_us = s->last.t_us;
			s->due = true;
			e->notes_due = true;
		}
		held |= s->held != 0;
	}
	e->notes_held = held;
}

/* A frame engine_is_j1939() took, handed to the claim procedure and the
 * diagnostics: whether it was a claim or a request (then it is no input). */
static inline bool engine_on_j1939(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	struct j1939_ac_note note;
	struct j1939_request r;
	uint64_t name;
	uint8_t sa;

	j1939_ac_on_frame(&e->ac, sf->t_us, &sf->f, &note);
	engine_keep_note(e, &note, sf->t_us);
	if (j1939_claim_parse(&sf->f, &name, &sa))
		return true;
	if (!j1939_request_parse(&sf->f, j1939_ac_address(&e->ac), &r))
		return false;
	j1939_diag_on_request(&e->diag, &r);
	return true;
}

/* [bus] priority into a J1939 identifier. */
static inline void engine_set_priority(struct bkd_frame *f, int prio)
{
	struct j1939_id id;

	j1939_id_unpack(f->id, &id);
	id.priority = (uint8_t)prio;
	f->id = j1939_id_pack(&id);
}

/* The trouble codes active at tick time t (docs/j1939.md, "Trouble
 * codes") from the samples, whether the tracker has a valid estimate and
 * the stale mask, handed to the diagnostics when the set changes. */
void engine_set_active_faults(struct bkd_engine *e, uint64_t t, bool tracked, uint8_t stale);

#endif
