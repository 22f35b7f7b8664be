/* SPDX-License-Identifier: MIT */
/*
 * engine.c - the step code live mode and replay mode share: validate and
 * store input frames, decide staleness at each tick, run the tracker and
 * encode the outputs.
 *
 * Pure. Every decision depends only on frame time stamps, tick times and
 * the tick index, never on wall-clock time or on how many calls came
 * before, which is what lets a replay reproduce a live run frame for frame
 * (docs/architecture.md, "Time and determinism").
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/errmsg.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"

/* Allowance on top of max_speed_mps * dt for the too-fast rule: sensor
 * quantisation (0.01 mm) and noise (tenths of a mm) must never make a slow
 * cylinder look fast when two samples arrive close together. */
#define SPEED_ALLOWANCE_M 0.001

/* Half a step of the Stroke signal (0.01 mm): a sensor at exactly full
 * stroke decodes to a hair above it in binary floating point and must
 * not be refused for that. */
#define STROKE_TOLERANCE_M 0.000005

/* Highest tick rate the grid arithmetic below is sized for. */
#define RATE_HZ_MAX 100000.0

/* Ticks between two frames of a stream at rate r; 0 if r does not divide
 * the tick rate by a whole number (config_validate() refuses that too). */
static uint64_t every_n_ticks(double rate, double r)
{
	double n;

	if (!(r > 0.0) || r > rate)
		return 0;
	n = rate / r;
	if (fabs(n - round(n)) > 1e-6 * n)
		return 0;
	return (uint64_t)llround(n);
}

static uint64_t seconds_to_us(double s)
{
	return (uint64_t)llround(s * 1e6);
}

int engine_init(struct bkd_engine *e, const struct bkd_config *cfg, char *err, size_t errlen)
{
	memset(e, 0, sizeof(*e));
	e->cfg = *cfg;

	if (!(cfg->rate_hz > 0.0) || cfg->rate_hz > RATE_HZ_MAX)
		return bkd_fail(err, errlen, "engine: rate_hz must be in (0, %g], got %g",
			    RATE_HZ_MAX, cfg->rate_hz);
	/* Millihertz keep a non-integer rate exact enough while the grid
	 * stays in integer arithmetic (a double of k * 1e6 loses
	 * microseconds once k is a few years of 200 Hz ticks). */
	e->rate_mhz = (uint64_t)llround(cfg->rate_hz * 1000.0);
	if (e->rate_mhz == 0)
		return bkd_fail(err, errlen, "engine: rate_hz %g is too small", cfg->rate_hz);

	e->output_every = every_n_ticks(cfg->rate_hz, cfg->output_rate_hz);
	if (!e->output_every)
		return bkd_fail(err, errlen, "engine: output_rate_hz %g must divide rate_hz %g by a whole number",
			    cfg->output_rate_hz, cfg->rate_hz);
	e->status_every = every_n_ticks(cfg->rate_hz, cfg->status_rate_hz);
	if (!e->status_every)
		return bkd_fail(err, errlen, "engine: status_rate_hz %g must divide rate_hz %g by a whole number",
			    cfg->status_rate_hz, cfg->rate_hz);

	if (!(cfg->stale_after_s > 0.0) || !(cfg->invalid_after_s >= 0.0) ||
	    cfg->stale_after_s > 3600.0 || cfg->invalid_after_s > 3600.0)
		return bkd_fail(err, errlen, "engine: stale_after_s %g and invalid_after_s %g must be in (0, 3600] and [0, 3600]",
			    cfg->stale_after_s, cfg->invalid_after_s);
	if (!(cfg->max_speed_mps > 0.0) || !isfinite(cfg->max_speed_mps))
		return bkd_fail(err, errlen, "engine: max_speed_mps must be positive, got %g", cfg->max_speed_mps);
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		if (!(cfg->stroke[c] > 0.0) || !isfinite(cfg->stroke[c]))
			return bkd_fail(err, errlen, "engine: stroke of cylinder %d must be positive, got %g",
				    c, cfg->stroke[c]);
	}
	e->stale_us = seconds_to_us(cfg->stale_after_s);
	e->invalid_us = seconds_to_us(cfg->invalid_after_s);

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		e->in_id[c] = frames_id(frames_cylinder_msg((enum bkd_cyl)c), 0);
	e->swing_id = frames_id(BKD_MSG_SWING, 0);
	e->stale_mask = BKD_STALE_BIT(BKD_CYL_BOOM) | BKD_STALE_BIT(BKD_CYL_STICK) |
			BKD_STALE_BIT(BKD_CYL_BUCKET);

	if (tracker_init(&e->tracker, cfg, err, errlen) < 0)
		return -1;
	return 0;
}

/* ------------------------------------------------------------ tick grid */

/* floor(k * 1e9 / M) without overflow: k = q*M + r, so the quotient is
 * q * 1e9 + floor(r * 1e9 / M), and r * 1e9 < M * 1e9 fits in 64 bits. */
uint64_t engine_tick_time(const struct bkd_engine *e, uint64_t k)
{
	uint64_t m = e->rate_mhz;

	return (k / m) * 1000000000u + (k % m) * 1000000000u / m;
}

uint64_t engine_tick_index_at_or_after(const struct bkd_engine *e, uint64_t t_us)
{
	uint64_t m = e->rate_mhz;
	/* Estimate k = t * M / 1e9 the same way, then settle on the exact
	 * first grid point at or after t. */
	uint64_t k = (t_us / 1000000000u) * m + (t_us % 1000000000u) * m / 1000000000u;

	/* The grid ends where tick times would pass 2^64 us (some 580,000
	 * years out): never step past it into a wrapped time. */
	while (engine_tick_time(e, k) < t_us && engine_tick_time(e, k + 1) > engine_tick_time(e, k))
		k++;
	while (k > 0 && engine_tick_time(e, k - 1) >= t_us)
		k--;
	return k;
}

/* ------------------------------------------------------------ frames */

/* Is a sample stored at t_last no longer fresh at time t? */
static bool is_stale(const struct bkd_engine *e, const struct bkd_sample *s, uint64_t t)
{
	return !s->seen || (t > s->t_us && t - s->t_us > e->stale_us);
}

static void store(struct bkd_sample *s, uint64_t t, double v)
{
	/* A frame stamped earlier than the stored one (a reordered log) is
	 * valid but not newer; keep the newest. */
	if (s->seen && t < s->t_us)
		return;
	s->seen = true;
	s->t_us = t;
	s->value = v;
}

static void on_cylinder(struct bkd_engine *e, int c, const struct bkd_stamped_frame *sf)
{
	struct bkd_decoded d;
	struct bkd_sample *s = &e->cyl[c];
	double stroke;

	if (frames_decode(&sf->f, &d, NULL, 0) < 0) {
		/* The id matched, so only the length can be wrong. */
		e->counters.bad_dlc++;
		return;
	}
	if (d.u.cylinder.status != 0) {
		e->counters.sensor_fault++;
		return;
	}
	stroke = d.u.cylinder.stroke;
	if (stroke < 0.0 || stroke > e->cfg.stroke[c] + STROKE_TOLERANCE_M) {
		e->counters.out_of_range++;
		return;
	}
	/* The speed rule compares with the last accepted sample only while
	 * that sample is fresh: after a dropout the cylinder may really have
	 * moved, and a rule against a stale sample would lock the sensor out
	 * forever after one glitch. */
	if (!is_stale(e, s, sf->t_us)) {
		double dt = sf->t_us > s->t_us ? (double)(sf->t_us - s->t_us) * 1e-6 : 0.0;

		/* Never judge over less than one tick period: a gateway or a
		 * loaded sender can bunch samples, and two frames 0.1 ms apart
		 * still carry a sample interval of motion between them. */
		if (dt < 1.0 / e->cfg.rate_hz)
			dt = 1.0 / e->cfg.rate_hz;

		if (fabs(stroke - s->value) > e->cfg.max_speed_mps * dt + SPEED_ALLOWANCE_M) {
			e->counters.too_fast++;
			return;
		}
	}
	e->counters.frames_in++;
	store(s, sf->t_us, stroke);
}

static void on_swing(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	struct bkd_decoded d;

	if (frames_decode(&sf->f, &d, NULL, 0) < 0) {
		e->counters.bad_dlc++;
		return;
	}
	if (d.u.swing.status != 0) {
		e->counters.sensor_fault++;
		return;
	}
	e->counters.frames_in++;
	store(&e->swing, sf->t_us, d.u.swing.angle);
}

void engine_on_frame(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	const struct bkd_frame *f = &sf->f;

	if (f->error) {
		e->counters.error_frames++;
		return;
	}
	/* A remote request for one of our ids carries no sample: it is not
	 * an input, whoever sent it. */
	if (f->extended && !f->rtr) {
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			if (f->id == e->in_id[c]) {
				on_cylinder(e, c, sf);
				return;
			}
		}
		if (f->id == e->swing_id) {
			on_swing(e, sf);
			return;
		}
	}
	e->counters.unknown_id++;
}

/* ------------------------------------------------------------ ticks */

static uint8_t mod256(uint32_t v)
{
	return (uint8_t)(v & 0xFFu);
}

size_t engine_on_tick(struct bkd_engine *e, uint64_t k, struct bkd_frame out[BKD_ENGINE_MAX_OUT])
{
	const uint64_t t = engine_tick_time(e, k);
	const uint8_t sa = e->cfg.source_address;
	const uint8_t counter = (uint8_t)(k & BKD_COUNTER_MASK);
	struct bkd_estimate est;
	uint8_t stale = 0;
	bool all_seen = true, expired = false, valid;
	size_t n = 0;

	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		const struct bkd_sample *s = &e->cyl[c];

		if (!s->seen)
			all_seen = false;
		if (is_stale(e, s, t)) {
			stale |= BKD_STALE_BIT(c);
			/* stale for longer than invalid_after_s */
			if (!s->seen || t - s->t_us > e->stale_us + e->invalid_us)
				expired = true;
		}
	}
	e->stale_mask = stale;

	memset(&est, 0, sizeof(est));
	if (expired) {
		/* Never guess: the outputs go invalid and the tracker forgets
		 * its state, so it re-seeds by exact assembly when data return
		 * instead of stepping from a pose the machine has long left. */
		if (!e->invalid) {
			tracker_reset(&e->tracker);
			e->invalid = true;
		}
	} else {
		double len[BKD_CYL_COUNT];

		e->invalid = false;
		for (int c = 0; c < BKD_CYL_COUNT; c++)
			len[c] = e->cfg.retracted[c] + e->cyl[c].value;
		tracker_step(&e->tracker, len, &est);
		if (est.flags & BKD_EST_RESEEDED) {
			e->counters.reseeds++;
			e->reseeded = true;
		}
	}
	valid = !expired && (est.flags & BKD_EST_VALID);
	if (!valid) {
		/* Zeroed, never a guess; keep the health flags for the status. */
		uint32_t flags = est.flags & ~BKD_EST_VALID;
		double sigma = est.sigma, residual = est.residual, deformation = est.deformation;

		memset(&est, 0, sizeof(est));
		est.flags = flags;
		if (!expired) {
			est.sigma = sigma;
			est.residual = residual;
			est.deformation = deformation;
		}
	}
	e->last = est;

	if (all_seen && k % e->output_every == 0) {
		struct bkd_out_bits bits = {
			.valid = valid,
			.distorted = valid && (est.flags & BKD_EST_DISTORTED),
			.stale = stale != 0,
			.counter = counter,
		};
		struct bkd_angles_msg a = { est.boom_angle, est.stick_angle, est.bucket_angle, bits };
		struct bkd_tip_msg tip = { est.tip_x, est.tip_y, bits };

		frames_encode_angles(&a, sa, &out[n++]);
		frames_encode_tip(&tip, sa, &out[n++]);

		/* The 3-D tip only while a healthy swing sample is fresh: an old
		 * swing angle would put the bucket where it is not. */
		if (!is_stale(e, &e->swing, t)) {
			struct bkd_tip3d_msg t3 = { 0.0, 0.0, 0.0, bits };

			if (valid) {
				double r = e->cfg.boom_foot_ahead_of_swing + est.tip_x;

				t3.x = r * cos(e->swing.value);
				t3.y = r * sin(e->swing.value);
				t3.z = e->cfg.boom_foot_height + est.tip_y;
			}
			frames_encode_tip3d(&t3, sa, &out[n++]);
		}
	}

	if (k % e->status_every == 0) {
		const struct bkd_counters *c = &e->counters;
		struct bkd_status_msg st = {
			.sigma = est.sigma,
			.residual = est.residual,
			.deformation = est.deformation,
			.valid = valid,
			.singular = est.flags & BKD_EST_SINGULAR,
			.distorted = est.flags & BKD_EST_DISTORTED,
			.unresolved = est.flags & BKD_EST_UNRESOLVED,
			.reseeded = e->reseeded,
			.stale_sensors = stale,
			.rejected = mod256(c->bad_dlc + c->out_of_range + c->too_fast + c->sensor_fault),
			.counter = counter,
		};
		struct bkd_counters_msg cm = {
			.bad_dlc = mod256(c->bad_dlc),
			.out_of_range = mod256(c->out_of_range),
			.too_fast = mod256(c->too_fast),
			.sensor_fault = mod256(c->sensor_fault),
			.unknown_id = mod256(c->unknown_id),
			.error_frames = mod256(c->error_frames),
			.reseeds = mod256(c->reseeds),
			.counter = counter,
		};

		frames_encode_status(&st, sa, &out[n++]);
		frames_encode_counters(&cm, sa, &out[n++]);
		e->reseeded = false;
	}

	e->counters.frames_out += (uint32_t)n;
	return n;
}

/* ------------------------------------------------------------ queries */

size_t engine_filters(const struct bkd_engine *e, struct bkd_filter *out, size_t max)
{
	size_t n = 0;

	for (int c = 0; c < BKD_CYL_COUNT && n < max; c++)
		out[n++] = (struct bkd_filter){ e->in_id[c], 0x1FFFFFFFu, true };
	if (n < max)
		out[n++] = (struct bkd_filter){ e->swing_id, 0x1FFFFFFFu, true };
	return n;
}

const struct bkd_counters *engine_counters(const struct bkd_engine *e)
{
	return &e->counters;
}

const struct bkd_estimate *engine_last_estimate(const struct bkd_engine *e)
{
	return &e->last;
}

uint8_t engine_stale_mask(const struct bkd_engine *e)
{
	return e->stale_mask;
}
