/* SPDX-License-Identifier: MIT */
/*
 * test_j1939.c - the J1939 module (src/j1939.c): NAME and identifier
 * layouts, Request parsing, every address claim rule, BAM, DM1/DM2 byte
 * layouts and cadence, identification payloads. The expected bytes are
 * written from the standards' field layouts, worked out in the comments,
 * never taken from the code under test.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/j1939.h"

#define T0 1700000000000000ull /* any epoch time, us */
#define MS 1000ull
#define SA 0xB0u

/* Arbitrary address capable (bit 63), industry group 3; the rest picked
 * so that every field is non-zero (see test_name_layout). */
#define OUR_NAME 0xB22A811D54A12345ull
#define HIGHER_PRIO (OUR_NAME - 1) /* lower NAME: wins */
#define LOWER_PRIO (OUR_NAME + 1)  /* higher NAME: loses */

static void frame_is(const struct bkd_frame *f, uint32_t id, const uint8_t *data, uint8_t len)
{
	assert_true(f->extended);
	assert_false(f->error);
	assert_false(f->rtr);
	assert_int_equal(f->id, id);
	assert_int_equal(f->len, len);
	assert_memory_equal(f->data, data, len);
}

static struct bkd_frame claim_of(uint64_t name, uint8_t sa)
{
	struct bkd_frame f;

	j1939_claim_frame(name, sa, &f);
	return f;
}

static struct bkd_frame request_of(uint32_t pgn, uint8_t sa, uint8_t da)
{
	struct bkd_frame f;

	j1939_request_frame(pgn, sa, da, &f);
	return f;
}

/* Our claim: 0x18EEFF<SA> (priority 6 = 0x18 >> 2, PF 0xEE, global), the
 * NAME least significant byte first. */
static void is_claim(const struct bkd_frame *f, uint64_t name, uint8_t sa)
{
	uint8_t b[8];

	for (int i = 0; i < 8; i++)
		b[i] = (uint8_t)(name >> (8 * i));
	frame_is(f, 0x18EEFF00u | sa, b, 8);
}

/* ------------------------------------------------------------ NAME, ids */

static void test_name_layout(void **state)
{
	(void)state;
	/* bit 63 = 1, group 3 in 62-60: 0xB0 in the top byte; system
	 * instance 2 in 59-56: 0xB2; vehicle system 0x15 in 55-49 and
	 * reserved 0 in 48: byte 6 = 0x15 << 1 = 0x2A; function 0x81:
	 * byte 5; function instance 3 in 39-35, ECU instance 5 in 34-32:
	 * byte 4 = 3 << 3 | 5 = 0x1D; manufacturer 0x2A5 in 31-21 and
	 * identity 0x12345 in 20-0: 0x2A5 << 21 | 0x12345 = 0x54A12345. */
	struct j1939_name n = {
		.arbitrary_address = true, .industry_group = 3, .vehicle_system_instance = 2,
		.vehicle_system = 0x15, .function = 0x81, .function_instance = 3,
		.ecu_instance = 5, .manufacturer = 0x2A5, .identity = 0x12345,
	}, back;
	uint8_t bytes[8];
	const uint8_t le[8] = { 0x45, 0x23, 0xA1, 0x54, 0x1D, 0x81, 0x2A, 0xB2 };

	assert_true(j1939_name_pack(&n) == OUR_NAME);
	j1939_name_unpack(OUR_NAME, &back);
	assert_true(back.arbitrary_address);
	assert_int_equal(back.industry_group, 3);
	assert_int_equal(back.vehicle_system_instance, 2);
	assert_int_equal(back.vehicle_system, 0x15);
	assert_false(back.reserved);
	assert_int_equal(back.function, 0x81);
	assert_int_equal(back.function_instance, 3);
	assert_int_equal(back.ecu_instance, 5);
	assert_int_equal(back.manufacturer, 0x2A5);
	assert_int_equal(back.identity, 0x12345);
	j1939_name_to_bytes(OUR_NAME, bytes);
	assert_memory_equal(bytes, le, 8);
	assert_true(j1939_name_from_bytes(le) == OUR_NAME);

	/* Out-of-width values stay in their field. */
	n = (struct j1939_name){ .identity = 0xFFFFFFFFu };
	assert_true(j1939_name_pack(&n) == 0x1FFFFFull);
	n = (struct j1939_name){ .manufacturer = 0xFFFF };
	assert_true(j1939_name_pack(&n) == 0x7FFull << 21);

	/* The default: bit 63 (0x80 << 56), group 3 (3 << 60 = 0x30 << 56),
	 * function 138 = 0x8A << 40. */
	assert_true(j1939_name_default() == 0xB0008A0000000000ull);
	assert_true(j1939_name_cmp(HIGHER_PRIO, OUR_NAME) < 0);
	assert_true(j1939_name_cmp(LOWER_PRIO, OUR_NAME) > 0);
	assert_int_equal(j1939_name_cmp(OUR_NAME, OUR_NAME), 0);
}

static void test_identifiers(void **state)
{
	struct j1939_id id = { .priority = 6, .pgn = J1939_PGN_ADDRESS_CLAIM, .da = 0xFF,
			       .sa = SA }, back;

	(void)state;
	/* priority 6 << 26 = 0x18000000, PF 0xEE, PS = destination */
	assert_int_equal(j1939_id_pack(&id), 0x18EEFFB0u);
	id.da = 0x12;
	assert_int_equal(j1939_id_pack(&id), 0x18EE12B0u);
	/* PDU2: PS is the group extension, the destination is ignored */
	id = (struct j1939_id){ .priority = 6, .pgn = J1939_PGN_DM1, .da = 0x12, .sa = SA };
	assert_int_equal(j1939_id_pack(&id), 0x18FECAB0u);
	/* priority 7, TP.CM: 0x1C << 24 */
	id = (struct j1939_id){ .priority = 7, .pgn = J1939_PGN_TP_CM, .da = 0xFF, .sa = 1 };
	assert_int_equal(j1939_id_pack(&id), 0x1CECFF01u);

	j1939_id_unpack(0x18EA10B0u, &back);
	assert_int_equal(back.priority, 6);
	assert_int_equal(back.pgn, J1939_PGN_REQUEST);
	assert_int_equal(back.da, 0x10);
	assert_int_equal(back.sa, SA);
	j1939_id_unpack(0x0CFF2283u, &back); /* proprietary B, priority 3 */
	assert_int_equal(back.priority, 3);
	assert_int_equal(back.pgn, 0xFF22u);
	assert_int_equal(back.da, J1939_ADDR_GLOBAL);
	assert_int_equal(back.sa, 0x83);
	/* data page bit: PGN 0x1FECA */
	j1939_id_unpack(0x19FECA00u, &back);
	assert_int_equal(back.pgn, 0x1FECAu);
	assert_false(j1939_pgn_is_pdu1(0xF000u));
	assert_true(j1939_pgn_is_pdu1(0xEF00u));
}

static void test_request_parse(void **state)
{
	struct bkd_frame f;
	struct j1939_request r;
	const uint8_t want[3] = { 0x00, 0xEE, 0x00 };

	(void)state;
	/* The Request for Address Claim from the null address to global:
	 * 18EAFFFE [3] 00 EE 00 */
	f = request_of(J1939_PGN_ADDRESS_CLAIM, J1939_ADDR_NULL, J1939_ADDR_GLOBAL);
	frame_is(&f, 0x18EAFFFEu, want, 3);
	assert_true(j1939_request_parse(&f, SA, &r));
	assert_int_equal(r.pgn, J1939_PGN_ADDRESS_CLAIM);
	assert_int_equal(r.requester, J1939_ADDR_NULL);
	assert_true(r.global);
	assert_true(r.to_us);
	assert_true(j1939_request_parse(&f, J1939_ADDR_NULL, &r));
	assert_true(r.to_us);

	f = request_of(J1939_PGN_SOFT_ID, 0x10, SA);
	assert_true(j1939_request_parse(&f, SA, &r));
	assert_int_equal(r.pgn, J1939_PGN_SOFT_ID);
	assert_false(r.global);
	assert_true(r.to_us);
	assert_true(j1939_request_parse(&f, SA + 1, &r));
	assert_false(r.to_us);

	/* Our address unknown: a request to 254 is not ours. */
	f = request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, J1939_ADDR_NULL);
	assert_true(j1939_request_parse(&f, J1939_ADDR_NULL, &r));
	assert_false(r.to_us);

	f = request_of(J1939_PGN_DM1, 0x10, SA);
	f.len = 2;
	assert_false(j1939_request_parse(&f, SA, &r));
	f.len = 3;
	f.extended = false;
	assert_false(j1939_request_parse(&f, SA, &r));
	f.extended = true;
	f.rtr = true;
	assert_false(j1939_request_parse(&f, SA, &r));
	f = claim_of(OUR_NAME, SA);
	assert_false(j1939_request_parse(&f, SA, &r));
}

static void test_nack(void **state)
{
	struct bkd_frame f;
	/* J1939-21 Acknowledgement: control 1 (NACK), group function and
	 * two reserved bytes 0xFF, the requester's address, PGN LE. */
	const uint8_t want[8] = { 0x01, 0xFF, 0xFF, 0xFF, 0x10, 0xE5, 0xFE, 0x00 };

	(void)state;
	j1939_nack_frame(0xFEE5u, 0x10, SA, &f);
	frame_is(&f, 0x18E8FFB0u, want, 8);
}

/* ------------------------------------------------------------ address claim */

static void init_ac(struct j1939_ac *ac, uint64_t name, uint8_t pref, uint8_t lo, uint8_t hi)
{
	char err[128];

	assert_int_equal(j1939_ac_init(ac, name, pref, lo, hi, err, sizeof(err)), 0);
}

/* One tick: the frame sent (if any) into *f, the number returned. */
static unsigned ac_tick(struct j1939_ac *ac, uint64_t t, struct bkd_frame *f,
			struct j1939_ac_note *note)
{
	struct bkd_frame out[J1939_AC_OUT_MAX];
	unsigned n = j1939_ac_on_tick(ac, t, out, note);

	assert_true(n <= J1939_AC_OUT_MAX);
	if (n && f)
		*f = out[0];
	return n;
}

static void ac_frame(struct j1939_ac *ac, uint64_t t, struct bkd_frame f,
		     struct j1939_ac_note *note)
{
	j1939_ac_on_frame(ac, t, &f, note);
}

/* Claimed at T0 and held from T0 + 250 ms. */
static void held_ac(struct j1939_ac *ac, uint64_t name, uint8_t lo, uint8_t hi)
{
	struct j1939_ac_note note;

	init_ac(ac, name, SA, lo, hi);
	assert_int_equal(ac_tick(ac, T0, NULL, NULL), 1);
	assert_int_equal(ac_tick(ac, T0 + 250 * MS, NULL, &note), 0);
	assert_int_equal(note.event, J1939_AC_EV_HELD);
	assert_true(j1939_ac_may_send(ac, T0 + 250 * MS));
}

static void test_ac_init_checks(void **state)
{
	struct j1939_ac ac;
	char err[128];

	(void)state;
	assert_int_equal(j1939_ac_init(&ac, OUR_NAME, 254, 1, 0, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "254"));
	assert_int_equal(j1939_ac_init(&ac, OUR_NAME, SA, 128, 254, err, sizeof(err)), -1);
	assert_int_equal(j1939_ac_init(&ac, OUR_NAME, SA, 255, 255, err, sizeof(err)), -1);
	assert_int_equal(j1939_ac_init(&ac, OUR_NAME, SA, 255, 0, err, sizeof(err)), 0);
	assert_int_equal(j1939_ac_init(&ac, OUR_NAME, SA, 128, 247, err, sizeof(err)), 0);
	assert_int_equal(ac.state, J1939_AC_START);
	assert_int_equal(j1939_ac_address(&ac), J1939_ADDR_NULL); /* nothing claimed yet */
	assert_false(j1939_ac_may_send(&ac, T0));
}

static void test_ac_claim_first_and_wait(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f, other = { .id = 0x18FF1081u, .extended = true, .len = 8 };

	(void)state;
	init_ac(&ac, OUR_NAME, SA, 1, 0);
	assert_false(j1939_ac_may_send(&ac, T0));
	/* frames before the first tick (replay starts with the log's first
	 * frame) send nothing and allow nothing */
	ac_frame(&ac, T0 - 5 * MS, other, &note);
	assert_int_equal(note.event, J1939_AC_EV_NONE);
	assert_false(j1939_ac_may_send(&ac, T0 - 5 * MS));
	assert_int_equal(ac_tick(&ac, T0, &f, &note), 1);
	assert_int_equal(note.event, J1939_AC_EV_CLAIM);
	assert_int_equal(note.address, SA);
	is_claim(&f, OUR_NAME, SA);
	assert_int_equal(ac.state, J1939_AC_CLAIMING);
	/* 0xB0 is in 128-247: nothing else for 250 ms from the tick that
	 * sent the claim */
	assert_false(j1939_ac_may_send(&ac, T0));
	assert_false(j1939_ac_may_send(&ac, T0 + 250 * MS - 1));
	assert_true(j1939_ac_may_send(&ac, T0 + 250 * MS));
	assert_int_equal(ac_tick(&ac, T0 + 100 * MS, NULL, &note), 0);
	assert_int_equal(note.event, J1939_AC_EV_NONE);
	assert_int_equal(ac_tick(&ac, T0 + 250 * MS, NULL, &note), 0);
	assert_int_equal(note.event, J1939_AC_EV_HELD);
	assert_int_equal(ac.state, J1939_AC_HELD);
	assert_int_equal(j1939_ac_address(&ac), SA);
	assert_int_equal(ac_tick(&ac, T0 + 260 * MS, NULL, &note), 0);

	/* Addresses 0-127 and 248-253 need no wait. */
	init_ac(&ac, OUR_NAME, 0x20, 1, 0);
	assert_false(j1939_ac_may_send(&ac, T0));
	ac_tick(&ac, T0, NULL, NULL);
	assert_true(j1939_ac_may_send(&ac, T0));
	init_ac(&ac, OUR_NAME, 248, 1, 0);
	ac_tick(&ac, T0, NULL, NULL);
	assert_true(j1939_ac_may_send(&ac, T0));
	init_ac(&ac, OUR_NAME, 247, 1, 0);
	ac_tick(&ac, T0, NULL, NULL);
	assert_false(j1939_ac_may_send(&ac, T0));
}

static void test_ac_request_answered(void **state)
{
	struct j1939_ac ac;
	struct bkd_frame f;

	(void)state;
	held_ac(&ac, OUR_NAME, 1, 0);
	ac_frame(&ac, T0 + 300 * MS,
		 request_of(J1939_PGN_ADDRESS_CLAIM, J1939_ADDR_NULL, J1939_ADDR_GLOBAL), NULL);
	assert_int_equal(ac_tick(&ac, T0 + 305 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, SA);
	/* a burst of requests between two ticks: one answer */
	for (int i = 0; i < 5; i++)
		ac_frame(&ac, T0 + 306 * MS, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, SA), NULL);
	assert_int_equal(ac_tick(&ac, T0 + 310 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, SA);
	assert_int_equal(ac_tick(&ac, T0 + 315 * MS, &f, NULL), 0);
	/* to someone else, or for another PGN: not the claim's business */
	ac_frame(&ac, T0 + 316 * MS, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, SA + 1), NULL);
	ac_frame(&ac, T0 + 317 * MS, request_of(J1939_PGN_DM1, 0x10, J1939_ADDR_GLOBAL), NULL);
	assert_int_equal(ac_tick(&ac, T0 + 320 * MS, NULL, NULL), 0);
	/* answering does not change the state */
	assert_int_equal(ac.state, J1939_AC_HELD);
	assert_true(j1939_ac_may_send(&ac, T0 + 320 * MS));

	/* a request during the wait is answered, the wait goes on */
	init_ac(&ac, OUR_NAME, SA, 1, 0);
	ac_tick(&ac, T0, NULL, NULL);
	ac_frame(&ac, T0 + 10 * MS, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, J1939_ADDR_GLOBAL),
		 NULL);
	assert_int_equal(ac_tick(&ac, T0 + 20 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, SA);
	assert_false(j1939_ac_may_send(&ac, T0 + 249 * MS));
	assert_true(j1939_ac_may_send(&ac, T0 + 250 * MS));

	/* before the first claim: that claim is the answer */
	init_ac(&ac, OUR_NAME, SA, 1, 0);
	ac_frame(&ac, T0 - 1, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, J1939_ADDR_GLOBAL), NULL);
	assert_int_equal(ac_tick(&ac, T0, &f, NULL), 1);
	assert_int_equal(ac_tick(&ac, T0 + 10 * MS, &f, NULL), 0);
}

static void test_ac_defend(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;

	(void)state;
	held_ac(&ac, OUR_NAME, 1, 0);
	ac_frame(&ac, T0 + 400 * MS, claim_of(LOWER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_DEFENDED);
	assert_true(note.rival == LOWER_PRIO);
	assert_int_equal(note.address, SA);
	assert_true(j1939_ac_may_send(&ac, T0 + 400 * MS));
	assert_int_equal(ac_tick(&ac, T0 + 405 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, SA);
	assert_int_equal(j1939_ac_address(&ac), SA);
	assert_true(j1939_ac_may_send(&ac, T0 + 405 * MS));
	assert_false(ac.taken[SA]);

	/* our own claim, echoed by the bus or in the log: ignored */
	ac_frame(&ac, T0 + 410 * MS, claim_of(OUR_NAME, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_NONE);
	assert_int_equal(ac_tick(&ac, T0 + 415 * MS, NULL, NULL), 0);
	assert_int_equal(ac.state, J1939_AC_HELD);
}

static void test_ac_yield_move(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;
	const uint64_t t = T0 + 500 * MS;

	(void)state;
	held_ac(&ac, OUR_NAME, 0x80, 0x83);
	/* 0x80 is someone else's: noted, nothing sent */
	ac_frame(&ac, t - 10 * MS, claim_of(0x1234, 0x80), &note);
	assert_int_equal(note.event, J1939_AC_EV_NONE);
	assert_true(ac.taken[0x80]);
	assert_int_equal(ac_tick(&ac, t - 5 * MS, NULL, NULL), 0);

	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_MOVED);
	assert_int_equal(note.lost_address, SA);
	assert_int_equal(note.address, 0x81);
	assert_true(note.rival == HIGHER_PRIO);
	/* given up at once: nothing more from 0xB0, nothing yet from 0x81 */
	assert_false(j1939_ac_may_send(&ac, t));
	assert_int_equal(j1939_ac_address(&ac), 0x81);
	assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, &note), 1);
	is_claim(&f, OUR_NAME, 0x81);
	assert_int_equal(note.event, J1939_AC_EV_CLAIM);
	/* a new claim: a new wait, from the tick that sent it */
	assert_false(j1939_ac_may_send(&ac, t + 254 * MS));
	assert_true(j1939_ac_may_send(&ac, t + 255 * MS));

	/* The holder of 0x80 moves to 0x90: 0x80 is free again. */
	ac_frame(&ac, t + 300 * MS, claim_of(0x1234, 0x90), NULL);
	assert_false(ac.taken[0x80]);
	assert_true(ac.taken[0x90]);
	/* A Cannot Claim frees its NAME's addresses. */
	ac_frame(&ac, t + 301 * MS, claim_of(0x1234, J1939_ADDR_NULL), NULL);
	assert_false(ac.taken[0x90]);
	assert_int_equal(ac_tick(&ac, t + 305 * MS, NULL, NULL), 0);
}

static void test_ac_yield_cannot_claim(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;
	const uint64_t name = OUR_NAME & ~(1ull << 63); /* not arbitrary capable */
	const uint64_t t = T0 + 500 * MS;
	/* The delay: the XOR of the NAME's bytes (0x45 ^ 0x23 ^ 0xA1 ^ 0x54
	 * ^ 0x1D ^ 0x81 ^ 0x2A ^ 0x32 = 0x17 = 23) times 0.6 ms. */
	const uint64_t delay = 23 * 600, tr = t + 1000 * MS;

	(void)state;
	held_ac(&ac, name, 0x80, 0x83); /* a range, but not arbitrary capable */
	ac_frame(&ac, t, claim_of(1, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
	assert_int_equal(note.address, J1939_ADDR_NULL);
	assert_int_equal(ac.state, J1939_AC_CANNOT_CLAIM);
	assert_false(j1939_ac_may_send(&ac, t));
	assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, NULL), 1);
	is_claim(&f, name, J1939_ADDR_NULL); /* 0x18EEFFFE */
	assert_int_equal(j1939_ac_address(&ac), J1939_ADDR_NULL);
	assert_false(j1939_ac_may_send(&ac, t + 3600 * 1000 * MS));

	/* a request for the claim: Cannot Claim after the delay, once */
	ac_frame(&ac, tr, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, J1939_ADDR_GLOBAL), NULL);
	assert_int_equal(ac_tick(&ac, tr + delay - 1, NULL, NULL), 0);
	assert_int_equal(ac_tick(&ac, tr + delay, &f, NULL), 1);
	is_claim(&f, name, J1939_ADDR_NULL);
	assert_int_equal(ac_tick(&ac, tr + 1000 * MS, NULL, NULL), 0);
	/* a request to the address we lost is not ours any more */
	ac_frame(&ac, tr + 2000 * MS, request_of(J1939_PGN_ADDRESS_CLAIM, 0x10, SA), NULL);
	assert_int_equal(ac_tick(&ac, tr + 3000 * MS, NULL, NULL), 0);

	/* Arbitrary capable but the range is full: Cannot Claim too. */
	held_ac(&ac, OUR_NAME, 0x80, 0x81);
	ac_frame(&ac, t, claim_of(7, 0x80), NULL);
	ac_frame(&ac, t, claim_of(8, 0x81), NULL);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
	assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, J1939_ADDR_NULL);

	/* No range at all: Cannot Claim. */
	held_ac(&ac, OUR_NAME, 1, 0);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
	assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, J1939_ADDR_NULL);
}

static void test_ac_taken_before_start(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;

	(void)state;
	/* The log's first frame is a higher-priority claim for our preferred
	 * address: the first claim is for the range instead. */
	init_ac(&ac, OUR_NAME, SA, 0x80, 0x80);
	ac_frame(&ac, T0 - 1, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_MOVED);
	assert_int_equal(ac_tick(&ac, T0, &f, NULL), 1);
	is_claim(&f, OUR_NAME, 0x80);
	assert_int_equal(j1939_ac_address(&ac), 0x80);
	/* 128 is in 128-247: the wait applies */
	assert_false(j1939_ac_may_send(&ac, T0));
}

static void test_ac_bus_reset(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;
	const uint64_t t = T0 + 10000 * MS;

	(void)state;
	held_ac(&ac, OUR_NAME, 1, 0);
	j1939_ac_bus_reset(&ac);
	assert_false(j1939_ac_may_send(&ac, t));
	assert_int_equal(ac_tick(&ac, t, &f, &note), 1);
	is_claim(&f, OUR_NAME, SA);
	assert_int_equal(note.event, J1939_AC_EV_CLAIM);
	assert_false(j1939_ac_may_send(&ac, t));
	assert_true(j1939_ac_may_send(&ac, t + 250 * MS));

	/* after Cannot Claim: the preferred address again, the claims seen
	 * forgotten (the bus may have changed while it was away) */
	ac_frame(&ac, t + 300 * MS, claim_of(HIGHER_PRIO, SA), NULL);
	ac_tick(&ac, t + 305 * MS, NULL, NULL);
	assert_int_equal(ac.state, J1939_AC_CANNOT_CLAIM);
	j1939_ac_bus_reset(&ac);
	assert_int_equal(ac_tick(&ac, t + 400 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, SA);
	assert_false(ac.taken[SA]);
	assert_int_equal(j1939_ac_address(&ac), SA);
	assert_false(j1939_ac_may_send(&ac, t + 649 * MS));
	assert_true(j1939_ac_may_send(&ac, t + 650 * MS));
}

/* After Cannot Claim, an address freed (its holder moves, or sends
 * Cannot Claim) is claimed again after the NAME's delay; an address we
 * do not want changes nothing. */
static void test_ac_reclaim(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;
	const uint64_t name = OUR_NAME & ~(1ull << 63), rival = name - 1, t = T0 + 500 * MS;
	const uint64_t delay = 23 * 600; /* test_ac_yield_cannot_claim */

	(void)state;
	for (int how = 0; how < 2; how++) {
		held_ac(&ac, name, 1, 0);
		ac_frame(&ac, t, claim_of(rival, SA), &note);
		assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
		assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, NULL), 1);
		is_claim(&f, name, J1939_ADDR_NULL);
		/* another NAME leaves another address: not ours to take */
		ac_frame(&ac, t + 10 * MS, claim_of(0x4444, 0x33), NULL);
		ac_frame(&ac, t + 11 * MS, claim_of(0x4444, J1939_ADDR_NULL), NULL);
		assert_int_equal(ac_tick(&ac, t + 500 * MS, NULL, NULL), 0);
		/* the rival moves to 0x90, or gives up with a Cannot Claim */
		ac_frame(&ac, t + 1000 * MS, claim_of(rival, how ? J1939_ADDR_NULL : 0x90),
			 &note);
		assert_int_equal(note.event, J1939_AC_EV_NONE);
		assert_int_equal(ac_tick(&ac, t + 1000 * MS + delay - 1, NULL, NULL), 0);
		assert_int_equal(ac_tick(&ac, t + 1000 * MS + delay, &f, &note), 1);
		is_claim(&f, name, SA);
		assert_int_equal(note.event, J1939_AC_EV_CLAIM);
		assert_int_equal(note.address, SA);
		assert_false(j1939_ac_may_send(&ac, t + 1000 * MS + delay + 249 * MS));
		assert_int_equal(ac_tick(&ac, t + 1000 * MS + delay + 250 * MS, NULL, &note), 0);
		assert_int_equal(note.event, J1939_AC_EV_HELD);
	}

	/* freed and taken again before the delay is over: no claim */
	held_ac(&ac, name, 1, 0);
	ac_frame(&ac, t, claim_of(rival, SA), NULL);
	ac_tick(&ac, t + 5 * MS, NULL, NULL);
	ac_frame(&ac, t + 10 * MS, claim_of(rival, 0x90), NULL);
	ac_frame(&ac, t + 11 * MS, claim_of(rival - 1, SA), NULL);
	assert_int_equal(ac_tick(&ac, t + 10 * MS + delay, NULL, NULL), 0);
	assert_int_equal(ac.state, J1939_AC_CANNOT_CLAIM);
	assert_int_equal(ac_tick(&ac, t + 2000 * MS, NULL, NULL), 0);
}

/* A clock step while a re-claim waits moves its delay with the clock:
 * the claim comes the delay after the address was freed, on the new
 * clock, in either direction. */
static void test_ac_reclaim_across_clock_step(void **state)
{
	struct j1939_ac ac;
	struct j1939_diag diag;
	struct bkd_frame f;
	const uint64_t name = OUR_NAME & ~(1ull << 63), rival = name - 1, t = T0 + 500 * MS;
	const uint64_t delay = 23 * 600; /* test_ac_yield_cannot_claim */
	const int64_t steps[2] = { -50000 * (int64_t)MS, 50000 * (int64_t)MS };

	(void)state;
	memset(&diag, 0, sizeof(diag));
	for (int i = 0; i < 2; i++) {
		const uint64_t freed = t + 1000 * MS, to = (uint64_t)((int64_t)freed + steps[i]);

		held_ac(&ac, name, 1, 0);
		ac_frame(&ac, t, claim_of(rival, SA), NULL);
		ac_tick(&ac, t + 5 * MS, NULL, NULL);
		ac_frame(&ac, freed, claim_of(rival, 0x90), NULL);
		j1939_clock_step(&ac, &diag, freed, to);
		assert_int_equal(ac_tick(&ac, to + delay - 1, NULL, NULL), 0);
		assert_int_equal(ac_tick(&ac, to + delay, &f, NULL), 1);
		is_claim(&f, name, SA);
	}
}

/* With a range, an address held by a lower-priority NAME is contested
 * (J1939-81) when nothing is free; after Cannot Claim, one freed in the
 * range, or taken by a lower-priority NAME, is claimed. */
static void test_ac_range_contest(void **state)
{
	struct j1939_ac ac;
	struct j1939_ac_note note;
	struct bkd_frame f;
	const uint64_t t = T0 + 500 * MS;
	/* OUR_NAME's bytes XOR to 0x97 = 151 (bit 63 set: 0xB2 for 0x32) */
	const uint64_t delay = 151 * 600;

	(void)state;
	held_ac(&ac, OUR_NAME, 0x80, 0x81);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO - 5, 0x80), NULL);
	ac_frame(&ac, t, claim_of(LOWER_PRIO, 0x81), NULL);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_MOVED);
	assert_int_equal(note.address, 0x81);
	assert_false(ac.taken[0x81]); /* its holder must yield: no longer its */
	assert_int_equal(ac_tick(&ac, t + 5 * MS, &f, NULL), 1);
	is_claim(&f, OUR_NAME, 0x81);
	/* the lower-priority holder answers with its claim: we defend */
	ac_frame(&ac, t + 6 * MS, claim_of(LOWER_PRIO, 0x81), &note);
	assert_int_equal(note.event, J1939_AC_EV_DEFENDED);

	/* every address of the range held by higher priorities */
	held_ac(&ac, OUR_NAME, 0x80, 0x81);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO - 5, 0x80), NULL);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO - 6, 0x81), NULL);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
	ac_tick(&ac, t + 5 * MS, NULL, NULL);
	/* 0x81's holder moves out and a lower priority takes 0x81 */
	ac_frame(&ac, t + 100 * MS, claim_of(HIGHER_PRIO - 6, 0x20), NULL);
	ac_frame(&ac, t + 100 * MS, claim_of(LOWER_PRIO, 0x81), NULL);
	assert_int_equal(ac_tick(&ac, t + 100 * MS + delay - 1, NULL, NULL), 0);
	assert_int_equal(ac_tick(&ac, t + 100 * MS + delay, &f, &note), 1);
	is_claim(&f, OUR_NAME, 0x81);
	assert_int_equal(note.address, 0x81);

	/* a lower priority alone takes an address of the range */
	held_ac(&ac, OUR_NAME, 0x80, 0x80);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO - 5, 0x80), NULL);
	ac_frame(&ac, t, claim_of(HIGHER_PRIO, SA), &note);
	assert_int_equal(note.event, J1939_AC_EV_CANNOT_CLAIM);
	ac_tick(&ac, t + 5 * MS, NULL, NULL);
	ac_frame(&ac, t + 50 * MS, claim_of(HIGHER_PRIO - 5, 0x10), NULL); /* 0x80 free */
	ac_frame(&ac, t + 51 * MS, claim_of(LOWER_PRIO, 0x80), NULL);     /* and taken */
	assert_int_equal(ac_tick(&ac, t + 50 * MS + delay, &f, NULL), 1);
	is_claim(&f, OUR_NAME, 0x80);
}

/* The table of the claims seen against a plain model (for each address
 * its NAME; a NAME at one address at most) on a seeded storm of claims
 * and Cannot Claims from a few hundred NAMEs at random addresses. */
static void test_ac_claims_table(void **state)
{
	static struct j1939_ac ac;
	uint64_t model[J1939_ADDR_MAX + 1] = { 0 }; /* 0: free */
	uint64_t names[400], x = 12345;

	(void)state;
	init_ac(&ac, OUR_NAME, SA, 1, 0);
	for (unsigned i = 0; i < 400; i++) {
		x = x * 6364136223846793005ull + 1442695040888963407ull;
		/* a few share their top bits: long probe chains */
		names[i] = i < 40 ? (0x123ull << 52) | i : (x | 1) >> 1;
	}
	for (unsigned step = 0; step < 100000; step++) {
		uint64_t name;
		uint8_t sa;

		x = x * 6364136223846793005ull + 1442695040888963407ull;
		name = names[(x >> 33) % 400];
		sa = (x >> 20) % 16 == 0 ? J1939_ADDR_NULL : (uint8_t)((x >> 40) % 0xB0);
		ac_frame(&ac, T0, claim_of(name, sa), NULL);
		for (unsigned a = 0; a <= J1939_ADDR_MAX; a++)
			if (model[a] == name && a != sa)
				model[a] = 0;
		if (sa <= J1939_ADDR_MAX)
			model[sa] = name;
		if (step % 997 == 0 || step > 99000)
			for (unsigned a = 0; a <= J1939_ADDR_MAX; a++) {
				assert_int_equal(ac.taken[a], model[a] != 0);
				if (model[a])
					assert_true(ac.owner[a] == model[a]);
			}
	}
}

/* ------------------------------------------------------------ DM1, BAM */

/* SPN 520192 = 0x7F000: bytes 0x00, 0xF0, and its bits 16-18 (7) in the
 * top 3 bits of the third byte over FMI 9: 7 << 5 | 9 = 0xE9; then CM 0
 * and OC 1. Amber lamp on: bits 4-3 of byte 1 = 01 -> 0x04; flash byte:
 * every lamp 11 (do not flash) = 0xFF; bytes 7-8 unused = 0xFF. */
static const uint8_t DM1_STALE_BOOM[8] = { 0x04, 0xFF, 0x00, 0xF0, 0xE9, 0x01, 0xFF, 0xFF };
/* No code: lamps off, SPN 0, FMI 0, OC 0. */
static const uint8_t DM1_NONE[8] = { 0x00, 0xFF, 0x00, 0x00, 0x00, 0x00, 0xFF, 0xFF };

static void test_dm1_single_frame(void **state)
{
	struct j1939_lamps lamps;
	struct j1939_dtc d;
	uint8_t buf[16];

	(void)state;
	assert_true(j1939_fault_dtc(J1939_FAULT_STALE, 0, &d));
	assert_int_equal(d.spn, 520192);
	assert_int_equal(d.fmi, 9);
	d.oc = 1;
	j1939_lamps_for(1, &lamps);
	assert_int_equal(j1939_dm_payload(&lamps, &d, 1, buf, sizeof(buf)), 8);
	assert_memory_equal(buf, DM1_STALE_BOOM, 8);
	j1939_lamps_for(0, &lamps);
	assert_int_equal(j1939_dm_payload(&lamps, NULL, 0, buf, sizeof(buf)), 8);
	assert_memory_equal(buf, DM1_NONE, 8);
	assert_int_equal(j1939_dm_payload(&lamps, NULL, 0, buf, 7), 0);

	/* every lamp: MIL 8-7, red stop 6-5, amber 4-3, protect 2-1 */
	lamps = (struct j1939_lamps){ .mil = 1, .red_stop = 0, .amber = 1, .protect = 1 };
	assert_int_equal(j1939_dm_payload(&lamps, NULL, 0, buf, sizeof(buf)), 8);
	assert_int_equal(buf[0], 0x45);
}

static void test_fault_table(void **state)
{
	struct j1939_dtc d;

	(void)state;
	assert_true(j1939_fault_dtc(J1939_FAULT_SENSOR, 2, &d));
	assert_int_equal(d.spn, 520194);
	assert_int_equal(d.fmi, 12);
	assert_true(j1939_fault_dtc(J1939_FAULT_OUT_OF_RANGE, 3, &d));
	assert_int_equal(d.spn, 520195);
	assert_int_equal(d.fmi, 2);
	assert_true(j1939_fault_dtc(J1939_FAULT_BAD_FRAME, 1, &d));
	assert_int_equal(d.fmi, 19);
	assert_true(j1939_fault_dtc(J1939_FAULT_TRACKING_LOST, 99, &d));
	assert_int_equal(d.spn, 520200);
	assert_int_equal(d.fmi, 31);
	assert_true(j1939_fault_dtc(J1939_FAULT_NOT_CALIBRATED, 0, &d));
	assert_int_equal(d.fmi, 13);
	assert_false(j1939_fault_dtc(J1939_FAULT_STALE, J1939_SENSORS, &d));
	assert_false(j1939_fault_dtc(J1939_FAULT_COUNT, 0, &d));
	for (int f = 0; f < J1939_FAULT_COUNT; f++)
		for (unsigned s = 0; s < J1939_SENSORS; s++)
			if (j1939_fault_dtc((enum j1939_fault)f, s, &d))
				assert_true(d.spn >= J1939_SPN_PROPRIETARY_LO &&
					    d.spn <= J1939_SPN_PROPRIETARY_HI);
}

static void test_dm1_bam(void **state)
{
	struct j1939_lamps lamps;
	struct j1939_dtc d[2];
	struct j1939_bam bam = { 0 };
	struct bkd_frame f;
	uint8_t buf[32];
	size_t len;
	/* Two codes: 2 + 2 * 4 = 10 bytes. The second, SPN 520200 = 0x7F008
	 * FMI 31 OC 3: 0x08, 0xF0, 7 << 5 | 31 = 0xFF, 0x03. */
	const uint8_t payload[10] = { 0x04, 0xFF, 0x00, 0xF0, 0xE9, 0x01,
				      0x08, 0xF0, 0xFF, 0x03 };
	/* TP.CM BAM (J1939-21): control 32, size 10 LE, 2 packets, 0xFF,
	 * PGN 65226 = 0x00FECA LE; priority 7 to global: 0x1CECFF<SA>. */
	const uint8_t cm[8] = { 0x20, 0x0A, 0x00, 0x02, 0xFF, 0xCA, 0xFE, 0x00 };
	/* TP.DT: sequence number, 7 bytes, the last packet padded 0xFF. */
	const uint8_t dt1[8] = { 0x01, 0x04, 0xFF, 0x00, 0xF0, 0xE9, 0x01, 0x08 };
	const uint8_t dt2[8] = { 0x02, 0xF0, 0xFF, 0x03, 0xFF, 0xFF, 0xFF, 0xFF };

	(void)state;
	j1939_fault_dtc(J1939_FAULT_STALE, 0, &d[0]);
	d[0].oc = 1;
	j1939_fault_dtc(J1939_FAULT_TRACKING_LOST, 0, &d[1]);
	d[1].oc = 3;
	j1939_lamps_for(2, &lamps);
	len = j1939_dm_payload(&lamps, d, 2, buf, sizeof(buf));
	assert_int_equal(len, 10);
	assert_memory_equal(buf, payload, 10);

	assert_int_equal(j1939_bam_start(&bam, T0, J1939_PGN_DM1, SA, buf, len), 0);
	assert_int_equal(j1939_bam_start(&bam, T0, J1939_PGN_DM1, SA, buf, len), -1);
	assert_true(j1939_bam_poll(&bam, T0, &f));
	frame_is(&f, 0x1CECFFB0u, cm, 8);
	assert_false(j1939_bam_poll(&bam, T0 + 50 * MS - 1, &f));
	/* late by 10 ms: the next gap counts from the late packet */
	assert_true(j1939_bam_poll(&bam, T0 + 60 * MS, &f));
	frame_is(&f, 0x1CEBFFB0u, dt1, 8);
	assert_false(j1939_bam_poll(&bam, T0 + 100 * MS, &f));
	assert_true(bam.busy);
	assert_true(j1939_bam_poll(&bam, T0 + 110 * MS, &f));
	frame_is(&f, 0x1CEBFFB0u, dt2, 8);
	assert_false(bam.busy);
	assert_false(j1939_bam_poll(&bam, T0 + 1000 * MS, &f));

	/* bounds: a single-frame message is not a BAM; too long is refused */
	assert_int_equal(j1939_bam_start(&bam, T0, J1939_PGN_DM1, SA, buf, 8), -1);
	assert_int_equal(j1939_bam_start(&bam, T0, J1939_PGN_DM1, SA, buf, J1939_TP_MAX + 1), -1);
}

/* ------------------------------------------------------------ diagnostics */

static void init_diag(struct j1939_diag *d)
{
	const char *soft[] = { "bucketd", "1.2.0" };
	const struct j1939_ecu_id ecu = { "P1", "S2", "", "T", NULL };
	char err[128];

	assert_int_equal(j1939_diag_init(d, soft, 2, &ecu, err, sizeof(err)), 0);
}

static struct j1939_dtc dtc(enum j1939_fault f, unsigned s)
{
	struct j1939_dtc d;

	assert_true(j1939_fault_dtc(f, s, &d));
	return d;
}

/* Runs a tick with the address ours; returns the number of frames sent
 * and copies the first. */
static unsigned tick(struct j1939_diag *d, uint64_t t, struct bkd_frame *first)
{
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	unsigned n = j1939_diag_on_tick(d, t, true, SA, out);

	if (n && first)
		*first = out[0];
	return n;
}

static void test_dm1_cadence(void **state)
{
	struct j1939_diag d;
	struct j1939_dtc a = dtc(J1939_FAULT_STALE, 0);
	struct bkd_frame f;

	(void)state;
	init_diag(&d);
	assert_int_equal(tick(&d, T0, NULL), 0); /* nothing active: silent */
	assert_true(j1939_diag_set_active(&d, &a, 1));
	assert_false(j1939_diag_set_active(&d, &a, 1));
	/* on change: at once */
	assert_int_equal(tick(&d, T0 + 10 * MS, &f), 1);
	frame_is(&f, 0x18FECAB0u, DM1_STALE_BOOM, 8);
	/* then 1 Hz while active */
	assert_int_equal(tick(&d, T0 + 500 * MS, NULL), 0);
	assert_int_equal(tick(&d, T0 + 1010 * MS - 1, NULL), 0);
	assert_int_equal(tick(&d, T0 + 1010 * MS, &f), 1);
	frame_is(&f, 0x18FECAB0u, DM1_STALE_BOOM, 8);
	assert_int_equal(tick(&d, T0 + 2010 * MS, NULL), 1);
	/* cleared: one DM1 without codes, then silence */
	assert_true(j1939_diag_set_active(&d, NULL, 0));
	assert_int_equal(tick(&d, T0 + 2500 * MS, &f), 1);
	frame_is(&f, 0x18FECAB0u, DM1_NONE, 8);
	assert_int_equal(tick(&d, T0 + 3500 * MS, NULL), 0);
	assert_int_equal(tick(&d, T0 + 9500 * MS, NULL), 0);

	/* not ours to send: nothing, and the DM1 waits */
	assert_true(j1939_diag_set_active(&d, &a, 1));
	{
		struct bkd_frame out[J1939_DIAG_OUT_MAX];

		assert_int_equal(j1939_diag_on_tick(&d, T0 + 9600 * MS, false, SA, out), 0);
	}
	assert_int_equal(tick(&d, T0 + 9700 * MS, &f), 1);
	/* the second activation counts: OC 2 */
	assert_int_equal(f.data[5], 2);
}

static void test_dm1_change_limit(void **state)
{
	struct j1939_diag d;
	struct j1939_dtc a = dtc(J1939_FAULT_STALE, 0), ab[2];
	struct bkd_frame f;

	(void)state;
	init_diag(&d);
	j1939_diag_set_active(&d, &a, 1);
	assert_int_equal(tick(&d, T0, NULL), 1);
	/* a flapping code: its clearing 200 ms later waits for its second */
	j1939_diag_set_active(&d, NULL, 0);
	assert_int_equal(tick(&d, T0 + 200 * MS, NULL), 0);
	assert_int_equal(tick(&d, T0 + 999 * MS, NULL), 0);
	assert_int_equal(tick(&d, T0 + 1000 * MS, &f), 1);
	frame_is(&f, 0x18FECAB0u, DM1_NONE, 8);

	/* a new code is reported at once even while another is held back */
	j1939_diag_set_active(&d, &a, 1);
	assert_int_equal(tick(&d, T0 + 1100 * MS, NULL), 0); /* a: limited */
	ab[0] = a;
	ab[1] = dtc(J1939_FAULT_TRACKING_LOST, 0);
	j1939_diag_set_active(&d, ab, 2);
	assert_int_equal(tick(&d, T0 + 1200 * MS, &f), 1);
	/* two codes: a BAM, its TP.CM first */
	assert_int_equal(f.id, 0x1CECFFB0u);
	assert_int_equal(f.data[1], 10);
}

/* A request frame to the diagnostics (parsed with our address SA), then
 * the tick at t that answers it: the frames of that tick. */
static unsigned ask(struct j1939_diag *d, uint64_t t, struct bkd_frame req,
		    struct bkd_frame out[J1939_DIAG_OUT_MAX])
{
	struct j1939_request r;

	assert_true(j1939_request_parse(&req, SA, &r));
	j1939_diag_on_request(d, &r);
	return j1939_diag_on_tick(d, t, true, SA, out);
}

static void test_dm2_after_clear(void **state)
{
	struct j1939_diag d;
	struct j1939_dtc a = dtc(J1939_FAULT_STALE, 0), prev[4];
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	const struct bkd_frame dm2_req = request_of(J1939_PGN_DM2, 0x10, J1939_ADDR_GLOBAL);
	/* DM2 has DM1's layout: boom stale, OC 1, lamps off now. */
	const uint8_t dm2[8] = { 0x00, 0xFF, 0x00, 0xF0, 0xE9, 0x01, 0xFF, 0xFF };

	(void)state;
	init_diag(&d);
	assert_int_equal(ask(&d, T0, dm2_req, out), 1);
	frame_is(&out[0], 0x18FECBB0u, DM1_NONE, 8);

	j1939_diag_set_active(&d, &a, 1);
	assert_int_equal(j1939_diag_previous(&d, prev, 4), 0);
	assert_int_equal(tick(&d, T0 + 10 * MS, NULL), 1); /* its DM1 */
	j1939_diag_set_active(&d, NULL, 0);
	assert_int_equal(j1939_diag_previous(&d, prev, 4), 1);
	assert_int_equal(prev[0].oc, 1);
	/* (the DM1 reporting the clearing waits for the code's second) */
	assert_int_equal(ask(&d, T0 + 20 * MS, dm2_req, out), 1);
	frame_is(&out[0], 0x18FECBB0u, dm2, 8);

	/* active again: OC 2, and no longer previously active */
	j1939_diag_set_active(&d, &a, 1);
	assert_int_equal(j1939_diag_active(&d, prev, 4), 1);
	assert_int_equal(prev[0].oc, 2);
	assert_int_equal(j1939_diag_previous(&d, prev, 4), 0);

	/* a DM1 request is answered with the DM1 (the due one, so one frame) */
	assert_int_equal(ask(&d, T0 + 2000 * MS, request_of(J1939_PGN_DM1, 0x10, SA), out), 1);
	assert_int_equal(out[0].id, 0x18FECAB0u);
	assert_int_equal(out[0].data[5], 2);
	assert_int_equal(ask(&d, T0 + 2010 * MS, request_of(J1939_PGN_DM1, 0x10, SA), out), 1);
	assert_int_equal(out[0].id, 0x18FECAB0u);
}

static void test_identification(void **state)
{
	struct j1939_diag d;
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	uint8_t buf[32];
	const char *one[] = { "v1" };
	const char *bad[] = { "a*b" };
	const struct j1939_ecu_id ecu = { "P1", "S2", "", "T", NULL };
	char err[128];
	/* 2 fields, each followed by '*' */
	const uint8_t soft[15] = { 2, 'b', 'u', 'c', 'k', 'e', 't', 'd', '*',
				   '1', '.', '2', '.', '0', '*' };
	const uint8_t soft_one[8] = { 1, 'v', '1', '*', 0xFF, 0xFF, 0xFF, 0xFF };
	/* part*serial*location*type*manufacturer* (NULL and "" are empty) */
	const uint8_t ecu_bytes[] = "P1*S2**T**";
	const struct bkd_frame soft_req = request_of(J1939_PGN_SOFT_ID, 0x10, J1939_ADDR_GLOBAL);
	struct j1939_request r;

	(void)state;
	assert_int_equal(j1939_soft_id_payload(one, 1, buf, sizeof(buf)), 4);
	assert_int_equal(j1939_ecu_id_payload(&ecu, buf, sizeof(buf)), 10);
	assert_memory_equal(buf, ecu_bytes, 10);
	assert_int_equal(j1939_soft_id_payload(bad, 1, buf, sizeof(buf)), 0);
	assert_int_equal(j1939_soft_id_payload(one, 1, buf, 3), 0);
	assert_int_equal(j1939_diag_init(&d, bad, 1, &ecu, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "software"));

	/* single frame */
	assert_int_equal(j1939_diag_init(&d, one, 1, &ecu, err, sizeof(err)), 0);
	assert_int_equal(ask(&d, T0, soft_req, out), 1);
	frame_is(&out[0], 0x18FEDAB0u, soft_one, 8);
	assert_int_equal(tick(&d, T0 + 10 * MS, NULL), 0); /* answered once */

	/* 15 bytes: a BAM; a second long answer waits for the first */
	init_diag(&d);
	assert_int_equal(ask(&d, T0, soft_req, out), 1);
	assert_int_equal(out[0].id, 0x1CECFFB0u);
	assert_int_equal(out[0].data[1], 15);
	assert_int_equal(out[0].data[3], 3);
	assert_int_equal(ask(&d, T0 + 10 * MS, request_of(J1939_PGN_ECU_ID, 0x10, SA), out), 0);
	assert_int_equal(tick(&d, T0 + 50 * MS, out), 1);
	assert_memory_equal(out[0].data + 1, soft, 7);
	assert_int_equal(tick(&d, T0 + 100 * MS, out), 1);
	assert_memory_equal(out[0].data + 1, soft + 7, 7);
	assert_int_equal(j1939_diag_on_tick(&d, T0 + 150 * MS, true, SA, out), 2);
	assert_int_equal(out[0].data[0], 3);
	assert_int_equal(out[0].data[1], soft[14]);
	assert_int_equal(out[0].data[2], 0xFF);
	/* the ECU identification's TP.CM right after: PGN 64965 = 0xFDC5 */
	assert_int_equal(out[1].id, 0x1CECFFB0u);
	assert_int_equal(out[1].data[1], 10);
	assert_int_equal(out[1].data[5], 0xC5);
	assert_int_equal(out[1].data[6], 0xFD);

	/* losing the address abandons the broadcast and the queue */
	assert_true(j1939_request_parse(&soft_req, SA, &r));
	j1939_diag_on_request(&d, &r);
	assert_int_equal(j1939_diag_on_tick(&d, T0 + 200 * MS, false, SA, out), 0);
	assert_false(d.bam.busy);
	assert_int_equal(tick(&d, T0 + 300 * MS, NULL), 0);

	/* an unknown PGN: NACK when asked alone, silence when asked all */
	assert_int_equal(ask(&d, T0 + 400 * MS, request_of(0xFEE5u, 0x10, SA), out), 1);
	assert_int_equal(out[0].id, 0x18E8FFB0u);
	assert_int_equal(ask(&d, T0 + 410 * MS, request_of(0xFEE5u, 0x10, J1939_ADDR_GLOBAL), out),
			 0);
	/* to another ECU: nothing */
	assert_int_equal(ask(&d, T0 + 420 * MS, request_of(J1939_PGN_SOFT_ID, 0x10, 0x33), out), 0);
	/* a burst of the same request: one answer */
	assert_true(j1939_request_parse(&soft_req, SA, &r));
	for (int i = 0; i < 20; i++)
		j1939_diag_on_request(&d, &r);
	assert_int_equal(tick(&d, T0 + 500 * MS, out), 1);
	assert_int_equal(out[0].id, 0x1CECFFB0u);
	for (uint64_t ms = 550; ms <= 700; ms += 50)
		assert_int_equal(tick(&d, T0 + ms * MS, NULL), ms <= 650 ? 1 : 0);
	assert_false(d.bam.busy);
	assert_int_equal(tick(&d, T0 + 1000 * MS, NULL), 0);
}

/* Requests do not starve each other: 8 requesters ask the ECU
 * identification (a BAM) at 10 Hz each and one the DM2 (one frame) at
 * 1 Hz, ticks at 200 Hz for 58 s: every DM2 request is answered at the
 * next tick, every ECU identification request by a BAM started after it
 * within a second, and no requester gets a second BAM while its first
 * is in progress. */
static void test_requests_not_starved(void **state)
{
	static struct j1939_diag d;
	const char *soft[] = { "bucketd" };
	const struct j1939_ecu_id ecu = { "PART-0123456789", "0123456789ABCDEF", "excavator-7",
					  "bucketd", "site" };
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	uint64_t asked[8] = { 0 }, bam_start = 0;
	bool waiting[8] = { false };
	unsigned dm2_asked = 0, dm2_answered = 0, bams = 0;
	char err[128];

	(void)state;
	assert_int_equal(j1939_diag_init(&d, soft, 1, &ecu, err, sizeof(err)), 0);
	assert_true(d.ecu_id_len > 8);
	for (uint64_t ms5 = 0; ms5 < 58 * 200; ms5++) {
		const uint64_t t = T0 + ms5 * 5 * MS;
		bool dm2_now = ms5 % 200 == 37;
		unsigned n;
		struct j1939_request r;
		struct bkd_frame q;

		for (unsigned k = 0; k < 8; k++)
			if (ms5 % 20 == 2 * k + 1) { /* 100 ms apart, staggered */
				q = request_of(J1939_PGN_ECU_ID, (uint8_t)(0x10 + k), k % 2 ? SA : 0xFF);
				assert_true(j1939_request_parse(&q, SA, &r));
				j1939_diag_on_request(&d, &r);
				if (!waiting[k])
					asked[k] = t;
				waiting[k] = true;
			}
		if (dm2_now) {
			q = request_of(J1939_PGN_DM2, 0x40, SA);
			assert_true(j1939_request_parse(&q, SA, &r));
			j1939_diag_on_request(&d, &r);
			dm2_asked++;
		}
		n = j1939_diag_on_tick(&d, t, true, SA, out);
		for (unsigned i = 0; i < n; i++) {
			if (out[i].id == 0x18FECBB0u && dm2_now)
				dm2_answered++;
			if (out[i].id == 0x1CECFFB0u && out[i].data[5] == 0xC5) {
				/* an ECU identification BAM: none overlaps, each
				 * serves every requester waiting */
				assert_true(bams == 0 || t >= bam_start + 50 * MS);
				bam_start = t;
				bams++;
				for (unsigned k = 0; k < 8; k++)
					if (waiting[k]) {
						assert_true(t - asked[k] < 1000 * MS);
						waiting[k] = false;
					}
			}
		}
	}
	assert_int_equal(dm2_asked, 58);
	assert_int_equal(dm2_answered, dm2_asked);
	assert_true(bams > 58);
	assert_int_equal(d.req_dropped, 0);
}

/* A requester asking again while its answer's BAM runs gets no second
 * BAM; another requester asking then gets one after it. NACKs beyond
 * the queue are counted. */
static void test_request_bam_once(void **state)
{
	struct j1939_diag d;
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	struct j1939_request r;
	unsigned starts = 0;

	(void)state;
	init_diag(&d); /* the software identification: 15 bytes, 3 packets */
	assert_int_equal(ask(&d, T0, request_of(J1939_PGN_SOFT_ID, 0x10, SA), out), 1);
	for (uint64_t ms = 5; ms <= 400; ms += 5) {
		if (ms == 20 || ms == 60) {
			struct bkd_frame q = request_of(J1939_PGN_SOFT_ID, 0x10, SA);

			assert_true(j1939_request_parse(&q, SA, &r));
			j1939_diag_on_request(&d, &r);
		}
		if (ms == 100) {
			struct bkd_frame q = request_of(J1939_PGN_SOFT_ID, 0x11, SA);

			assert_true(j1939_request_parse(&q, SA, &r));
			j1939_diag_on_request(&d, &r);
		}
		for (unsigned i = 0, n = j1939_diag_on_tick(&d, T0 + ms * MS, true, SA, out); i < n;
		     i++)
			starts += out[i].id == 0x1CECFFB0u;
	}
	/* 0x11's, after the first; 0x10 asked twice more for nothing */
	assert_int_equal(starts, 1);

	init_diag(&d);
	for (unsigned i = 0; i < J1939_REQ_QUEUE + 3; i++) {
		struct bkd_frame q = request_of(0xFEE5u, (uint8_t)i, SA);

		assert_true(j1939_request_parse(&q, SA, &r));
		j1939_diag_on_request(&d, &r);
	}
	assert_int_equal(d.req_dropped, 3);
	assert_int_equal(tick(&d, T0, out), J1939_DIAG_OUT_MAX); /* NACKs, as many as fit */
	assert_int_equal(out[0].id, 0x18E8FFB0u);
	assert_int_equal(tick(&d, T0 + 5 * MS, out), J1939_DIAG_OUT_MAX);
	assert_int_equal(tick(&d, T0 + 10 * MS, out), 0);
	/* the address lost: the requests owed are dropped and counted */
	{
		struct bkd_frame q = request_of(J1939_PGN_DM2, 0x10, SA);

		assert_true(j1939_request_parse(&q, SA, &r));
		j1939_diag_on_request(&d, &r);
	}
	assert_int_equal(j1939_diag_on_tick(&d, T0 + 20 * MS, false, SA, out), 0);
	assert_int_equal(d.req_dropped, 4);
	assert_int_equal(tick(&d, T0 + 25 * MS, out), 0);
}

static void test_bam_not_from_old_address(void **state)
{
	struct j1939_diag d;
	struct j1939_dtc ab[2] = { dtc(J1939_FAULT_STALE, 0), dtc(J1939_FAULT_TRACKING_LOST, 0) };
	struct bkd_frame out[J1939_DIAG_OUT_MAX];
	unsigned n;

	(void)state;
	/* A DM1 BAM from 0x20; the address moves to 0x10 (both outside
	 * 128-247, so may_send never drops): the old session must not go
	 * on from the new address, a new DM1 starts from it. */
	init_diag(&d);
	j1939_diag_set_active(&d, ab, 2);
	assert_int_equal(j1939_diag_on_tick(&d, T0, true, 0x20, out), 1);
	assert_int_equal(out[0].id, 0x1CECFF20u);
	n = j1939_diag_on_tick(&d, T0 + 1000 * MS, true, 0x10, out);
	assert_int_equal(n, 1);
	assert_int_equal(out[0].id, 0x1CECFF10u); /* a new TP.CM, no TP.DT 1 */
	assert_int_equal(out[0].data[0], J1939_TP_CTRL_BAM);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_name_layout),
		cmocka_unit_test(test_identifiers),
		cmocka_unit_test(test_request_parse),
		cmocka_unit_test(test_nack),
		cmocka_unit_test(test_ac_init_checks),
		cmocka_unit_test(test_ac_claim_first_and_wait),
		cmocka_unit_test(test_ac_request_answered),
		cmocka_unit_test(test_ac_defend),
		cmocka_unit_test(test_ac_yield_move),
		cmocka_unit_test(test_ac_yield_cannot_claim),
		cmocka_unit_test(test_ac_taken_before_start),
		cmocka_unit_test(test_ac_bus_reset),
		cmocka_unit_test(test_ac_reclaim),
		cmocka_unit_test(test_ac_reclaim_across_clock_step),
		cmocka_unit_test(test_ac_range_contest),
		cmocka_unit_test(test_ac_claims_table),
		cmocka_unit_test(test_dm1_single_frame),
		cmocka_unit_test(test_fault_table),
		cmocka_unit_test(test_dm1_bam),
		cmocka_unit_test(test_dm1_cadence),
		cmocka_unit_test(test_dm1_change_limit),
		cmocka_unit_test(test_dm2_after_clear),
		cmocka_unit_test(test_identification),
		cmocka_unit_test(test_bam_not_from_old_address),
		cmocka_unit_test(test_requests_not_starved),
		cmocka_unit_test(test_request_bam_once),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
