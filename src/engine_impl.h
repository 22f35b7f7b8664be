/* SPDX-License-Identifier: MIT */
/*
 * engine_impl.h - what the engine's modules share, private to them.
 * engine.c (init, the tick grid, a frame's dispatch, the tick, queries)
 * calls engine_samples.c (the sample rules: a sensor's frame into its
 * sample, the speed rule, the sensors' periods, the stroke rates, the
 * lengths' variances for TipSigma), engine_j1939.c with
 * src/engine_j1939.h (the address claim, the diagnostics, their notes and
 * trouble codes) and engine_output.c (a tick's estimate and stroke rates
 * into the output frames); none of them calls engine.c. They judge a sample's
 * age by the staleness rules below, which are inline, as the small
 * helpers after them: they run for every frame and tick.
 */
#ifndef BUCKETD_ENGINE_IMPL_H
#define BUCKETD_ENGINE_IMPL_H

#include <stdbool.h>
#include <stdint.h>

#include "bucketd/canopen.h"
#include "bucketd/engine.h"

/* ------------------------------------------------------------ staleness */

/* How far apart two times are, either way. */
static inline uint64_t apart(uint64_t a, uint64_t b)
{
	return a > b ? a - b : b - a;
}

/* Is a sample no longer fresh at time t? A sample is fed before the tick
 * it belongs to, so one stamped ahead of t by more than stale_after is
 * not of this clock (a step the engine was not told of): stale too. */
static inline bool is_stale(const struct bkd_engine *e, const struct bkd_sample *s, uint64_t t)
{
	return !s->seen || apart(t, s->t_us) > e->stale_us;
}

/* One period of the tick grid, rounded down. */
static inline uint64_t tick_period_us(const struct bkd_engine *e)
{
	return 1000000000u / e->rate_mhz;
}

/* Is the newest sample late for its sensor's own period at t (or is it
 * not to be trusted for another reason the outputs must say)? */
static inline bool is_overdue(const struct bkd_engine *e, const struct bkd_sample *s, uint64_t t)
{
	uint64_t limit = e->stale_us;

	if (is_stale(e, s, t) || s->fault || s->held)
		return true;
	if (s->period_us && BKD_OVERDUE_PERIODS * s->period_us < limit)
		limit = BKD_OVERDUE_PERIODS * s->period_us;
	/* staleness is judged at ticks: never sooner than a tick period */
	if (limit < tick_period_us(e))
		limit = tick_period_us(e);
	return t > s->t_us && t - s->t_us > limit;
}

/* Whether a sample has been stale for longer than invalid_after_s (or
 * was never seen): then it is no longer held. */
static inline bool is_expired(const struct bkd_engine *e, const struct bkd_sample *s, uint64_t t)
{
	return is_stale(e, s, t) && (!s->seen || apart(t, s->t_us) > e->stale_us + e->invalid_us);
}

/* ------------------------------------------------------------ the samples */

/* Seconds from `from` to t; 0 when t is not later. */
static inline double gap_s(uint64_t t, uint64_t from)
{
	return t > from ? (double)(t - from) * 1e-6 : 0.0;
}

/* The sample that input i (BKD_INPUT_*) feeds. */
static inline struct bkd_sample *input_sample(struct bkd_engine *e, int i)
{
	if (i < BKD_CYL_COUNT)
		return &e->cyl[i];
	return i == BKD_INPUT_SWING ? &e->swing : &e->tilt[i - BKD_INPUT_PITCH];
}

/* Whether mapped input i is a CANopen node at fault (canopen_fault()). */
static inline bool canopen_faulted(const struct bkd_engine *e, int i)
{
	return e->canopen_of[i] >= 0 && canopen_fault(&e->canopen[e->canopen_of[i]]);
}

/* ------------------------------------------------------------ sample rules (engine_samples.c) */

/* Frames of bucketd's own input messages (no [inputs]): a cylinder's
 * stroke, the swing angle. Each counts its refusals (length, sensor
 * fault, range, speed) and flags its sample for the trouble codes. */
void engine_on_cylinder(struct bkd_engine *e, int c, const struct bkd_stamped_frame *sf);
void engine_on_swing(struct bkd_engine *e, const struct bkd_stamped_frame *sf);

/* A frame under an [inputs] mapping: whether any input took it. */
bool engine_on_mapped(struct bkd_engine *e, const struct bkd_stamped_frame *sf);

/* After a clock step: what of a sample was measured against the old clock. */
void engine_forget_sample(struct bkd_sample *s);

/* The cylinders' stroke rates at a tick, fitted once for BucketRates,
 * TipSigma and the lengths at the median instant: ok[c] when rate[c]
 * (m/s) holds one, not while the samples do not cover the fit's span
 * (engine_samples.c, engine_stroke_rate()); and, when all are ok, age:
 * the mean age (s) at the tick of the instants they belong to
 * (BucketRates' SampleAge). */
struct bkd_stroke_rates {
	bool ok[BKD_CYL_COUNT];
	double rate[BKD_CYL_COUNT];
	double age;
};

void engine_stroke_rates(const struct bkd_engine *e, uint64_t t, struct bkd_stroke_rates *sr);

/* The variances (m^2) of the lengths the tracker steps on this tick, for
 * TipSigma (tracker_length_var()): each sensor's measured noise, and,
 * with the stroke rates sr (NULL: none, and no sample's offset counted),
 * engine_offset_var()'s term. */
void engine_length_var(struct bkd_engine *e, const struct bkd_stroke_rates *sr,
		       double var[BKD_CYL_COUNT]);

/* [tracker] sample_instant = median: the three cylinders' pin-to-pin
 * lengths len, as sampled, brought to the median of their sample times
 * along the stroke rates sr. */
void engine_align_lengths(const struct bkd_engine *e, const struct bkd_stroke_rates *sr,
			  double len[BKD_CYL_COUNT]);

/* ------------------------------------------------------------ output encoding (engine_output.c) */

/* The position frames of tick time t from est, whose bits they carry,
 * and the tick's stroke rates sr: BucketAngles, BucketRates, BucketTip,
 * and BucketTip3D while the swing sample is fresh, into out (at most 4);
 * the count written. */
size_t engine_put_positions(const struct bkd_engine *e, uint64_t t, const struct bkd_estimate *est,
			    const struct bkd_stroke_rates *sr, const struct bkd_out_bits *bits,
			    uint8_t sa, struct bkd_frame *out);

/* TrackerStatus, TrackerCounters and BusHealth into out[0..3); 3. */
size_t engine_put_status(struct bkd_engine *e, const struct bkd_estimate *est, bool valid,
			 uint8_t stale, uint8_t counter, uint8_t sa, struct bkd_frame *out);

#endif
