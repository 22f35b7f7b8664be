/* SPDX-License-Identifier: MIT */
/*
 * test_engine.c - the step code: tick grid, rejection rules and their
 * counters, staleness, invalidity and recovery, decimation and rolling
 * counters by tick index, filters, the 3-D tip and determinism.
 *
 * The engine is driven the way replay drives it (docs/architecture.md):
 * before a frame stamped t, every tick with tick time < t runs.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/clock.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"

#define T0 1700000000000000ull /* a tick time at 200 Hz */
#define MS 1000ull

/* Frames the engine produced, with the tick that produced them: bucketd's
 * own messages in f, the J1939 ones (claims, DM1, ...) in j. */
#define CAP_MAX 8192
struct capture {
	size_t n;
	uint64_t k[CAP_MAX];
	struct bkd_frame f[CAP_MAX];
	size_t nj;
	uint64_t jk[CAP_MAX];
	struct bkd_frame j[CAP_MAX];
};

struct rig {
	struct bkd_config cfg;
	struct bkd_engine e;
	uint64_t k;               /* next tick to run */
	double pin_stroke[BKD_CYL_COUNT]; /* strokes at the configured pin pose */
	struct capture cap;
};

static double dist(const double a[2], const double b[2])
{
	return hypot(a[0] - b[0], a[1] - b[1]);
}

static void rig_init_cfg(struct rig *r, uint64_t t_start)
{
	char err[BKD_ERR_MAX];

	if (engine_init(&r->e, &r->cfg, err, sizeof(err)) != 0)
		fail_msg("engine_init: %s", err);
	r->k = engine_tick_index_at_or_after(&r->e, t_start);
	r->pin_stroke[BKD_CYL_BOOM] = dist(r->cfg.pin[BKD_PIN_C], r->cfg.pin[BKD_PIN_E]) - r->cfg.retracted[BKD_CYL_BOOM];
	r->pin_stroke[BKD_CYL_STICK] = dist(r->cfg.pin[BKD_PIN_D], r->cfg.pin[BKD_PIN_J]) - r->cfg.retracted[BKD_CYL_STICK];
	r->pin_stroke[BKD_CYL_BUCKET] = dist(r->cfg.pin[BKD_PIN_H], r->cfg.pin[BKD_PIN_L]) - r->cfg.retracted[BKD_CYL_BUCKET];
	r->cap.n = 0;
	r->cap.nj = 0;
}

static struct rig *rig_new(void)
{
	struct rig *r = calloc(1, sizeof(*r));

	assert_non_null(r);
	config_defaults(&r->cfg);
	/* The built-in geometry is the simulated reference machine exactly. */
	r->cfg.calibrated = true;
	/* An address below 128 may send as soon as it is claimed (J1939-81):
	 * the outputs start at the first tick, as these tests expect; the
	 * 250 ms wait of 0xB0 is test_j1939_claim_first's. */
	r->cfg.source_address = 0x2B;
	return r;
}

/* Run every tick with tick time < t (replay's rule), capturing outputs. */
static void run_before(struct rig *r, uint64_t t)
{
	while (engine_tick_time(&r->e, r->k) < t) {
		struct bkd_frame out[BKD_ENGINE_MAX_OUT];
		size_t n = engine_on_tick(&r->e, r->k, out);

		assert_true(n <= BKD_ENGINE_MAX_OUT);
		for (size_t i = 0; i < n; i++) {
			struct capture *c = &r->cap;

			if (frames_lookup(out[i].id, out[i].extended) == BKD_MSG_NONE) {
				assert_true(c->nj < CAP_MAX);
				c->jk[c->nj] = r->k;
				c->j[c->nj++] = out[i];
				continue;
			}
			assert_true(c->n < CAP_MAX);
			c->k[c->n] = r->k;
			c->f[c->n++] = out[i];
		}
		r->k++;
	}
}

static void feed_frame(struct rig *r, uint64_t t, const struct bkd_frame *f)
{
	struct bkd_stamped_frame sf = { t, *f };

	run_before(r, t);
	engine_on_frame(&r->e, &sf);
}

static void feed(struct rig *r, int cyl, uint64_t t, double stroke, uint8_t status)
{
	struct bkd_cylinder_msg v = { stroke, status };
	struct bkd_frame f;

	frames_encode_cylinder(frames_cylinder_msg((enum bkd_cyl)cyl), &v, &f);
	feed_frame(r, t, &f);
}

/* All three cylinders at the pin pose, every 5 ms from t0 to t1 (both
 * included), 1 ms after each tick; cylinders whose bit is in skip send
 * nothing. */
static void feed_steady(struct rig *r, uint64_t t0, uint64_t t1, unsigned skip)
{
	for (uint64_t t = t0; t <= t1; t += 5 * MS) {
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			if (!(skip & (1u << c)))
				feed(r, c, t, r->pin_stroke[c], 0);
		}
	}
}

/* All three cylinders at the pin pose at t, except cylinder c at v. */
static void feed_pose(struct rig *r, uint64_t t, int c, double v, uint8_t status)
{
	for (int i = 0; i < BKD_CYL_COUNT; i++)
		feed(r, i, t, i == c ? v : r->pin_stroke[i], i == c ? status : 0);
}

static size_t count_msg(const struct capture *c, enum bkd_msg m)
{
	size_t n = 0;

	for (size_t i = 0; i < c->n; i++)
		n += frames_lookup(c->f[i].id, c->f[i].extended) == m;
	return n;
}

/* The last frame of message m produced at tick k or before; fails if none. */
static struct bkd_decoded last_msg(const struct capture *c, enum bkd_msg m, uint64_t *k)
{
	char err[128];
	struct bkd_decoded d = { .msg = BKD_MSG_NONE };

	for (size_t i = c->n; i-- > 0;) {
		if (frames_lookup(c->f[i].id, c->f[i].extended) != m)
			continue;
		if (frames_decode(&c->f[i], &d, err, sizeof(err)) != 0)
			fail_msg("engine produced an undecodable %s: %s", frames_name(m), err);
		if (k)
			*k = c->k[i];
		return d;
	}
	fail_msg("no %s produced", frames_name(m));
	return d;
}

/* ------------------------------------------------------------ init */

static void test_init_refuses_bad_rates(void **state)
{
	struct rig *r = rig_new();
	char err[BKD_ERR_MAX];

	(void)state;
	r->cfg.output_rate_hz = 30.0; /* 200 / 30 is not whole */
	assert_int_equal(engine_init(&r->e, &r->cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "output_rate_hz"));
	config_defaults(&r->cfg);
	r->cfg.status_rate_hz = 0.0;
	assert_int_equal(engine_init(&r->e, &r->cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "status_rate_hz"));
	config_defaults(&r->cfg);
	r->cfg.rate_hz = -1.0;
	assert_int_equal(engine_init(&r->e, &r->cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "rate_hz"));
	config_defaults(&r->cfg);
	r->cfg.max_speed_mps = 0.0;
	assert_int_equal(engine_init(&r->e, &r->cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[sensors] max_speed"));
	config_defaults(&r->cfg);
	assert_int_equal(engine_init(&r->e, &r->cfg, err, sizeof(err)), 0);
	free(r);
}

static void test_filters(void **state)
{
	struct rig *r = rig_new();
	struct bkd_filter fl[8];
	const uint32_t want[] = { 0x18FF1081, 0x18FF1182, 0x18FF1283, 0x18FF1384 };
	size_t n;

	(void)state;
	rig_init_cfg(r, T0);
	n = engine_filters(&r->e, fl, 8);
	assert_int_equal(n, 6);
	for (size_t i = 0; i < 4; i++) {
		assert_int_equal(fl[i].id, want[i]);
		assert_int_equal(fl[i].mask, 0x1FFFFFFF);
		assert_true(fl[i].extended);
	}
	/* address claims (PGN 0xEE00) and requests (0xEA00): any priority,
	 * destination and source */
	assert_int_equal(fl[4].id, 0x00EE0000);
	assert_int_equal(fl[5].id, 0x00EA0000);
	for (size_t i = 4; i < 6; i++) {
		assert_int_equal(fl[i].mask, 0x03FF0000);
		assert_true(fl[i].extended);
	}
	assert_int_equal(engine_filters(&r->e, fl, 2), 2);
	assert_int_equal(engine_filters(&r->e, fl, 0), 0);
	free(r);
}

/* ------------------------------------------------------------ tick grid */

static void test_tick_grid(void **state)
{
	struct rig *r = rig_new();
	uint64_t k;

	(void)state;
	rig_init_cfg(r, 0);
	assert_true(engine_tick_time(&r->e, 0) == 0);
	assert_true(engine_tick_time(&r->e, 3) == 15000);
	/* far from the epoch, where a double of k * 1e6 would lose microseconds */
	k = T0 / 5000;
	assert_true(engine_tick_time(&r->e, k) == T0);
	assert_true(engine_tick_time(&r->e, k + 1) == T0 + 5000);
	assert_true(engine_tick_index_at_or_after(&r->e, T0) == k);
	assert_true(engine_tick_index_at_or_after(&r->e, T0 + 1) == k + 1);
	assert_true(engine_tick_index_at_or_after(&r->e, T0 - 1) == k);
	assert_true(engine_tick_index_at_or_after(&r->e, 0) == 0);
	/* the far end of the grid returns (does not spin on a wrapped time) */
	k = engine_tick_index_at_or_after(&r->e, UINT64_MAX);
	assert_true(engine_tick_time(&r->e, k) > UINT64_MAX - 5000);

	/* a rate that does not divide a second: floor(k * 1e6 / rate) */
	r->cfg.rate_hz = 300.0;
	r->cfg.output_rate_hz = 100.0;
	r->cfg.status_rate_hz = 30.0;
	rig_init_cfg(r, 0);
	assert_true(engine_tick_time(&r->e, 1) == 3333);
	assert_true(engine_tick_time(&r->e, 2) == 6666);
	assert_true(engine_tick_time(&r->e, 3) == 10000);
	for (uint64_t t = T0; t < T0 + 20000; t += 777) {
		k = engine_tick_index_at_or_after(&r->e, t);
		assert_true(engine_tick_time(&r->e, k) >= t);
		assert_true(k == 0 || engine_tick_time(&r->e, k - 1) < t);
	}
	free(r);
}

/* ------------------------------------------------------------ outputs */

static void test_before_all_seen_only_status(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded d;

	(void)state;
	rig_init_cfg(r, T0);
	run_before(r, T0 + 100 * MS);
	/* nothing seen: status (and counters) at 20 Hz only */
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUCKET_ANGLES), 0);
	assert_int_equal(count_msg(&r->cap, BKD_MSG_TRACKER_STATUS), 2);
	d = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_false(d.u.status.valid);
	assert_int_equal(d.u.status.stale_sensors, 7);
	assert_int_equal(engine_stale_mask(&r->e), 7);

	/* boom and stick but never the bucket: still only status */
	feed_steady(r, T0 + 101 * MS, T0 + 300 * MS, BKD_STALE_BIT(BKD_CYL_BUCKET));
	run_before(r, T0 + 301 * MS);
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUCKET_ANGLES), 0);
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUCKET_TIP), 0);
	d = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_false(d.u.status.valid);
	assert_int_equal(d.u.status.stale_sensors, BKD_STALE_BIT(BKD_CYL_BUCKET));
	/* TrackerStatus, TrackerCounters and BusHealth, nothing else */
	assert_int_equal(r->cap.n, count_msg(&r->cap, BKD_MSG_TRACKER_STATUS) * 3);
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUS_HEALTH), count_msg(&r->cap, BKD_MSG_TRACKER_STATUS));
	free(r);
}

/* 100 ms at the configuration's pin pose; the last angles, tip and status. */
static void run_at_pin_pose(struct rig *r, struct bkd_decoded *a, struct bkd_decoded *tip,
			    struct bkd_decoded *st)
{
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	run_before(r, T0 + 102 * MS);
	*a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	*tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	*st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
}

static void test_valid_at_pin_pose(void **state)
{
	struct rig *r = rig_new();
	const double *t = r->cfg.pin[BKD_PIN_T];
	struct bkd_decoded a, tip, st;

	(void)state;
	run_at_pin_pose(r, &a, &tip, &st);
	assert_true(a.u.angles.bits.valid);
	assert_false(a.u.angles.bits.stale);
	assert_true(tip.u.tip.bits.valid);
	assert_true(st.u.status.valid);
	assert_int_equal(st.u.status.stale_sensors, 0);
	/* the pins are a valid pose: the tracker must land on them */
	assert_true(fabs(tip.u.tip.x - t[0]) < 2e-3);
	assert_true(fabs(tip.u.tip.y - t[1]) < 2e-3);
	assert_true(fabs(a.u.angles.boom - atan2(r->cfg.pin[BKD_PIN_I][1], r->cfg.pin[BKD_PIN_I][0])) < 1e-3);
	assert_true(st.u.status.sigma > 0.1);
	/* no swing sensor, no 3-D tip */
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUCKET_TIP_3D), 0);
	assert_true(engine_counters(&r->e)->reseeds >= 1);
	assert_true(engine_last_estimate(&r->e)->flags & BKD_EST_VALID);
	free(r);
}

/* At the pin pose (normal tracking) BucketTip carries the tip's sigma
 * (about 2 mm from the 0.3 mm length noise), and the position frames say
 * Distorted exactly when it exceeds [tracker] tip_sigma_limit; Valid and
 * TrackerStatus.Distorted do not follow it. */
static void test_distorted_from_tip_sigma(void **state)
{
	const double limits[2] = { 0.010, 0.001 };

	(void)state;
	for (int k = 0; k < 2; k++) {
		struct rig *r = rig_new();
		struct bkd_decoded a, tip, st;

		r->cfg.tip_sigma_limit = limits[k];
		run_at_pin_pose(r, &a, &tip, &st);
		assert_true(tip.u.tip.bits.valid);
		assert_true(tip.u.tip.sigma >= 0.0005 && tip.u.tip.sigma <= 0.005);
		assert_int_equal(tip.u.tip.bits.distorted, tip.u.tip.sigma > limits[k]);
		assert_int_equal(a.u.angles.bits.distorted, tip.u.tip.bits.distorted);
		assert_int_equal(k, tip.u.tip.bits.distorted);
		assert_true(a.u.angles.bits.valid);
		assert_false(st.u.status.distorted);
		free(r);
	}
}

/* The last BucketTip's TipSigma after the sensors moved at the pin pose
 * until t1 (the stick at rate m/s from t0, samples every 5 ms), the
 * cylinders in skip silent from hold on. */
static double tip_sigma_after(struct rig *r, uint64_t t0, uint64_t hold, uint64_t t1, unsigned skip,
			      double rate)
{
	for (uint64_t t = t0; t <= t1; t += 5 * MS) {
		const double moved = rate * (double)(t - t0) * 1e-6;

		for (int c = 0; c < BKD_CYL_COUNT; c++)
			if (t < hold || !(skip & (1u << c)))
				feed(r, c, t, r->pin_stroke[c] + (c == 1 ? moved : 0.0), 0);
		run_before(r, t + 1 * MS);
	}
	return last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL).u.tip.sigma;
}

/* TipSigma's lengths: the noise measured on each sensor stands in for
 * length_noise once enough samples are in (noise-free samples: nothing
 * left of the 2 mm), and a sample held while its sensor's frames stop
 * (Stale, still Valid) adds the stroke its rate says it misses. */
static void test_tip_sigma_measures_noise_and_age(void **state)
{
	struct rig *r = rig_new();
	double early, fresh, held;
	struct bkd_decoded tip;

	(void)state;
	rig_init_cfg(r, T0);
	early = tip_sigma_after(r, T0 + 1 * MS, UINT64_MAX, T0 + 101 * MS, 0, 0.0);
	assert_true(early >= 0.001);
	fresh = tip_sigma_after(r, T0 + 106 * MS, UINT64_MAX, T0 + 1006 * MS, 0, 0.0);
	assert_true(fresh <= 0.0005);
	fresh = tip_sigma_after(r, T0 + 1011 * MS, UINT64_MAX, T0 + 1211 * MS, 0, 0.05);
	held = tip_sigma_after(r, T0 + 1216 * MS, T0 + 1216 * MS, T0 + 1241 * MS, 2, 0.05);
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	assert_true(tip.u.tip.bits.valid && tip.u.tip.bits.stale);
	assert_true(held >= 0.003 && held >= 4.0 * fresh);
	free(r);
}

/* After a clock step back the stored samples lie in the future of the new
 * ticks; kept, they would count as fresh until the clock caught up. */
static void test_clock_step_forgets_samples(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded st;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	run_before(r, T0 + 102 * MS);
	assert_true(last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL).u.status.valid);
	engine_clock_step(&r->e, T0 - 1000 * MS);
	r->k = engine_tick_index_at_or_after(&r->e, T0 - 1000 * MS);
	run_before(r, T0 - 900 * MS);
	st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_false(st.u.status.valid);
	assert_int_equal(st.u.status.stale_sensors, 7);
	free(r);
}

/* The sensors' periods are of the old clock's arrivals: after a step back
 * to sensors at another rate (logs joined), each period is measured again
 * on the new clock, so a 50 Hz sensor is not overdue by the 200 Hz
 * period it had (kept, the old arrivals lie ahead of every new frame and
 * none of these would count until the clock caught up with them). */
static void test_clock_step_measures_periods_again(void **state)
{
	struct rig *r = rig_new();
	const uint64_t t1 = T0 - 50000 * MS;
	size_t from, stale = 0, tips = 0;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 1000 * MS, 0);
	run_before(r, T0 + 1001 * MS);
	engine_clock_step(&r->e, t1);
	r->k = engine_tick_index_at_or_after(&r->e, t1);
	from = 0;
	for (uint64_t t = t1 + 1 * MS; t <= t1 + 1000 * MS; t += 20 * MS) {
		if (!from && t > t1 + 500 * MS)
			from = r->cap.n;
		for (int c = 0; c < BKD_CYL_COUNT; c++)
			feed(r, c, t, r->pin_stroke[c], 0);
	}
	run_before(r, t1 + 1001 * MS);
	for (size_t i = from; i < r->cap.n; i++) {
		struct bkd_decoded d;

		if (frames_lookup(r->cap.f[i].id, r->cap.f[i].extended) != BKD_MSG_BUCKET_TIP)
			continue;
		assert_int_equal(frames_decode(&r->cap.f[i], &d, NULL, 0), 0);
		tips++;
		stale += d.u.tip.bits.stale || !d.u.tip.bits.valid;
	}
	assert_true(tips >= 90);
	assert_int_equal(stale, 0);
	free(r);
}

/* Frames on the new clock before its first tick: the tracker re-seeds
 * from them all the same, its state (and the undistorted stage's
 * history) being a series of the old samples. */
static void test_clock_step_reseeds(void **state)
{
	struct rig *r = rig_new();
	const uint64_t t1 = T0 - 50000 * MS;
	uint32_t reseeds;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	run_before(r, T0 + 102 * MS);
	reseeds = engine_counters(&r->e)->reseeds;
	assert_int_equal(reseeds, 1);
	engine_clock_step(&r->e, t1);
	r->k = engine_tick_index_at_or_after(&r->e, t1);
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		feed(r, c, t1 - 2 * MS, r->pin_stroke[c], 0);
	run_before(r, t1 + 1 * MS);
	assert_int_equal(engine_counters(&r->e)->reseeds, reseeds + 1);
	assert_true(last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL).u.status.reseeded);
	free(r);
}

/* Samples stamped far ahead of the clock, the engine not told of a step
 * (a log joined out of order, a frame fed directly): they are stale, so
 * never held as fresh, and the frames of the new clock replace them. The
 * tip then is the one a fresh engine gives for the new frames. */
static void test_samples_far_ahead_are_stale(void **state)
{
	struct rig *r = rig_new(), *fresh = rig_new();
	const uint64_t t1 = T0 - 50000 * MS;
	struct bkd_decoded a, b;

	(void)state;
	rig_init_cfg(r, T0);
	rig_init_cfg(fresh, t1);
	feed_steady(r, T0 + 1 * MS, T0 + 201 * MS, 0);
	run_before(r, T0 + 202 * MS);
	r->k = engine_tick_index_at_or_after(&r->e, t1);
	for (uint64_t t = t1 + 1 * MS; t <= t1 + 201 * MS; t += 5 * MS) {
		feed_pose(r, t, BKD_CYL_BOOM, r->pin_stroke[BKD_CYL_BOOM] + 0.05, 0);
		feed_pose(fresh, t, BKD_CYL_BOOM, fresh->pin_stroke[BKD_CYL_BOOM] + 0.05, 0);
	}
	run_before(r, t1 + 202 * MS);
	run_before(fresh, t1 + 202 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	b = last_msg(&fresh->cap, BKD_MSG_BUCKET_TIP, NULL);
	assert_true(a.u.tip.bits.valid && !a.u.tip.bits.stale && b.u.tip.bits.valid);
	assert_true(fabs(a.u.tip.x - b.u.tip.x) < 1e-3 && fabs(a.u.tip.y - b.u.tip.y) < 1e-3);
	free(r);
	free(fresh);
}

/* BusHealth: the shell's counts as given, mod 65536; BusTrouble in the
 * first BusHealth after any of them or the error frames grew, and not in
 * the one after that; clock steps counted by the engine itself. */
static void test_bus_health(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded b;
	struct bkd_frame err = { .id = 0x20, .extended = false, .error = true, .len = 8 };

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	run_before(r, T0 + 102 * MS);
	b = last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL);
	assert_false(b.u.bus.trouble);
	assert_int_equal(b.u.bus.tx_dropped, 0);
	assert_int_equal(b.u.bus.clock_steps, 0);

	engine_note_bus(&r->e, &(struct bkd_bus_tally){ .tx_dropped = 65536 + 7, .late_unsent = 3,
							.rx_dropped = 2 });
	feed_steady(r, T0 + 106 * MS, T0 + 151 * MS, 0);
	run_before(r, T0 + 152 * MS);
	b = last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL);
	assert_true(b.u.bus.trouble);
	assert_int_equal(b.u.bus.tx_dropped, 7);
	assert_int_equal(b.u.bus.late_unsent, 3);
	assert_int_equal(b.u.bus.rx_dropped, 2);
	/* nothing new: the next one is clear, the counts stay */
	feed_steady(r, T0 + 156 * MS, T0 + 201 * MS, 0);
	run_before(r, T0 + 202 * MS);
	b = last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL);
	assert_false(b.u.bus.trouble);
	assert_int_equal(b.u.bus.tx_dropped, 7);
	/* each count alone sets it, and so does an error frame */
	engine_note_bus(&r->e, &(struct bkd_bus_tally){ .tx_dropped = 65536 + 7, .late_unsent = 3,
							.rx_dropped = 3 });
	run_before(r, T0 + 252 * MS);
	assert_true(last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL).u.bus.trouble);
	run_before(r, T0 + 302 * MS);
	assert_false(last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL).u.bus.trouble);
	feed_frame(r, T0 + 303 * MS, &err);
	run_before(r, T0 + 352 * MS);
	assert_true(last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL).u.bus.trouble);
	engine_clock_step(&r->e, T0 + 352 * MS);
	engine_clock_step(&r->e, T0 + 352 * MS);
	run_before(r, T0 + 402 * MS);
	assert_int_equal(last_msg(&r->cap, BKD_MSG_BUS_HEALTH, NULL).u.bus.clock_steps, 2);
	free(r);
}

static void test_decimation_and_counters_by_tick(void **state)
{
	struct rig *r = rig_new();
	size_t angles = 0, rates = 0, status = 0;

	(void)state;
	r->cfg.output_rate_hz = 100.0;
	r->cfg.status_rate_hz = 20.0;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 400 * MS, 0);
	run_before(r, T0 + 401 * MS);
	for (size_t i = 0; i < r->cap.n; i++) {
		enum bkd_msg m = frames_lookup(r->cap.f[i].id, true);
		struct bkd_decoded d;
		unsigned counter;

		assert_int_equal(frames_decode(&r->cap.f[i], &d, NULL, 0), 0);
		switch (m) {
		case BKD_MSG_BUCKET_ANGLES: counter = d.u.angles.bits.counter; angles++;
			assert_int_equal(r->cap.k[i] % 2, 0); break;
		case BKD_MSG_BUCKET_TIP: counter = d.u.tip.bits.counter;
			assert_int_equal(r->cap.k[i] % 2, 0); break;
		case BKD_MSG_BUCKET_RATES: counter = d.u.rates.bits.counter; rates++;
			assert_int_equal(r->cap.k[i] % 2, 0); break;
		case BKD_MSG_TRACKER_STATUS: counter = d.u.status.counter; status++;
			assert_int_equal(r->cap.k[i] % 10, 0); break;
		case BKD_MSG_TRACKER_COUNTERS: counter = d.u.counters.counter;
			assert_int_equal(r->cap.k[i] % 10, 0); break;
		case BKD_MSG_BUS_HEALTH: counter = d.u.bus.counter;
			assert_int_equal(r->cap.k[i] % 10, 0); break;
		default: fail_msg("unexpected %s", frames_name(m)); return;
		}
		/* the rolling counter is the tick index, not a frame count */
		assert_int_equal(counter, r->cap.k[i] & 0x0F);
		assert_int_equal(r->cap.f[i].id & 0xFF, 0x2B);
	}
	/* ticks T0+5ms .. T0+400ms: 80 ticks, angles on the 40 even ones
	 * (the first tick, at T0, came before any frame) */
	assert_int_equal(angles, 40);
	assert_int_equal(rates, angles); /* BucketRates goes out with BucketAngles */
	assert_int_equal(status, 9); /* ticks 0, 10, ..., 80 */
	/* and the address claim, the first frame of all */
	assert_int_equal(r->cap.nj, 1);
	assert_int_equal(r->cap.jk[0], r->cap.k[0]);
	assert_int_equal(engine_counters(&r->e)->frames_out, r->cap.n + r->cap.nj);
	free(r);
}

/* Every output from [bus] source_address, with [bus] priority. */
static void test_source_address(void **state)
{
	struct rig *r = rig_new();

	(void)state;
	r->cfg.source_address = 0x2A;
	r->cfg.priority = 3;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 50 * MS, 0);
	run_before(r, T0 + 51 * MS);
	assert_true(r->cap.n > 0);
	for (size_t i = 0; i < r->cap.n; i++) {
		assert_int_equal(r->cap.f[i].id & 0xFF, 0x2A);
		assert_int_equal(r->cap.f[i].id >> 26, 3);
	}
	free(r);
}

/* ------------------------------------------------------------ rejection */

static void test_rejection_rules(void **state)
{
	struct rig *r = rig_new();
	const struct bkd_counters *c;
	struct bkd_frame f;
	struct bkd_cylinder_msg v = { 1.0, 0 };
	struct bkd_decoded st, cm;
	uint64_t t = T0 + 1 * MS;

	(void)state;
	rig_init_cfg(r, T0);
	c = engine_counters(&r->e);

	feed(r, BKD_CYL_BOOM, t, 1.0, 0);
	assert_int_equal(c->frames_in, 1);

	/* wrong DLC */
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &f);
	f.len = 7;
	feed_frame(r, t + 1, &f);
	assert_int_equal(c->rejected[BKD_REJECT_BAD_DLC], 1);

	/* a CAN FD frame with a cylinder's id (a sensor switched to FD):
	 * refused and counted, the sample not taken */
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &f);
	f.fd = true;
	feed_frame(r, t + 1, &f);
	assert_int_equal(c->rejected[BKD_REJECT_CAN_FD], 1);
	assert_int_equal(c->frames_in, 1);

	/* SensorStatus != 0 */
	feed(r, BKD_CYL_BOOM, t + 2, 1.0, 3);
	assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], 1);

	/* outside 0..stroke (boom stroke 2.5 m) */
	feed(r, BKD_CYL_BOOM, t + 3, 2.5003, 0); /* past the 0.1 mm end_stop_tolerance */
	assert_int_equal(c->rejected[BKD_REJECT_OUT_OF_RANGE], 1);
	feed(r, BKD_CYL_BOOM, t + 4, 2.5, 0); /* the end itself is in */
	assert_int_equal(c->rejected[BKD_REJECT_OUT_OF_RANGE], 1);
	/* ... but 1.5 m in 4 us is too fast: held until the next frame */
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 0);
	assert_int_equal(c->frames_in, 1);

	/* too fast: 1 m/s over 5 ms is 5 mm, plus the 1 mm allowance; this
	 * one disagrees with both the held 2.5 and the accepted 1.0, so the
	 * held one was a glitch, and this one is held in turn */
	feed(r, BKD_CYL_BOOM, t + 5 * MS, 1.0065, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 1);
	/* agrees with the accepted sample: the held 1.0065 was a glitch */
	feed(r, BKD_CYL_BOOM, t + 5 * MS, 1.0055, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 2);
	assert_int_equal(c->frames_in, 2);
	/* measured from the last ACCEPTED sample (1.0055 at t + 5 ms) */
	feed(r, BKD_CYL_BOOM, t + 10 * MS, 1.0055 + 0.0059, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 2);
	assert_int_equal(c->frames_in, 3);

	/* bunched samples (a burst after a stalled sender) are judged over
	 * one tick period, not over the 0.1 ms between their arrivals: 4 mm
	 * is within 1 m/s over 5 ms plus the allowance */
	feed(r, BKD_CYL_BOOM, t + 10 * MS + 100, 1.0055 + 0.0059 + 0.004, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 2);
	assert_int_equal(c->frames_in, 4);
	/* ... but 7 mm is not: held */
	feed(r, BKD_CYL_BOOM, t + 10 * MS + 200, 1.0055 + 0.0059 + 0.004 + 0.007, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 2);
	assert_int_equal(c->frames_in, 4);

	/* a stale sensor takes the next in-range sample whatever the jump,
	 * or one glitch during a dropout would lock it out for good; the
	 * frame still held is a glitch */
	feed(r, BKD_CYL_BOOM, t + 200 * MS, 2.0, 0);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 3);
	assert_int_equal(c->frames_in, 5);

	/* unknown ids: standard, another source address, a remote request */
	f = (struct bkd_frame){ .id = 0x123, .len = 8 };
	feed_frame(r, t + 201 * MS, &f);
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &f);
	f.id = 0x18FF1080;
	feed_frame(r, t + 201 * MS, &f);
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &f);
	f.rtr = true;
	feed_frame(r, t + 201 * MS, &f);
	assert_int_equal(c->unknown_id, 3);

	/* error frames */
	f = (struct bkd_frame){ .id = 0x04, .error = true, .len = 8 };
	feed_frame(r, t + 202 * MS, &f);
	assert_int_equal(c->error_frames, 1);

	/* swing: bad DLC and faults are counted as for the cylinders */
	{
		struct bkd_swing_msg s = { 0.5, 1 };

		frames_encode_swing(&s, &f);
		feed_frame(r, t + 203 * MS, &f);
		assert_int_equal(c->rejected[BKD_REJECT_SENSOR_FAULT], 2);
		f.len = 2;
		feed_frame(r, t + 203 * MS, &f);
		assert_int_equal(c->rejected[BKD_REJECT_BAD_DLC], 2);
	}
	assert_int_equal(c->frames_in, 5);

	/* the counts on the bus */
	run_before(r, t + 300 * MS);
	st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	cm = last_msg(&r->cap, BKD_MSG_TRACKER_COUNTERS, NULL);
	assert_int_equal(st.u.status.rejected, 2 + 2 + 1 + 3 + 1);
	assert_int_equal(cm.u.counters.rejected[BKD_REJECT_CAN_FD], 1);
	assert_int_equal(cm.u.counters.rejected[BKD_REJECT_BAD_DLC], 2);
	assert_int_equal(cm.u.counters.rejected[BKD_REJECT_SENSOR_FAULT], 2);
	assert_int_equal(cm.u.counters.rejected[BKD_REJECT_OUT_OF_RANGE], 1);
	assert_int_equal(cm.u.counters.rejected[BKD_REJECT_TOO_FAST], 3);
	assert_int_equal(cm.u.counters.unknown_id, 3);
	assert_int_equal(cm.u.counters.error_frames, 1);
	free(r);
}

/* The first sample after a dropout is taken whatever it is; if that one
 * was a glitch, the true samples after it look too fast, are refused, and
 * so let it go stale in turn: the sensor is back on the true value within
 * stale_after_s, never locked on the glitch. */
static void test_glitch_after_dropout_recovers(void **state)
{
	struct rig *r = rig_new();
	const struct bkd_counters *c;
	const double truth = 1.0, glitch = 2.0;
	uint64_t t, back = 0;

	(void)state;
	rig_init_cfg(r, T0);
	c = engine_counters(&r->e);
	feed(r, BKD_CYL_BOOM, T0 + 1 * MS, truth, 0);
	/* 100 ms dropout, then a glitch */
	t = T0 + 101 * MS;
	feed(r, BKD_CYL_BOOM, t, glitch, 0);
	assert_int_equal(c->frames_in, 2);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 0);
	for (t += 5 * MS; t < T0 + 300 * MS; t += 5 * MS) {
		uint32_t before = c->frames_in;

		feed(r, BKD_CYL_BOOM, t, truth, 0);
		if (c->frames_in > before && !back)
			back = t;
	}
	assert_true(back != 0);
	assert_true(c->rejected[BKD_REJECT_TOO_FAST] >= 1);
	/* refused while the glitch was fresh, accepted once it went stale */
	assert_true(back > T0 + 101 * MS + 50 * MS);
	assert_true(back <= T0 + 101 * MS + 50 * MS + 5 * MS);
	free(r);
}

/* ------------------------------------------------------------ issue 15 */

/* A bucket dump faster than max_speed (2 m/s, 10 mm per 5 ms frame) is
 * real motion: after the first frame is held, every frame is accepted,
 * the event is counted once, nothing is rejected, and the outputs are
 * flagged Stale only while a frame is held. */
static void test_fast_motion_tracked(void **state)
{
	struct rig *r = rig_new();
	const struct bkd_counters *c;
	const int b = BKD_CYL_BUCKET;
	double v = 0.0;
	uint64_t t = T0 + 1 * MS;
	int stale_ticks = 0;

	(void)state;
	rig_init_cfg(r, T0);
	c = engine_counters(&r->e);
	feed_steady(r, T0 + 1 * MS, T0 + 51 * MS, 0);
	for (int i = 1; i <= 40; i++) {
		t = T0 + 56 * MS + (uint64_t)(i - 1) * 5 * MS;
		v = r->pin_stroke[b] - 0.010 * i;
		feed_pose(r, t, b, v, 0);
		run_before(r, t + 1);
		stale_ticks += (engine_stale_mask(&r->e) & BKD_STALE_BIT(b)) != 0;
	}
	run_before(r, t + 2 * MS);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 0);
	assert_int_equal(c->fast_motion, 1);
	assert_int_equal(c->frames_in, 11 * 3 + 40 * 3);
	/* held for one frame at the start of the motion only */
	assert_true(stale_ticks >= 1 && stale_ticks <= 2);
	assert_int_equal(engine_stale_mask(&r->e), 0);
	assert_true(last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL).u.tip.bits.valid);
	assert_false(last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL).u.tip.bits.stale);
	free(r);
}

/* The angle of output i (boom, stick, bucket) of a BucketAngles frame. */
static double angle_of(const struct bkd_decoded *d, int i)
{
	return i == 0 ? d->u.angles.boom : i == 1 ? d->u.angles.stick : d->u.angles.bucket;
}

static double rate_of(const struct bkd_decoded *d, int i)
{
	return i == 0 ? d->u.rates.boom : i == 1 ? d->u.rates.stick : d->u.rates.bucket;
}

/* Every cylinder moving at its own steady stroke rate: BucketRates are
 * the angles' derivatives at the instant SampleAge before the tick
 * (checked against a central difference of BucketAngles around it), not
 * valid before a smoothing_window of samples, and zero and invalid with
 * the positions once a cylinder has expired. */
static void test_rates_follow_strokes(void **state)
{
	static const double speed[BKD_CYL_COUNT] = { 0.05, -0.08, 0.1 }; /* m/s */
	struct rig *r = rig_new();
	struct bkd_decoded d, a0, a1;
	uint64_t t = T0 + 1 * MS, k, half;
	bool any_invalid = false;

	(void)state;
	rig_init_cfg(r, T0);
	for (int i = 0; i < 100; i++, t += 5 * MS)
		for (int c = 0; c < BKD_CYL_COUNT; c++)
			feed(r, c, t, r->pin_stroke[c] + speed[c] * (double)i * 5e-3 - 0.1 * (c == 2), 0);
	run_before(r, t);
	for (size_t i = 0; i < r->cap.n; i++) {
		if (frames_lookup(r->cap.f[i].id, true) != BKD_MSG_BUCKET_RATES || r->cap.k[i] > r->cap.k[0] + 10)
			continue;
		assert_int_equal(frames_decode(&r->cap.f[i], &d, NULL, 0), 0);
		any_invalid |= !d.u.rates.bits.valid;
	}
	assert_true(any_invalid); /* the first ticks have no smoothing_window yet */
	d = last_msg(&r->cap, BKD_MSG_BUCKET_RATES, &k);
	assert_true(d.u.rates.bits.valid);
	assert_false(d.u.rates.bits.distorted);
	assert_true(d.u.rates.sample_age > 0.0 && d.u.rates.sample_age < r->cfg.smoothing_window);
	/* angles at k and k - 2 * age (in ticks): their difference is
	 * centred on the rates' instant */
	half = (uint64_t)llround(d.u.rates.sample_age * r->cfg.rate_hz);
	a1 = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	for (size_t i = r->cap.n; i-- > 0;) {
		if (frames_lookup(r->cap.f[i].id, true) == BKD_MSG_BUCKET_ANGLES && r->cap.k[i] == k - 2 * half)
			assert_int_equal(frames_decode(&r->cap.f[i], &a0, NULL, 0), 0);
	}
	for (int i = 0; i < 3; i++) {
		double diff = (angle_of(&a1, i) - angle_of(&a0, i)) * r->cfg.rate_hz / (double)(2 * half);

		if (!(fabs(rate_of(&d, i) - diff) < 5e-3))
			fail_msg("rate %d: %.4f rad/s, angles give %.4f", i, rate_of(&d, i), diff);
		assert_true(fabs(diff) > 0.01); /* the joints do move */
	}
	/* silence past stale_after + invalid_after: invalid, zero */
	run_before(r, t + bkd_seconds_to_us(r->cfg.stale_after_s + r->cfg.invalid_after_s) + 20 * MS);
	d = last_msg(&r->cap, BKD_MSG_BUCKET_RATES, NULL);
	assert_false(last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL).u.angles.bits.valid);
	assert_false(d.u.rates.bits.valid);
	assert_true(d.u.rates.boom == 0.0 && d.u.rates.stick == 0.0 && d.u.rates.bucket == 0.0);
	assert_true(d.u.rates.sample_age == 0.0);
	free(r);
}

/* Every cylinder at its own steady stroke rate, sampled at time offsets
 * off[c] after each 5 ms grid step (from 1 ms after a tick), for n
 * samples, with [tracker] sample_instant = instant; then the last
 * BucketAngles. */
static struct bkd_decoded steady_run(const uint64_t off[BKD_CYL_COUNT], int n,
				     enum bkd_sample_instant instant)
{
	static const double speed[BKD_CYL_COUNT] = { 0.2, -0.25, 0.3 }; /* m/s */
	struct rig *r = rig_new();
	struct bkd_decoded a;
	uint64_t t = T0 + 1 * MS;

	r->cfg.sample_instant = instant;
	rig_init_cfg(r, T0);
	for (int i = 0; i < n; i++, t += 5 * MS)
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			double at = (double)i * 5e-3 + (double)off[c] * 1e-6;

			feed(r, c, t + off[c], r->pin_stroke[c] + speed[c] * at - 0.1 * (c == 2), 0);
		}
	run_before(r, t);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.valid);
	free(r);
	return a;
}

/* Sensors sampling at their own phases (0, 1.5 and 3.5 ms into each
 * period): with sample_instant = median the tracker gets their lengths
 * at one instant, the median sample time, so its angles are those of all
 * three sampled then; with newest (the default) they are the lengths as
 * sampled, 1.5 to 2 ms of motion off that pose. */
static void test_lengths_at_one_instant(void **state)
{
	static const uint64_t phased[BKD_CYL_COUNT] = { 0, 1500, 3500 };
	static const uint64_t at_median[BKD_CYL_COUNT] = { 1500, 1500, 1500 };
	struct bkd_decoded a = steady_run(phased, 100, BKD_INSTANT_MEDIAN);
	struct bkd_decoded raw = steady_run(phased, 100, BKD_INSTANT_NEWEST);
	struct bkd_decoded b = steady_run(at_median, 100, BKD_INSTANT_NEWEST);
	struct bkd_decoded b0 = steady_run(at_median, 99, BKD_INSTANT_NEWEST);
	double worst_raw = 0.0;

	(void)state;
	for (int i = 0; i < 3; i++) {
		/* the angle's motion over the 2 ms the bucket sensor is off */
		double off = fabs(angle_of(&b, i) - angle_of(&b0, i)) * 2.0 / 5.0;

		assert_true(off > 1e-4);
		if (!(fabs(angle_of(&a, i) - angle_of(&b, i)) < 0.05 * off))
			fail_msg("angle %d: %.3g rad from the pose at the median time (2 ms of motion: %.3g)", i,
				 fabs(angle_of(&a, i) - angle_of(&b, i)), off);
		if (fabs(angle_of(&raw, i) - angle_of(&b, i)) / off > worst_raw)
			worst_raw = fabs(angle_of(&raw, i) - angle_of(&b, i)) / off;
	}
	/* as sampled, some angle is a good part of that motion off */
	assert_true(worst_raw > 0.3);
}

/*
 * BucketRates' fit window, counted in samples: all three cylinders every
 * 5 ms from 1 ms after a tick. The tick after frame i fits the frames of
 * the last smoothing_window before the newest (80 ms: n = min(i + 1, 17)
 * of them), valid only once they cover that span to within the overdue
 * allowance (2 periods: 5 (n - 1) + 10 >= 80 ms, n >= 15), and SampleAge
 * is the tick's distance from the middle of their times, 4 ms + 2.5 (n - 1)
 * ms, to the frame's 1 ms.
 */
static void test_rates_age_and_span(void **state)
{
	struct rig *r = rig_new();
	uint64_t t = T0 + 1 * MS;
	int first_valid = -1;

	(void)state;
	rig_init_cfg(r, T0);
	assert_true(fabs(r->cfg.smoothing_window - 0.08) < 1e-12);
	for (int i = 0; i < 40; i++, t += 5 * MS) {
		struct bkd_decoded d;
		int n = i + 1 < 17 ? i + 1 : 17;

		for (int c = 0; c < BKD_CYL_COUNT; c++)
			feed(r, c, t, r->pin_stroke[c] + 0.05 * (double)i * 5e-3 - 0.1 * (c == 2), 0);
		r->cap.n = 0;
		run_before(r, t + 5 * MS);
		assert_true(count_msg(&r->cap, BKD_MSG_BUCKET_RATES) == 1);
		d = last_msg(&r->cap, BKD_MSG_BUCKET_RATES, NULL);
		if (!d.u.rates.bits.valid)
			continue;
		if (first_valid < 0)
			first_valid = i;
		if (!(fabs(d.u.rates.sample_age - (4.0 + 2.5 * (n - 1)) * 1e-3) <= 0.5e-3 + 1e-9))
			fail_msg("frame %d: SampleAge %.4f s, %d samples give %.4f s", i,
				 d.u.rates.sample_age, n, (4.0 + 2.5 * (n - 1)) * 1e-3);
	}
	assert_int_equal(first_valid, 14);
	free(r);
}

/* A lone frame that disagrees with both neighbours is a glitch, also in
 * the middle of a fast motion; the motion goes on being tracked. */
/* Motion just past max_speed for one frame, which the next frame confirms
 * by lying on the line through it (within the 1 mm allowance), is motion,
 * not a glitch: both are accepted and nothing is counted too fast. A
 * frame off that line still is. */
static void test_just_past_the_limit(void **state)
{
	struct rig *r = rig_new();
	const double lim = r->cfg.max_speed_mps * 0.005; /* m per 5 ms frame */
	double s0;
	uint32_t in0;

	(void)state;
	rig_init_cfg(r, T0);
	s0 = r->pin_stroke[BKD_CYL_BOOM];
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	in0 = engine_counters(&r->e)->frames_in;
	/* 0.2 mm past the band after 5 ms, back inside it after 10 ms,
	 * 0.8 mm off the line between */
	feed(r, BKD_CYL_BOOM, T0 + 106 * MS, s0 + lim + 0.0012, 0);
	feed(r, BKD_CYL_BOOM, T0 + 111 * MS, s0 + 2 * lim + 0.0008, 0);
	assert_int_equal(engine_counters(&r->e)->rejected[BKD_REJECT_TOO_FAST], 0);
	assert_int_equal(engine_counters(&r->e)->frames_in, in0 + 2);
	/* a frame 3 mm off the line through its neighbours is a glitch */
	feed(r, BKD_CYL_BOOM, T0 + 116 * MS, s0 + 3 * lim + 0.0040, 0);
	feed(r, BKD_CYL_BOOM, T0 + 121 * MS, s0 + 4 * lim - 0.0005, 0);
	assert_int_equal(engine_counters(&r->e)->rejected[BKD_REJECT_TOO_FAST], 1);
	free(r);
}

static void test_glitch_in_fast_motion(void **state)
{
	struct rig *r = rig_new();
	const struct bkd_counters *c;
	const int b = BKD_CYL_BUCKET;
	uint64_t t;

	(void)state;
	rig_init_cfg(r, T0);
	c = engine_counters(&r->e);
	feed_steady(r, T0 + 1 * MS, T0 + 51 * MS, 0);
	for (int i = 1; i <= 30; i++) {
		double v = r->pin_stroke[b] - 0.010 * i;

		t = T0 + 56 * MS + (uint64_t)(i - 1) * 5 * MS;
		feed_pose(r, t, b, i == 15 ? v + 0.08 : v, 0);
	}
	run_before(r, t + 2 * MS);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 1);
	assert_int_equal(c->fast_motion, 1);
	assert_int_equal(c->frames_in, 11 * 3 + 30 * 3 - 1);
	assert_int_equal(engine_stale_mask(&r->e), 0);
	free(r);
}

/* A sensor that reports a fault flags the outputs at the next tick (its
 * held value is Stale), and a healthy frame clears it. */
static void test_sensor_fault_flags_at_once(void **state)
{
	struct rig *r = rig_new();
	const int s = BKD_CYL_STICK;
	struct bkd_decoded tip;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 51 * MS, 0);
	feed_pose(r, T0 + 56 * MS, s, r->pin_stroke[s], 7);
	run_before(r, T0 + 61 * MS); /* the tick at T0 + 60 ms */
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	assert_true(tip.u.tip.bits.stale);
	assert_true(tip.u.tip.bits.valid);
	assert_int_equal(engine_stale_mask(&r->e), BKD_STALE_BIT(s));
	feed_steady(r, T0 + 61 * MS, T0 + 61 * MS, 0);
	run_before(r, T0 + 66 * MS);
	assert_false(last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL).u.tip.bits.stale);
	free(r);
}

/* The swing angle has a configured range and speed rule, counted in the
 * same classes as the cylinders'; a single-turn sensor passing its wrap
 * is not a jump. */
static void test_swing_range_and_speed(void **state)
{
	struct rig *r = rig_new();
	const struct bkd_counters *c;
	struct bkd_frame f;
	const double angles[] = { 3.14, 3.142, 3.1435, -3.1382, /* wrapped: 2 mm rad steps */
				  7.0,                          /* outside +-2 pi */
				  -2.0,                         /* a jump, alone */
				  -3.136 };
	uint64_t t = T0 + 1 * MS;

	(void)state;
	r->cfg.swing_min = -4.0;
	r->cfg.swing_max = 4.0;
	r->cfg.swing_max_speed = 1.0;
	rig_init_cfg(r, T0);
	c = engine_counters(&r->e);
	for (size_t i = 0; i < sizeof(angles) / sizeof(angles[0]); i++, t += 5 * MS) {
		struct bkd_swing_msg m = { angles[i], 0 };

		frames_encode_swing(&m, &f);
		feed_frame(r, t, &f);
	}
	assert_int_equal(c->rejected[BKD_REJECT_OUT_OF_RANGE], 1);
	assert_int_equal(c->rejected[BKD_REJECT_TOO_FAST], 1);
	assert_int_equal(c->frames_in, 5);
	free(r);
}

/* A stroke a hair past its end stop (0.01 mm) is inside end_stop_tolerance
 * in the engine and in the tracker: accepted and tracked, Valid. */
static void test_end_stop_tolerance(void **state)
{
	struct rig *r = rig_new();
	const int b = BKD_CYL_BOOM;
	struct bkd_decoded tip;

	(void)state;
	rig_init_cfg(r, T0);
	for (uint64_t t = T0 + 1 * MS; t <= T0 + 31 * MS; t += 5 * MS)
		feed_pose(r, t, b, r->cfg.stroke[b] + 1e-5, 0);
	run_before(r, T0 + 32 * MS);
	assert_int_equal(engine_counters(&r->e)->rejected[BKD_REJECT_OUT_OF_RANGE], 0);
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	assert_true(tip.u.tip.bits.valid);
	assert_false(engine_last_estimate(&r->e)->flags & BKD_EST_OUT_OF_STROKE);
	free(r);
}

/* ------------------------------------------------------------ staleness */

static void check_finite_frames(const struct capture *cap)
{
	for (size_t i = 0; i < cap->n; i++) {
		struct bkd_decoded d;
		const double *v;
		size_t nv;

		assert_int_equal(frames_decode(&cap->f[i], &d, NULL, 0), 0);
		switch (d.msg) {
		case BKD_MSG_BUCKET_ANGLES: v = &d.u.angles.boom; nv = 3;
			assert_false(d.u.angles.bits.saturated); break;
		case BKD_MSG_BUCKET_TIP: v = &d.u.tip.x; nv = 2;
			assert_false(d.u.tip.bits.saturated); break;
		case BKD_MSG_BUCKET_TIP_3D: v = &d.u.tip3d.x; nv = 3; break;
		case BKD_MSG_TRACKER_STATUS: v = &d.u.status.sigma; nv = 3; break;
		default: continue;
		}
		for (size_t j = 0; j < nv; j++)
			assert_true(isfinite(v[j]));
	}
}

/* Frames that arrive bunched (a loaded gateway delivering a backlog at
 * once) do not shrink the sensor's period: after a burst, a sample one
 * period and a bit old is not overdue. */
static void test_bunched_frames_keep_the_period(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded a;
	const uint64_t burst = T0 + 141 * MS;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	/* a 40 ms stall, then the eight samples of each cylinder it held
	 * back, delivered 50 us apart */
	for (int i = 0; i < 8; i++)
		for (int c = 0; c < BKD_CYL_COUNT; c++)
			feed(r, c, burst + (uint64_t)i * 50u, r->pin_stroke[c], 0);
	/* 7 ms after the burst: under two periods of 5 ms */
	run_before(r, burst + 7 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.valid);
	assert_false(a.u.angles.bits.stale);
	/* and the period still flags a silent sensor at two periods: the
	 * first tick more than 10 ms after the newest sample is at 155 ms */
	run_before(r, burst + 15 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.stale);
	free(r);
}

/*
 * Frames delivered in pairs 0.6 ms apart every 10.6 ms (a starved
 * gateway): the sensor still sends every 5.3 ms, and a sample 11 ms old
 * is overdue. A smoothed interval that skipped the bunched ones measured
 * 10.6 ms and let samples go 21 ms old unflagged.
 */
static void test_paired_frames_measure_the_sensor(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded a;
	uint64_t t = T0 + 1 * MS;

	(void)state;
	rig_init_cfg(r, T0);
	for (int i = 0; i < 20; i++, t += 10600u)
		for (int j = 0; j < 2; j++)
			for (int c = 0; c < BKD_CYL_COUNT; c++)
				feed(r, c, t + (uint64_t)j * 600u, r->pin_stroke[c], 0);
	t -= 10600u - 600u; /* the newest samples */
	run_before(r, t + 4 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.valid);
	assert_false(a.u.angles.bits.stale);
	/* the last tick before t + 16 ms is more than 11 ms after t */
	run_before(r, t + 16 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.stale);
	free(r);
}

static void test_stale_invalid_recover(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded a, tip, st;
	uint64_t k, reseeds;
	const unsigned bucket = BKD_STALE_BIT(BKD_CYL_BUCKET);

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 101 * MS, 0);
	reseeds = engine_counters(&r->e)->reseeds;

	/* the bucket sensor goes quiet after T0 + 101 ms; 8 ms later its
	 * sample is not overdue yet (2 periods of 5 ms) ... */
	feed_steady(r, T0 + 106 * MS, T0 + 106 * MS, bucket);
	run_before(r, T0 + 110 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_false(a.u.angles.bits.stale);
	assert_true(a.u.angles.bits.valid);
	/* ... 14 ms later it is, long before stale_after (50 ms) */
	feed_steady(r, T0 + 111 * MS, T0 + 111 * MS, bucket);
	run_before(r, T0 + 116 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	assert_true(a.u.angles.bits.stale);
	assert_true(a.u.angles.bits.valid);
	assert_int_equal(engine_stale_mask(&r->e), bucket);
	feed_steady(r, T0 + 116 * MS, T0 + 141 * MS, bucket);

	/* 100 ms of silence: stale, held, still valid */
	feed_steady(r, T0 + 146 * MS, T0 + 201 * MS, bucket);
	run_before(r, T0 + 202 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_true(a.u.angles.bits.stale);
	assert_true(a.u.angles.bits.valid);
	assert_true(tip.u.tip.bits.stale);
	assert_true(fabs(tip.u.tip.x - r->cfg.pin[BKD_PIN_T][0]) < 2e-3);
	assert_int_equal(st.u.status.stale_sensors, bucket);
	assert_int_equal(engine_stale_mask(&r->e), bucket);
	assert_true(st.u.status.valid);

	/* stale for longer than invalid_after (250 ms): invalid, zero */
	feed_steady(r, T0 + 206 * MS, T0 + 500 * MS, bucket);
	run_before(r, T0 + 501 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, &k);
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_false(a.u.angles.bits.valid);
	assert_true(a.u.angles.bits.stale);
	assert_true(a.u.angles.boom == 0.0 && a.u.angles.stick == 0.0 && a.u.angles.bucket == 0.0);
	assert_false(tip.u.tip.bits.valid);
	assert_true(tip.u.tip.x == 0.0 && tip.u.tip.y == 0.0);
	assert_false(st.u.status.valid);
	assert_int_equal(st.u.status.stale_sensors, bucket);
	assert_false(engine_last_estimate(&r->e)->flags & BKD_EST_VALID);
	/* the boundary: valid while the age is at most stale + invalid */
	{
		bool seen_valid_late = false;

		for (size_t i = 0; i < r->cap.n; i++) {
			struct bkd_decoded d;
			uint64_t tt = engine_tick_time(&r->e, r->cap.k[i]);

			if (frames_lookup(r->cap.f[i].id, true) != BKD_MSG_BUCKET_ANGLES)
				continue;
			frames_decode(&r->cap.f[i], &d, NULL, 0);
			if (tt > T0 + 101 * MS + 300 * MS)
				assert_false(d.u.angles.bits.valid);
			else if (tt >= T0 + 101 * MS && tt <= T0 + 101 * MS + 300 * MS)
				seen_valid_late |= d.u.angles.bits.valid && tt > T0 + 380 * MS;
		}
		assert_true(seen_valid_late);
	}
	check_finite_frames(&r->cap);

	/* the sensor returns: valid again by itself, from a fresh seed */
	feed_steady(r, T0 + 506 * MS, T0 + 600 * MS, 0);
	run_before(r, T0 + 601 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	st = last_msg(&r->cap, BKD_MSG_TRACKER_STATUS, NULL);
	assert_true(a.u.angles.bits.valid);
	assert_false(a.u.angles.bits.stale);
	assert_int_equal(st.u.status.stale_sensors, 0);
	assert_true(engine_counters(&r->e)->reseeds > reseeds);
	tip = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	assert_true(fabs(tip.u.tip.x - r->cfg.pin[BKD_PIN_T][0]) < 2e-3);
	check_finite_frames(&r->cap);
	free(r);
}

/* Samples that cannot assemble: the tracker says so, the outputs go
 * invalid and carry no NaN. */
static void test_unassemblable_gives_invalid_not_nan(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded a;

	(void)state;
	rig_init_cfg(r, T0);
	for (uint64_t t = T0 + 1 * MS; t < T0 + 200 * MS; t += 5 * MS) {
		feed(r, BKD_CYL_BOOM, t, 0.0, 0);
		feed(r, BKD_CYL_STICK, t, r->cfg.stroke[BKD_CYL_STICK], 0);
		feed(r, BKD_CYL_BUCKET, t, 0.0, 0);
	}
	run_before(r, T0 + 201 * MS);
	a = last_msg(&r->cap, BKD_MSG_BUCKET_ANGLES, NULL);
	check_finite_frames(&r->cap);
	if (!a.u.angles.bits.valid)
		assert_true(a.u.angles.boom == 0.0 && a.u.angles.stick == 0.0);
	free(r);
}

/* ------------------------------------------------------------ swing */

static void test_swing_3d(void **state)
{
	struct rig *r = rig_new();
	struct bkd_decoded t2, t3;
	struct bkd_frame f;
	const double psi = 0.7;
	double rad;

	(void)state;
	rig_init_cfg(r, T0);
	for (uint64_t t = T0 + 1 * MS; t <= T0 + 101 * MS; t += 5 * MS) {
		struct bkd_swing_msg s = { psi, 0 };

		for (int c = 0; c < BKD_CYL_COUNT; c++)
			feed(r, c, t, r->pin_stroke[c], 0);
		frames_encode_swing(&s, &f);
		feed_frame(r, t, &f);
	}
	run_before(r, T0 + 102 * MS);
	assert_true(count_msg(&r->cap, BKD_MSG_BUCKET_TIP_3D) > 0);
	assert_int_equal(count_msg(&r->cap, BKD_MSG_BUCKET_TIP_3D), count_msg(&r->cap, BKD_MSG_BUCKET_TIP));
	t2 = last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL);
	t3 = last_msg(&r->cap, BKD_MSG_BUCKET_TIP_3D, NULL);
	assert_true(t3.u.tip3d.bits.valid);
	rad = r->cfg.boom_foot_ahead_of_swing + t2.u.tip.x;
	assert_true(fabs(t3.u.tip3d.x - rad * cos(psi)) < 1.5e-3);
	assert_true(fabs(t3.u.tip3d.y - rad * sin(psi)) < 1.5e-3);
	assert_true(fabs(t3.u.tip3d.z - (r->cfg.boom_foot_height + t2.u.tip.y)) < 1.5e-3);

	/* the swing sensor stops: no 3-D tip once its sample is stale */
	r->cap.n = 0;
	feed_steady(r, T0 + 106 * MS, T0 + 300 * MS, 0);
	run_before(r, T0 + 301 * MS);
	for (size_t i = 0; i < r->cap.n; i++) {
		if (frames_lookup(r->cap.f[i].id, true) == BKD_MSG_BUCKET_TIP_3D)
			assert_true(engine_tick_time(&r->e, r->cap.k[i]) <= T0 + 101 * MS + 50 * MS);
	}
	assert_true(last_msg(&r->cap, BKD_MSG_BUCKET_TIP, NULL).u.tip.bits.valid);
	free(r);
}

/* ------------------------------------------------------------ determinism */

/* A scripted input with noise, a dropout, glitches and foreign frames. */
static void scripted_run(struct rig *r, uint64_t t_start)
{
	uint64_t seed = 12345;

	rig_init_cfg(r, t_start);
	for (uint64_t t = T0 + 2 * MS; t < T0 + 1500 * MS; t += 5 * MS) {
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			double s = r->pin_stroke[c] + 0.2 * sin((double)(t - T0) * 1e-6 * (1.0 + c));
			struct bkd_frame f;

			seed = seed * 6364136223846793005ull + 1442695040888963407ull;
			s += ((double)(seed >> 40) / (double)(1ull << 24) - 0.5) * 4e-4;
			if (c == BKD_CYL_STICK && t > T0 + 600 * MS && t < T0 + 1000 * MS)
				continue; /* dropout past invalid_after */
			if ((seed >> 20) % 97 == 0)
				s += 0.3; /* glitch */
			if (t < t_start)
				continue;
			feed(r, c, t + (uint64_t)c * 300, s, 0);
			if ((seed >> 30) % 53 == 0) {
				f = (struct bkd_frame){ .id = 0x0C000000u | (uint32_t)(seed & 0xFFFF), .extended = true, .len = 8 };
				feed_frame(r, t + 1000, &f);
			}
		}
	}
	run_before(r, T0 + 1500 * MS);
}

/* Whether any frame in c is a position output with Valid=1; every
 * Valid=0 position must be zeros. Counts TrackerCounters with
 * Uncalibrated set in *uncal. */
static bool any_valid_position(const struct capture *c, size_t *uncal)
{
	bool any = false;

	*uncal = 0;
	for (size_t i = 0; i < c->n; i++) {
		struct bkd_decoded d;

		assert_int_equal(frames_decode(&c->f[i], &d, NULL, 0), 0);
		switch (d.msg) {
		case BKD_MSG_BUCKET_ANGLES:
			any |= d.u.angles.bits.valid;
			if (!d.u.angles.bits.valid)
				assert_true(d.u.angles.boom == 0.0 && d.u.angles.bucket == 0.0);
			break;
		case BKD_MSG_BUCKET_TIP:
			any |= d.u.tip.bits.valid;
			if (!d.u.tip.bits.valid)
				assert_true(d.u.tip.x == 0.0 && d.u.tip.y == 0.0);
			break;
		case BKD_MSG_TRACKER_STATUS:
			any |= d.u.status.valid;
			break;
		case BKD_MSG_TRACKER_COUNTERS:
			*uncal += d.u.counters.uncalibrated;
			break;
		default:
			break;
		}
	}
	return any;
}

/* calibrated = no: the same run, every output Valid=0, and TrackerCounters
 * says why; the calibrated run of the same input does send Valid=1. */
static void test_uncalibrated_never_valid(void **state)
{
	struct rig *cal = rig_new(), *unc = rig_new();
	size_t uncal_cal, uncal_unc;

	(void)state;
	unc->cfg.calibrated = false;
	scripted_run(cal, T0);
	scripted_run(unc, T0);
	assert_int_equal(cal->cap.n, unc->cap.n);
	assert_true(any_valid_position(&cal->cap, &uncal_cal));
	assert_int_equal(uncal_cal, 0);
	assert_false(any_valid_position(&unc->cap, &uncal_unc));
	assert_int_equal(uncal_unc, count_msg(&unc->cap, BKD_MSG_TRACKER_COUNTERS));
	assert_true(uncal_unc > 0);
	/* The tracker still ran: the health figures are there. */
	assert_true(last_msg(&unc->cap, BKD_MSG_TRACKER_STATUS, NULL).u.status.sigma > 0.0);
	free(cal);
	free(unc);
}

static void test_determinism(void **state)
{
	struct rig *a = rig_new(), *b = rig_new();

	(void)state;
	scripted_run(a, T0);
	scripted_run(b, T0);
	assert_true(a->cap.n > 500);
	assert_int_equal(a->cap.n, b->cap.n);
	assert_memory_equal(a->cap.k, b->cap.k, a->cap.n * sizeof(a->cap.k[0]));
	assert_memory_equal(a->cap.f, b->cap.f, a->cap.n * sizeof(a->cap.f[0]));
	assert_true(memcmp(engine_counters(&a->e), engine_counters(&b->e), sizeof(struct bkd_counters)) == 0);
	check_finite_frames(&a->cap);
	/* the scripted dropout made it invalid at some point and it recovered */
	{
		bool invalid = false, valid_after = false;

		for (size_t i = 0; i < a->cap.n; i++) {
			struct bkd_decoded d;

			if (frames_lookup(a->cap.f[i].id, true) != BKD_MSG_BUCKET_ANGLES)
				continue;
			frames_decode(&a->cap.f[i], &d, NULL, 0);
			if (!d.u.angles.bits.valid && engine_tick_time(&a->e, a->cap.k[i]) > T0 + 600 * MS)
				invalid = true;
			if (invalid && d.u.angles.bits.valid)
				valid_after = true;
		}
		assert_true(invalid);
		assert_true(valid_after);
	}
	assert_true(engine_counters(&a->e)->rejected[BKD_REJECT_TOO_FAST] > 0);
	free(a);
	free(b);
}

/* A run that starts later (the daemon restarted) produces, once it has
 * recovered, frames at the same ticks with the same counters as one that
 * ran all along: decimation and counters come from the tick index. */
static void test_late_start_agrees(void **state)
{
	struct rig *a = rig_new(), *b = rig_new();
	size_t ia = 0, ib = 0, compared = 0;
	const uint64_t cut = T0 + 1200 * MS;

	(void)state;
	scripted_run(a, T0);
	scripted_run(b, T0 + 1003 * MS);
	for (; ia < a->cap.n && engine_tick_time(&a->e, a->cap.k[ia]) < cut; ia++)
		;
	for (; ib < b->cap.n && engine_tick_time(&b->e, b->cap.k[ib]) < cut; ib++)
		;
	for (; ia < a->cap.n && ib < b->cap.n; ia++, ib++) {
		assert_true(a->cap.k[ia] == b->cap.k[ib]);
		assert_int_equal(a->cap.f[ia].id, b->cap.f[ib].id);
		/* the counter nibble of byte 7 */
		assert_int_equal(a->cap.f[ia].data[7] >> 4, b->cap.f[ib].data[7] >> 4);
		compared++;
	}
	assert_true(compared > 50);
	free(a);
	free(b);
}


/* A replay of a log that starts when the sensors do sends what the daemon
 * that was running all along sent at the same ticks, once its own address
 * claim (0xB0 waits 250 ms) lets it send: nothing held back during the
 * wait (the first re-seed's Reseeded) may reach a later frame. */
static void test_replay_from_the_log_start_agrees(void **state)
{
	struct rig *a = rig_new(), *b = rig_new();
	struct bkd_config d;
	size_t ia = 0;

	(void)state;
	config_defaults(&d);
	assert_true(d.source_address >= 128); /* the claim wait applies */
	a->cfg.source_address = b->cfg.source_address = d.source_address;
	scripted_run(a, T0 - 1000 * MS); /* ticking for 1 s before any frame */
	scripted_run(b, T0);
	assert_true(b->cap.n > 500);
	assert_true(engine_tick_time(&b->e, b->cap.k[0]) >= T0 + 250 * MS);
	while (ia < a->cap.n && a->cap.k[ia] < b->cap.k[0])
		ia++;
	assert_int_equal(a->cap.n - ia, b->cap.n);
	assert_memory_equal(&a->cap.k[ia], b->cap.k, b->cap.n * sizeof(b->cap.k[0]));
	for (size_t i = 0; i < b->cap.n; i++)
		if (memcmp(&a->cap.f[ia + i], &b->cap.f[i], sizeof(b->cap.f[i])))
			fail_msg("tick %llu, frame %zu (0x%08X): the replay differs",
				 (unsigned long long)b->cap.k[i], i, (unsigned)b->cap.f[i].id);
	assert_true(engine_counters(&b->e)->reseeds >= 2); /* the start and the dropout */
	free(a);
	free(b);
}

/* ------------------------------------------------------------ J1939 */

#define CLAIM_ID(sa) (0x18EEFF00u | (sa))
#define DM1_ID(sa) (0x18FECA00u | (sa))

/* J1939 frames captured with identifier id, from index from on. */
static size_t count_j(const struct capture *c, uint32_t id, size_t from)
{
	size_t n = 0;

	for (size_t i = from; i < c->nj; i++)
		n += c->j[i].id == id;
	return n;
}

static uint64_t name_of(const struct bkd_frame *f)
{
	return j1939_name_from_bytes(f->data);
}

/* Another ECU's claim of sa for name, at t. */
static void rival_claim(struct rig *r, uint64_t t, uint64_t name, uint8_t sa)
{
	struct bkd_frame f;

	j1939_claim_frame(name, sa, &f);
	feed_frame(r, t, &f);
}

/* The claim is the first frame out, with the configured NAME; nothing
 * else leaves for the 250 ms an address of 128-247 waits; then every
 * output is from it. */
static void test_j1939_claim_first(void **state)
{
	struct rig *r = rig_new();
	uint64_t k_first;

	(void)state;
	r->cfg.source_address = 0xB0;
	r->cfg.j1939_name = 0xB000FF00002A0001ull;
	rig_init_cfg(r, T0);
	k_first = r->k;
	feed_steady(r, T0 + 1 * MS, T0 + 500 * MS, 0);
	run_before(r, T0 + 501 * MS);
	assert_true(r->cap.nj >= 1);
	assert_int_equal(r->cap.j[0].id, CLAIM_ID(0xB0));
	assert_int_equal(r->cap.jk[0], k_first);
	assert_true(name_of(&r->cap.j[0]) == r->cfg.j1939_name);
	assert_int_equal(count_j(&r->cap, CLAIM_ID(0xB0), 0), 1); /* and no other */
	assert_true(r->cap.n > 0);
	assert_true(engine_tick_time(&r->e, r->cap.k[0]) >= engine_tick_time(&r->e, k_first) + 250 * MS);
	for (size_t i = 0; i < r->cap.n; i++)
		assert_int_equal(r->cap.f[i].id & 0xFF, 0xB0);
	free(r);
}

/* A higher-priority NAME (lower number) claims our address: from that
 * frame on nothing leaves from it; with a range, bucketd claims the first
 * free address of it (not the one a third ECU holds) and sends from
 * there after its wait; without one, Cannot Claim from 254 and silence. */
static void test_j1939_yield(void **state)
{
	for (int with_range = 0; with_range < 2; with_range++) {
		struct rig *r = rig_new();
		struct bkd_j1939_note note;
		size_t jn, on;

		(void)state;
		r->cfg.source_address = 0x2B;
		if (with_range)
			r->cfg.address_range = (struct bkd_addr_range){ true, 0x80, 0x83 };
		rig_init_cfg(r, T0);
		rival_claim(r, T0 + 1 * MS, 0x0000010000000005ull, 0x80); /* a third ECU on 0x80 */
		feed_steady(r, T0 + 1 * MS, T0 + 100 * MS, 0);
		run_before(r, T0 + 101 * MS);
		assert_true(r->cap.n > 0);
		while (engine_take_j1939_note(&r->e, &note))
			;
		rival_claim(r, T0 + 102 * MS, 0x0000010000000001ull, 0x2B);
		assert_true(engine_take_j1939_note(&r->e, &note));
		assert_true(note.t_us == T0 + 102 * MS); /* at the claim's time */
		assert_int_equal(note.ac.event, with_range ? J1939_AC_EV_MOVED : J1939_AC_EV_CANNOT_CLAIM);
		assert_int_equal(note.ac.lost_address, 0x2B);
		jn = r->cap.nj;
		on = r->cap.n;
		feed_steady(r, T0 + 105 * MS, T0 + 800 * MS, 0);
		run_before(r, T0 + 801 * MS);
		for (size_t i = on; i < r->cap.n; i++)
			assert_int_not_equal(r->cap.f[i].id & 0xFF, 0x2B);
		for (size_t i = jn; i < r->cap.nj; i++)
			assert_int_not_equal(r->cap.j[i].id & 0xFF, 0x2B);
		if (with_range) {
			/* 0x80 is taken: 0x81, claimed at the next tick, outputs
			 * 250 ms later */
			assert_int_equal(r->cap.j[jn].id, CLAIM_ID(0x81));
			assert_true(r->cap.n > on);
			assert_int_equal(r->cap.f[on].id & 0xFF, 0x81);
			assert_true(engine_tick_time(&r->e, r->cap.k[on]) >=
				    engine_tick_time(&r->e, r->cap.jk[jn]) + 250 * MS);
		} else {
			assert_int_equal(r->cap.j[jn].id, CLAIM_ID(J1939_ADDR_NULL));
			assert_int_equal(r->cap.n, on); /* outputs stopped */
			assert_int_equal(r->cap.nj, jn + 1);
		}
		free(r);
	}
}

/* A claim flood (a lower-priority NAME claiming our address at 1 kHz for
 * 5 s, then a higher-priority one taking it and the address after it at
 * 1 kHz): the notes are limited per event, the first at once, then one
 * per BKD_J1939_NOTE_WINDOW_US with the count; the counts add up to every
 * event, and the last note of each event is shown. */
static void test_j1939_note_flood(void **state)
{
	struct rig *r = rig_new();
	struct bkd_j1939_note note;
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	unsigned shown[J1939_AC_EV_COUNT] = { 0 }, total[J1939_AC_EV_COUNT] = { 0 };
	uint64_t last_shown[J1939_AC_EV_COUNT] = { 0 };
	const uint64_t rival = 0xB000FF0000000009ull;

	(void)state;
	r->cfg.j1939_name = 0x8000010000000001ull;
	r->cfg.address_range = (struct bkd_addr_range){ true, 0x10, 0x1F };
	rig_init_cfg(r, T0);
	for (uint64_t us = 0; us < 10000 * MS; us += MS) {
		const uint64_t t = T0 + MS + us;

		while (engine_tick_time(&r->e, r->k) < t)
			engine_on_tick(&r->e, r->k++, out);
		if (us < 5000 * MS)
			rival_claim(r, t, rival, 0x2B);
		else /* a higher priority chases us through the range */
			rival_claim(r, t, 0x10 + us / MS % 2, j1939_ac_address(engine_j1939_ac(&r->e)));
		while (engine_take_j1939_note(&r->e, &note)) {
			const enum j1939_ac_event ev = note.ac.event;

			assert_true(note.count >= 1);
			if (shown[ev]) {
				assert_true(note.t_us >= last_shown[ev]);
				assert_true(note.count == 1 ||
					    note.since_us == last_shown[ev]);
			}
			shown[ev]++;
			total[ev] += note.count;
			last_shown[ev] = note.t_us;
		}
	}
	engine_flush_j1939_notes(&r->e);
	while (engine_take_j1939_note(&r->e, &note)) {
		shown[note.ac.event]++;
		total[note.ac.event] += note.count;
	}
	assert_int_equal(total[J1939_AC_EV_DEFENDED], 5000);
	for (int ev = 1; ev < (int)J1939_AC_EV_COUNT; ev++) {
		print_message("event %d: %u notes shown for %u\n", ev, shown[ev], total[ev]);
		/* at most one a window over the 10 s, and the last */
		assert_true(shown[ev] <= 10 * BKD_US_PER_S / BKD_J1939_NOTE_WINDOW_US + 2);
	}
	assert_true(total[J1939_AC_EV_MOVED] + total[J1939_AC_EV_CANNOT_CLAIM] > 1000);
	free(r);
}

/* A lower-priority NAME claims our address: bucketd claims it again at
 * the next tick and goes on sending from it. */
static void test_j1939_defend(void **state)
{
	struct rig *r = rig_new();
	struct bkd_j1939_note note;
	size_t on;

	(void)state;
	r->cfg.j1939_name = 0x8000010000000001ull;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 50 * MS, 0);
	run_before(r, T0 + 51 * MS);
	while (engine_take_j1939_note(&r->e, &note))
		;
	rival_claim(r, T0 + 52 * MS, 0xB000FF0000000009ull, 0x2B);
	assert_true(engine_take_j1939_note(&r->e, &note));
	assert_int_equal(note.ac.event, J1939_AC_EV_DEFENDED);
	on = r->cap.n;
	feed_steady(r, T0 + 55 * MS, T0 + 100 * MS, 0);
	run_before(r, T0 + 101 * MS);
	assert_int_equal(count_j(&r->cap, CLAIM_ID(0x2B), 0), 2);
	assert_int_equal(r->cap.jk[1], engine_tick_index_at_or_after(&r->e, T0 + 52 * MS));
	assert_true(r->cap.n > on);
	assert_int_equal(r->cap.f[r->cap.n - 1].id & 0xFF, 0x2B);
	free(r);
}

/* Requests: the address claim, the software identification (a BAM:
 * TP.CM, then TP.DT), a NACK for a PGN bucketd does not send, asked of
 * it alone. */
static void test_j1939_requests(void **state)
{
	struct rig *r = rig_new();
	struct bkd_frame f;
	size_t jn;

	(void)state;
	snprintf(r->cfg.software_version, sizeof(r->cfg.software_version), "%s", "1.2.3");
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 20 * MS, 0);
	run_before(r, T0 + 21 * MS);
	jn = r->cap.nj;
	j1939_request_frame(J1939_PGN_ADDRESS_CLAIM, 0x10, J1939_ADDR_GLOBAL, &f);
	feed_frame(r, T0 + 22 * MS, &f);
	j1939_request_frame(J1939_PGN_SOFT_ID, 0x10, 0x2B, &f);
	feed_frame(r, T0 + 23 * MS, &f);
	j1939_request_frame(0xFEE5, 0x10, 0x2B, &f); /* engine hours: not ours */
	feed_frame(r, T0 + 23 * MS, &f);
	feed_steady(r, T0 + 24 * MS, T0 + 300 * MS, 0);
	run_before(r, T0 + 301 * MS);
	assert_int_equal(count_j(&r->cap, CLAIM_ID(0x2B), jn), 1);
	/* "\x02bucketd*1.2.3*": 15 bytes, a BAM of 3 packets */
	assert_int_equal(count_j(&r->cap, 0x1CECFF2Bu, jn), 1);
	assert_int_equal(count_j(&r->cap, 0x1CEBFF2Bu, jn), 3);
	for (size_t i = jn; i < r->cap.nj; i++) {
		if (r->cap.j[i].id == 0x1CECFF2Bu) {
			assert_int_equal(r->cap.j[i].data[0], J1939_TP_CTRL_BAM);
			assert_int_equal(r->cap.j[i].data[1], 15);
			assert_int_equal(r->cap.j[i].data[5] | r->cap.j[i].data[6] << 8, 0xFEDA);
		}
		if (r->cap.j[i].id == 0x1CEBFF2Bu && r->cap.j[i].data[0] == 1)
			assert_memory_equal(r->cap.j[i].data + 1, "\x02" "bucket", 7);
	}
	assert_int_equal(count_j(&r->cap, 0x18E8FF2Bu, jn), 1); /* the NACK */
	free(r);
}

/* DM1: a cylinder falls silent, its "abnormal update rate" code is sent
 * at once with the amber lamp, every second while it lasts, and one DM1
 * without codes reports it cleared; then none. */
static void test_j1939_dm1(void **state)
{
	struct rig *r = rig_new();
	const uint32_t spn = J1939_SPN_SENSOR_BASE + BKD_CYL_STICK;
	uint64_t t_on = 0, t_off = 0;
	size_t active = 0, cleared = 0;

	(void)state;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 500 * MS, 0);
	feed_steady(r, T0 + 501 * MS, T0 + 3000 * MS, 1u << BKD_CYL_STICK);
	feed_steady(r, T0 + 3001 * MS, T0 + 6000 * MS, 0);
	run_before(r, T0 + 6001 * MS);
	for (size_t i = 0; i < r->cap.nj; i++) {
		const struct bkd_frame *f = &r->cap.j[i];
		uint64_t t = engine_tick_time(&r->e, r->cap.jk[i]);

		if (f->id != DM1_ID(0x2B))
			continue;
		if (f->data[2] | f->data[3] | f->data[4]) {
			assert_int_equal(f->data[0], 0x04);  /* amber lamp on */
			assert_int_equal(f->data[2] | f->data[3] << 8 | (f->data[4] >> 5) << 16, spn);
			assert_int_equal(f->data[4] & 0x1F, J1939_FMI_UPDATE_RATE);
			assert_int_equal(f->data[5], 1);     /* first occurrence */
			if (active++ == 0)
				t_on = t;
			else
				assert_true(t - t_off == 1000 * MS); /* t_off: the last one */
			t_off = t;
		} else {
			assert_int_equal(f->data[0], 0x00);  /* lamps off */
			assert_true(t > T0 + 3000 * MS);
			cleared++;
		}
	}
	/* stale after 50 ms of silence: the first DM1 at the tick past it */
	assert_true(t_on >= T0 + 550 * MS && t_on <= T0 + 555 * MS);
	assert_int_equal(active, 3); /* 0.55, 1.55, 2.55 s */
	assert_int_equal(cleared, 1);
	free(r);
}

/* A clock step forgets the samples but is no silence: sensors that go on
 * speaking on the new clock, back or forward, raise no trouble code; one
 * that stays silent does, stale_after after its last sample. */
static void test_j1939_no_dm1_for_a_clock_step(void **state)
{
	static const int64_t step_ms[] = { -1000, 10000 };

	(void)state;
	for (size_t s = 0; s < 2; s++) {
		struct rig *r = rig_new();
		const uint64_t t1 = (uint64_t)((int64_t)T0 + step_ms[s] * (int64_t)MS);
		size_t jn, with_codes = 0;

		rig_init_cfg(r, T0);
		feed_steady(r, T0 + 1 * MS, T0 + 300 * MS, 0);
		run_before(r, T0 + 301 * MS);
		engine_clock_step(&r->e, t1);
		r->k = engine_tick_index_at_or_after(&r->e, t1);
		jn = r->cap.nj;
		feed_steady(r, t1 + 1 * MS, t1 + 496 * MS, 0);  /* the boom's last at t1 + 496 ms */
		feed_steady(r, t1 + 501 * MS, t1 + 700 * MS, 1u << BKD_CYL_BOOM);
		run_before(r, t1 + 701 * MS);
		for (size_t i = jn; i < r->cap.nj; i++) {
			const struct bkd_frame *f = &r->cap.j[i];

			if (f->id != DM1_ID(0x2B) || !(f->data[2] | f->data[3] | f->data[4]))
				continue;
			with_codes++;
			assert_true(engine_tick_time(&r->e, r->cap.jk[i]) > t1 + 546 * MS);
			assert_int_equal(f->data[2] | f->data[3] << 8 | (f->data[4] >> 5) << 16,
					 J1939_SPN_SENSOR_BASE + BKD_CYL_BOOM);
		}
		assert_true(with_codes > 0); /* the boom's silence, once it is one */
		free(r);
	}
}

/* The DM1 period across a clock step either way: the next DM1 comes a
 * period after the last one as the time passed says (not 50 s late, or
 * at once), the code (not calibrated) being active throughout. */
static void test_clock_step_keeps_the_dm1_period(void **state)
{
	static const int64_t step_s[] = { -50, 50 };

	(void)state;
	for (size_t s = 0; s < 2; s++) {
		struct rig *r = rig_new();
		const uint64_t t1 = (uint64_t)((int64_t)T0 + step_s[s] * 1000000);
		uint64_t last = 0, gone, first = 0;
		size_t jn, n = 0;

		r->cfg.calibrated = false;
		rig_init_cfg(r, T0);
		feed_steady(r, T0 + 1 * MS, T0 + 2301 * MS, 0);
		run_before(r, T0 + 2302 * MS);
		for (size_t i = 0; i < r->cap.nj; i++)
			if (r->cap.j[i].id == DM1_ID(0x2B))
				last = engine_tick_time(&r->e, r->cap.jk[i]);
		assert_true(last > T0 + 1000 * MS);
		gone = engine_tick_time(&r->e, r->k - 1) - last;
		engine_clock_step(&r->e, t1);
		r->k = engine_tick_index_at_or_after(&r->e, t1);
		jn = r->cap.nj;
		feed_steady(r, t1 + 1 * MS, t1 + 2301 * MS, 0);
		run_before(r, t1 + 2302 * MS);
		for (size_t i = jn; i < r->cap.nj; i++) {
			if (r->cap.j[i].id != DM1_ID(0x2B))
				continue;
			if (!n++)
				first = engine_tick_time(&r->e, r->cap.jk[i]);
		}
		assert_int_equal(first, t1 - gone + 1000 * MS);
		assert_int_equal(n, 2); /* at 0.7 and 1.7 s */
		free(r);
	}
}

/* A clock step in the 250 ms wait of a claim for 0xB0: the outputs start
 * when the rest of the wait has passed, not 50 s late nor at once. */
static void test_clock_step_in_the_claim_wait(void **state)
{
	static const int64_t step_s[] = { -50, 50 };

	(void)state;
	for (size_t s = 0; s < 2; s++) {
		struct rig *r = rig_new();
		const uint64_t t1 = (uint64_t)((int64_t)T0 + step_s[s] * 1000000);
		size_t on;

		r->cfg.source_address = 0xB0;
		rig_init_cfg(r, T0);
		feed_steady(r, T0 + 1 * MS, T0 + 96 * MS, 0);
		run_before(r, T0 + 97 * MS); /* the last tick at 95 ms */
		assert_int_equal(r->cap.n, 0);
		engine_clock_step(&r->e, t1);
		r->k = engine_tick_index_at_or_after(&r->e, t1);
		on = r->cap.n;
		feed_steady(r, t1 + 1 * MS, t1 + 400 * MS, 0);
		run_before(r, t1 + 401 * MS);
		assert_true(r->cap.n > on);
		/* claimed at T0, the wait ends at T0 + 250 ms: 155 ms after 95 */
		assert_int_equal(engine_tick_time(&r->e, r->cap.k[on]), t1 + 155 * MS);
		free(r);
	}
}

/* An error frame saying the controller restarted (bus-off recovered):
 * the address is claimed again, and 0xB0 waits its 250 ms again. */
static void test_j1939_bus_reset(void **state)
{
	struct rig *r = rig_new();
	struct bkd_frame err = { .id = BKD_CAN_ERR_RESTARTED, .error = true, .len = 8 };
	size_t jn, on;

	(void)state;
	r->cfg.source_address = 0xB0;
	rig_init_cfg(r, T0);
	feed_steady(r, T0 + 1 * MS, T0 + 400 * MS, 0);
	run_before(r, T0 + 401 * MS);
	feed_frame(r, T0 + 402 * MS, &err);
	jn = r->cap.nj;
	on = r->cap.n;
	feed_steady(r, T0 + 403 * MS, T0 + 800 * MS, 0);
	run_before(r, T0 + 801 * MS);
	assert_int_equal(r->cap.j[jn].id, CLAIM_ID(0xB0));
	assert_true(r->cap.n > on);
	assert_true(engine_tick_time(&r->e, r->cap.k[on]) >=
		    engine_tick_time(&r->e, r->cap.jk[jn]) + 250 * MS);
	free(r);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_init_refuses_bad_rates),
		cmocka_unit_test(test_filters),
		cmocka_unit_test(test_tick_grid),
		cmocka_unit_test(test_before_all_seen_only_status),
		cmocka_unit_test(test_valid_at_pin_pose),
		cmocka_unit_test(test_distorted_from_tip_sigma),
		cmocka_unit_test(test_tip_sigma_measures_noise_and_age),
		cmocka_unit_test(test_clock_step_forgets_samples),
		cmocka_unit_test(test_clock_step_measures_periods_again),
		cmocka_unit_test(test_clock_step_reseeds),
		cmocka_unit_test(test_samples_far_ahead_are_stale),
		cmocka_unit_test(test_decimation_and_counters_by_tick),
		cmocka_unit_test(test_bus_health),
		cmocka_unit_test(test_source_address),
		cmocka_unit_test(test_rejection_rules),
		cmocka_unit_test(test_glitch_after_dropout_recovers),
		cmocka_unit_test(test_fast_motion_tracked),
		cmocka_unit_test(test_just_past_the_limit),
		cmocka_unit_test(test_glitch_in_fast_motion),
		cmocka_unit_test(test_rates_follow_strokes),
		cmocka_unit_test(test_lengths_at_one_instant),
		cmocka_unit_test(test_rates_age_and_span),
		cmocka_unit_test(test_sensor_fault_flags_at_once),
		cmocka_unit_test(test_swing_range_and_speed),
		cmocka_unit_test(test_end_stop_tolerance),
		cmocka_unit_test(test_bunched_frames_keep_the_period),
		cmocka_unit_test(test_paired_frames_measure_the_sensor),
		cmocka_unit_test(test_stale_invalid_recover),
		cmocka_unit_test(test_unassemblable_gives_invalid_not_nan),
		cmocka_unit_test(test_swing_3d),
		cmocka_unit_test(test_determinism),
		cmocka_unit_test(test_uncalibrated_never_valid),
		cmocka_unit_test(test_late_start_agrees),
		cmocka_unit_test(test_replay_from_the_log_start_agrees),
		cmocka_unit_test(test_j1939_claim_first),
		cmocka_unit_test(test_j1939_yield),
		cmocka_unit_test(test_j1939_defend),
		cmocka_unit_test(test_j1939_note_flood),
		cmocka_unit_test(test_j1939_requests),
		cmocka_unit_test(test_j1939_dm1),
		cmocka_unit_test(test_j1939_bus_reset),
		cmocka_unit_test(test_j1939_no_dm1_for_a_clock_step),
		cmocka_unit_test(test_clock_step_keeps_the_dm1_period),
		cmocka_unit_test(test_clock_step_in_the_claim_wait),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
