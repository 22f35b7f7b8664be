/* SPDX-License-Identifier: MIT */
/*
 * frames.c - physical-value encode/decode of bucketd's messages on top of
 * the cantools-generated codec, with clamping and a readable rendering.
 *
 * The generated functions cast a double straight to the raw integer type;
 * a NaN or an out-of-range value there is undefined behaviour and would put
 * garbage on the bus. So every value is made finite and clamped to the
 * signal's physical range here first, and the clamp is reported.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/decimal.h"
#include "bucketd/errmsg.h"
#include "bucketd/frames.h"
#include "bucketd_dbc.h"

#define REJECT_NAME_(u, n, sig) [BKD_REJECT_##u] = n,
#define REJECT_SIGNAL_(u, n, sig) [BKD_REJECT_##u] = sig,
static const char *const reject_table[] = { BKD_REJECT_LIST(REJECT_NAME_) };
static const char *const reject_signal_table[] = { BKD_REJECT_LIST(REJECT_SIGNAL_) };

BKD_DEFINE_STRING_TABLE(bkd_reject, enum bkd_reject, reject_table)
BKD_DEFINE_STRING_TABLE(bkd_reject_signal, enum bkd_reject, reject_signal_table)

/* J1939: the source address is the low byte of the identifier. */
#define SA_MASK 0xFFu
/* ... and the priority bits 26-28 its top (J1939-21). */
#define PRIORITY_MASK (7u << 26)

static const struct {
	const char *name;
	uint32_t id;       /* as in the DBC, default source address */
	bool output;
} msgs[BKD_MSG_COUNT] = {
	[BKD_MSG_BOOM_CYLINDER] = { BUCKETD_DBC_BOOM_CYLINDER_NAME, BUCKETD_DBC_BOOM_CYLINDER_FRAME_ID, false },
	[BKD_MSG_STICK_CYLINDER] = { BUCKETD_DBC_STICK_CYLINDER_NAME, BUCKETD_DBC_STICK_CYLINDER_FRAME_ID, false },
	[BKD_MSG_BUCKET_CYLINDER] = { BUCKETD_DBC_BUCKET_CYLINDER_NAME, BUCKETD_DBC_BUCKET_CYLINDER_FRAME_ID, false },
	[BKD_MSG_SWING] = { BUCKETD_DBC_SWING_NAME, BUCKETD_DBC_SWING_FRAME_ID, false },
	[BKD_MSG_BUCKET_ANGLES] = { BUCKETD_DBC_BUCKET_ANGLES_NAME, BUCKETD_DBC_BUCKET_ANGLES_FRAME_ID, true },
	[BKD_MSG_BUCKET_TIP] = { BUCKETD_DBC_BUCKET_TIP_NAME, BUCKETD_DBC_BUCKET_TIP_FRAME_ID, true },
	[BKD_MSG_TRACKER_STATUS] = { BUCKETD_DBC_TRACKER_STATUS_NAME, BUCKETD_DBC_TRACKER_STATUS_FRAME_ID, true },
	[BKD_MSG_BUCKET_TIP_3D] = { BUCKETD_DBC_BUCKET_TIP3_D_NAME, BUCKETD_DBC_BUCKET_TIP3_D_FRAME_ID, true },
	[BKD_MSG_TRACKER_COUNTERS] = { BUCKETD_DBC_TRACKER_COUNTERS_NAME, BUCKETD_DBC_TRACKER_COUNTERS_FRAME_ID, true },
	[BKD_MSG_BUCKET_RATES] = { BUCKETD_DBC_BUCKET_RATES_NAME, BUCKETD_DBC_BUCKET_RATES_FRAME_ID, true },
	[BKD_MSG_BUS_HEALTH] = { BUCKETD_DBC_BUS_HEALTH_NAME, BUCKETD_DBC_BUS_HEALTH_FRAME_ID, true },
};

static bool msg_ok(enum bkd_msg m)
{
	return m > BKD_MSG_NONE && m < BKD_MSG_COUNT;
}

const char *frames_name(enum bkd_msg m)
{
	return msg_ok(m) ? msgs[m].name : "?";
}

uint32_t frames_id(enum bkd_msg m, uint8_t sa)
{
	if (!msg_ok(m))
		return 0;
	if (!msgs[m].output)
		return msgs[m].id;
	return (msgs[m].id & ~SA_MASK) | sa;
}

bool frames_is_output(enum bkd_msg m)
{
	return msg_ok(m) && msgs[m].output;
}

/* An output is its PGN: any source address ([bus] source_address or the
 * address claimed) and any priority ([bus] priority). */
#define OUT_ANY_MASK (SA_MASK | PRIORITY_MASK)

enum bkd_msg frames_lookup(uint32_t id, bool extended)
{
	if (!extended)
		return BKD_MSG_NONE;
	for (int m = 0; m < BKD_MSG_COUNT; m++) {
		if (msgs[m].output ? (id & ~OUT_ANY_MASK) == (msgs[m].id & ~OUT_ANY_MASK)
				   : id == msgs[m].id)
			return (enum bkd_msg)m;
	}
	return BKD_MSG_NONE;
}

enum bkd_msg frames_cylinder_msg(enum bkd_cyl c)
{
	switch (c) {
	case BKD_CYL_BOOM: return BKD_MSG_BOOM_CYLINDER;
	case BKD_CYL_STICK: return BKD_MSG_STICK_CYLINDER;
	case BKD_CYL_BUCKET: return BKD_MSG_BUCKET_CYLINDER;
	default: return BKD_MSG_NONE;
	}
}

/*
 * A value made safe for its signal: lo..hi are the physical limits of the
 * raw integer (raw limit * factor), so the generated encoder's cast is
 * always defined. Non-finite values become nan_to.
 */
static double fit(double v, double lo, double hi, double nan_to, bool *clamped)
{
	if (!isfinite(v)) {
		*clamped = true;
		return nan_to;
	}
	if (v < lo) {
		*clamped = true;
		return lo;
	}
	if (v > hi) {
		*clamped = true;
		return hi;
	}
	return v;
}

/* Physical ranges of the raw integers, from the DBC's bit widths. */
#define STROKE_HI   (4294967295.0 * 1e-5)
#define SWING_LO    (-2147483648.0 * 1e-6)
#define SWING_HI    (2147483647.0 * 1e-6)
#define ANGLE_LO    (-32768.0 * 1e-4)
#define ANGLE_HI    (32767.0 * 1e-4)
#define RATE_LO     (-32768.0 * 1e-3)
#define RATE_HI     (32767.0 * 1e-3)
#define TIP_LO      (-8388608.0 * 1e-4)
#define TIP_HI      (8388607.0 * 1e-4)
#define TIP3D_LO    (-32768.0 * 1e-3)
#define TIP3D_HI    (32767.0 * 1e-3)
#define SIGMA_HI    (65535.0 * 1e-4)
#define RESIDUAL_HI (65535.0 * 1e-6)
#define DEFORM_HI   (4095.0 * 1e-3)

static void frame_start(struct bkd_frame *f, uint32_t id)
{
	memset(f, 0, sizeof(*f));
	f->id = id;
	f->extended = true;
	f->len = BKD_FRAME_DLC;
}

int frames_encode_cylinder(enum bkd_msg m, const struct bkd_cylinder_msg *v, struct bkd_frame *f)
{
	bool clamped = false;
	double s = fit(v->stroke, 0.0, STROKE_HI, 0.0, &clamped);

	/* The three cylinder messages share one layout; the generated code
	 * still has one struct per message, so use the one that matches. */
	frame_start(f, frames_id(m, 0));
	switch (m) {
	case BKD_MSG_BOOM_CYLINDER: {
		struct bucketd_dbc_boom_cylinder_t r = {
			.stroke = bucketd_dbc_boom_cylinder_stroke_encode(s),
			.sensor_status = v->status,
		};
		bucketd_dbc_boom_cylinder_pack(f->data, &r, sizeof(f->data));
		break;
	}
	case BKD_MSG_STICK_CYLINDER: {
		struct bucketd_dbc_stick_cylinder_t r = {
			.stroke = bucketd_dbc_stick_cylinder_stroke_encode(s),
			.sensor_status = v->status,
		};
		bucketd_dbc_stick_cylinder_pack(f->data, &r, sizeof(f->data));
		break;
	}
	case BKD_MSG_BUCKET_CYLINDER: {
		struct bucketd_dbc_bucket_cylinder_t r = {
			.stroke = bucketd_dbc_bucket_cylinder_stroke_encode(s),
			.sensor_status = v->status,
		};
		bucketd_dbc_bucket_cylinder_pack(f->data, &r, sizeof(f->data));
		break;
	}
	default:
		memset(f, 0, sizeof(*f));
		return -1;
	}
	return clamped;
}

int frames_encode_swing(const struct bkd_swing_msg *v, struct bkd_frame *f)
{
	bool clamped = false;
	struct bucketd_dbc_swing_t r = {
		.swing_angle = bucketd_dbc_swing_swing_angle_encode(fit(v->angle, SWING_LO, SWING_HI, 0.0, &clamped)),
		.sensor_status = v->status,
	};

	frame_start(f, frames_id(BKD_MSG_SWING, 0));
	bucketd_dbc_swing_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

/* The bits of a position output after encoding: a clamp saturates and
 * invalidates. */
static struct bkd_out_bits out_bits(const struct bkd_out_bits *b, bool clamped)
{
	struct bkd_out_bits o = *b;

	if (clamped) {
		o.saturated = true;
		o.valid = false;
	}
	o.counter &= BKD_COUNTER_MASK;
	return o;
}

/* The flag bits and counter every position message carries, into the
 * generated struct r (its type differs per message, hence a macro; the
 * decode side has BITS_FROM). */
#define BITS_TO(r, bits) do { \
	struct bkd_out_bits b_ = (bits); \
	(r).valid = b_.valid; (r).distorted = b_.distorted; \
	(r).saturated = b_.saturated; (r).stale = b_.stale; (r).counter = b_.counter; \
} while (0)

int frames_encode_angles(const struct bkd_angles_msg *v, uint8_t sa, struct bkd_frame *f)
{
	bool clamped = false;
	struct bucketd_dbc_bucket_angles_t r = {
		.boom_angle = bucketd_dbc_bucket_angles_boom_angle_encode(fit(v->boom, ANGLE_LO, ANGLE_HI, 0.0, &clamped)),
		.stick_angle = bucketd_dbc_bucket_angles_stick_angle_encode(fit(v->stick, ANGLE_LO, ANGLE_HI, 0.0, &clamped)),
		.bucket_angle = bucketd_dbc_bucket_angles_bucket_angle_encode(fit(v->bucket, ANGLE_LO, ANGLE_HI, 0.0, &clamped)),
	};
	BITS_TO(r, out_bits(&v->bits, clamped));
	frame_start(f, frames_id(BKD_MSG_BUCKET_ANGLES, sa));
	bucketd_dbc_bucket_angles_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

int frames_encode_rates(const struct bkd_rates_msg *v, uint8_t sa, struct bkd_frame *f)
{
	bool clamped = false, age_clamped = false;
	double age_ms = fit(v->sample_age * 1e3, 0.0, BKD_RATES_AGE_MAX_MS, BKD_RATES_AGE_MAX_MS,
			    &age_clamped);
	struct bucketd_dbc_bucket_rates_t r = {
		.boom_rate = bucketd_dbc_bucket_rates_boom_rate_encode(fit(v->boom, RATE_LO, RATE_HI, 0.0, &clamped)),
		.stick_rate = bucketd_dbc_bucket_rates_stick_rate_encode(fit(v->stick, RATE_LO, RATE_HI, 0.0, &clamped)),
		.bucket_rate = bucketd_dbc_bucket_rates_bucket_rate_encode(fit(v->bucket, RATE_LO, RATE_HI, 0.0, &clamped)),
		.sample_age = (uint8_t)lround(age_ms),
	};
	BITS_TO(r, out_bits(&v->bits, clamped));
	frame_start(f, frames_id(BKD_MSG_BUCKET_RATES, sa));
	bucketd_dbc_bucket_rates_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

int frames_encode_tip(const struct bkd_tip_msg *v, uint8_t sa, struct bkd_frame *f)
{
	bool clamped = false;
	struct bucketd_dbc_bucket_tip_t r = {
		.tip_x = bucketd_dbc_bucket_tip_tip_x_encode(fit(v->x, TIP_LO, TIP_HI, 0.0, &clamped)),
		.tip_y = bucketd_dbc_bucket_tip_tip_y_encode(fit(v->y, TIP_LO, TIP_HI, 0.0, &clamped)),
	};
	BITS_TO(r, out_bits(&v->bits, clamped));
	frame_start(f, frames_id(BKD_MSG_BUCKET_TIP, sa));
	bucketd_dbc_bucket_tip_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

int frames_encode_tip3d(const struct bkd_tip3d_msg *v, uint8_t sa, struct bkd_frame *f)
{
	bool clamped = false;
	struct bucketd_dbc_bucket_tip3_d_t r = {
		.tip_x3_d = bucketd_dbc_bucket_tip3_d_tip_x3_d_encode(fit(v->x, TIP3D_LO, TIP3D_HI, 0.0, &clamped)),
		.tip_y3_d = bucketd_dbc_bucket_tip3_d_tip_y3_d_encode(fit(v->y, TIP3D_LO, TIP3D_HI, 0.0, &clamped)),
		.tip_z3_d = bucketd_dbc_bucket_tip3_d_tip_z3_d_encode(fit(v->z, TIP3D_LO, TIP3D_HI, 0.0, &clamped)),
	};
	BITS_TO(r, out_bits(&v->bits, clamped));
	r.tilt_applied = v->tilt_applied;
	frame_start(f, frames_id(BKD_MSG_BUCKET_TIP_3D, sa));
	bucketd_dbc_bucket_tip3_d_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

int frames_encode_status(const struct bkd_status_msg *v, uint8_t sa, struct bkd_frame *f)
{
	bool clamped = false;
	/* A NaN health figure is reported as the alarming end of its range:
	 * sigma 0 (singular), residual and deformation at their maximum. */
	struct bucketd_dbc_tracker_status_t r = {
		.sigma = bucketd_dbc_tracker_status_sigma_encode(fit(v->sigma, 0.0, SIGMA_HI, 0.0, &clamped)),
		.residual = bucketd_dbc_tracker_status_residual_encode(fit(v->residual, 0.0, RESIDUAL_HI, RESIDUAL_HI, &clamped)),
		.deformation = bucketd_dbc_tracker_status_deformation_encode(fit(v->deformation, 0.0, DEFORM_HI, DEFORM_HI, &clamped)),
		.valid = v->valid,
		.singular = v->singular,
		.distorted = v->distorted,
		.unresolved = v->unresolved,
		.stale_sensors = v->stale_sensors & 0x7u,
		.reseeded = v->reseeded,
		.rejected = v->rejected,
		.counter = v->counter & BKD_COUNTER_MASK,
	};

	frame_start(f, frames_id(BKD_MSG_TRACKER_STATUS, sa));
	bucketd_dbc_tracker_status_pack(f->data, &r, sizeof(f->data));
	return clamped;
}

int frames_encode_counters(const struct bkd_counters_msg *v, uint8_t sa, struct bkd_frame *f)
{
	struct bucketd_dbc_tracker_counters_t r = {
		.bad_dlc = v->rejected[BKD_REJECT_BAD_DLC],
		.out_of_range = v->rejected[BKD_REJECT_OUT_OF_RANGE],
		.too_fast = v->rejected[BKD_REJECT_TOO_FAST],
		.sensor_fault = v->rejected[BKD_REJECT_SENSOR_FAULT],
		.can_fd = v->rejected[BKD_REJECT_CAN_FD] & BKD_CAN_FD_COUNT_MASK,
		.uncalibrated = v->uncalibrated,
		.unknown_id = v->unknown_id,
		.error_frames = v->error_frames,
		.reseeds = v->reseeds,
		.counter = v->counter & BKD_COUNTER_MASK,
	};

	frame_start(f, frames_id(BKD_MSG_TRACKER_COUNTERS, sa));
	bucketd_dbc_tracker_counters_pack(f->data, &r, sizeof(f->data));
	return 0;
}

int frames_encode_bus_health(const struct bkd_bus_health_msg *v, uint8_t sa, struct bkd_frame *f)
{
	struct bucketd_dbc_bus_health_t r = {
		.tx_dropped = v->tx_dropped,
		.late_unsent = v->late_unsent,
		.rx_dropped = v->rx_dropped,
		.bus_trouble = v->trouble,
		.clock_steps = v->clock_steps,
		.requests_dropped = v->requests_dropped & 7u,
		.counter = v->counter & BKD_COUNTER_MASK,
	};

	frame_start(f, frames_id(BKD_MSG_BUS_HEALTH, sa));
	bucketd_dbc_bus_health_pack(f->data, &r, sizeof(f->data));
	return 0;
}

/* ------------------------------------------------------------ decode */

#define BITS_FROM(r, b) do { \
	(b).valid = (r).valid; (b).distorted = (r).distorted; \
	(b).saturated = (r).saturated; (b).stale = (r).stale; \
	(b).counter = (r).counter; } while (0)

/* The sensors' messages. */
static void decode_input(enum bkd_msg m, const struct bkd_frame *f, struct bkd_decoded *out)
{
	switch (m) {
	case BKD_MSG_BOOM_CYLINDER: {
		struct bucketd_dbc_boom_cylinder_t r;
		bucketd_dbc_boom_cylinder_unpack(&r, f->data, f->len);
		out->u.cylinder.stroke = bucketd_dbc_boom_cylinder_stroke_decode(r.stroke);
		out->u.cylinder.status = r.sensor_status;
		break;
	}
	case BKD_MSG_STICK_CYLINDER: {
		struct bucketd_dbc_stick_cylinder_t r;
		bucketd_dbc_stick_cylinder_unpack(&r, f->data, f->len);
		out->u.cylinder.stroke = bucketd_dbc_stick_cylinder_stroke_decode(r.stroke);
		out->u.cylinder.status = r.sensor_status;
		break;
	}
	case BKD_MSG_BUCKET_CYLINDER: {
		struct bucketd_dbc_bucket_cylinder_t r;
		bucketd_dbc_bucket_cylinder_unpack(&r, f->data, f->len);
		out->u.cylinder.stroke = bucketd_dbc_bucket_cylinder_stroke_decode(r.stroke);
		out->u.cylinder.status = r.sensor_status;
		break;
	}
	case BKD_MSG_SWING: {
		struct bucketd_dbc_swing_t r;
		bucketd_dbc_swing_unpack(&r, f->data, f->len);
		out->u.swing.angle = bucketd_dbc_swing_swing_angle_decode(r.swing_angle);
		out->u.swing.status = r.sensor_status;
		break;
	}
	default:
		break;
	}
}

/* BucketAngles, BucketRates, BucketTip, BucketTip3D. */
static void decode_position(enum bkd_msg m, const struct bkd_frame *f, struct bkd_decoded *out)
{
	switch (m) {
	case BKD_MSG_BUCKET_ANGLES: {
		struct bucketd_dbc_bucket_angles_t r;
		bucketd_dbc_bucket_angles_unpack(&r, f->data, f->len);
		out->u.angles.boom = bucketd_dbc_bucket_angles_boom_angle_decode(r.boom_angle);
		out->u.angles.stick = bucketd_dbc_bucket_angles_stick_angle_decode(r.stick_angle);
		out->u.angles.bucket = bucketd_dbc_bucket_angles_bucket_angle_decode(r.bucket_angle);
		BITS_FROM(r, out->u.angles.bits);
		break;
	}
	case BKD_MSG_BUCKET_RATES: {
		struct bucketd_dbc_bucket_rates_t r;
		bucketd_dbc_bucket_rates_unpack(&r, f->data, f->len);
		out->u.rates.boom = bucketd_dbc_bucket_rates_boom_rate_decode(r.boom_rate);
		out->u.rates.stick = bucketd_dbc_bucket_rates_stick_rate_decode(r.stick_rate);
		out->u.rates.bucket = bucketd_dbc_bucket_rates_bucket_rate_decode(r.bucket_rate);
		out->u.rates.sample_age = r.sample_age * 1e-3;
		BITS_FROM(r, out->u.rates.bits);
		break;
	}
	case BKD_MSG_BUCKET_TIP: {
		struct bucketd_dbc_bucket_tip_t r;
		bucketd_dbc_bucket_tip_unpack(&r, f->data, f->len);
		out->u.tip.x = bucketd_dbc_bucket_tip_tip_x_decode(r.tip_x);
		out->u.tip.y = bucketd_dbc_bucket_tip_tip_y_decode(r.tip_y);
		BITS_FROM(r, out->u.tip.bits);
		break;
	}
	case BKD_MSG_BUCKET_TIP_3D: {
		struct bucketd_dbc_bucket_tip3_d_t r;
		bucketd_dbc_bucket_tip3_d_unpack(&r, f->data, f->len);
		out->u.tip3d.x = bucketd_dbc_bucket_tip3_d_tip_x3_d_decode(r.tip_x3_d);
		out->u.tip3d.y = bucketd_dbc_bucket_tip3_d_tip_y3_d_decode(r.tip_y3_d);
		out->u.tip3d.z = bucketd_dbc_bucket_tip3_d_tip_z3_d_decode(r.tip_z3_d);
		out->u.tip3d.tilt_applied = r.tilt_applied;
		BITS_FROM(r, out->u.tip3d.bits);
		break;
	}
	default:
		break;
	}
}

/* TrackerStatus, TrackerCounters and BusHealth. */
static void decode_health(enum bkd_msg m, const struct bkd_frame *f, struct bkd_decoded *out)
{
	switch (m) {
	case BKD_MSG_TRACKER_STATUS: {
		struct bucketd_dbc_tracker_status_t r;
		struct bkd_status_msg *s = &out->u.status;
		bucketd_dbc_tracker_status_unpack(&r, f->data, f->len);
		s->sigma = bucketd_dbc_tracker_status_sigma_decode(r.sigma);
		s->residual = bucketd_dbc_tracker_status_residual_decode(r.residual);
		s->deformation = bucketd_dbc_tracker_status_deformation_decode(r.deformation);
		s->valid = r.valid;
		s->singular = r.singular;
		s->distorted = r.distorted;
		s->unresolved = r.unresolved;
		s->reseeded = r.reseeded;
		s->stale_sensors = r.stale_sensors;
		s->rejected = r.rejected;
		s->counter = r.counter;
		break;
	}
	case BKD_MSG_TRACKER_COUNTERS: {
		struct bucketd_dbc_tracker_counters_t r;
		struct bkd_counters_msg *c = &out->u.counters;
		bucketd_dbc_tracker_counters_unpack(&r, f->data, f->len);
		c->rejected[BKD_REJECT_BAD_DLC] = r.bad_dlc;
		c->rejected[BKD_REJECT_OUT_OF_RANGE] = r.out_of_range;
		c->rejected[BKD_REJECT_TOO_FAST] = r.too_fast;
		c->rejected[BKD_REJECT_SENSOR_FAULT] = r.sensor_fault;
		c->rejected[BKD_REJECT_CAN_FD] = r.can_fd;
		c->uncalibrated = r.uncalibrated;
		c->unknown_id = r.unknown_id;
		c->error_frames = r.error_frames;
		c->reseeds = r.reseeds;
		c->counter = r.counter;
		break;
	}
	case BKD_MSG_BUS_HEALTH: {
		struct bucketd_dbc_bus_health_t r;
		struct bkd_bus_health_msg *b = &out->u.bus;
		bucketd_dbc_bus_health_unpack(&r, f->data, f->len);
		b->tx_dropped = r.tx_dropped;
		b->late_unsent = r.late_unsent;
		b->rx_dropped = r.rx_dropped;
		b->trouble = r.bus_trouble;
		b->clock_steps = r.clock_steps;
		b->requests_dropped = r.requests_dropped;
		b->counter = r.counter;
		break;
	}
	default:
		break;
	}
}

int frames_decode(const struct bkd_frame *f, struct bkd_decoded *out, char *err, size_t errlen)
{
	enum bkd_msg m;

	memset(out, 0, sizeof(*out));
	out->msg = BKD_MSG_NONE;
	if (f->error)
		return bkd_fail(err, errlen, "error frame");
	m = frames_lookup(f->id, f->extended);
	if (m == BKD_MSG_NONE)
		return bkd_fail(err, errlen, "not a bucketd frame");
	if (f->rtr)
		return bkd_fail(err, errlen, "%s: remote request", frames_name(m));
	if (f->len != BKD_FRAME_DLC)
		return bkd_fail(err, errlen, "%s: DLC %u, expected %u", frames_name(m),
			    (unsigned)f->len, (unsigned)BKD_FRAME_DLC);
	out->msg = m;
	decode_input(m, f, out);
	decode_position(m, f, out);
	decode_health(m, f, out);
	return 0;
}

/* ------------------------------------------------------------ describe */

/* A line being built (decimal.h), and how many fields it has. */
struct line {
	struct bkd_line b;
	int fields;
};

static void put_ch(struct line *l, char c)
{
	bkd_line_ch(&l->b, c);
}

static void put(struct line *l, const char *s)
{
	bkd_line_str(&l->b, s);
}

static void field(struct line *l, const char *name)
{
	if (l->fields++)
		put(l, ", ");
	put(l, name);
	put(l, ": ");
}

/* One signal; decimals match the signal's resolution (0.0001 -> 4). The
 * decoded values are finite and far inside 64 bits once scaled. */
static void sig(struct line *l, const char *name, double v, int decimals, const char *unit)
{
	field(l, name);
	bkd_line_fixed(&l->b, v, decimals);
	if (unit[0]) {
		put_ch(l, ' ');
		put(l, unit);
	}
}

static void sigu(struct line *l, const char *name, unsigned v)
{
	field(l, name);
	bkd_line_u64(&l->b, v, 1);
}

static void flag_bits(struct line *l, const struct bkd_out_bits *b)
{
	sigu(l, "Valid", b->valid);
	sigu(l, "Distorted", b->distorted);
	sigu(l, "Saturated", b->saturated);
	sigu(l, "Stale", b->stale);
}

static void bits(struct line *l, const struct bkd_out_bits *b)
{
	flag_bits(l, b);
	sigu(l, "Counter", b->counter);
}

/* BoomCylinder, StickCylinder, BucketCylinder, Swing. */
static void describe_input(struct line *l, const struct bkd_decoded *d)
{
	switch (d->msg) {
	case BKD_MSG_BOOM_CYLINDER:
	case BKD_MSG_STICK_CYLINDER:
	case BKD_MSG_BUCKET_CYLINDER:
		sig(l, "Stroke", d->u.cylinder.stroke, 5, "m");
		sigu(l, "SensorStatus", d->u.cylinder.status);
		break;
	case BKD_MSG_SWING:
		sig(l, "SwingAngle", d->u.swing.angle, 6, "rad");
		sigu(l, "SensorStatus", d->u.swing.status);
		break;
	default:
		break;
	}
}

/* BucketAngles, BucketRates, BucketTip, BucketTip3D. */
static void describe_position(struct line *l, const struct bkd_decoded *d)
{
	switch (d->msg) {
	case BKD_MSG_BUCKET_ANGLES:
		sig(l, "BoomAngle", d->u.angles.boom, 4, "rad");
		sig(l, "StickAngle", d->u.angles.stick, 4, "rad");
		sig(l, "BucketAngle", d->u.angles.bucket, 4, "rad");
		bits(l, &d->u.angles.bits);
		break;
	case BKD_MSG_BUCKET_RATES:
		sig(l, "BoomRate", d->u.rates.boom, 3, "rad/s");
		sig(l, "StickRate", d->u.rates.stick, 3, "rad/s");
		sig(l, "BucketRate", d->u.rates.bucket, 3, "rad/s");
		flag_bits(l, &d->u.rates.bits);
		sigu(l, "SampleAge", (unsigned)lround(d->u.rates.sample_age * 1e3));
		sigu(l, "Counter", d->u.rates.bits.counter);
		break;
	case BKD_MSG_BUCKET_TIP:
		sig(l, "TipX", d->u.tip.x, 4, "m");
		sig(l, "TipY", d->u.tip.y, 4, "m");
		bits(l, &d->u.tip.bits);
		break;
	case BKD_MSG_BUCKET_TIP_3D:
		sig(l, "TipX3D", d->u.tip3d.x, 3, "m");
		sig(l, "TipY3D", d->u.tip3d.y, 3, "m");
		sig(l, "TipZ3D", d->u.tip3d.z, 3, "m");
		bits(l, &d->u.tip3d.bits);
		sigu(l, "TiltApplied", d->u.tip3d.tilt_applied);
		break;
	default:
		break;
	}
}

/* TrackerStatus, TrackerCounters and BusHealth. */
static void describe_health(struct line *l, const struct bkd_decoded *d)
{
	switch (d->msg) {
	case BKD_MSG_TRACKER_STATUS:
		sig(l, "Sigma", d->u.status.sigma, 4, "");
		sig(l, "Residual", d->u.status.residual, 6, "m");
		sig(l, "Deformation", d->u.status.deformation, 3, "");
		sigu(l, "Valid", d->u.status.valid);
		sigu(l, "Singular", d->u.status.singular);
		sigu(l, "Distorted", d->u.status.distorted);
		sigu(l, "Unresolved", d->u.status.unresolved);
		sigu(l, "StaleSensors", d->u.status.stale_sensors);
		sigu(l, "Reseeded", d->u.status.reseeded);
		sigu(l, "Rejected", d->u.status.rejected);
		sigu(l, "Counter", d->u.status.counter);
		break;
	case BKD_MSG_TRACKER_COUNTERS:
		for (int r = 0; r < BKD_REJECT_COUNT; r++)
			sigu(l, bkd_reject_signal_to_string((enum bkd_reject)r),
			     d->u.counters.rejected[r]);
		sigu(l, "UnknownId", d->u.counters.unknown_id);
		sigu(l, "ErrorFrames", d->u.counters.error_frames);
		sigu(l, "Reseeds", d->u.counters.reseeds);
		sigu(l, "Uncalibrated", d->u.counters.uncalibrated);
		sigu(l, "Counter", d->u.counters.counter);
		break;
	case BKD_MSG_BUS_HEALTH:
		sigu(l, "TxDropped", d->u.bus.tx_dropped);
		sigu(l, "LateUnsent", d->u.bus.late_unsent);
		sigu(l, "RxDropped", d->u.bus.rx_dropped);
		sigu(l, "BusTrouble", d->u.bus.trouble);
		sigu(l, "RequestsDropped", d->u.bus.requests_dropped);
		sigu(l, "ClockSteps", d->u.bus.clock_steps);
		sigu(l, "Counter", d->u.bus.counter);
		break;
	default:
		break;
	}
}

int frames_describe(const struct bkd_frame *f, char *buf, size_t len)
{
	struct bkd_decoded d;
	struct line l = { { buf, len, 0 }, 0 };

	if (len)
		buf[0] = '\0';
	if (frames_decode(f, &d, buf, len) < 0)
		return -1;

	put(&l, frames_name(d.msg));
	put_ch(&l, '(');
	describe_input(&l, &d);
	describe_position(&l, &d);
	describe_health(&l, &d);
	put_ch(&l, ')');
	return (int)l.b.n;
}
