/* SPDX-License-Identifier: MIT */
/*
 * test_sched.c - the tick scheduler (src/sched.c) against a recording fake
 * engine: ticks fall on the absolute grid, a frame goes before the first
 * tick whose time is >= its stamp, frames that arrive early are held
 * across ticks in arrival order, missed ticks run in order, and long jumps
 * restart the grid instead of running hours of ticks. One test drives the
 * scheduler with the real engine's grid.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/engine.h"
#include "bucketd/sched.h"

#define MAX_EVENTS 2048

/* One callback seen by the fake: a feed (value = frame stamp) or a tick
 * (value = k). */
struct event {
	char kind; /* 'f' or 't' */
	uint64_t value;
};

struct fake {
	uint64_t period_num, period_den; /* tick k at floor(k * num / den) us */
	struct event ev[MAX_EVENTS];
	size_t n;
};

static uint64_t fake_tick_time(void *ctx, uint64_t k)
{
	struct fake *f = ctx;

	return k * f->period_num / f->period_den;
}

static uint64_t fake_index_at_or_after(void *ctx, uint64_t t)
{
	struct fake *f = ctx;
	/* smallest k with floor(k * num / den) >= t */
	uint64_t k = t * f->period_den / f->period_num;

	while (k > 0 && fake_tick_time(f, k - 1) >= t)
		k--;
	while (fake_tick_time(f, k) < t)
		k++;
	return k;
}

static void fake_feed(void *ctx, const struct bkd_stamped_frame *sf)
{
	struct fake *f = ctx;

	assert_true(f->n < MAX_EVENTS);
	f->ev[f->n].kind = 'f';
	f->ev[f->n++].value = sf->t_us;
}

static void fake_tick(void *ctx, uint64_t k)
{
	struct fake *f = ctx;

	assert_true(f->n < MAX_EVENTS);
	f->ev[f->n].kind = 't';
	f->ev[f->n++].value = k;
}

/* The engine forgetting its samples: event 's', the new time. */
static void fake_clock_step(void *ctx, uint64_t t_us)
{
	struct fake *f = ctx;

	assert_true(f->n < MAX_EVENTS);
	f->ev[f->n].kind = 's';
	f->ev[f->n++].value = t_us;
}

static const struct bkd_sched_ops fake_ops = {
	.tick_time = fake_tick_time,
	.tick_index_at_or_after = fake_index_at_or_after,
	.feed = fake_feed,
	.tick = fake_tick,
	.clock_step = fake_clock_step,
};

static struct fake fk;
static struct bkd_sched sc;

/* 200 Hz: tick k at 5000 k us. */
static void setup_200(uint64_t max_catchup)
{
	memset(&fk, 0, sizeof(fk));
	fk.period_num = 1000000;
	fk.period_den = 200;
	sched_init(&sc, &fake_ops, &fk, max_catchup);
}

static void offer(uint64_t t)
{
	struct bkd_stamped_frame sf;

	memset(&sf, 0, sizeof(sf));
	sf.t_us = t;
	sf.f.id = 0x18FF1081;
	sf.f.extended = true;
	sf.f.len = 8;
	sched_offer(&sc, &sf);
}

/* Compare the recorded events with a string like "t100 f501000 t101". */
static void expect_events(const char *want)
{
	char got[8192] = "";
	size_t i, len = 0;

	for (i = 0; i < fk.n; i++)
		len += (size_t)snprintf(got + len, sizeof(got) - len, "%s%c%llu", i ? " " : "",
					fk.ev[i].kind, (unsigned long long)fk.ev[i].value);
	assert_string_equal(got, want);
}

/* Live start: the grid is absolute, whatever the time we start at. */
static void test_grid_alignment(void **state)
{
	uint64_t now = 1700000000002345ull;

	(void)state;
	setup_200(400);
	sched_start(&sc, fake_index_at_or_after(&fk, now));
	assert_int_equal(sched_next_time(&sc) % 5000, 0);
	assert_true(sched_next_time(&sc) >= now);
	assert_true(sched_next_time(&sc) - now < 5000);

	/* Nothing is due before the first grid point... */
	assert_int_equal(sched_run_through(&sc, now + 1000), 0);
	expect_events("");
	/* ...and exactly the ticks at or before now are due after it. */
	assert_int_equal(sched_run_through(&sc, 1700000000005000ull), 1);
	expect_events("t340000000001");
	assert_int_equal(sched_next_time(&sc), 1700000000010000ull);
}

/* A grid whose period is not a whole number of microseconds (300 Hz):
 * the scheduler follows the engine's floor(k * 1e6 / rate), it does not
 * accumulate its own period. */
static void test_grid_non_integer_period(void **state)
{
	uint64_t k;

	(void)state;
	memset(&fk, 0, sizeof(fk));
	fk.period_num = 1000000;
	fk.period_den = 300;
	sched_init(&sc, &fake_ops, &fk, 1000);
	sched_start(&sc, 0);
	assert_int_equal(sched_run_through(&sc, 10000), 4); /* 0, 3333, 6666, 10000 */
	for (k = 0; k < 4; k++)
		assert_int_equal(fk.ev[k].value, k);
	assert_int_equal(sched_next_time(&sc), 13333);
}

/* A frame stamped at or before the pending tick goes to the engine at
 * once; one stamped after it waits until the tick has run. */
static void test_frames_held_across_ticks(void **state)
{
	(void)state;
	setup_200(400);
	sched_start(&sc, 100); /* pending tick at 500000 */
	offer(499000);         /* before the pending tick: fed now */
	offer(500000);         /* exactly on it: still before it */
	offer(503000);         /* after it: held */
	expect_events("f499000 f500000");
	assert_int_equal(sc.count, 1);
	assert_int_equal(sched_run_through(&sc, 500000), 1);
	/* Tick 100 ran, then the held frame (it belongs before tick 101). */
	expect_events("f499000 f500000 t100 f503000");
	assert_int_equal(sc.count, 0);
	assert_int_equal(sc.held_total, 1);
}

/* Held frames keep arrival order: a frame that could go now waits behind
 * an older held one (the engine sees frames in the socket's order). */
static void test_held_frames_keep_order(void **state)
{
	(void)state;
	setup_200(400);
	sched_start(&sc, 100);
	offer(503000); /* held */
	offer(499500); /* late and could go, but arrived after 503000 */
	expect_events("");
	sched_run_through(&sc, 500000);
	expect_events("t100 f503000 f499500");
}

/* Ticks missed by a late wake-up run in order, each after its frames:
 * the output is the same function of the input as without the delay. */
static void test_missed_ticks_run_in_order(void **state)
{
	(void)state;
	setup_200(400);
	sched_start(&sc, 100);
	offer(501000);
	offer(506000);
	offer(512000);
	assert_int_equal(sched_run_through(&sc, 515000), 4);
	expect_events("t100 f501000 t101 f506000 t102 f512000 t103");
	assert_int_equal(sc.catchups, 1);
	assert_int_equal(sc.max_run, 4);
	assert_int_equal(sched_next_time(&sc), 520000);
}

/* The same input through the replay rule (ticks with time < t before
 * the frame stamped t) and through the live rule with a timer that fires
 * late by random amounts gives the same sequence of calls. */
static void test_replay_and_live_agree(void **state)
{
	static const uint64_t stamps[] = { 500100, 501700, 503300, 505000, 506200, 509900,
					   510000, 510001, 514999, 530000, 531000 };
	struct event replay_ev[64];
	size_t nrep, i, s;
	uint64_t now;

	(void)state;
	setup_200(400);
	for (i = 0; i < sizeof(stamps) / sizeof(stamps[0]); i++) {
		sched_run_before(&sc, stamps[i]);
		offer(stamps[i]);
	}
	sched_run_before(&sc, 535000); /* a last frame would come here */
	nrep = fk.n;
	memcpy(replay_ev, fk.ev, nrep * sizeof(fk.ev[0]));

	setup_200(400);
	/* Live: the first frame arrives, the loop wakes at irregular times
	 * (up to 3 ticks late) and drains what has been received by then. */
	s = 0;
	sched_offer(&sc, &(struct bkd_stamped_frame){ .t_us = stamps[s++] });
	for (now = 500100; now < 535000; now += 7300) {
		while (s < sizeof(stamps) / sizeof(stamps[0]) && stamps[s] <= now)
			offer(stamps[s++]);
		sched_run_through(&sc, now);
	}
	while (s < sizeof(stamps) / sizeof(stamps[0]))
		offer(stamps[s++]);
	sched_run_before(&sc, 535000);

	assert_int_equal(fk.n, nrep);
	for (i = 0; i < nrep; i++) {
		assert_int_equal(fk.ev[i].kind, replay_ev[i].kind);
		assert_int_equal(fk.ev[i].value, replay_ev[i].value);
	}
}

/* Replay: the first frame starts the grid at the tick at or after it,
 * and a frame exactly on a tick is fed before that tick. */
static void test_replay_rule(void **state)
{
	(void)state;
	setup_200(400);
	sched_run_before(&sc, 502000); /* not started: nothing */
	offer(502000);                 /* starts the grid at k = 101 (505000) */
	assert_int_equal(sc.next_k, 101);
	sched_run_before(&sc, 505000); /* tick 101 is not < 505000 */
	offer(505000);
	sched_run_before(&sc, 515001); /* ticks 101, 102, 103 (515000 < 515001) */
	offer(515001);
	expect_events("f502000 f505000 t101 t102 t103 f515001");
}

/* A jump longer than max_catchup ticks restarts the grid: no hours of
 * ticks after a suspend, a clock step or a gap in a log. */
static void test_long_jump_restarts_grid(void **state)
{
	(void)state;
	setup_200(10);
	sched_start(&sc, 100);
	assert_int_equal(sched_run_through(&sc, 500000 + 9 * 5000), 10); /* 10 ticks: fine */
	assert_int_equal(sc.gaps, 0);
	fk.n = 0;
	assert_int_equal(sched_run_through(&sc, 500000 + 3600ull * 1000000), 0);
	assert_int_equal(sc.gaps, 1);
	expect_events("");
	/* The grid continues from the next tick after the jump. */
	assert_int_equal(sched_next_time(&sc), 500000 + 3600ull * 1000000 + 5000);

	/* Same in replay: a gap in the log. */
	setup_200(10);
	offer(500000);
	sched_run_before(&sc, 500000 + 86400ull * 1000000);
	assert_int_equal(sc.gaps, 1);
	expect_events("f500000");
	assert_int_equal(sched_next_time(&sc), 500000 + 86400ull * 1000000);
}

/* The clock stepped back: the grid restarts near the new now instead of
 * waiting an hour for the old next tick. */
static void test_clock_step_back(void **state)
{
	uint64_t t0 = 3600ull * 1000000 * 10;

	(void)state;
	setup_200(10);
	sched_start(&sc, fake_index_at_or_after(&fk, t0));
	sched_run_through(&sc, t0);
	offer(t0 + 7000); /* after the pending tick: held */
	fk.n = 0;
	assert_int_equal(sched_run_through(&sc, t0 - 3600ull * 1000000), 0);
	assert_int_equal(sc.gaps, 1);
	expect_events("f36000007000"); /* the held frame is not lost */
	assert_true(sched_next_time(&sc) <= t0 - 3600ull * 1000000 + 5000);
	assert_true(sched_next_time(&sc) > t0 - 3600ull * 1000000);
}

/* A ring full of frames for a pending tick: the oldest goes early (and is
 * counted) rather than a new one being lost or the order changing. */
static void test_hold_ring_overflow(void **state)
{
	uint64_t i;

	(void)state;
	setup_200(400);
	sched_start(&sc, 100);
	for (i = 0; i < BKD_SCHED_HOLD + 2; i++)
		offer(500001 + i);
	assert_int_equal(sc.overflow, 2);
	expect_events("f500001 f500002");
	sched_run_through(&sc, 500000);
	assert_int_equal(fk.n, BKD_SCHED_HOLD + 3);
	assert_int_equal(fk.ev[2].kind, 't');
	for (i = 3; i < fk.n; i++)
		assert_int_equal(fk.ev[i].value, 500001 + i - 1);
}

/* Late frames (stamped before a tick that already ran) are fed and
 * counted. */
static void test_late_frame_counted(void **state)
{
	(void)state;
	setup_200(400);
	sched_start(&sc, 100);
	sched_run_through(&sc, 505000); /* ticks 100 and 101 */
	offer(504000);                  /* belonged before tick 101 */
	assert_int_equal(sc.late, 1);
	expect_events("t100 t101 f504000");
}

/* ------------------------------------------------ with the real engine */

static struct bkd_engine eng;
static struct event real_ev[64];
static size_t real_n;

static uint64_t real_tick_time(void *ctx, uint64_t k)
{
	return engine_tick_time(ctx, k);
}

static uint64_t real_index(void *ctx, uint64_t t)
{
	return engine_tick_index_at_or_after(ctx, t);
}

static void real_feed(void *ctx, const struct bkd_stamped_frame *sf)
{
	engine_on_frame(ctx, sf);
	real_ev[real_n].kind = 'f';
	real_ev[real_n++].value = sf->t_us;
}

static void real_tick(void *ctx, uint64_t k)
{
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];

	engine_on_tick(ctx, k, out);
	real_ev[real_n].kind = 't';
	real_ev[real_n++].value = engine_tick_time(ctx, k);
}

static const struct bkd_sched_ops real_ops = {
	.tick_time = real_tick_time,
	.tick_index_at_or_after = real_index,
	.feed = real_feed,
	.tick = real_tick,
};

/* With the engine's own grid: every frame is fed before the first tick
 * whose time is >= its stamp, and every tick after the frames before it. */
static void test_with_engine_grid(void **state)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	uint64_t now = 1700000000000000ull + 1234, last_tick = 0;
	size_t i;

	(void)state;
	config_defaults(&cfg);
	cfg.calibrated = true;
	cfg.rate_hz = 150; /* a period of 6666.67 us: floor matters */
	cfg.output_rate_hz = 150;
	cfg.status_rate_hz = 10;
	if (engine_init(&eng, &cfg, err, sizeof(err)))
		fail_msg("engine_init: %s", err);
	real_n = 0;
	sched_init(&sc, &real_ops, &eng, 1000);
	sched_start(&sc, engine_tick_index_at_or_after(&eng, now));
	for (i = 0; i < 12; i++) {
		sched_offer(&sc, &(struct bkd_stamped_frame){ .t_us = now + i * 4100 });
		if (i % 3 == 2)
			sched_run_through(&sc, now + i * 4100 + 2000);
	}
	for (i = 0; i < real_n; i++) {
		if (real_ev[i].kind == 't') {
			assert_true(real_ev[i].value > last_tick);
			last_tick = real_ev[i].value;
		} else {
			/* no tick at or after this frame's time ran before it */
			assert_true(real_ev[i].value > last_tick);
		}
	}
	assert_true(last_tick > 0);
}

/*
 * Live, CLOCK_REALTIME steps back by 1000 s while CLOCK_MONOTONIC runs on:
 * the grid restarts at the new time at once, the engine forgets its
 * samples, and ticks run again on the new clock. Without the step check
 * the bus-proven limit (the newest stamp, on the old clock) and the held
 * future-stamped frames would keep every tick waiting for 1000 s.
 */
static void test_live_step_back(void **state)
{
	uint64_t real = 1700000000000000ull, mono = 5000000000ull;
	uint64_t back = 1000ull * 1000000ull;

	(void)state;
	setup_200(2000);
	sched_start(&sc, fake_index_at_or_after(&fk, real));
	assert_int_equal(sched_run_live(&sc, real, mono, 5000), 0);
	offer(real + 1000);
	assert_int_equal(sched_run_live(&sc, real + 10000, mono + 10000, 5000), 2);
	expect_events("t340000000000 f1700000000001000 t340000000001");
	fk.n = 0;
	offer(real + 12000); /* held: after the pending tick */
	/* The step: real time 1000 s back, monotonic 20 ms on. */
	assert_int_equal(sched_run_live(&sc, real + 20000 - back, mono + 20000, 5000), 0);
	assert_int_equal(sc.steps, 1);
	expect_events("f1700000000012000 s1699999000020000");
	fk.n = 0;
	/* A frame queued before the step, stamped on the old clock: dropped. */
	offer(real + 15000);
	assert_int_equal(sc.future, 1);
	/* A frame on the new clock, and the ticks run on. */
	offer(real + 21000 - back);
	assert_int_equal(sched_run_live(&sc, real + 30000 - back, mono + 30000, 5000), 2);
	expect_events("t339999800004 f1699999000021000 t339999800005");
	assert_int_equal(sc.steps, 1);
}

/*
 * The loop stalls 300 ms (a starved gateway) between two readings of the
 * clock: the frames stamped in the stall are judged ahead of the clock
 * against the newest reading, so none is dropped; against the previous
 * reading every one more than BKD_SCHED_STEP_US after it would be.
 */
static void test_live_stall_keeps_frames(void **state)
{
	uint64_t real = 1700000000000000ull, mono = 5000000000ull;

	(void)state;
	setup_200(2000);
	sched_start(&sc, fake_index_at_or_after(&fk, real));
	assert_int_equal(sched_run_live(&sc, real, mono, 5000), 0);
	assert_false(sched_see_clock(&sc, real + 300000, mono + 300000));
	for (uint64_t t = real + 1000; t < real + 300000; t += 5000)
		offer(t);
	assert_int_equal(sc.future, 0);
	assert_in_range(sched_run_live(&sc, real + 300000, mono + 300000, 5000), 55, 61);
	assert_int_equal(sc.fed, 60);
	assert_int_equal(sc.steps, 0);
	/* without the newest reading, the frames after 100 ms are lost */
	setup_200(2000);
	sched_start(&sc, fake_index_at_or_after(&fk, real));
	assert_int_equal(sched_run_live(&sc, real, mono, 5000), 0);
	for (uint64_t t = real + 1000; t < real + 300000; t += 5000)
		offer(t);
	assert_true(sc.future > 0);
}

/* A step forward restarts too (no 10 s of catch-up ticks computed from
 * samples stamped on the old clock), and a frame read after it but stamped
 * on the old clock is dropped, not taken for a sample 5 s old; slow drift
 * is not a step. */
static void test_live_step_forward_and_drift(void **state)
{
	uint64_t real = 1700000000000000ull, mono = 5000000000ull;
	uint64_t i;

	(void)state;
	setup_200(2000);
	sched_start(&sc, fake_index_at_or_after(&fk, real));
	/* 500 ppm of slew for 100 s in 100 ms steps: never a step. */
	for (i = 1; i <= 1000; i++) {
		sched_run_live(&sc, real + i * 100050, mono + i * 100000, 5000);
		fk.n = 0;
	}
	assert_int_equal(sc.steps, 0);
	assert_int_equal(sc.gaps, 0);
	real += 1000 * 100050;
	mono += 1000 * 100000;
	assert_int_equal(sched_run_live(&sc, real + 5000000, mono + 5000, 5000), 0);
	assert_int_equal(sc.steps, 1);
	expect_events("s1700000105050000");
	assert_int_equal(sched_next_time(&sc), real + 5000000);
	/* a frame queued before the step, stamped on the old clock: dropped;
	 * one of the new clock stamped before the reading: fed */
	fk.n = 0;
	offer(real + 4000);
	assert_int_equal(sc.before_step, 1);
	offer(real + 5000000 - 50000);
	assert_int_equal(sc.before_step, 1);
	expect_events("f1700000105000000");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_grid_alignment),
		cmocka_unit_test(test_grid_non_integer_period),
		cmocka_unit_test(test_frames_held_across_ticks),
		cmocka_unit_test(test_held_frames_keep_order),
		cmocka_unit_test(test_missed_ticks_run_in_order),
		cmocka_unit_test(test_replay_and_live_agree),
		cmocka_unit_test(test_replay_rule),
		cmocka_unit_test(test_long_jump_restarts_grid),
		cmocka_unit_test(test_clock_step_back),
		cmocka_unit_test(test_hold_ring_overflow),
		cmocka_unit_test(test_late_frame_counted),
		cmocka_unit_test(test_with_engine_grid),
		cmocka_unit_test(test_live_step_back),
		cmocka_unit_test(test_live_stall_keeps_frames),
		cmocka_unit_test(test_live_step_forward_and_drift),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
