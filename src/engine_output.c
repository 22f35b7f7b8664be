/* SPDX-License-Identifier: MIT */
/*
 * engine_output.c - the engine's output frames from a tick's estimate:
 * BucketAngles, BucketRates (the tracker's rates for the fitted stroke
 * rates), BucketTip and BucketTip3D (swung, and levelled by the [inputs]
 * tilt), then TrackerStatus, TrackerCounters and BusHealth, with their
 * Valid, Distorted and Stale bits. The codec is frames.c's (from
 * dbc/bucketd.dbc); which frames a tick sends is engine_on_tick()'s.
 *
 * Pure, as the engine.
 */
#include <math.h>

#include "bucketd/engine.h"
#include "bucketd/frames.h"
#include "engine_impl.h"

static uint8_t mod256(uint32_t v)
{
	return (uint8_t)(v & 0xFFu);
}

/*
 * The tooth tip r ahead of the swing axis and h above the ground at it,
 * in the house frame (x forward along the boom, y to the left, z up),
 * levelled by the house's pitch (front up positive) and roll (right side
 * down positive), pitch applied after roll as an inclinometer on the house
 * reports them, then turned by the swing angle about the vertical:
 *   v = Ry(pitch) Rx(roll) (r, 0, h),  out = Rz(swing) v.
 * docs/bus.md, "Chassis tilt", is this formula's documentation.
 */
static void level_tip(double r, double h, double pitch, double roll, double swing, double out[3])
{
	double vx = r * cos(pitch) - h * cos(roll) * sin(pitch);
	double vy = -h * sin(roll);
	double vz = r * sin(pitch) + h * cos(roll) * cos(pitch);

	out[0] = vx * cos(swing) - vy * sin(swing);
	out[1] = vx * sin(swing) + vy * cos(swing);
	out[2] = vz;
}

/* BucketTip3D: the swing's 3-D tip, levelled when [inputs] maps the
 * tilt. An expired tilt makes it invalid, a stale one stale: a tip on
 * sloping ground without the slope is not the tip. */
static void put_tip3d(const struct bkd_engine *e, uint64_t t, const struct bkd_estimate *est,
		      const struct bkd_out_bits *bits, struct bkd_tip3d_msg *t3)
{
	const bool tilt = e->cfg.inputs.present && e->cfg.inputs.in[BKD_INPUT_PITCH].ref[0];
	double r = e->cfg.boom_foot_ahead_of_swing + est->tip_x;
	double h = e->cfg.boom_foot_height + est->tip_y;
	double p[3];

	*t3 = (struct bkd_tip3d_msg){ .bits = *bits };
	if (tilt) {
		bool gone = is_expired(e, &e->tilt[0], t) || is_expired(e, &e->tilt[1], t);

		t3->bits.valid = bits->valid && !gone;
		t3->bits.distorted = t3->bits.valid && bits->distorted;
		t3->bits.stale = bits->stale || is_stale(e, &e->tilt[0], t) || is_stale(e, &e->tilt[1], t);
		t3->tilt_applied = !gone;
	}
	if (!t3->bits.valid)
		return;
	if (!tilt) {
		t3->x = r * cos(e->swing.value);
		t3->y = r * sin(e->swing.value);
		t3->z = h;
		return;
	}
	level_tip(r, h, e->tilt[0].value, e->tilt[1].value, e->swing.value, p);
	t3->x = p[0];
	t3->y = p[1];
	t3->z = p[2];
}

/* BucketRates: the tracker's angular rates for the cylinders' fitted
 * stroke rates, valid with the positions; Distorted while the reference
 * is deformed (its Jacobian is not the machine's). */
static void put_rates(const struct bkd_engine *e, const struct bkd_estimate *est,
		      const struct bkd_stroke_rates *sr, const struct bkd_out_bits *bits, uint8_t sa,
		      struct bkd_frame *f)
{
	struct bkd_rates_msg r = { .bits = *bits };
	double rate[3];
	bool ok = bits->valid;

	for (int c = 0; c < BKD_CYL_COUNT && ok; c++)
		ok = sr->ok[c];
	ok = ok && tracker_rates(&e->tracker, sr->rate, rate) == 0;
	r.bits.valid = ok;
	r.bits.distorted = ok && (bits->distorted || est->deformation > 0.0);
	if (ok) {
		r.boom = rate[0];
		r.stick = rate[1];
		r.bucket = rate[2];
		r.sample_age = sr->age;
	}
	frames_encode_rates(&r, sa, f);
}

size_t engine_put_positions(const struct bkd_engine *e, uint64_t t, const struct bkd_estimate *est,
			    const struct bkd_stroke_rates *sr, const struct bkd_out_bits *bits,
			    uint8_t sa, struct bkd_frame *out)
{
	struct bkd_angles_msg a = { est->boom_angle, est->stick_angle, est->bucket_angle, *bits };
	struct bkd_tip_msg tip = { est->tip_x, est->tip_y, *bits, est->tip_sigma };
	size_t n = 0;

	frames_encode_angles(&a, sa, &out[n++]);
	put_rates(e, est, sr, bits, sa, &out[n++]);
	frames_encode_tip(&tip, sa, &out[n++]);

	/* The 3-D tip only while a swing sample is fresh: an old swing angle
	 * would put the bucket where it is not; a late one says Stale. */
	if (!is_stale(e, &e->swing, t)) {
		struct bkd_tip3d_msg t3;

		put_tip3d(e, t, est, bits, &t3);
		t3.bits.stale |= is_overdue(e, &e->swing, t);
		frames_encode_tip3d(&t3, sa, &out[n++]);
	}
	return n;
}

/* BusHealth: the shell's tally, and whether it or the error frames grew
 * since the last BusHealth frame: trouble while the address claim held
 * the frames back still reaches the consumers; and the J1939 requests
 * never answered (the diagnostics' count). */
static void put_bus_health(struct bkd_engine *e, uint8_t counter, uint8_t sa, struct bkd_frame *f)
{
	const struct bkd_bus_tally *b = &e->bus, *was = &e->bus_sent;
	struct bkd_bus_health_msg m = {
		.tx_dropped = (uint16_t)b->tx_dropped,
		.late_unsent = (uint16_t)b->late_unsent,
		.rx_dropped = (uint16_t)b->rx_dropped,
		.trouble = b->tx_dropped != was->tx_dropped || b->late_unsent != was->late_unsent ||
			   b->rx_dropped != was->rx_dropped ||
			   e->counters.error_frames != e->error_frames_sent,
		.clock_steps = mod256(e->counters.clock_steps),
		.counter = counter,
		.requests_dropped = (uint8_t)(e->diag.req_dropped & 7u),
	};

	frames_encode_bus_health(&m, sa, f);
	e->bus_sent = *b;
	e->error_frames_sent = e->counters.error_frames;
}

size_t engine_put_status(struct bkd_engine *e, const struct bkd_estimate *est, bool valid,
			 uint8_t stale, uint8_t counter, uint8_t sa, struct bkd_frame *out)
{
	const struct bkd_counters *c = &e->counters;
	struct bkd_status_msg st = {
		.sigma = est->sigma,
		.residual = est->residual,
		.deformation = est->deformation,
		.valid = valid,
		.singular = est->flags & BKD_EST_SINGULAR,
		.distorted = est->flags & BKD_EST_DISTORTED,
		.unresolved = est->flags & BKD_EST_UNRESOLVED,
		.reseeded = e->reseeded,
		.stale_sensors = stale,
		.rejected = mod256(engine_rejected_total(c)),
		.counter = counter,
	};
	struct bkd_counters_msg cm = {
		.unknown_id = mod256(c->unknown_id),
		.error_frames = mod256(c->error_frames),
		.reseeds = mod256(c->reseeds),
		.uncalibrated = !e->cfg.calibrated,
		.counter = counter,
	};

	for (int r = 0; r < BKD_REJECT_COUNT; r++)
		cm.rejected[r] = mod256(c->rejected[r]);
	frames_encode_status(&st, sa, &out[0]);
	frames_encode_counters(&cm, sa, &out[1]);
	put_bus_health(e, counter, sa, &out[2]);
	return 3;
}

uint32_t engine_rejected_total(const struct bkd_counters *c)
{
	uint32_t sum = 0;

	for (int r = 0; r < BKD_REJECT_COUNT; r++)
		sum += c->rejected[r];
	return sum;
}
