/* SPDX-License-Identifier: MIT */
/*
 * engine_samples.c - the sample rules of the engine: a sensor's frame
 * decoded (bucketd's own messages, or an [inputs] mapping through
 * inputs.c) and judged (length, sensor status, the range with the
 * end-stop band, the speed rule that holds a jump until the next frame
 * tells motion from a glitch) into the newest sample of its input; the
 * sensors' periods from their arrivals; the stroke history and the
 * stroke rate of BucketRates; the sensors' measured noise and the
 * variances of the lengths TipSigma takes (engine_length_var()).
 *
 * Pure, as the engine: every decision depends only on the frames' time
 * stamps (docs/architecture.md, "Time and determinism").
 */
#include <math.h>
#include <string.h>

#include "bucketd/engine.h"
#include "bucketd/frames.h"
#include "bucketd/inputs.h"
#include "engine_impl.h"

/* Allowance on top of max_speed * dt for the speed rule, in the signal's
 * unit (m of stroke, rad of swing): sensor quantisation (0.01 mm) and
 * noise (tenths of a mm) must never make a slow cylinder look fast when
 * two samples arrive close together. */
#define SPEED_ALLOWANCE 0.001

/* The swing angle's speed rule compares angles modulo a turn, so a
 * single-turn sensor passing its wrap is not a jump. */
#define TURN_RAD 6.283185307179586

/*
 * The sensor's period from the arrivals of its frames: the mean of the
 * last BKD_PERIOD_WINDOW intervals. A gap of stale_after or more is a
 * dropout, not a period: it counts as one period, so the frames a stall
 * then delivers bunched pull the mean down no more than they would after
 * a shorter stall. A stall and its bunched frames leave the mean as it
 * was, where a smoothed interval would either shrink with the bunched
 * intervals or, skipping them, grow with the stall.
 */
static void note_arrival(const struct bkd_engine *e, struct bkd_sample *s, uint64_t t)
{
	uint64_t dt = t - s->arrival_us;

	if (s->arrival_us) {
		/* not after the last arrival: a frame out of order, unless it
		 * lies more than stale_after before it (the last is of another
		 * clock): a gap, as a dropout is */
		if (t <= s->arrival_us && s->arrival_us - t <= e->stale_us)
			return;
		if (apart(t, s->arrival_us) >= e->stale_us)
			dt = s->period_us; /* 0 before the first period: not counted */
		if (dt) {
			if (s->intervals == BKD_PERIOD_WINDOW)
				s->interval_sum -= s->interval_us[s->interval_head];
			else
				s->intervals++;
			s->interval_us[s->interval_head] = (uint32_t)dt;
			s->interval_sum += dt;
			s->interval_head = (s->interval_head + 1) % BKD_PERIOD_WINDOW;
			s->period_us = s->interval_sum / (uint64_t)s->intervals;
		}
	}
	s->arrival_us = t;
}

/* The fewest samples a stroke rate is fitted through. */
#define RATE_MIN_SAMPLES 3

/* A stroke-rate fit's samples, newest first: time (s, before the newest)
 * and stroke relative to the newest, and the age (us) of the oldest. */
struct rate_fit {
	double x[BKD_TRACKER_HIST], y[BKD_TRACKER_HIST];
	double sx, sy;      /* their sums, in the order taken */
	uint64_t oldest_age;
	int n;
};

/*
 * Take the ring's slots from, from - 1, ... (count of them, contiguous)
 * while within span of t0 (v0 the newest stroke); false once one is not.
 * An age within span is far below 2^63, so its signed conversion gives
 * the double the unsigned one would.
 */
static bool take_run(const struct bkd_stroke_hist *h, int from, int count, uint64_t t0,
		     double v0, uint64_t span, struct rate_fit *f)
{
	const uint64_t *t = &h->t_us[from];
	const double *v = &h->v[from];
	double *x = &f->x[f->n], *y = &f->y[f->n];
	double sx = f->sx, sy = f->sy;
	int i;

	for (i = 0; i < count; i++) {
		const uint64_t age = t0 - t[-i];

		if (age > span)
			break;
		x[i] = -(double)(int64_t)age * 1e-6;
		y[i] = v[-i] - v0;
		sx += x[i];
		sy += y[i];
	}
	f->sx = sx;
	f->sy = sy;
	if (i > 0)
		f->oldest_age = t0 - t[1 - i];
	f->n += i;
	return i == count;
}

/*
 * Cylinder c's stroke rate (m/s): the slope of the least-squares straight
 * line through its samples of the last smoothing_window before the newest
 * (at least RATE_MIN_SAMPLES of the sensor's periods), and the instant it
 * belongs to, the mean of their times. -1 when fewer than RATE_MIN_SAMPLES
 * samples lie in that span or they do not cover it (at start, after a
 * dropout or a clock step).
 */
static int engine_stroke_rate(const struct bkd_engine *e, int c, double *rate, uint64_t *centre_us)
{
	const struct bkd_stroke_hist *h = &e->hist[c];
	const int newest = (h->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST;
	const uint64_t t0 = h->t_us[newest];
	uint64_t span = e->rate_window_us;
	struct rate_fit f;
	double mx, my, sxx = 0.0, sxy = 0.0;

	if (RATE_MIN_SAMPLES * e->cyl[c].period_us > span)
		span = RATE_MIN_SAMPLES * e->cyl[c].period_us;
	f.sx = f.sy = 0.0;
	f.oldest_age = 0;
	f.n = 0;
	/* the ring newest first: the slots down to 0, then from the top */
	if (take_run(h, newest, newest + 1 < h->n ? newest + 1 : h->n, t0, h->v[newest], span,
		     &f) &&
	    h->n > newest + 1)
		take_run(h, BKD_TRACKER_HIST - 1, h->n - newest - 1, t0, h->v[newest], span, &f);
	/* the fit must cover its span (to within the sensor's overdue
	 * allowance): a line through the first few samples after a start or
	 * a dropout is mostly noise */
	if (f.n < RATE_MIN_SAMPLES ||
	    f.oldest_age + BKD_OVERDUE_PERIODS * e->cyl[c].period_us < span)
		return -1;
	mx = f.sx / f.n;
	my = f.sy / f.n;
	for (int i = 0; i < f.n; i++) {
		double dx = f.x[i] - mx;

		sxx += dx * dx;
		sxy += dx * (f.y[i] - my);
	}
	if (!(sxx > 0.0))
		return -1;
	*rate = sxy / sxx;
	*centre_us = t0 - (uint64_t)llround(-mx * 1e6);
	return 0;
}

void engine_stroke_rates(const struct bkd_engine *e, uint64_t t, struct bkd_stroke_rates *sr)
{
	sr->age = 0.0;
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		uint64_t centre = t;

		sr->ok[c] = engine_stroke_rate(e, c, &sr->rate[c], &centre) == 0;
		sr->age += gap_s(t, centre) / BKD_CYL_COUNT;
	}
}

/* The sensor noise's measure: an exponential mean of this many second
 * differences (about 1.3 s at 200 Hz), and the fewest before it is
 * believed over [tracker] length_noise. */
#define NOISE_SPAN 256
#define NOISE_MIN_N 32

/* The sensors' phases: how many of the offsets engine_offset_var() sees
 * make their mean. */
#define PHASE_SPAN 16

/* a - b in us, either sign (both within stale_after + invalid_after of
 * each other: far below 2^63). */
static double signed_us(uint64_t a, uint64_t b)
{
	return a >= b ? (double)(int64_t)(a - b) : -(double)(int64_t)(b - a);
}

/* The median of three times. */
static uint64_t median3(uint64_t a, uint64_t b, uint64_t c)
{
	if (a > b) {
		uint64_t x = a;

		a = b;
		b = x;
	}
	return c <= a ? a : c >= b ? b : c;
}

/*
 * With sample_instant = median, each stroke is brought to the median of
 * the three newest sample times along its fitted rate (the least-squares
 * slope over the last smoothing_window, engine_stroke_rate()): the
 * sensors sample at their own phases, up to a period apart, and on a
 * fast pass the lengths of three instants put the tip millimetres off any
 * pose the machine took. The slope of many samples, not the step between
 * the last two: receive stamps that jitter make the rate between two
 * close samples their noise over a fraction of a period. By at most the
 * sensor's own period, and not at all without a fit (a start, a dropout):
 * a sample later than that is Stale, not guessed.
 */
void engine_align_lengths(const struct bkd_engine *e, const struct bkd_stroke_rates *sr,
			  double len[BKD_CYL_COUNT])
{
	const struct bkd_sample *s = e->cyl;
	const uint64_t tm = median3(s[0].t_us, s[1].t_us, s[2].t_us);

	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		double dt = signed_us(tm, s[c].t_us);
		double cap = (double)s[c].period_us;

		if (!sr->ok[c])
			continue;
		dt = dt > cap ? cap : (dt < -cap ? -cap : dt);
		len[c] += sr->rate[c] * dt * 1e-6;
	}
}

/*
 * A sample at t of value v after the newest two of h: when the three are
 * evenly spaced (to an eighth), the square of their second difference
 * over 6 (its variance for independent noise of variance s^2 is 6 s^2;
 * a stroke accelerating at 1 m/s^2 adds 0.025 mm at 200 Hz, a tenth of
 * the noise) joins the noise's measure. Slower sensors, whose strokes'
 * own second differences are larger, measure more than their noise, and
 * length_noise caps it (engine_length_var()).
 */
static void noise_update(struct bkd_stroke_hist *h, uint64_t t, double v)
{
	const int i1 = (h->head ? h->head : BKD_TRACKER_HIST) - 1;
	const int i0 = (i1 ? i1 : BKD_TRACKER_HIST) - 1;
	uint64_t d1, d0;
	double d2;

	/* the history's times increase (store() pushes only a later one) */
	if (h->n < 2)
		return;
	d1 = t - h->t_us[i1];
	d0 = h->t_us[i1] - h->t_us[i0];
	if (apart(d1, d0) * 8 > d1)
		return;
	d2 = v - 2.0 * h->v[i1] + h->v[i0];
	if (h->noise_n < NOISE_SPAN)
		h->noise_n += 1.0;
	h->noise_var += (d2 * d2 / 6.0 - h->noise_var) / h->noise_n;
}

/*
 * The sample offset in time: the variance (m^2) of the stroke cylinder
 * c's sample misses by lying off the outputs' reference time ref (the
 * median of the three samples' times), its fitted stroke rate (ok: one
 * was fitted) times that offset. With the strokes used as sampled the
 * whole offset counts; with sample_instant = median, which brings them to
 * ref by up to a period, only the excess beyond it. Within a sensor
 * period the offset is the sensors' phases, steady, so their mean over
 * PHASE_SPAN ticks counts (a receiver's jitter in the stamps averages
 * out); beyond a period, as a sensor's frames are rejected and its last
 * sample holds, the excess counts at once. Without a fitted rate (the
 * first samples, after a dropout) the term is 0: max_speed in its place
 * would flag healthy ticks whose stamps jitter.
 */
static double engine_offset_var(struct bkd_engine *e, int c, uint64_t ref, bool ok, double rate)
{
	struct bkd_stroke_hist *h = &e->hist[c];
	/* the samples lie within stale_after + invalid_after of the tick
	 * (none has expired), a period below stale_after: far below 2^63,
	 * where the signed conversions give the unsigned ones' doubles */
	const uint64_t t = e->cyl[c].t_us;
	const double period = (double)(int64_t)e->cyl[c].period_us;
	const double off = signed_us(ref, t);
	const double excess = fabs(off) - period;
	double miss;

	/* with sample_instant = median the stroke was brought to ref, by up
	 * to a period: only the excess misses */
	if (e->cfg.sample_instant == BKD_INSTANT_MEDIAN)
		h->phase_us = 0.0;
	else
		h->phase_us += ((excess > 0.0 ? copysign(period, off) : off) - h->phase_us) / PHASE_SPAN;
	if (!ok)
		return 0.0;
	miss = rate * (fabs(h->phase_us) + (excess > 0.0 ? excess : 0.0)) * 1e-6;
	return miss * miss;
}

/* Each sensor's noise: the measured one once NOISE_MIN_N second
 * differences are in, at most [tracker] length_noise (the prior, and
 * what the undistorted stage's filter takes), and the offset term. */
void engine_length_var(struct bkd_engine *e, const struct bkd_stroke_rates *sr,
		       double var[BKD_CYL_COUNT])
{
	const double ln2 = e->cfg.length_noise * e->cfg.length_noise;
	const uint64_t ref = median3(e->cyl[0].t_us, e->cyl[1].t_us, e->cyl[2].t_us);

	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		const struct bkd_stroke_hist *h = &e->hist[c];

		var[c] = h->noise_n >= NOISE_MIN_N && h->noise_var < ln2 ? h->noise_var : ln2;
		/* every tick, sent or not: the phases' mean must not depend on
		 * whether the bus let the positions out (a replay of the
		 * recorded inputs knows nothing of the live bus) */
		var[c] += engine_offset_var(e, c, ref, sr && sr->ok[c], sr ? sr->rate[c] : 0.0);
	}
}

/* The speed rule of one input: its speed limit, and a turn (0 for none) it
 * compares modulo. */
struct motion_limit {
	double max_speed;
	double turn;
};

/* Does v at t follow from ref at ref_t moving at rate, to within the speed
 * limit? Never judged over less than one tick period: a gateway or a loaded
 * sender can bunch samples, and two frames 0.1 ms apart still carry a
 * sample interval of motion between them. */
static bool consistent(const struct bkd_engine *e, const struct motion_limit *r, double v,
		       uint64_t t, double ref, uint64_t ref_t, double rate)
{
	double dt = gap_s(t, ref_t);
	double d = v - ref - rate * dt;

	if (r->turn > 0.0)
		d = remainder(d, r->turn);
	return fabs(d) <= r->max_speed * fmax(dt, 1.0 / e->cfg.rate_hz) + SPEED_ALLOWANCE;
}

/* The rate from (from_t, from) to (t, v), over at least one tick. */
static double rate_between(const struct bkd_engine *e, const struct motion_limit *r, double from,
			   uint64_t from_t, double v, uint64_t t)
{
	double d = v - from;

	if (r->turn > 0.0)
		d = remainder(d, r->turn);
	return d / fmax(gap_s(t, from_t), 1.0 / e->cfg.rate_hz);
}

/* The stroke history of s, if s is a cylinder's sample. */
static struct bkd_stroke_hist *hist_of(struct bkd_engine *e, const struct bkd_sample *s)
{
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		if (s == &e->cyl[c])
			return &e->hist[c];
	return NULL;
}

static void hist_push(struct bkd_stroke_hist *h, uint64_t t, double v)
{
	noise_update(h, t, v);
	h->t_us[h->head] = t;
	h->v[h->head] = v;
	h->head = (h->head + 1) % BKD_TRACKER_HIST;
	if (h->n < BKD_TRACKER_HIST)
		h->n++;
}

static void store(struct bkd_engine *e, struct bkd_sample *s, uint64_t t, double v)
{
	struct bkd_stroke_hist *h = hist_of(e, s);

	/* A frame stamped earlier than the stored one (a reordered log) is
	 * valid but not newer; keep the newest, unless the stored one lies
	 * more than stale_after ahead: it is of another clock, forget it. */
	if (s->seen && t < s->t_us) {
		if (s->t_us - t <= e->stale_us)
			return;
		s->seen = false;
		if (h)
			h->n = 0;
	}
	if (h && s->seen && t == s->t_us && h->n) {
		/* a second sample at the same instant replaces the first */
		h->n--;
		h->head = (h->head + BKD_TRACKER_HIST - 1) % BKD_TRACKER_HIST;
	}
	if (h)
		hist_push(h, t, v);
	s->seen = true;
	s->t_us = t;
	s->value = v;
	s->fault = false;
	s->out_of_range = false;
	s->bad_frame = false;
}

/* Does (x_t, x) lie on the line from (a_t, a) to (b_t, b), a_t < x_t <
 * b_t, to within SPEED_ALLOWANCE (modulo r->turn, if any)? */
static bool on_line(const struct motion_limit *r, double a, uint64_t a_t, double b, uint64_t b_t,
		    double x, uint64_t x_t)
{
	double d, f;

	if (!(a_t < x_t && x_t < b_t))
		return false;
	f = (double)(x_t - a_t) / (double)(b_t - a_t);
	d = b - a;
	if (r->turn > 0.0)
		d = remainder(d, r->turn);
	d = x - (a + f * d);
	if (r->turn > 0.0)
		d = remainder(d, r->turn);
	return fabs(d) <= SPEED_ALLOWANCE;
}

/* A held frame the next one did not confirm: it disagreed with both its
 * neighbours, a glitch. */
static void drop_held(struct bkd_engine *e, struct bkd_sample *s)
{
	if (s->held)
		e->counters.rejected[BKD_REJECT_TOO_FAST]++;
	s->held = false;
}

/*
 * The speed rule. A frame that agrees with the newest sample (moving at
 * the rate of a confirmed fast motion, if any) is accepted. One that does
 * not is held; if the next frame agrees with the held one, moving as the
 * held one says, the motion is real: both are accepted and the event is
 * counted (fast_motion). A held frame that lies on the line from the
 * newest sample to the next frame (motion just past the limit) is
 * accepted with it. A held frame the next one does not confirm is a
 * glitch, rejected as too fast. The rule compares with the newest sample
 * only while that sample is fresh: after a dropout the cylinder may really
 * have moved, and a rule against a stale sample would lock the sensor out
 * forever after one glitch.
 */
static void speed_rule(struct bkd_engine *e, struct bkd_sample *s, const struct motion_limit *r,
		       uint64_t t, double v)
{
	const bool fresh = !is_stale(e, s, t);

	if (!fresh || consistent(e, r, v, t, s->value, s->t_us, s->rate)) {
		/* a held frame on the line from the newest sample to this one
		 * (within SPEED_ALLOWANCE) was motion just past the limit that
		 * this frame confirms, not a glitch */
		if (fresh && s->held &&
		    on_line(r, s->value, s->t_us, v, t, s->held_value, s->held_t_us)) {
			s->held = false;
			e->counters.frames_in++;
			store(e, s, s->held_t_us, s->held_value);
		}
		drop_held(e, s);
		/* still faster than the limit: follow it at its new rate */
		s->rate = fresh && !consistent(e, r, v, t, s->value, s->t_us, 0.0) ?
			rate_between(e, r, s->value, s->t_us, v, t) : 0.0;
		e->counters.frames_in++;
		store(e, s, t, v);
		return;
	}
	if (s->held) {
		double held_rate = rate_between(e, r, s->value, s->t_us, s->held_value, s->held_t_us);

		if (consistent(e, r, v, t, s->held_value, s->held_t_us, held_rate)) {
			if (s->rate == 0.0)
				e->counters.fast_motion++;
			s->held = false;
			s->rate = rate_between(e, r, s->held_value, s->held_t_us, v, t);
			e->counters.frames_in += 2;
			store(e, s, s->held_t_us, s->held_value);
			store(e, s, t, v);
			return;
		}
		drop_held(e, s);
	}
	s->held = true;
	s->held_t_us = t;
	s->held_value = v;
}

/* A stroke sample of cylinder c at t, judged by the end-stop band and
 * the speed rule. */
static void accept_stroke(struct bkd_engine *e, int c, uint64_t t, double stroke)
{
	const struct motion_limit rule = { e->cfg.max_speed_mps, 0.0 };
	const double tol = e->cfg.end_stop_tolerance;

	if (!inputs_stroke_in_range(stroke, e->cfg.stroke[c], tol)) {
		e->counters.rejected[BKD_REJECT_OUT_OF_RANGE]++;
		e->cyl[c].out_of_range = true;
		return;
	}
	speed_rule(e, &e->cyl[c], &rule, t, stroke);
}

/* A swing angle at t, judged by its range and its speed rule (modulo a
 * turn). */
static void accept_swing(struct bkd_engine *e, uint64_t t, double angle)
{
	const struct motion_limit rule = { e->cfg.swing_max_speed, TURN_RAD };

	if (angle < e->cfg.swing_min || angle > e->cfg.swing_max) {
		e->counters.rejected[BKD_REJECT_OUT_OF_RANGE]++;
		e->swing.out_of_range = true;
		return;
	}
	speed_rule(e, &e->swing, &rule, t, angle);
}

/* Everything of a sample that is a time or was measured against one goes:
 * the sample, a held frame, the speed it followed, the arrivals its period
 * came from. What its last frame said of the sensor (fault, out of range,
 * bad length: trouble codes) stays until a sample is accepted. */
void engine_forget_sample(struct bkd_sample *s)
{
	const struct bkd_sample was = *s;

	memset(s, 0, sizeof(*s));
	s->fault = was.fault;
	s->out_of_range = was.out_of_range;
	s->bad_frame = was.bad_frame;
}

void engine_on_cylinder(struct bkd_engine *e, int c, const struct bkd_stamped_frame *sf)
{
	struct bkd_decoded d;

	if (frames_decode(&sf->f, &d, NULL, 0) < 0) {
		/* The id matched, so only the length can be wrong. */
		e->counters.rejected[BKD_REJECT_BAD_DLC]++;
		e->cyl[c].bad_frame = true;
		return;
	}
	note_arrival(e, &e->cyl[c], sf->t_us);
	if (d.u.cylinder.status != 0) {
		e->counters.rejected[BKD_REJECT_SENSOR_FAULT]++;
		e->cyl[c].fault = true;
		return;
	}
	accept_stroke(e, c, sf->t_us, d.u.cylinder.stroke);
}

void engine_on_swing(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	struct bkd_decoded d;

	if (frames_decode(&sf->f, &d, NULL, 0) < 0) {
		e->counters.rejected[BKD_REJECT_BAD_DLC]++;
		e->swing.bad_frame = true;
		return;
	}
	note_arrival(e, &e->swing, sf->t_us);
	if (d.u.swing.status != 0) {
		e->counters.rejected[BKD_REJECT_SENSOR_FAULT]++;
		e->swing.fault = true;
		return;
	}
	accept_swing(e, sf->t_us, d.u.swing.angle);
}

/* One accepted reading of mapped input i: cylinders and the swing by
 * their own rules, the tilt within BKD_TILT_LIMIT_RAD. */
static void accept_mapped(struct bkd_engine *e, int i, uint64_t t, double v)
{
	if (i < BKD_CYL_COUNT) {
		accept_stroke(e, i, t, v);
		return;
	}
	if (i == BKD_INPUT_SWING) {
		accept_swing(e, t, v);
		return;
	}
	if (fabs(v) > BKD_TILT_LIMIT_RAD) {
		e->counters.rejected[BKD_REJECT_OUT_OF_RANGE]++;
		return;
	}
	e->counters.frames_in++;
	store(e, input_sample(e, i), t, v);
}

/* A frame under an [inputs] mapping: each input whose message it is
 * judges it on its own (a frame that carries pitch and roll gives two
 * samples, or two rejections). Whether any input took it. A frame of the
 * right length counts as an arrival for the sensor's period, as engine_on_cylinder()
 * does; a sensor fault flags the sample at once. */
bool engine_on_mapped(struct bkd_engine *e, const struct bkd_stamped_frame *sf)
{
	bool mine = false;

	for (int i = 0; i < BKD_INPUT_COUNT; i++) {
		const struct bkd_input_map *m = &e->cfg.inputs.in[i];
		double v = 0.0;
		int why;

		if (!inputs_matches(m, &sf->f))
			continue;
		mine = true;
		/* a CANopen node at fault: as a SensorStatus that is not ok */
		why = canopen_faulted(e, i) ? BKD_REJECT_SENSOR_FAULT : inputs_read(m, &sf->f, &v);
		if (why != BKD_REJECT_BAD_DLC)
			note_arrival(e, input_sample(e, i), sf->t_us);
		if (why == BKD_REJECT_SENSOR_FAULT)
			input_sample(e, i)->fault = true;
		if (why == BKD_REJECT_BAD_DLC)
			input_sample(e, i)->bad_frame = true;
		if (why >= 0)
			e->counters.rejected[why]++;
		else
			accept_mapped(e, i, sf->t_us, v);
	}
	return mine;
}
