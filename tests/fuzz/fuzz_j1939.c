// SPDX-License-Identifier: MIT
/*
 * fuzz_j1939.c - the address claim state machine and the diagnostics
 * (j1939.h) driven as the engine will drive them, by random frame and time
 * sequences.
 *
 * Input: 4 bytes of setup (preferred address, range low, range high, bit 0
 * of the fourth: the NAME is arbitrary address capable), then records of
 * 14 bytes: op, time step (2 bytes LE, in 100 us: time never goes back),
 * a, b, c, and 8 bytes x. op % 7:
 *   0 tick: address claim, then diagnostics with may_send
 *   1 a claim from another NAME for address a: ours + (int8_t)b (so
 *     equal, just above and just below ours), or x when c is odd
 *   2 a Request (PGN 59904) for the address claim from b to a
 *   3 bus reset
 *   4 a raw frame: identifier x[0..3], flags a (extended, error, rtr),
 *     length b % 9, data x (with c odd: a PGN of ours in the identifier)
 *   5 diagnostics: the active codes are the bits of x[0..2] over the table
 *   6 a Request for a diagnostics PGN (b % 5 picks it) from 0x10 to a
 *
 * Properties: the address claim only sends claims, on ticks, with our
 * NAME, from the address it then claims (or 254 after Cannot Claim), at
 * most one a tick; the
 * address is the preferred one, one of the range (arbitrary capable NAME
 * only) or none; nothing but claims goes out unless may_send, and
 * may_send only when the address was claimed long enough ago (250 ms for
 * 128-247) and no higher-priority NAME claimed it since; diagnostics
 * frames carry the address they were sent from, BAM packets keep their
 * 50 ms gaps and sequence; NAME and identifiers pack back to themselves;
 * every address the claim procedure counts as taken was last claimed by
 * the NAME it names, and its table by NAME holds each taken address once
 * and nothing else.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/j1939.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define REC 14u

/* The harness's own view of the bus: who claimed what, in order. */
struct model {
	bool claimed[256];
	uint64_t name[256];
	uint64_t seq[256];
	uint64_t now_seq;
	/* our latest claim of the address we hold: its time and order */
	uint8_t our_sa;
	uint64_t our_t, our_seq;
	/* BAM pacing */
	bool tp_open;
	uint8_t tp_sa, tp_next, tp_packets;
	uint64_t tp_last_t;
};

static bool in_range(const struct j1939_ac *ac, uint8_t a)
{
	return (ac->name >> 63) && ac->range_lo <= ac->range_hi && a >= ac->range_lo &&
	       a <= ac->range_hi;
}

/* After a call: frames are the tick's (n = 0 after a frame); restart: a
 * claim sent now starts a new wait even from the same address (start,
 * bus reset). */
static void check_ac(const struct j1939_ac *ac, struct model *m, uint64_t t,
		     const struct bkd_frame *out, unsigned n, bool *restart)
{
	uint64_t name;
	uint8_t sa, addr = j1939_ac_address(ac);

	FUZZ_CHECK(n <= J1939_AC_OUT_MAX, "%u frames", n);
	for (unsigned i = 0; i < n; i++) {
		FUZZ_CHECK(j1939_claim_parse(&out[i], &name, &sa),
			   "the address claim sent a frame that is not a claim: 0x%08x",
			   (unsigned)out[i].id);
		FUZZ_CHECK(name == ac->name, "a claim with another NAME");
		FUZZ_CHECK((out[i].id >> 26) == J1939_PRIO_DEFAULT, "claim priority");
		FUZZ_CHECK(sa == addr || (sa == J1939_ADDR_NULL && ac->state == J1939_AC_CANNOT_CLAIM),
			   "claim from 0x%02x, address 0x%02x, state %s", sa, addr,
			   j1939_ac_state_name(ac->state));
		if (sa != J1939_ADDR_NULL && (*restart || sa != m->our_sa)) {
			m->our_sa = sa;
			m->our_t = t;
			m->our_seq = ++m->now_seq;
			*restart = false;
		}
	}
	FUZZ_CHECK(addr == J1939_ADDR_NULL || addr == ac->preferred || in_range(ac, addr),
		   "address 0x%02x neither preferred 0x%02x nor in %u..%u", addr, ac->preferred,
		   ac->range_lo, ac->range_hi);
	if (j1939_ac_may_send(ac, t)) {
		uint64_t wait = addr >= 128 && addr <= 247 ? J1939_AC_WAIT_US : 0;

		FUZZ_CHECK(addr != J1939_ADDR_NULL, "may send without an address");
		FUZZ_CHECK(!*restart && addr == m->our_sa,
			   "may send from 0x%02x, last claim sent from 0x%02x", addr, m->our_sa);
		FUZZ_CHECK(t >= m->our_t + wait, "may send %llu us after the claim",
			   (unsigned long long)(t - m->our_t));
		FUZZ_CHECK(!(m->claimed[addr] && m->name[addr] < ac->name &&
			     m->seq[addr] > m->our_seq),
			   "holds 0x%02x after a higher-priority NAME claimed it", addr);
	}
}

/* The claims seen: taken[] agrees with the model's claims (a bus reset
 * may have forgotten some), by_name[] holds each taken address once. */
static void check_table(const struct j1939_ac *ac, const struct model *m)
{
	unsigned seen[J1939_ADDR_MAX + 1] = { 0 };

	for (unsigned i = 0; i < J1939_AC_SLOTS; i++) {
		const uint8_t a = ac->by_name[i];

		if (a == J1939_ADDR_GLOBAL)
			continue;
		FUZZ_CHECK(a <= J1939_ADDR_MAX && ac->taken[a], "slot %u names free address %u", i, a);
		seen[a]++;
	}
	for (unsigned a = 0; a <= J1939_ADDR_MAX; a++) {
		if (!ac->taken[a])
			continue;
		FUZZ_CHECK(seen[a] == 1, "taken address %u in %u slots", a, seen[a]);
		FUZZ_CHECK(m->claimed[a] && m->name[a] == ac->owner[a],
			   "address %u taken by a NAME that does not hold it", a);
	}
}

static void check_diag_out(const struct j1939_ac *ac, struct model *m, uint64_t t,
			   const struct bkd_frame *out, unsigned n, bool may_send)
{
	struct j1939_id id;

	FUZZ_CHECK(n <= J1939_DIAG_OUT_MAX, "%u diagnostics frames", n);
	FUZZ_CHECK(n == 0 || may_send, "diagnostics sent while the address is not ours");
	for (unsigned i = 0; i < n; i++) {
		FUZZ_CHECK(out[i].extended && out[i].len == 8, "diagnostics frame shape");
		j1939_id_unpack(out[i].id, &id);
		FUZZ_CHECK(id.sa == j1939_ac_address(ac), "sent from 0x%02x, holds 0x%02x", id.sa,
			   j1939_ac_address(ac));
		if (id.pgn == J1939_PGN_TP_CM) {
			/* a BAM from an address we no longer hold is abandoned */
			FUZZ_CHECK(!m->tp_open || m->tp_sa != id.sa, "TP.CM during a BAM");
			FUZZ_CHECK(out[i].data[0] == J1939_TP_CTRL_BAM, "TP.CM not a BAM");
			m->tp_open = true;
			m->tp_sa = id.sa;
			m->tp_packets = out[i].data[3];
			FUZZ_CHECK(m->tp_packets == (out[i].data[1] + 6) / 7 && out[i].data[2] == 0 &&
				   out[i].data[1] > 8, "TP.CM size %u in %u packets", out[i].data[1],
				   m->tp_packets);
			m->tp_next = 1;
			m->tp_last_t = t;
		} else if (id.pgn == J1939_PGN_TP_DT) {
			FUZZ_CHECK(m->tp_open, "TP.DT without TP.CM");
			FUZZ_CHECK(out[i].data[0] == m->tp_next, "TP.DT %u, expected %u",
				   out[i].data[0], m->tp_next);
			FUZZ_CHECK(t >= m->tp_last_t + J1939_TP_GAP_US, "TP.DT %llu us after the last",
				   (unsigned long long)(t - m->tp_last_t));
			m->tp_next++;
			m->tp_last_t = t;
			if (out[i].data[0] == m->tp_packets)
				m->tp_open = false;
		}
	}
}

/* A BAM that the diagnostics gave up (the address was not ours) or ended. */
static void sync_tp(const struct j1939_diag *d, struct model *m)
{
	if (!d->bam.busy)
		m->tp_open = false;
}

static void note_claim(struct model *m, uint64_t name, uint8_t sa, uint64_t ours)
{
	/* 255 is no source address: such a "claim" is nobody's (the claim
	 * procedure ignores it too) */
	if (name == ours || sa == J1939_ADDR_GLOBAL)
		return;
	for (unsigned a = 0; a < 256; a++)
		if (m->claimed[a] && m->name[a] == name && a != sa)
			m->claimed[a] = false;
	if (sa > J1939_ADDR_MAX)
		return;
	m->claimed[sa] = true;
	m->name[sa] = name;
	m->seq[sa] = ++m->now_seq;
}

static void check_roundtrips(uint64_t name, uint32_t raw)
{
	struct j1939_name n;
	struct j1939_id id;
	uint8_t b[8];
	uint32_t id29 = raw & 0x1fffffffu;

	j1939_name_unpack(name, &n);
	FUZZ_CHECK(j1939_name_pack(&n) == name, "NAME does not pack back");
	j1939_name_to_bytes(name, b);
	FUZZ_CHECK(j1939_name_from_bytes(b) == name, "NAME bytes do not read back");
	j1939_id_unpack(id29, &id);
	FUZZ_CHECK(j1939_id_pack(&id) == id29, "identifier 0x%08x does not pack back",
		   (unsigned)id29);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const uint32_t diag_pgns[5] = { J1939_PGN_DM1, J1939_PGN_DM2, J1939_PGN_SOFT_ID,
					       J1939_PGN_ECU_ID, 0xFEE5u };
	static const char *const soft[] = { "bucketd", "0.0.0-fuzz" };
	static const struct j1939_ecu_id ecu = { "part", "serial", "boom", "tracker", "m" };
	struct j1939_ac ac;
	struct j1939_diag diag;
	struct bkd_frame aout[J1939_AC_OUT_MAX], dout[J1939_DIAG_OUT_MAX], f;
	struct j1939_request r;
	struct model *m;
	uint64_t name, t = 1700000000000000ull;
	bool restart = true;

	if (size < 4)
		return 0;
	name = 0xB000FF0000000000ull ^ ((uint64_t)data[0] << 13) ^ ((uint64_t)data[1] << 29);
	if (!(data[3] & 1))
		name &= ~(1ull << 63);
	if (j1939_ac_init(&ac, name, data[0] % 254, data[1], data[2], NULL, 0) != 0)
		return 0;
	FUZZ_CHECK(j1939_diag_init(&diag, soft, 2, &ecu, NULL, 0) == 0, "diag init");
	m = calloc(1, sizeof(*m));
	if (!m)
		return 0;
	m->our_sa = J1939_ADDR_NULL;

	for (size_t at = 4; at + REC <= size; at += REC) {
		const uint8_t *p = data + at, *x = p + 6;
		uint8_t op = p[0] % 7, a = p[3], b = p[4], c = p[5];
		uint64_t xv = 0;

		memcpy(&xv, x, 8);
		t += (uint64_t)(p[1] | p[2] << 8) * 100u;
		check_roundtrips(xv, (uint32_t)xv);
		memset(&f, 0, sizeof(f));
		switch (op) {
		case 0: {
			unsigned n;
			bool may;

			n = j1939_ac_on_tick(&ac, t, aout, NULL);
			check_ac(&ac, m, t, aout, n, &restart);
			may = j1939_ac_may_send(&ac, t);
			n = j1939_diag_on_tick(&diag, t, may, j1939_ac_address(&ac), dout);
			check_diag_out(&ac, m, t, dout, n, may);
			sync_tp(&diag, m);
			break;
		}
		case 1: {
			uint64_t rival = (c & 1) ? xv : name + (uint64_t)(int64_t)(int8_t)b;

			j1939_claim_frame(rival, a, &f);
			j1939_ac_on_frame(&ac, t, &f, NULL);
			note_claim(m, rival, a, name);
			check_ac(&ac, m, t, NULL, 0, &restart);
			check_table(&ac, m);
			break;
		}
		case 2:
			j1939_request_frame(J1939_PGN_ADDRESS_CLAIM, b, a, &f);
			j1939_ac_on_frame(&ac, t, &f, NULL);
			check_ac(&ac, m, t, NULL, 0, &restart);
			break;
		case 3:
			j1939_ac_bus_reset(&ac);
			restart = true;
			check_ac(&ac, m, t, NULL, 0, &restart);
			break;
		case 4: {
			uint64_t rn;
			uint8_t rsa;

			f.id = (uint32_t)xv & 0x1fffffffu;
			if (c & 1)
				f.id = (f.id & 0xfc0000ffu) | ((c & 2 ? J1939_PGN_ADDRESS_CLAIM
								      : J1939_PGN_REQUEST) << 8) |
				       ((uint32_t)b << 8);
			f.extended = a & 1;
			f.error = a & 2;
			f.rtr = a & 4;
			f.len = b % 9;
			memcpy(f.data, x, 8);
			j1939_ac_on_frame(&ac, t, &f, NULL);
			if (j1939_claim_parse(&f, &rn, &rsa))
				note_claim(m, rn, rsa, name);
			check_ac(&ac, m, t, NULL, 0, &restart);
			check_table(&ac, m);
			break;
		}
		case 5: {
			struct j1939_dtc act[J1939_DTC_MAX];
			size_t n = 0;
			uint32_t bits = x[0] | x[1] << 8 | (uint32_t)x[2] << 16;

			/* duplicates (a tracker fault once per sensor bit) included */
			for (int fault = 0; fault < J1939_FAULT_COUNT; fault++)
				for (unsigned s = 0; s < J1939_SENSORS; s++, bits >>= 1)
					if ((bits & 1) &&
					    j1939_fault_dtc((enum j1939_fault)fault, s, &act[n]))
						n++;
			j1939_diag_set_active(&diag, act, n);
			for (size_t i = n; i-- > 0;)
				for (size_t k = 0; k < i; k++)
					if (act[k].spn == act[i].spn && act[k].fmi == act[i].fmi) {
						n--;
						break;
					}
			FUZZ_CHECK(j1939_diag_active(&diag, act, J1939_DTC_MAX) == n,
				   "active codes lost");
			FUZZ_CHECK(diag.dropped == 0, "the table did not fit");
			break;
		}
		case 6: {

			j1939_request_frame(diag_pgns[b % 5], 0x10, a, &f);
			if (j1939_request_parse(&f, j1939_ac_address(&ac), &r))
				j1939_diag_on_request(&diag, &r);
			FUZZ_CHECK(diag.nreq <= J1939_REQ_QUEUE, "request queue");
			break;
		}
		}
	}
	free(m);
	return 0;
}
