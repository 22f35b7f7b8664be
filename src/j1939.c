/* SPDX-License-Identifier: MIT */
/*
 * j1939.c - NAME, identifiers, address claiming, requests, BAM and
 * diagnostics (include/bucketd/j1939.h). Pure: no I/O, no clock.
 */
#include "bucketd/j1939.h"

#include <stdio.h>
#include <string.h>

#include "bucketd/errmsg.h"

/* ------------------------------------------------------------ NAME */

/* Field positions and widths of the NAME (J1939-81). */
#define NAME_FIELD(v, shift, bits) (((uint64_t)(v) & ((1ull << (bits)) - 1u)) << (shift))
#define NAME_GET(name, shift, bits) (((name) >> (shift)) & ((1ull << (bits)) - 1u))

uint64_t j1939_name_pack(const struct j1939_name *n)
{
	return NAME_FIELD(n->arbitrary_address, 63, 1) | NAME_FIELD(n->industry_group, 60, 3) |
	       NAME_FIELD(n->vehicle_system_instance, 56, 4) |
	       NAME_FIELD(n->vehicle_system, 49, 7) | NAME_FIELD(n->reserved, 48, 1) |
	       NAME_FIELD(n->function, 40, 8) | NAME_FIELD(n->function_instance, 35, 5) |
	       NAME_FIELD(n->ecu_instance, 32, 3) | NAME_FIELD(n->manufacturer, 21, 11) |
	       NAME_FIELD(n->identity, 0, 21);
}

void j1939_name_unpack(uint64_t name, struct j1939_name *n)
{
	n->arbitrary_address = NAME_GET(name, 63, 1);
	n->industry_group = (uint8_t)NAME_GET(name, 60, 3);
	n->vehicle_system_instance = (uint8_t)NAME_GET(name, 56, 4);
	n->vehicle_system = (uint8_t)NAME_GET(name, 49, 7);
	n->reserved = NAME_GET(name, 48, 1);
	n->function = (uint8_t)NAME_GET(name, 40, 8);
	n->function_instance = (uint8_t)NAME_GET(name, 35, 5);
	n->ecu_instance = (uint8_t)NAME_GET(name, 32, 3);
	n->manufacturer = (uint16_t)NAME_GET(name, 21, 11);
	n->identity = (uint32_t)NAME_GET(name, 0, 21);
}

uint64_t j1939_name_default(void)
{
	const struct j1939_name n = {
		.arbitrary_address = J1939_DEFAULT_ARBITRARY,
		.industry_group = J1939_DEFAULT_INDUSTRY_GROUP,
		.function = J1939_DEFAULT_FUNCTION,
		.manufacturer = J1939_DEFAULT_MANUFACTURER,
		.identity = J1939_DEFAULT_IDENTITY,
	};

	return j1939_name_pack(&n);
}

int j1939_name_cmp(uint64_t a, uint64_t b)
{
	return a < b ? -1 : a > b;
}

void j1939_name_to_bytes(uint64_t name, uint8_t out[8])
{
	for (unsigned i = 0; i < 8; i++)
		out[i] = (uint8_t)(name >> (8 * i));
}

uint64_t j1939_name_from_bytes(const uint8_t in[8])
{
	uint64_t name = 0;

	for (unsigned i = 0; i < 8; i++)
		name |= (uint64_t)in[i] << (8 * i);
	return name;
}

/* ------------------------------------------------------------ identifiers */

#define PGN_PF(pgn) (((pgn) >> 8) & 0xffu)

bool j1939_pgn_is_pdu1(uint32_t pgn)
{
	return PGN_PF(pgn) < 240u;
}

uint32_t j1939_id_pack(const struct j1939_id *id)
{
	uint32_t pgn = id->pgn & 0x3ffffu;
	uint32_t v = ((uint32_t)(id->priority & 7u) << 26) | id->sa;

	if (j1939_pgn_is_pdu1(pgn))
		v |= ((pgn & 0x3ff00u) | id->da) << 8;
	else
		v |= pgn << 8;
	return v;
}

void j1939_id_unpack(uint32_t id, struct j1939_id *out)
{
	uint32_t pgn = (id >> 8) & 0x3ffffu;

	out->priority = (uint8_t)((id >> 26) & 7u);
	out->sa = (uint8_t)(id & 0xffu);
	if (j1939_pgn_is_pdu1(pgn)) {
		out->da = (uint8_t)(pgn & 0xffu);
		out->pgn = pgn & 0x3ff00u;
	} else {
		out->da = J1939_ADDR_GLOBAL;
		out->pgn = pgn;
	}
}

static void frame_init(struct bkd_frame *f, uint8_t prio, uint32_t pgn, uint8_t da, uint8_t sa,
		       uint8_t len)
{
	const struct j1939_id id = { .priority = prio, .pgn = pgn, .da = da, .sa = sa };

	memset(f, 0, sizeof(*f));
	f->id = j1939_id_pack(&id);
	f->extended = true;
	f->len = len;
	memset(f->data, 0xff, sizeof(f->data));
}

/* A J1939 frame: 29-bit, not an error frame or a remote request. */
static bool j1939_frame(const struct bkd_frame *f, struct j1939_id *id)
{
	if (!f->extended || f->error || f->rtr)
		return false;
	j1939_id_unpack(f->id, id);
	return true;
}

static void put_pgn(uint8_t *p, uint32_t pgn)
{
	p[0] = (uint8_t)pgn;
	p[1] = (uint8_t)(pgn >> 8);
	p[2] = (uint8_t)(pgn >> 16);
}

/* ------------------------------------------------------------ requests */

bool j1939_request_parse(const struct bkd_frame *f, uint8_t our_sa, struct j1939_request *r)
{
	struct j1939_id id;

	if (!j1939_frame(f, &id) || id.pgn != J1939_PGN_REQUEST || f->len < 3)
		return false;
	r->pgn = ((uint32_t)f->data[0] | (uint32_t)f->data[1] << 8 |
		  (uint32_t)f->data[2] << 16) & 0x3ffffu;
	r->requester = id.sa;
	r->global = id.da == J1939_ADDR_GLOBAL;
	r->to_us = r->global || (our_sa <= J1939_ADDR_MAX && id.da == our_sa);
	return true;
}

void j1939_request_frame(uint32_t pgn, uint8_t sa, uint8_t da, struct bkd_frame *f)
{
	frame_init(f, J1939_PRIO_DEFAULT, J1939_PGN_REQUEST, da, sa, 3);
	put_pgn(f->data, pgn);
}

void j1939_nack_frame(uint32_t pgn, uint8_t requester, uint8_t sa, struct bkd_frame *f)
{
	frame_init(f, J1939_PRIO_DEFAULT, J1939_PGN_ACK, J1939_ADDR_GLOBAL, sa, 8);
	f->data[0] = 1; /* control byte: NACK; bytes 1-3 stay 0xFF */
	f->data[4] = requester;
	put_pgn(f->data + 5, pgn);
}

/* ------------------------------------------------------------ address claim */

void j1939_claim_frame(uint64_t name, uint8_t sa, struct bkd_frame *f)
{
	frame_init(f, J1939_PRIO_DEFAULT, J1939_PGN_ADDRESS_CLAIM, J1939_ADDR_GLOBAL, sa, 8);
	j1939_name_to_bytes(name, f->data);
}

bool j1939_claim_parse(const struct bkd_frame *f, uint64_t *name, uint8_t *sa)
{
	struct j1939_id id;

	if (!j1939_frame(f, &id) || id.pgn != J1939_PGN_ADDRESS_CLAIM || f->len != 8)
		return false;
	*name = j1939_name_from_bytes(f->data);
	*sa = id.sa;
	return true;
}

int j1939_ac_init(struct j1939_ac *st, uint64_t name, uint8_t preferred, uint8_t range_lo,
		  uint8_t range_hi, char *err, size_t errlen)
{
	if (preferred > J1939_ADDR_MAX)
		return bkd_fail(err, errlen, "source address %u is not 0..%u", preferred,
				J1939_ADDR_MAX);
	if (range_lo <= range_hi && range_hi > J1939_ADDR_MAX)
		return bkd_fail(err, errlen, "address range %u..%u goes past %u", range_lo,
				range_hi, J1939_ADDR_MAX);
	memset(st, 0, sizeof(*st));
	st->name = name;
	st->preferred = preferred;
	st->range_lo = range_lo;
	st->range_hi = range_hi;
	st->state = J1939_AC_START;
	st->address = preferred;
	st->owed = true;
	st->new_claim = true;
	memset(st->by_name, J1939_ADDR_GLOBAL, sizeof(st->by_name));
	return 0;
}

static bool arbitrary(const struct j1939_ac *st)
{
	return st->name >> 63;
}

static uint64_t wait_for(uint8_t address)
{
	return address >= J1939_ADDR_SELFCFG_LO && address <= J1939_ADDR_SELFCFG_HI
		       ? J1939_AC_WAIT_US : 0;
}

static void note_event(const struct j1939_ac *st, struct j1939_ac_note *note,
		       enum j1939_ac_event ev, uint64_t rival, uint8_t lost)
{
	if (!note)
		return;
	note->event = ev;
	note->rival = rival;
	note->lost_address = lost;
	note->address = j1939_ac_address(st);
}

static void note_reset(const struct j1939_ac *st, struct j1939_ac_note *note)
{
	note_event(st, note, J1939_AC_EV_NONE, 0, J1939_ADDR_NULL);
}

/* A new claim of st->address is owed: the wait starts when it is sent. */
static void owe_new_claim(struct j1939_ac *st)
{
	st->state = J1939_AC_CLAIMING;
	st->owed = true;
	st->new_claim = true;
	st->cc_pending = false;
	st->retry_pending = false;
}

/* ------------ the claims seen: taken[], owner[] and by_name[] */

#define SLOT_MASK (J1939_AC_SLOTS - 1u)
_Static_assert(J1939_AC_SLOTS >= 2 * (J1939_ADDR_MAX + 1), "the table at most half full");

/* The home slot of a NAME: its top bits after a multiplicative mix. */
static unsigned home_slot(uint64_t name)
{
	return (unsigned)((name * 0x9E3779B97F4A7C15ull) >> (64 - J1939_AC_SLOT_BITS));
}

/* The slot holding name's address, or the empty slot where it would go. */
static unsigned find_slot(const struct j1939_ac *st, uint64_t name)
{
	unsigned i = home_slot(name);

	while (st->by_name[i] != J1939_ADDR_GLOBAL && st->owner[st->by_name[i]] != name)
		i = (i + 1) & SLOT_MASK;
	return i;
}

/* Empties slot i and moves up the entries after it that probed past it
 * (linear probing without tombstones). */
static void clear_slot(struct j1939_ac *st, unsigned i)
{
	unsigned j = i;

	st->by_name[i] = J1939_ADDR_GLOBAL;
	for (;;) {
		unsigned k;

		j = (j + 1) & SLOT_MASK;
		if (st->by_name[j] == J1939_ADDR_GLOBAL)
			return;
		k = home_slot(st->owner[st->by_name[j]]);
		if (((i - k) & SLOT_MASK) < ((j - k) & SLOT_MASK)) {
			st->by_name[i] = st->by_name[j];
			st->by_name[j] = J1939_ADDR_GLOBAL;
			i = j;
		}
	}
}

/* Address a is free again. */
static void release(struct j1939_ac *st, uint8_t a)
{
	clear_slot(st, find_slot(st, st->owner[a]));
	st->taken[a] = false;
}

/* name holds sa (it holds no other address). */
static void take(struct j1939_ac *st, uint8_t sa, uint64_t name)
{
	if (st->taken[sa]) {
		if (st->owner[sa] == name)
			return;
		release(st, sa);
	}
	st->taken[sa] = true;
	st->owner[sa] = name;
	st->by_name[find_slot(st, name)] = sa;
}

/* name's address other than keep is free again: that address, or
 * J1939_ADDR_NULL. */
static uint8_t forget_name(struct j1939_ac *st, uint64_t name, uint8_t keep)
{
	unsigned i = find_slot(st, name);
	uint8_t a = st->by_name[i];

	if (a == J1939_ADDR_GLOBAL || a == keep)
		return J1939_ADDR_NULL;
	clear_slot(st, i);
	st->taken[a] = false;
	return a;
}

static void forget_all(struct j1939_ac *st)
{
	memset(st->taken, 0, sizeof(st->taken));
	memset(st->by_name, J1939_ADDR_GLOBAL, sizeof(st->by_name));
}

/* ------------ the address to claim */

static bool in_range(const struct j1939_ac *st, unsigned a)
{
	return arbitrary(st) && st->range_lo <= a && a <= st->range_hi;
}

/* Free, or held by a lower-priority NAME (which yields to our claim). */
static bool may_take(const struct j1939_ac *st, unsigned a)
{
	return !st->taken[a] || j1939_name_cmp(st->name, st->owner[a]) < 0;
}

/* An address we would claim: the preferred one or one of the range. */
static bool wanted(const struct j1939_ac *st, unsigned a)
{
	return a == st->preferred || in_range(st, a);
}

/* The preferred address if we may take it, else the range's first free
 * address, else its first held by a lower-priority NAME; else
 * J1939_ADDR_NULL. */
static uint8_t pick_address(const struct j1939_ac *st)
{
	uint8_t contested = J1939_ADDR_NULL;

	if (may_take(st, st->preferred))
		return st->preferred;
	if (!arbitrary(st) || st->range_lo > st->range_hi)
		return J1939_ADDR_NULL;
	for (unsigned a = st->range_lo; a <= st->range_hi; a++) {
		if (!st->taken[a])
			return (uint8_t)a;
		if (contested == J1939_ADDR_NULL && may_take(st, a))
			contested = (uint8_t)a;
	}
	return contested;
}

/* Claims pick_address() (true) or finds none. A lower-priority holder of
 * it must yield: the address is no longer counted as its. */
static bool claim_picked(struct j1939_ac *st)
{
	st->address = pick_address(st);
	if (st->address == J1939_ADDR_NULL)
		return false;
	if (st->taken[st->address])
		release(st, st->address);
	owe_new_claim(st);
	return true;
}

static bool has_address(const struct j1939_ac *st)
{
	return st->state == J1939_AC_START || st->state == J1939_AC_CLAIMING ||
	       st->state == J1939_AC_HELD;
}

/* 0..255 from the NAME, the same on every run. */
static unsigned cc_delay_steps(uint64_t name)
{
	uint8_t b[8], x = 0;

	j1939_name_to_bytes(name, b);
	for (unsigned i = 0; i < 8; i++)
		x ^= b[i];
	return x;
}

/* After Cannot Claim, address a (just freed or newly held) may be ours:
 * a retry is due after the NAME's delay. */
static void maybe_retry(struct j1939_ac *st, uint64_t t_us, uint8_t a)
{
	if (st->state != J1939_AC_CANNOT_CLAIM || st->retry_pending || a > J1939_ADDR_MAX ||
	    !wanted(st, a) || !may_take(st, a))
		return;
	st->retry_pending = true;
	st->retry_us = t_us + (uint64_t)cc_delay_steps(st->name) * J1939_AC_CC_STEP_US;
}

static void on_claim(struct j1939_ac *st, uint64_t t_us, uint64_t name, uint8_t sa,
		     struct j1939_ac_note *note)
{
	uint8_t lost;

	if (name == st->name)
		return; /* our own claim, echoed or in the log */
	if (sa > J1939_ADDR_MAX) {
		if (sa == J1939_ADDR_NULL) /* its Cannot Claim */
			maybe_retry(st, t_us, forget_name(st, name, J1939_ADDR_NULL));
		return;
	}
	maybe_retry(st, t_us, forget_name(st, name, sa));
	if (has_address(st) && sa == st->address && j1939_name_cmp(st->name, name) < 0) {
		st->owed = true;
		note_event(st, note, J1939_AC_EV_DEFENDED, name, J1939_ADDR_NULL);
		return;
	}
	take(st, sa, name);
	maybe_retry(st, t_us, sa);
	if (!has_address(st) || sa != st->address)
		return;
	/* Lost: the address is the rival's from now on. */
	lost = st->address;
	if (claim_picked(st)) {
		note_event(st, note, J1939_AC_EV_MOVED, name, lost);
	} else {
		st->state = J1939_AC_CANNOT_CLAIM;
		st->owed = true; /* the Cannot Claim */
		st->new_claim = false;
		st->cc_pending = false;
		st->retry_pending = false;
		note_event(st, note, J1939_AC_EV_CANNOT_CLAIM, name, lost);
	}
}

void j1939_ac_on_frame(struct j1939_ac *st, uint64_t t_us, const struct bkd_frame *f,
		       struct j1939_ac_note *note)
{
	struct j1939_request r;
	uint64_t name;
	uint8_t sa;

	note_reset(st, note);
	if (j1939_claim_parse(f, &name, &sa)) {
		on_claim(st, t_us, name, sa, note);
		return;
	}
	if (!j1939_request_parse(f, j1939_ac_address(st), &r) ||
	    r.pgn != J1939_PGN_ADDRESS_CLAIM || !r.to_us)
		return;
	if (st->state != J1939_AC_CANNOT_CLAIM)
		st->owed = true; /* START: the first claim answers it */
	else if (!st->cc_pending && !st->owed) {
		st->cc_pending = true;
		st->cc_due_us = t_us + (uint64_t)cc_delay_steps(st->name) * J1939_AC_CC_STEP_US;
	}
}

unsigned j1939_ac_on_tick(struct j1939_ac *st, uint64_t t_us,
			  struct bkd_frame out[J1939_AC_OUT_MAX], struct j1939_ac_note *note)
{
	unsigned n = 0;

	note_reset(st, note);
	if (st->retry_pending && t_us >= st->retry_us) {
		st->retry_pending = false;
		claim_picked(st);
	}
	if (st->owed) {
		bool cc = st->state == J1939_AC_CANNOT_CLAIM;

		j1939_claim_frame(st->name, cc ? J1939_ADDR_NULL : st->address, &out[n++]);
		st->owed = false;
		if (!cc && st->new_claim) {
			st->state = J1939_AC_CLAIMING;
			st->settle_us = t_us + wait_for(st->address);
			st->new_claim = false;
			note_event(st, note, J1939_AC_EV_CLAIM, 0, J1939_ADDR_NULL);
		}
	} else if (st->cc_pending && t_us >= st->cc_due_us) {
		st->cc_pending = false;
		j1939_claim_frame(st->name, J1939_ADDR_NULL, &out[n++]);
	}
	if (st->state == J1939_AC_CLAIMING && !st->new_claim && t_us >= st->settle_us) {
		st->state = J1939_AC_HELD;
		note_event(st, note, J1939_AC_EV_HELD, 0, J1939_ADDR_NULL);
	}
	return n;
}

void j1939_ac_bus_reset(struct j1939_ac *st)
{
	if (st->state == J1939_AC_CANNOT_CLAIM) {
		forget_all(st);
		st->address = st->preferred;
	}
	owe_new_claim(st);
}

uint8_t j1939_ac_address(const struct j1939_ac *st)
{
	return st->state == J1939_AC_CLAIMING || st->state == J1939_AC_HELD ? st->address
									   : J1939_ADDR_NULL;
}

bool j1939_ac_may_send(const struct j1939_ac *st, uint64_t t_us)
{
	return st->state == J1939_AC_HELD ||
	       (st->state == J1939_AC_CLAIMING && !st->new_claim && t_us >= st->settle_us);
}

const char *j1939_ac_state_name(enum j1939_ac_state s)
{
	switch (s) {
	case J1939_AC_START: return "not claimed";
	case J1939_AC_CLAIMING: return "claiming";
	case J1939_AC_HELD: return "held";
	case J1939_AC_CANNOT_CLAIM: return "cannot claim";
	}
	return "?";
}

const char *j1939_ac_event_name(enum j1939_ac_event e)
{
	switch (e) {
	case J1939_AC_EV_NONE: return "none";
	case J1939_AC_EV_CLAIM: return "claim sent";
	case J1939_AC_EV_HELD: return "address held";
	case J1939_AC_EV_DEFENDED: return "address defended";
	case J1939_AC_EV_MOVED: return "address lost, moved";
	case J1939_AC_EV_CANNOT_CLAIM: return "address lost, cannot claim";
	}
	return "?";
}

bool j1939_ac_note_text(const struct j1939_ac_note *n, char *buf, size_t len)
{
	const unsigned long long rival = (unsigned long long)n->rival;

	switch (n->event) {
	case J1939_AC_EV_NONE:
		snprintf(buf, len, "%s", "");
		return false;
	case J1939_AC_EV_CLAIM:
		snprintf(buf, len, "J1939 claiming address 0x%02X", n->address);
		return false;
	case J1939_AC_EV_HELD:
		snprintf(buf, len, "J1939 address 0x%02X held", n->address);
		return false;
	case J1939_AC_EV_DEFENDED:
		snprintf(buf, len, "J1939 address 0x%02X defended against NAME 0x%016llX",
			 n->address, rival);
		return false;
	case J1939_AC_EV_MOVED:
		snprintf(buf, len, "J1939 address 0x%02X lost to NAME 0x%016llX; claiming 0x%02X",
			 n->lost_address, rival, n->address);
		return true;
	case J1939_AC_EV_CANNOT_CLAIM:
		snprintf(buf, len, "J1939 address 0x%02X lost to NAME 0x%016llX; cannot claim an "
			 "address: outputs stopped", n->lost_address, rival);
		return true;
	}
	snprintf(buf, len, "%s", "J1939 ?");
	return false;
}

/* ------------------------------------------------------------ transport (BAM) */

void j1939_single_frame(uint32_t pgn, uint8_t prio, uint8_t sa, uint8_t da,
			const uint8_t *data, size_t len, struct bkd_frame *f)
{
	frame_init(f, prio, pgn, da, sa, 8);
	memcpy(f->data, data, len < 8 ? len : 8);
}

int j1939_bam_start(struct j1939_bam *b, uint64_t t_us, uint32_t pgn, uint8_t sa,
		    const uint8_t *data, size_t len)
{
	if (b->busy || len <= 8 || len > J1939_TP_MAX)
		return -1;
	b->busy = true;
	b->pgn = pgn;
	b->sa = sa;
	memcpy(b->data, data, len);
	b->len = (uint16_t)len;
	b->packets = (uint8_t)((len + 6) / 7);
	b->next_seq = 0;
	b->due_us = t_us;
	return 0;
}

bool j1939_bam_poll(struct j1939_bam *b, uint64_t t_us, struct bkd_frame *f)
{
	if (!b->busy || t_us < b->due_us)
		return false;
	if (b->next_seq == 0) {
		frame_init(f, J1939_PRIO_TP, J1939_PGN_TP_CM, J1939_ADDR_GLOBAL, b->sa, 8);
		f->data[0] = J1939_TP_CTRL_BAM;
		f->data[1] = (uint8_t)b->len;
		f->data[2] = (uint8_t)(b->len >> 8);
		f->data[3] = b->packets;
		put_pgn(f->data + 5, b->pgn); /* byte 4 stays 0xFF */
	} else {
		size_t at = (size_t)(b->next_seq - 1) * 7, n = b->len - at < 7 ? b->len - at : 7;

		frame_init(f, J1939_PRIO_TP, J1939_PGN_TP_DT, J1939_ADDR_GLOBAL, b->sa, 8);
		f->data[0] = b->next_seq;
		memcpy(f->data + 1, b->data + at, n);
	}
	if (b->next_seq == b->packets)
		b->busy = false;
	b->next_seq++;
	b->due_us = t_us + J1939_TP_GAP_US;
	return true;
}

void j1939_bam_abort(struct j1939_bam *b)
{
	b->busy = false;
}

/* ------------------------------------------------------------ DTCs */

size_t j1939_dm_payload(const struct j1939_lamps *lamps, const struct j1939_dtc *codes,
			size_t n, uint8_t *buf, size_t cap)
{
	size_t len = n < 2 ? 8 : 2 + 4 * n;
	static const struct j1939_dtc none = { 0, 0, 0 };

	if (cap < len)
		return 0;
	memset(buf, 0xff, len);
	buf[0] = (uint8_t)((lamps->mil & 3u) << 6 | (lamps->red_stop & 3u) << 4 |
			   (lamps->amber & 3u) << 2 | (lamps->protect & 3u));
	buf[1] = (uint8_t)(J1939_FLASH_NONE << 6 | J1939_FLASH_NONE << 4 |
			   J1939_FLASH_NONE << 2 | J1939_FLASH_NONE);
	for (size_t i = 0; i < (n ? n : 1); i++) {
		const struct j1939_dtc *c = n ? &codes[i] : &none;
		uint8_t *p = buf + 2 + 4 * i;

		p[0] = (uint8_t)c->spn;
		p[1] = (uint8_t)(c->spn >> 8);
		p[2] = (uint8_t)(((c->spn >> 16) & 7u) << 5 | (c->fmi & 0x1fu));
		p[3] = c->oc & 0x7fu; /* bit 7: conversion method 0 */
	}
	return len;
}

/* bucketd's fault table: one row per fault, the SPN of a sensor fault is
 * offset by the sensor's index. */
static const struct {
	bool per_sensor;
	uint8_t fmi;
} fault_table[J1939_FAULT_COUNT] = {
	[J1939_FAULT_STALE] = { true, J1939_FMI_UPDATE_RATE },
	[J1939_FAULT_OUT_OF_RANGE] = { true, J1939_FMI_ERRATIC },
	[J1939_FAULT_SENSOR] = { true, J1939_FMI_BAD_DEVICE },
	[J1939_FAULT_BAD_FRAME] = { true, J1939_FMI_NETWORK },
	[J1939_FAULT_TRACKING_LOST] = { false, J1939_FMI_CONDITION },
	[J1939_FAULT_NOT_CALIBRATED] = { false, J1939_FMI_CALIBRATION },
};

_Static_assert(4 * J1939_SENSORS + 2 <= J1939_DTC_MAX, "every code of the table fits");

bool j1939_fault_dtc(enum j1939_fault fault, unsigned sensor, struct j1939_dtc *dtc)
{
	if ((unsigned)fault >= J1939_FAULT_COUNT)
		return false;
	if (fault_table[fault].per_sensor) {
		if (sensor >= J1939_SENSORS)
			return false;
		dtc->spn = J1939_SPN_SENSOR_BASE + sensor;
	} else {
		dtc->spn = J1939_SPN_TRACKER;
	}
	dtc->fmi = fault_table[fault].fmi;
	dtc->oc = 0;
	return true;
}

void j1939_lamps_for(size_t n_active, struct j1939_lamps *lamps)
{
	lamps->mil = J1939_LAMP_OFF;
	lamps->red_stop = J1939_LAMP_OFF;
	lamps->protect = J1939_LAMP_OFF;
	lamps->amber = n_active ? J1939_LAMP_ON : J1939_LAMP_OFF;
}

/* ------------------------------------------------------------ identification */

static bool put_field(const char *s, uint8_t *buf, size_t cap, size_t *len)
{
	size_t n = s ? strlen(s) : 0;

	if ((s && strchr(s, '*')) || n + 1 > cap - *len)
		return false;
	memcpy(buf + *len, s ? s : "", n);
	buf[*len + n] = '*';
	*len += n + 1;
	return true;
}

size_t j1939_soft_id_payload(const char *const *fields, size_t nfields, uint8_t *buf,
			     size_t cap)
{
	size_t len = 1;

	if (cap < 1 || nfields > 255)
		return 0;
	buf[0] = (uint8_t)nfields;
	for (size_t i = 0; i < nfields; i++)
		if (!put_field(fields[i], buf, cap, &len))
			return 0;
	return len;
}

size_t j1939_ecu_id_payload(const struct j1939_ecu_id *id, uint8_t *buf, size_t cap)
{
	const char *f[] = { id->part_number, id->serial_number, id->location, id->type,
			    id->manufacturer };
	size_t len = 0;

	for (size_t i = 0; i < sizeof(f) / sizeof(f[0]); i++)
		if (!put_field(f[i], buf, cap, &len))
			return 0;
	return len;
}

/* ------------------------------------------------------------ diagnostics */

int j1939_diag_init(struct j1939_diag *d, const char *const *soft_fields, size_t nsoft,
		    const struct j1939_ecu_id *ecu, char *err, size_t errlen)
{
	size_t n;

	memset(d, 0, sizeof(*d));
	n = j1939_soft_id_payload(soft_fields, nsoft, d->soft_id, sizeof(d->soft_id));
	if (!n)
		return bkd_fail(err, errlen, "software identification: a field holds '*' or "
				"the fields exceed %u bytes", J1939_TP_MAX);
	d->soft_id_len = (uint16_t)n;
	n = j1939_ecu_id_payload(ecu, d->ecu_id, sizeof(d->ecu_id));
	if (!n)
		return bkd_fail(err, errlen, "ECU identification: a field holds '*' or "
				"the fields exceed %u bytes", J1939_TP_MAX);
	d->ecu_id_len = (uint16_t)n;
	return 0;
}

static bool dtc_in(const struct j1939_dtc *set, size_t n, uint32_t spn, uint8_t fmi)
{
	for (size_t i = 0; i < n; i++)
		if (set[i].spn == spn && set[i].fmi == fmi)
			return true;
	return false;
}

bool j1939_diag_set_active(struct j1939_diag *d, const struct j1939_dtc *active, size_t n)
{
	bool changed = false;

	for (unsigned i = 0; i < d->nrec; i++) {
		struct j1939_dtc_rec *r = &d->rec[i];
		bool now = dtc_in(active, n, r->spn, r->fmi);

		if (now && !r->active && r->oc < J1939_OC_MAX)
			r->oc++;
		changed |= now != r->active;
		r->active = now;
	}
	for (size_t i = 0; i < n; i++) {
		bool known = false;

		for (unsigned k = 0; k < d->nrec && !known; k++)
			known = d->rec[k].spn == active[i].spn && d->rec[k].fmi == active[i].fmi;
		if (known || dtc_in(active, i, active[i].spn, active[i].fmi))
			continue;
		if (d->nrec == J1939_DTC_MAX) {
			d->dropped++;
			continue;
		}
		d->rec[d->nrec++] = (struct j1939_dtc_rec){
			.spn = active[i].spn, .fmi = active[i].fmi, .oc = 1, .active = true,
		};
		changed = true;
	}
	return changed;
}

static size_t copy_codes(const struct j1939_diag *d, bool active, struct j1939_dtc *out,
			 size_t cap)
{
	size_t n = 0;

	for (unsigned i = 0; i < d->nrec; i++) {
		const struct j1939_dtc_rec *r = &d->rec[i];

		if (r->active != active)
			continue;
		if (n < cap)
			out[n] = (struct j1939_dtc){ r->spn, r->fmi, r->oc };
		n++;
	}
	return n;
}

size_t j1939_diag_active(const struct j1939_diag *d, struct j1939_dtc *out, size_t cap)
{
	return copy_codes(d, true, out, cap);
}

size_t j1939_diag_previous(const struct j1939_diag *d, struct j1939_dtc *out, size_t cap)
{
	return copy_codes(d, false, out, cap);
}

#define DM_PAYLOAD_MAX (2 + 4 * J1939_DTC_MAX)

/* The payload of a PGN we answer; 0 for others. */
static size_t payload_of(const struct j1939_diag *d, uint32_t pgn, uint8_t *buf)
{
	struct j1939_dtc codes[J1939_DTC_MAX], act[J1939_DTC_MAX];
	struct j1939_lamps lamps;
	size_t n, na = j1939_diag_active(d, act, J1939_DTC_MAX);

	j1939_lamps_for(na, &lamps);
	switch (pgn) {
	case J1939_PGN_DM1:
		return j1939_dm_payload(&lamps, act, na, buf, DM_PAYLOAD_MAX);
	case J1939_PGN_DM2:
		n = j1939_diag_previous(d, codes, J1939_DTC_MAX);
		return j1939_dm_payload(&lamps, codes, n, buf, DM_PAYLOAD_MAX);
	case J1939_PGN_SOFT_ID:
		memcpy(buf, d->soft_id, d->soft_id_len);
		return d->soft_id_len;
	case J1939_PGN_ECU_ID:
		memcpy(buf, d->ecu_id, d->ecu_id_len);
		return d->ecu_id_len;
	default:
		return 0;
	}
}

_Static_assert(DM_PAYLOAD_MAX <= J1939_TP_MAX, "a DM1 of every code fits a BAM");

/* A DM1 went out at t: every code's state as of now is reported. */
static void dm1_sent(struct j1939_diag *d, uint64_t t_us)
{
	for (unsigned i = 0; i < d->nrec; i++) {
		struct j1939_dtc_rec *r = &d->rec[i];

		if (r->reported != r->active || !r->ever_reported) {
			r->reported = r->active;
			r->ever_reported = true;
			r->change_sent_us = t_us;
		}
	}
	d->dm1_sent = true;
	d->dm1_last_us = t_us;
}

static const uint32_t answered_pgn[J1939_ANSWERED] = {
	J1939_PGN_DM1, J1939_PGN_DM2, J1939_PGN_SOFT_ID, J1939_PGN_ECU_ID,
};

/* The index of an answered PGN in answered_pgn, or -1. */
static int answered(uint32_t pgn)
{
	for (unsigned i = 0; i < J1939_ANSWERED; i++)
		if (answered_pgn[i] == pgn)
			return (int)i;
	return -1;
}

static void set_add(struct j1939_addr_set *s, uint8_t a)
{
	s->bit[a / 32] |= 1u << (a % 32);
}

static bool set_has(const struct j1939_addr_set *s, uint8_t a)
{
	return s->bit[a / 32] >> (a % 32) & 1u;
}

/* Sends pgn now: one frame into out, or a BAM whose TP.CM goes into out.
 * false when it needs the BAM and the BAM is busy. The requests owed for
 * pgn are answered by it. */
static bool send_pgn(struct j1939_diag *d, uint64_t t_us, uint32_t pgn, uint8_t sa,
		     struct bkd_frame *out, unsigned *n)
{
	uint8_t buf[J1939_TP_MAX];
	size_t len = payload_of(d, pgn, buf);
	int i = answered(pgn);

	if (len <= 8) {
		j1939_single_frame(pgn, J1939_PRIO_DEFAULT, sa, J1939_ADDR_GLOBAL, buf, len,
				   &out[(*n)++]);
	} else {
		if (j1939_bam_start(&d->bam, t_us, pgn, sa, buf, len) != 0)
			return false;
		j1939_bam_poll(&d->bam, t_us, &out[(*n)++]);
		d->bam_askers = d->askers[i];
	}
	if (pgn == J1939_PGN_DM1)
		dm1_sent(d, t_us);
	d->owed[i] = false;
	memset(&d->askers[i], 0, sizeof(d->askers[i]));
	return true;
}

static void queue_nack(struct j1939_diag *d, const struct j1939_request *r)
{
	for (unsigned i = 0; i < d->nreq; i++)
		if (d->req[i].pgn == r->pgn && d->req[i].requester == r->requester)
			return;
	if (d->nreq == J1939_REQ_QUEUE) {
		d->req_dropped++;
		return;
	}
	d->req[d->nreq++] = *r;
}

void j1939_diag_on_request(struct j1939_diag *d, const struct j1939_request *r)
{
	int i = answered(r->pgn);

	if (!r->to_us || r->pgn == J1939_PGN_ADDRESS_CLAIM || (r->global && i < 0))
		return;
	if (i < 0) {
		queue_nack(d, r);
		return;
	}
	if (d->bam.busy && d->bam.pgn == r->pgn && set_has(&d->bam_askers, r->requester))
		return; /* its answer is on the way */
	d->owed[i] = true;
	set_add(&d->askers[i], r->requester);
}

/* A DM1 is due: a code's change not yet reported (a code's first report
 * at once, later ones a period after its last), or the period since the
 * last DM1 is over while a code is active. */
static bool dm1_due(const struct j1939_diag *d, uint64_t t_us)
{
	bool any_active = false;

	for (unsigned i = 0; i < d->nrec; i++) {
		const struct j1939_dtc_rec *r = &d->rec[i];

		any_active |= r->active;
		if (r->active != r->reported &&
		    (!r->ever_reported || t_us >= r->change_sent_us + J1939_DM1_PERIOD_US))
			return true;
	}
	return any_active && (!d->dm1_sent || t_us >= d->dm1_last_us + J1939_DM1_PERIOD_US);
}

/* The owed answers that fit now: single frames first (a DM1 sent this
 * tick has answered its requests; none between the packets of its own
 * PGN's BAM), then the NACKs, then one BAM start,
 * the owed answers by BAM in turn from bam_next. */
static void answer_owed(struct j1939_diag *d, uint64_t t_us, uint8_t sa, struct bkd_frame *out,
			unsigned *n)
{
	uint8_t buf[J1939_TP_MAX];

	for (unsigned i = 0; i < J1939_ANSWERED && *n < J1939_DIAG_OUT_MAX; i++)
		if (d->owed[i] && payload_of(d, answered_pgn[i], buf) <= 8 &&
		    !(d->bam.busy && d->bam.pgn == answered_pgn[i]))
			send_pgn(d, t_us, answered_pgn[i], sa, out, n);
	for (; d->nreq && *n < J1939_DIAG_OUT_MAX; d->nreq--) {
		j1939_nack_frame(d->req[0].pgn, d->req[0].requester, sa, &out[(*n)++]);
		memmove(d->req, d->req + 1, (d->nreq - 1) * sizeof(d->req[0]));
	}
	if (d->bam.busy)
		return;
	for (unsigned k = 0; k < J1939_ANSWERED && *n < J1939_DIAG_OUT_MAX; k++) {
		unsigned i = (d->bam_next + k) % J1939_ANSWERED;

		if (d->owed[i] && send_pgn(d, t_us, answered_pgn[i], sa, out, n)) {
			d->bam_next = (i + 1) % J1939_ANSWERED;
			return;
		}
	}
}

/* The address is not ours: the answers owed are dropped. */
static void drop_owed(struct j1939_diag *d)
{
	for (unsigned i = 0; i < J1939_ANSWERED; i++) {
		d->req_dropped += d->owed[i];
		d->owed[i] = false;
		memset(&d->askers[i], 0, sizeof(d->askers[i]));
	}
	d->req_dropped += d->nreq;
	d->nreq = 0;
}

unsigned j1939_diag_on_tick(struct j1939_diag *d, uint64_t t_us, bool may_send, uint8_t sa,
			    struct bkd_frame out[J1939_DIAG_OUT_MAX])
{
	unsigned n = 0;

	if (!may_send) {
		j1939_bam_abort(&d->bam);
		drop_owed(d);
		return 0;
	}
	if (d->bam.busy && d->bam.sa != sa)
		j1939_bam_abort(&d->bam); /* started from an address we no longer hold */
	if (j1939_bam_poll(&d->bam, t_us, &out[n]))
		n++;
	/* A single-frame DM1 may go between the packets of another PGN's
	 * BAM, never between a DM1's. */
	if (dm1_due(d, t_us) && !(d->bam.busy && d->bam.pgn == J1939_PGN_DM1))
		send_pgn(d, t_us, J1939_PGN_DM1, sa, out, &n);
	answer_owed(d, t_us, sa, out, &n);
	return n;
}

void j1939_clock_step(struct j1939_ac *ac, struct j1939_diag *d, uint64_t from_us,
		      uint64_t to_us)
{
	uint64_t *at[5 + J1939_DTC_MAX] = { &ac->settle_us, &ac->cc_due_us, &ac->retry_us,
					    &d->dm1_last_us, &d->bam.due_us };
	size_t n = 5;

	for (unsigned i = 0; i < d->nrec && i < J1939_DTC_MAX; i++)
		at[n++] = &d->rec[i].change_sent_us;
	/* each moves by to - from, clamped to the clock's range */
	for (size_t i = 0; i < n; i++) {
		uint64_t v = *at[i];

		if (v >= from_us)
			*at[i] = v - from_us > UINT64_MAX - to_us ? UINT64_MAX : to_us + (v - from_us);
		else
			*at[i] = from_us - v > to_us ? 0 : to_us - (from_us - v);
	}
}
