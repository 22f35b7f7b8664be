/* SPDX-License-Identifier: MIT */
/*
 * engine.c - the step code live mode and replay mode share: the engine
 * set up from a configuration, the tick grid, each received frame handed
 * to the J1939 wiring (engine_j1939.c), a CANopen node or the sample
 * rules (engine_samples.c), and the tick: staleness, one tracker step,
 * the output frames (engine_output.c) and the diagnostics; the queries of
 * engine.h.
 *
 * Pure. Every decision depends only on frame time stamps, tick times and
 * the tick index, never on wall-clock time or on how many calls came
 * before, which is what lets a replay reproduce a live run frame for frame
 * (docs/architecture.md, "Time and determinism").
 */
#include <math.h>
#include <string.h>

#include "bucketd/canopen.h"
#include "bucketd/clock.h"
#include "bucketd/errmsg.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"
#include "bucketd/inputs.h"
#include "bucketd/j1939.h"
#include "engine_impl.h"
#include "engine_j1939.h"

/* The stale mask before any sample: every cylinder. */
#define ALL_STALE (BKD_STALE_BIT(BKD_CYL_BOOM) | BKD_STALE_BIT(BKD_CYL_STICK) | \
		   BKD_STALE_BIT(BKD_CYL_BUCKET))

/* A node per distinct [inputs] X_canopen_node (pitch and roll may share
 * one inclinometer). */
static void canopen_setup(struct bkd_engine *e)
{
	e->heartbeat_timeout_us = bkd_seconds_to_us(e->cfg.inputs.heartbeat_timeout_s);
	for (int i = 0; i < BKD_INPUT_COUNT; i++) {
		int id = e->cfg.inputs.present ? e->cfg.inputs.in[i].canopen_node : 0;
		int j = 0;

		e->canopen_of[i] = -1;
		if (!id)
			continue;
		while (j < e->canopen_count && e->canopen[j].id != id)
			j++;
		if (j == e->canopen_count)
			canopen_init(&e->canopen[e->canopen_count++], (uint8_t)id);
		e->canopen_of[i] = j;
	}
}

int engine_init(struct bkd_engine *e, const struct bkd_config *cfg, char *err, size_t errlen)
{
	memset(e, 0, sizeof(*e));
	e->cfg = *cfg;

	/* The ranges and rates are the key table's (config.h); the caller
	 * has validated cfg, and a config that bypassed that is refused. */
	if (config_check_keys(cfg, err, errlen))
		return -1;
	if (cfg->inputs.present && !cfg->inputs.resolved)
		return bkd_fail(err, errlen, "[inputs]: the signals of %s are not loaded "
				"(config_load() reads the DBC)", cfg->inputs.dbc);
	/* Millihertz keep a non-integer rate exact enough while the grid
	 * stays in integer arithmetic. */
	e->rate_mhz = (uint64_t)llround(cfg->rate_hz * 1000.0);
	e->output_every = config_decimation(cfg->rate_hz, cfg->output_rate_hz);
	e->status_every = config_decimation(cfg->rate_hz, cfg->status_rate_hz);
	e->stale_us = bkd_seconds_to_us(cfg->stale_after_s);
	e->invalid_us = bkd_seconds_to_us(cfg->invalid_after_s);
	e->rate_window_us = bkd_seconds_to_us(cfg->smoothing_window);

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		e->in_id[c] = frames_id(frames_cylinder_msg((enum bkd_cyl)c), 0);
	e->swing_id = frames_id(BKD_MSG_SWING, 0);
	e->stale_mask = ALL_STALE;
	canopen_setup(e);

	if (tracker_init(&e->tracker, cfg, err, errlen) < 0)
		return -1;
	return engine_j1939_init(e, err, errlen);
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

void engine_clock_step(struct bkd_engine *e, uint64_t t_us)
{
	e->counters.clock_steps++;
	for (int i = 0; i < BKD_INPUT_COUNT; i++)
		engine_forget_sample(input_sample(e, i));
	memset(e->hist, 0, sizeof(e->hist));
	/* the tracker's state and the undistorted stage's history are a
	 * series of those samples: it re-seeds from the first set */
	tracker_reset(&e->tracker);
	e->stale_mask = ALL_STALE;
	/* the claim's and the diagnostics' timers run on from the new time */
	if (e->any_tick)
		j1939_clock_step(&e->ac, &e->diag, e->last_tick_us, t_us);
	/* the sensors have stale_after on the new clock to speak again before
	 * their silence is a trouble code */
	e->ticked = false;
}

void engine_on_frame(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	const struct bkd_frame *f = &sf->f;

	if (f->error) {
		e->counters.error_frames++;
		/* the controller is back from bus-off: claim again, so that a
		 * replay of the log re-claims where the live run did */
		if (f->id & BKD_CAN_ERR_RESTARTED)
			engine_bus_reset(e);
		return;
	}
	if (engine_is_j1939(f) && engine_on_j1939(e, sf))
		return;
	for (int j = 0; j < e->canopen_count; j++)
		if (canopen_on_frame(&e->canopen[j], sf))
			return;
	if (e->cfg.inputs.present) {
		if (!engine_on_mapped(e, sf))
			e->counters.unknown_id++;
		return;
	}
	/* A remote request for one of our ids carries no sample: it is not
	 * an input, whoever sent it. */
	if (f->extended && !f->rtr) {
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			if (f->id == e->in_id[c]) {
				if (f->fd)
					e->counters.rejected[BKD_REJECT_CAN_FD]++;
				else
					engine_on_cylinder(e, c, sf);
				return;
			}
		}
		if (f->id == e->swing_id) {
			if (f->fd)
				e->counters.rejected[BKD_REJECT_CAN_FD]++;
			else
				engine_on_swing(e, sf);
			return;
		}
	}
	e->counters.unknown_id++;
}

/* ------------------------------------------------------------ ticks */

/* Stale mask at t (is_overdue()), and whether a cylinder's newest sample
 * is older than stale_after_s + invalid_after_s (or it was never seen),
 * which makes the outputs invalid. */
static uint8_t stale_at(const struct bkd_engine *e, uint64_t t, bool *expired, bool *all_seen)
{
	uint8_t stale = 0;

	*expired = false;
	*all_seen = true;
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		const struct bkd_sample *s = &e->cyl[c];

		if (!s->seen)
			*all_seen = false;
		if (is_overdue(e, s, t)) {
			stale |= BKD_STALE_BIT(c);
			if (!s->seen || apart(t, s->t_us) > e->stale_us + e->invalid_us)
				*expired = true;
		}
	}
	return stale;
}

/* One tracker step into est, or, when the inputs have expired, none: the
 * tracker then forgets its state and re-seeds by exact assembly when data
 * return instead of stepping from a pose the machine has long left.
 * need_sigma: this tick reports sigma (TrackerStatus); sr: the stroke
 * rates of a tick that sends the positions or brings the lengths to one
 * instant (NULL on others), for the lengths (engine_align_lengths()) and
 * their variances (engine_length_var()). */
static void track(struct bkd_engine *e, bool expired, bool need_sigma,
		  const struct bkd_stroke_rates *sr, struct bkd_estimate *est)
{
	double len[BKD_CYL_COUNT], var[BKD_CYL_COUNT];

	memset(est, 0, sizeof(*est));
	if (expired) {
		if (!e->invalid) {
			tracker_reset(&e->tracker);
			e->invalid = true;
		}
		return;
	}
	e->invalid = false;
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		len[c] = e->cfg.retracted[c] + e->cyl[c].value;
	if (e->cfg.sample_instant == BKD_INSTANT_MEDIAN && sr)
		engine_align_lengths(e, sr, len);
	engine_length_var(e, sr, var);
	tracker_need_sigma(&e->tracker, need_sigma);
	tracker_length_var(&e->tracker, var);
	tracker_step(&e->tracker, len, est);
	if (est->flags & BKD_EST_RESEEDED) {
		e->counters.reseeds++;
		e->reseeded = true;
	}
}

/* An invalid estimate is zeroed, never a guess; the health figures stay
 * for TrackerStatus unless the inputs have expired. */
static void zero_invalid(struct bkd_estimate *est, bool expired)
{
	struct bkd_estimate keep = *est;

	memset(est, 0, sizeof(*est));
	est->flags = keep.flags & ~BKD_EST_VALID;
	est->tip_sigma = INFINITY;
	if (!expired) {
		est->sigma = keep.sigma;
		est->residual = keep.residual;
		est->deformation = keep.deformation;
	}
}

/* The CANopen nodes at tick time t: their heartbeats judged, a node at
 * fault flags its inputs' samples (as SensorStatus does, until a sample
 * is accepted), and the due NMT Starts into out (at most
 * BKD_INPUT_COUNT). The count written. */
static size_t canopen_tick(struct bkd_engine *e, uint64_t t, struct bkd_frame *out)
{
	size_t n = 0;

	for (int j = 0; j < e->canopen_count; j++)
		n += canopen_on_tick(&e->canopen[j], t, e->heartbeat_timeout_us, &out[n]);
	for (int i = 0; i < BKD_INPUT_COUNT; i++)
		if (canopen_faulted(e, i))
			input_sample(e, i)->fault = true;
	return n;
}

size_t engine_on_tick(struct bkd_engine *e, uint64_t k, struct bkd_frame out[BKD_ENGINE_MAX_OUT])
{
	const uint64_t t = engine_tick_time(e, k);
	const uint8_t counter = (uint8_t)(k & BKD_COUNTER_MASK);
	struct bkd_estimate est;
	struct bkd_stroke_rates sr;
	struct j1939_ac_note note;
	struct bkd_frame nmt[BKD_INPUT_COUNT];
	bool all_seen, expired, valid, tracked, may, put, fitted;
	uint8_t stale, sa;
	size_t n, own, n_nmt;

	if (!e->ticked) {
		e->ticked = true;
		e->first_tick_us = t;
	}
	e->any_tick = true;
	e->last_tick_us = t;
	engine_flush_notes(e, t, false);
	/* The claim goes first; nothing else leaves before it holds. */
	n = j1939_ac_on_tick(&e->ac, t, out, &note);
	engine_keep_note(e, &note, t);
	may = j1939_ac_may_send(&e->ac, t);
	sa = j1939_ac_address(&e->ac);

	/* before staleness: a CANopen node at fault flags this tick's outputs */
	n_nmt = canopen_tick(e, t, nmt);
	stale = stale_at(e, t, &expired, &all_seen);
	e->stale_mask = stale;
	put = may && all_seen && k % e->output_every == 0;
	fitted = put || e->cfg.sample_instant == BKD_INSTANT_MEDIAN;
	if (fitted)
		engine_stroke_rates(e, t, &sr);
	track(e, expired, k % e->status_every == 0, fitted ? &sr : NULL, &est);
	tracked = !expired && (est.flags & BKD_EST_VALID);
	/* An uncalibrated configuration tracks as usual but never vouches
	 * for its positions. */
	valid = tracked && e->cfg.calibrated;
	if (!valid)
		zero_invalid(&est, expired);
	e->last = est;

	own = n;
	if (put) {
		struct bkd_out_bits bits = {
			.valid = valid,
			.distorted = valid && ((est.flags & BKD_EST_DISTORTED) ||
					       !(est.tip_sigma <= e->cfg.tip_sigma_limit)),
			.stale = stale != 0,
			.counter = counter,
		};

		n += engine_put_positions(e, t, &est, &sr, &bits, sa, &out[n]);
	}
	if (k % e->status_every == 0) {
		if (may)
			n += engine_put_status(e, &est, valid, stale, counter, sa, &out[n]);
		/* Reseeded reports the status period, sent or not: so a
		 * replay of a log that starts mid-run, whose own address
		 * claim holds its first frames back, sends the live run's
		 * TrackerStatus at the same tick. (Reseeds counts them all.) */
		e->reseeded = false;
	}
	for (size_t i = own; i < n; i++)
		engine_set_priority(&out[i], e->cfg.priority);

	engine_set_active_faults(e, t, tracked, stale);
	n += j1939_diag_on_tick(&e->diag, t, may, sa, &out[n]);
	memcpy(&out[n], nmt, n_nmt * sizeof(nmt[0]));
	n += n_nmt;

	e->counters.frames_out += (uint32_t)n;
	return n;
}

/* ------------------------------------------------------------ queries */

/* The PGN part of a J1939 identifier (EDP, DP, PF), any priority, source
 * and, for these PDU1 PGNs, destination. */
#define J1939_PF_FILTER_MASK 0x03FF0000u

size_t engine_filters(const struct bkd_engine *e, struct bkd_filter *out, size_t max)
{
	static const uint32_t j1939_pgns[] = { J1939_PGN_ADDRESS_CLAIM, J1939_PGN_REQUEST };
	size_t n = 0;

	if (e->cfg.inputs.present) {
		for (int i = 0; i < BKD_INPUT_COUNT && n < max; i++)
			if (e->cfg.inputs.in[i].ref[0])
				out[n++] = inputs_filter(&e->cfg.inputs.in[i]);
	} else {
		for (int c = 0; c < BKD_CYL_COUNT && n < max; c++)
			out[n++] = (struct bkd_filter){ e->in_id[c], 0x1FFFFFFFu, true };
		if (n < max)
			out[n++] = (struct bkd_filter){ e->swing_id, 0x1FFFFFFFu, true };
	}
	for (int j = 0; j < e->canopen_count && n < max; j++)
		out[n++] = canopen_filter(&e->canopen[j]);
	/* then address claims and requests from anyone, to anyone */
	for (size_t i = 0; i < sizeof(j1939_pgns) / sizeof(j1939_pgns[0]) && n < max; i++)
		out[n++] = (struct bkd_filter){ j1939_pgns[i] << 8, J1939_PF_FILTER_MASK, true };
	return n;
}

void engine_note_bus(struct bkd_engine *e, const struct bkd_bus_tally *b)
{
	e->bus = *b;
}

const struct bkd_counters *engine_counters(const struct bkd_engine *e)
{
	return &e->counters;
}

uint64_t engine_sample_age(const struct bkd_engine *e, enum bkd_cyl c, uint64_t t)
{
	const struct bkd_sample *s = &e->cyl[c];

	if (!s->seen)
		return UINT64_MAX;
	return t > s->t_us ? t - s->t_us : 0;
}

const struct bkd_estimate *engine_last_estimate(const struct bkd_engine *e)
{
	return &e->last;
}

uint8_t engine_stale_mask(const struct bkd_engine *e)
{
	return e->stale_mask;
}
