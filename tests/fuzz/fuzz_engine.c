// SPDX-License-Identifier: MIT
/*
 * fuzz_engine.c - the engine's input validation: arbitrary frames at
 * arbitrary times through engine_on_frame(), with every tick run between
 * them through engine_on_tick(), as replay mode drives it.
 *
 * Input: byte 0 picks the machine (bit 0: the reference backhoe, else the
 * reference face shovel); then records of
 *   op     bits 0-1: 0 a frame on one of the engine's own input IDs
 *                    (from engine_filters(), so no DBC knowledge here),
 *                    1 a frame with any identifier, 2 an error frame,
 *                    3 no frame, only time passes (with bit 7: the
 *                      clock steps to the new time, engine_clock_step());
 *          bits 2-5: data length 0..15, cut to 8 (the struct's limit);
 *          bit 6:    flip the extended flag; bit 7: remote request
 *   dt     int16 little-endian, in 100 us: time to this frame (negative:
 *          a frame stamped earlier than the last one, as in a corrupt log)
 *   sel    one byte (op 0: which filter; op 1: low id bits)  [op 0, 1]
 *   data   len bytes
 * A bus attacker controls all of this except the timestamps, which come
 * from the kernel; the log reader hands over whatever a log says.
 *
 * Properties: no sanitizer report; each tick gives at most
 * BKD_ENGINE_MAX_OUT well-formed frames; the last estimate is finite;
 * counters only grow; a position frame with Valid=1 means every cylinder's
 * sample is within stale_after + invalid_after (and within stale_after
 * when Stale=0); Valid=0 carries zeroed values; the position frames' Valid
 * agrees with TrackerStatus's of the same tick; after a clock step no
 * output is Valid on a sample from before it (fuzz_check_since_step());
 * the address claim's notes stand for one change or more each, and no
 * three of one event are shown within BKD_J1939_NOTE_WINDOW_US (a note,
 * then the count held after it: no peer makes a log line per frame).
 */
#include <stdint.h>
#include <string.h>

#include "bucketd/clock.h"
#include "bucketd/config.h"
#include "bucketd/engine.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define T0_US 1700000000000000ull
#define MAX_TICKS 4000 /* per input (20 s of ticks, past invalid_after_s): keeps runs short */

static struct bkd_engine engine;
static struct fuzz_since_step since;

static void check_counters(const struct bkd_counters *now, struct bkd_counters *before)
{
	const uint32_t *a = (const uint32_t *)now, *b = (const uint32_t *)before;

	for (size_t i = 0; i < sizeof(*now) / sizeof(uint32_t); i++)
		FUZZ_CHECK(a[i] >= b[i], "counter %zu went back: %u -> %u", i, b[i], a[i]);
	*before = *now;
}

/* The Valid and Stale promises of one position frame at tick time t. */
static void check_position(const struct bkd_decoded *d, uint64_t t, const struct bkd_config *cfg)
{
	const struct bkd_out_bits *b = d->msg == BKD_MSG_BUCKET_ANGLES ? &d->u.angles.bits :
				       d->msg == BKD_MSG_BUCKET_TIP ? &d->u.tip.bits : &d->u.tip3d.bits;
	const uint64_t stale = bkd_seconds_to_us(cfg->stale_after_s);
	const uint64_t invalid = stale + bkd_seconds_to_us(cfg->invalid_after_s);

	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		uint64_t age = engine_sample_age(&engine, (enum bkd_cyl)c, t);

		FUZZ_CHECK(!b->valid || age <= invalid, "Valid=1 with %s %llu us old", frames_name(d->msg),
			   (unsigned long long)age);
		FUZZ_CHECK(b->stale || age <= stale, "Stale=0 with %s %llu us old", frames_name(d->msg),
			   (unsigned long long)age);
	}
	if (!b->valid) {
		const double *v = d->msg == BKD_MSG_BUCKET_ANGLES ? &d->u.angles.boom :
				  d->msg == BKD_MSG_BUCKET_TIP ? &d->u.tip.x : &d->u.tip3d.x;
		int nv = d->msg == BKD_MSG_BUCKET_TIP ? 2 : 3;

		for (int i = 0; i < nv; i++)
			FUZZ_CHECK(v[i] == 0.0, "Valid=0 %s with a value %g", frames_name(d->msg), v[i]);
	}
}

/* Every frame of one tick: well-formed, and the position promises. */
static void check_tick(const struct bkd_frame *out, size_t n, uint64_t t, const struct bkd_config *cfg)
{
	int valid_pos = -1, valid_status = -1;

	for (size_t j = 0; j < n; j++) {
		struct bkd_decoded d;

		FUZZ_CHECK(out[j].len <= 8 && !out[j].error && !out[j].rtr &&
			   out[j].id <= (out[j].extended ? 0x1fffffffu : 0x7ffu),
			   "malformed output frame id 0x%x len %u", out[j].id, out[j].len);
		if (fuzz_is_j1939(&out[j]))
			continue;
		FUZZ_CHECK(frames_decode(&out[j], &d, NULL, 0) == 0, "undecodable output 0x%x", out[j].id);
		if (d.msg == BKD_MSG_BUCKET_ANGLES || d.msg == BKD_MSG_BUCKET_TIP ||
		    d.msg == BKD_MSG_BUCKET_TIP_3D) {
			bool v = d.msg == BKD_MSG_BUCKET_ANGLES ? d.u.angles.bits.valid :
				 d.msg == BKD_MSG_BUCKET_TIP ? d.u.tip.bits.valid : d.u.tip3d.bits.valid;

			check_position(&d, t, cfg);
			FUZZ_CHECK(valid_pos < 0 || valid_pos == v, "position frames disagree on Valid");
			valid_pos = v;
		} else if (d.msg == BKD_MSG_TRACKER_STATUS) {
			valid_status = d.u.status.valid;
		}
	}
	FUZZ_CHECK(valid_pos < 0 || valid_status < 0 || valid_pos == valid_status,
		   "positions Valid=%d, TrackerStatus Valid=%d", valid_pos, valid_status);
}

/* The take times of the last two notes of each event, and how many. */
static uint64_t note_at[J1939_AC_EV_COUNT][2];
static unsigned note_n[J1939_AC_EV_COUNT];

static void check_notes(uint64_t now)
{
	struct bkd_j1939_note n;

	while (engine_take_j1939_note(&engine, &n)) {
		const unsigned ev = (unsigned)n.ac.event;

		FUZZ_CHECK(ev > J1939_AC_EV_NONE && ev < J1939_AC_EV_COUNT, "note of event %u", ev);
		FUZZ_CHECK(n.count >= 1, "a note for no change");
		if (note_n[ev] && now < note_at[ev][1])
			note_n[ev] = 0; /* the log's time went back */
		FUZZ_CHECK(note_n[ev] < 2 || now - note_at[ev][0] >= BKD_J1939_NOTE_WINDOW_US,
			   "three notes of event %u within %llu us", ev,
			   (unsigned long long)(now - note_at[ev][0]));
		note_at[ev][0] = note_at[ev][1];
		note_at[ev][1] = now;
		note_n[ev] += note_n[ev] < 2;
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	struct bkd_filter filt[16];
	size_t nfilt;
	struct bkd_counters seen;
	uint64_t t = T0_US, k;
	long ticks = 0;

	if (size < 1)
		return 0;
	fuzz_reference_config(data[0] & 1, &cfg);
	cfg.calibrated = true; /* the reference machine: Valid=1 outputs are exercised */
	if (engine_init(&engine, &cfg, err, sizeof(err)) != 0)
		FUZZ_FAIL("engine_init on the reference machine: %s", err);
	nfilt = engine_filters(&engine, filt, sizeof(filt) / sizeof(filt[0]));
	FUZZ_CHECK(nfilt > 0 && nfilt <= sizeof(filt) / sizeof(filt[0]), "%zu filters", nfilt);
	memset(&seen, 0, sizeof(seen));
	memset(note_n, 0, sizeof(note_n));
	check_counters(engine_counters(&engine), &seen);
	k = engine_tick_index_at_or_after(&engine, t);
	memset(&since, 0, sizeof(since));

	for (size_t at = 1; at + 3 <= size && ticks < MAX_TICKS;) {
		const uint8_t op = data[at];
		const int16_t dt = (int16_t)(data[at + 1] | data[at + 2] << 8);
		const int kind = op & 3;
		struct bkd_stamped_frame sf;
		unsigned len = (op >> 2) & 15;

		at += 3;
		if (dt < 0 && (uint64_t)(-dt) * 100 > t - T0_US)
			t = T0_US;
		else
			t += (int64_t)dt * 100;

		/* A clock step: the grid restarts at the new time. */
		if (kind == 3 && (op & 0x80)) {
			engine_clock_step(&engine, t);
			fuzz_note_step(&since);
			k = engine_tick_index_at_or_after(&engine, t);
			continue;
		}
		/* Every tick before the frame, as replay does. */
		while (engine_tick_time(&engine, k) < t && ticks < MAX_TICKS) {
			struct bkd_frame out[BKD_ENGINE_MAX_OUT];
			size_t n;

			memset(out, 0xa5, sizeof(out));
			n = engine_on_tick(&engine, k, out);
			FUZZ_CHECK(n <= BKD_ENGINE_MAX_OUT, "tick %llu gave %zu frames",
				   (unsigned long long)k, n);
			check_tick(out, n, engine_tick_time(&engine, k), &cfg);
			fuzz_check_since_step(&since, k, out, n);
			fuzz_check_estimate(engine_last_estimate(&engine), "engine tick");
			check_counters(engine_counters(&engine), &seen);
			check_notes(engine_tick_time(&engine, k));
			k++;
			ticks++;
		}
		if (kind == 3)
			continue;

		memset(&sf, 0, sizeof(sf));
		sf.t_us = t;
		if (kind == 0 || kind == 1) {
			if (at >= size)
				break;
			const uint8_t sel = data[at++];

			if (kind == 0) {
				const struct bkd_filter *fl = &filt[sel % nfilt];

				/* Any identifier the filter lets through. */
				sf.f.id = (fl->id & fl->mask) | (((uint32_t)sel * 0x01010101u) & ~fl->mask);
				sf.f.extended = fl->extended;
			} else {
				sf.f.id = ((uint32_t)sel | (uint32_t)len << 8 | (uint32_t)op << 12) * 2654435761u;
				sf.f.extended = true;
			}
		} else {
			sf.f.error = true;
			sf.f.id = (uint32_t)op << 1;
		}
		if (op & 0x40)
			sf.f.extended = !sf.f.extended;
		sf.f.id &= sf.f.extended ? 0x1fffffffu : 0x7ffu;
		sf.f.rtr = (op & 0x80) != 0;
		if (len > 8)
			len = 8;
		if (len > size - at)
			len = (unsigned)(size - at);
		sf.f.len = (uint8_t)len;
		memcpy(sf.f.data, data + at, len);
		at += len;
		engine_on_frame(&engine, &sf);
		fuzz_note_fed(&since, &engine, &sf);
		check_counters(engine_counters(&engine), &seen);
		check_notes(t);
	}
	return 0;
}
