// SPDX-License-Identifier: MIT
/*
 * fuzz_sched.c - live tick scheduling (sched.c's sched_run_live(): the
 * clock-step check and the live tick limit) driving the real engine over
 * arbitrary clock histories: CLOCK_REALTIME stepping both ways, stalls,
 * bursts of frames, frames stamped ahead of the clock.
 *
 * Input: records of
 *   op    bits 0-2: 0 a wake-up: both clocks advance by arg * 100 us;
 *                   1 a step of CLOCK_REALTIME alone by (int16)arg * 10 ms;
 *                   2 a stall: both clocks advance by arg * 10 ms;
 *                   3 one frame per cylinder, stamped arg * 10 us ago;
 *                   4 a burst: (arg & 15) + 1 frames of one cylinder;
 *                   5 a frame stamped arg * 1 ms ahead of the clock;
 *                   6, 7 a wake-up after one cylinder frame (the usual);
 *         bits 3-7: low bits of the stroke (mm around mid-stroke)
 *   arg   uint16 little-endian
 * Every record ends with a wake-up (sched_run_live() with the clocks).
 * As in the live loop, the scheduler sees the clocks (sched_see_clock())
 * before the frames stamped on them are offered: the usual wake-up
 * moves the clocks and offers a frame within one record.
 *
 * Properties: no sanitizer report; ticks run in increasing order except
 * across a counted step or gap; after a wake-up the next pending tick is
 * never further ahead of the clock than the step tolerance and a period
 * (a step cannot silence the outputs); fuzz_check_tick_outputs() on
 * every tick; after a clock step no output is Valid on a frame fed
 * before it (fuzz_check_since_step()).
 */
#include <stdint.h>
#include <string.h>

#include "bucketd/clock.h"
#include "bucketd/config.h"
#include "bucketd/engine.h"
#include "bucketd/sched.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define REAL0_US 1700000000000000ull
#define MONO0_US 1000000000ull
#define MAX_TICKS 6000 /* per input: keeps runs short */

struct rig {
	struct bkd_engine e;
	struct bkd_sched s;
	uint64_t real, mono;
	bool ran_any;
	uint64_t last_k, steps_gaps;
	long ticks;
	struct fuzz_since_step since;
};

static struct rig rig;

static uint64_t op_tick_time(void *ctx, uint64_t k)
{
	return engine_tick_time(&((struct rig *)ctx)->e, k);
}

static uint64_t op_index(void *ctx, uint64_t t)
{
	return engine_tick_index_at_or_after(&((struct rig *)ctx)->e, t);
}

static void op_feed(void *ctx, const struct bkd_stamped_frame *sf)
{
	struct rig *r = ctx;

	engine_on_frame(&r->e, sf);
	fuzz_note_fed(&r->since, &r->e, sf);
}

static void op_tick(void *ctx, uint64_t k)
{
	struct rig *r = ctx;
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	size_t n = engine_on_tick(&r->e, k, out);

	FUZZ_CHECK(n <= BKD_ENGINE_MAX_OUT, "%zu frames", n);
	if (r->ran_any && r->s.steps + r->s.gaps == r->steps_gaps)
		FUZZ_CHECK(k > r->last_k, "tick %llu after %llu without a step",
			   (unsigned long long)k, (unsigned long long)r->last_k);
	r->ran_any = true;
	r->last_k = k;
	r->steps_gaps = r->s.steps + r->s.gaps;
	r->ticks++;
	fuzz_check_tick_outputs(&r->e, k, engine_tick_time(&r->e, k), out, n, BKD_SCHED_STEP_US);
	fuzz_check_since_step(&r->since, k, out, n);
	fuzz_check_estimate(engine_last_estimate(&r->e), "sched tick");
}

static void op_clock_step(void *ctx, uint64_t t_us)
{
	struct rig *r = ctx;

	engine_clock_step(&r->e, t_us);
	fuzz_note_step(&r->since);
}

static const struct bkd_sched_ops ops = {
	.tick_time = op_tick_time,
	.tick_index_at_or_after = op_index,
	.feed = op_feed,
	.tick = op_tick,
	.clock_step = op_clock_step,
};

static void offer(struct rig *r, int cyl, uint64_t t, unsigned mm)
{
	struct bkd_stamped_frame sf;
	struct bkd_cylinder_msg v = { r->e.cfg.stroke[cyl] / 2 + mm * 1e-3, 0 };

	memset(&sf, 0, sizeof(sf));
	frames_encode_cylinder(frames_cylinder_msg((enum bkd_cyl)cyl), &v, &sf.f);
	sf.t_us = t;
	sched_offer(&r->s, &sf);
}

static void wake(struct rig *r, uint64_t guard)
{
	uint64_t period = engine_tick_time(&r->e, 1) - engine_tick_time(&r->e, 0);

	sched_run_live(&r->s, r->real, r->mono, guard);
	FUZZ_CHECK(sched_next_time(&r->s) <= r->real + BKD_SCHED_STEP_US + 2 * period,
		   "next tick %llu us ahead of the clock",
		   (unsigned long long)(sched_next_time(&r->s) - r->real));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct rig *r = &rig;
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	uint64_t guard, catchup;
	int next_cyl = 0;

	memset(r, 0, sizeof(*r));
	config_defaults(&cfg);
	cfg.calibrated = true;
	if (engine_init(&r->e, &cfg, err, sizeof(err)) != 0)
		FUZZ_FAIL("engine_init on the reference machine: %s", err);
	guard = engine_tick_time(&r->e, 1) - engine_tick_time(&r->e, 0);
	catchup = engine_tick_index_at_or_after(&r->e, engine_tick_time(&r->e, 0) +
							BKD_SCHED_MAX_CATCHUP_S * BKD_US_PER_S);
	sched_init(&r->s, &ops, r, catchup);
	r->real = REAL0_US;
	r->mono = MONO0_US;
	sched_start(&r->s, engine_tick_index_at_or_after(&r->e, r->real));

	for (size_t at = 0; at + 3 <= size && r->ticks < MAX_TICKS; at += 3) {
		const uint8_t op = data[at];
		const uint16_t arg = (uint16_t)(data[at + 1] | data[at + 2] << 8);
		const unsigned mm = op >> 3;

		switch (op & 7) {
		case 0:
			r->real += (uint64_t)arg * 100;
			r->mono += (uint64_t)arg * 100;
			break;
		case 1: {
			int64_t d = (int64_t)(int16_t)arg * 10000;

			if (d < 0 && (uint64_t)-d > r->real - REAL0_US / 2)
				d = 0;
			r->real += (uint64_t)d;
			break;
		}
		case 2:
			r->real += (uint64_t)arg * 10000;
			r->mono += (uint64_t)arg * 10000;
			break;
		case 3:
			for (int c = 0; c < BKD_CYL_COUNT; c++)
				offer(r, c, r->real - (uint64_t)arg * 10, mm);
			break;
		case 4:
			for (unsigned i = 0; i <= (arg & 15u); i++)
				offer(r, (int)(arg >> 4) % BKD_CYL_COUNT, r->real, mm + i);
			break;
		case 5:
			offer(r, next_cyl, r->real + (uint64_t)arg * 1000, mm);
			break;
		default:
			r->real += 1700;
			r->mono += 1700;
			sched_see_clock(&r->s, r->real, r->mono);
			offer(r, next_cyl, r->real - (arg & 1023u), mm);
			next_cyl = (next_cyl + 1) % BKD_CYL_COUNT;
			break;
		}
		wake(r, guard);
	}
	return 0;
}
