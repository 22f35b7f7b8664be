/* SPDX-License-Identifier: MIT */
/*
 * test_frames.c - every signal through the C codec and back: the ends of
 * its range, zero, a value in the middle, and values that must be clamped.
 * Identifiers with source addresses, decode refusals and the readable line.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/frames.h"

/* A decoded value within half a resolution step of what went in. */
#define assert_close(got, want, step) do { \
	double g_ = (got), w_ = (want); \
	if (!(fabs(g_ - w_) <= (step) * 0.5 + 1e-12)) \
		fail_msg("%s = %.9f, expected %.9f (step %g)", #got, g_, w_, (double)(step)); \
} while (0)

static struct bkd_decoded decode_ok(const struct bkd_frame *f, enum bkd_msg m)
{
	struct bkd_decoded d;
	char err[128];

	if (frames_decode(f, &d, err, sizeof(err)) != 0)
		fail_msg("own %s frame refused: %s", frames_name(m), err);
	assert_int_equal(d.msg, m);
	assert_true(f->extended);
	assert_int_equal(f->len, BKD_FRAME_DLC);
	return d;
}

/* value in, expected value out, expected encoder result (1 = clamped) */
struct probe { double in, out; int rc; };

static void test_cylinders(void **state)
{
	const double max = 4294967295.0 * 1e-5;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { max, max, 0 }, { 1.23456, 1.23456, 0 }, { 2.5, 2.5, 0 },
		{ 0.000004, 0.0, 0 }, { 0.000006, 0.00001, 0 },
		{ -0.001, 0.0, 1 }, { 1e6, max, 1 }, { NAN, 0.0, 1 }, { INFINITY, 0.0, 1 },
	};
	const uint8_t status[] = { 0, 1, 0x7F, 0xFF };

	(void)state;
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		enum bkd_msg m = frames_cylinder_msg((enum bkd_cyl)c);

		for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
			struct bkd_cylinder_msg v = { p[i].in, status[i % 4] };
			struct bkd_frame f;
			struct bkd_decoded d;

			assert_int_equal(frames_encode_cylinder(m, &v, &f), p[i].rc);
			assert_int_equal(f.id, frames_id(m, 0));
			d = decode_ok(&f, m);
			assert_close(d.u.cylinder.stroke, p[i].out, 1e-5);
			assert_int_equal(d.u.cylinder.status, status[i % 4]);
		}
	}
}

static void test_cylinder_layout(void **state)
{
	/* 1 m = 100000 steps of 0.01 mm, little-endian in bytes 0..3, the
	 * status in byte 4: the layout the DBC states. */
	struct bkd_cylinder_msg v = { 1.0, 0x5A };
	struct bkd_frame f;
	const uint8_t want[8] = { 0xA0, 0x86, 0x01, 0x00, 0x5A, 0, 0, 0 };

	(void)state;
	assert_int_equal(frames_encode_cylinder(BKD_MSG_STICK_CYLINDER, &v, &f), 0);
	assert_int_equal(f.id, 0x18FF1182);
	assert_memory_equal(f.data, want, 8);
	/* not a cylinder message */
	assert_int_equal(frames_encode_cylinder(BKD_MSG_SWING, &v, &f), -1);
}

static void test_swing(void **state)
{
	const double lo = -2147483648.0 * 1e-6, hi = 2147483647.0 * 1e-6;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { lo, lo, 0 }, { hi, hi, 0 }, { 1.234567, 1.234567, 0 },
		{ -3.14159265, -3.14159265, 0 }, { 1e5, hi, 1 }, { -1e5, lo, 1 }, { NAN, 0.0, 1 },
	};

	(void)state;
	for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
		struct bkd_swing_msg v = { p[i].in, (uint8_t)i };
		struct bkd_frame f;
		struct bkd_decoded d;

		assert_int_equal(frames_encode_swing(&v, &f), p[i].rc);
		d = decode_ok(&f, BKD_MSG_SWING);
		assert_close(d.u.swing.angle, p[i].out, 1e-6);
		assert_int_equal(d.u.swing.status, (uint8_t)i);
	}
}

static void check_bits(const struct bkd_out_bits *got, const struct bkd_out_bits *in, int rc)
{
	assert_int_equal(got->valid, rc ? false : in->valid);
	assert_int_equal(got->saturated, rc ? true : in->saturated);
	assert_int_equal(got->distorted, in->distorted);
	assert_int_equal(got->stale, in->stale);
	assert_int_equal(got->counter, in->counter & 0x0F);
}

/* Bits of case i: every combination over the cases, counters past 15. */
static struct bkd_out_bits bits_of(size_t i)
{
	return (struct bkd_out_bits){
		.valid = i & 1, .distorted = i & 2, .saturated = (i & 12) == 12, .stale = i & 4,
		.counter = (uint8_t)(i * 5),
	};
}

static void test_angles(void **state)
{
	const double lo = -3.2768, hi = 3.2767;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { lo, lo, 0 }, { hi, hi, 0 }, { 0.5236, 0.5236, 0 },
		{ -3.14159265358979, -3.14159265358979, 0 }, { 3.14159265358979, 3.14159265358979, 0 }, { 0.00004, 0.0, 0 },
		{ 4.0, hi, 1 }, { -4.0, lo, 1 }, { NAN, 0.0, 1 }, { -INFINITY, 0.0, 1 },
	};

	(void)state;
	for (size_t s = 0; s < 3; s++) {
		for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
			/* the probed signal gets p[i], the others a fixed value */
			double v3[3] = { 0.1, -0.2, 0.3 };
			struct bkd_angles_msg v;
			struct bkd_frame f;
			struct bkd_decoded d;

			v3[s] = p[i].in;
			v = (struct bkd_angles_msg){ v3[0], v3[1], v3[2], bits_of(i) };
			assert_int_equal(frames_encode_angles(&v, 0xB0, &f), p[i].rc);
			assert_int_equal(f.id, 0x18FF20B0);
			d = decode_ok(&f, BKD_MSG_BUCKET_ANGLES);
			v3[s] = p[i].out;
			assert_close(d.u.angles.boom, v3[0], 1e-4);
			assert_close(d.u.angles.stick, v3[1], 1e-4);
			assert_close(d.u.angles.bucket, v3[2], 1e-4);
			check_bits(&d.u.angles.bits, &v.bits, p[i].rc);
		}
	}
}

static void test_rates(void **state)
{
	const double lo = -32.768, hi = 32.767;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { lo, lo, 0 }, { hi, hi, 0 }, { 0.25, 0.25, 0 }, { -1.5, -1.5, 0 },
		{ 0.0004, 0.0, 0 }, { 40.0, hi, 1 }, { -40.0, lo, 1 }, { NAN, 0.0, 1 }, { INFINITY, 0.0, 1 },
	};
	/* the age in s, and SampleAge as decoded: whole ms, saturating
	 * without clamping the rates */
	const struct probe age[] = { { 0.0, 0.0, 0 }, { 0.0404, 0.040, 0 }, { 0.255, 0.255, 0 },
				     { 3.0, 0.255, 0 }, { NAN, 0.255, 0 } };

	(void)state;
	for (size_t s = 0; s < 3; s++) {
		for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
			double v3[3] = { 0.1, -0.2, 0.3 };
			const struct probe *a = &age[i % (sizeof(age) / sizeof(age[0]))];
			struct bkd_rates_msg v;
			struct bkd_frame f;
			struct bkd_decoded d;

			v3[s] = p[i].in;
			v = (struct bkd_rates_msg){ v3[0], v3[1], v3[2], bits_of(i), a->in };
			assert_int_equal(frames_encode_rates(&v, 0xB0, &f), p[i].rc);
			assert_int_equal(f.id, 0x18FF25B0);
			d = decode_ok(&f, BKD_MSG_BUCKET_RATES);
			v3[s] = p[i].out;
			assert_close(d.u.rates.boom, v3[0], 1e-3);
			assert_close(d.u.rates.stick, v3[1], 1e-3);
			assert_close(d.u.rates.bucket, v3[2], 1e-3);
			assert_close(d.u.rates.sample_age, a->out, 1e-3);
			check_bits(&d.u.rates.bits, &v.bits, p[i].rc);
		}
	}
}

static void test_tip(void **state)
{
	const double lo = -838.8608, hi = 838.8607;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { lo, lo, 0 }, { hi, hi, 0 }, { 11.5, 11.5, 0 }, { -3.2109, -3.2109, 0 },
		{ 1e4, hi, 1 }, { -1e4, lo, 1 }, { NAN, 0.0, 1 },
	};

	(void)state;
	for (size_t s = 0; s < 2; s++) {
		for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
			double v2[2] = { 12.0, -1.0 };
			struct bkd_tip_msg v;
			struct bkd_frame f;
			struct bkd_decoded d;

			v2[s] = p[i].in;
			v = (struct bkd_tip_msg){ v2[0], v2[1], bits_of(i) };
			assert_int_equal(frames_encode_tip(&v, 0x21, &f), p[i].rc);
			assert_int_equal(f.id, 0x18FF2121);
			d = decode_ok(&f, BKD_MSG_BUCKET_TIP);
			v2[s] = p[i].out;
			assert_close(d.u.tip.x, v2[0], 1e-4);
			assert_close(d.u.tip.y, v2[1], 1e-4);
			check_bits(&d.u.tip.bits, &v.bits, p[i].rc);
		}
	}
}

static void test_tip3d(void **state)
{
	const double lo = -32.768, hi = 32.767;
	const struct probe p[] = {
		{ 0.0, 0.0, 0 }, { lo, lo, 0 }, { hi, hi, 0 }, { 13.9, 13.9, 0 }, { -5.001, -5.001, 0 },
		{ 40.0, hi, 1 }, { -40.0, lo, 1 }, { NAN, 0.0, 1 },
	};

	(void)state;
	for (size_t s = 0; s < 3; s++) {
		for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
			double v3[3] = { 10.0, -2.0, 5.2 };
			struct bkd_tip3d_msg v;
			struct bkd_frame f;
			struct bkd_decoded d;

			v3[s] = p[i].in;
			v = (struct bkd_tip3d_msg){ v3[0], v3[1], v3[2], bits_of(i), i % 2 == 0 };
			assert_int_equal(frames_encode_tip3d(&v, 0xB0, &f), p[i].rc);
			assert_int_equal(f.id, 0x18FF23B0);
			d = decode_ok(&f, BKD_MSG_BUCKET_TIP_3D);
			v3[s] = p[i].out;
			assert_close(d.u.tip3d.x, v3[0], 1e-3);
			assert_close(d.u.tip3d.y, v3[1], 1e-3);
			assert_close(d.u.tip3d.z, v3[2], 1e-3);
			check_bits(&d.u.tip3d.bits, &v.bits, p[i].rc);
		}
	}
}

static void test_status(void **state)
{
	/* sigma, residual, deformation: in, out, rc for each */
	const struct { struct probe s, r, d; } p[] = {
		{ { 0, 0, 0 }, { 0, 0, 0 }, { 0, 0, 0 } },
		{ { 6.5535, 6.5535, 0 }, { 0.065535, 0.065535, 0 }, { 4.095, 4.095, 0 } },
		{ { 0.6, 0.6, 0 }, { 1.5e-5, 1.5e-5, 0 }, { 0.123, 0.123, 0 } },
		{ { 10.0, 6.5535, 1 }, { 1.0, 0.065535, 1 }, { 9.0, 4.095, 1 } },
		{ { -1.0, 0.0, 1 }, { -1e-3, 0.0, 1 }, { -1.0, 0.0, 1 } },
		/* a NaN health figure reads as the alarming end of its range */
		{ { NAN, 0.0, 1 }, { NAN, 0.065535, 1 }, { NAN, 4.095, 1 } },
	};

	(void)state;
	for (size_t i = 0; i < sizeof(p) / sizeof(p[0]); i++) {
		for (unsigned bits = 0; bits < 32; bits += 7) {
			struct bkd_status_msg v = {
				.sigma = p[i].s.in, .residual = p[i].r.in, .deformation = p[i].d.in,
				.valid = bits & 1, .singular = bits & 2, .distorted = bits & 4,
				.unresolved = bits & 8, .reseeded = bits & 16,
				.stale_sensors = (uint8_t)(bits % 8), .rejected = (uint8_t)(bits * 9),
				.counter = (uint8_t)(bits + i),
			};
			struct bkd_frame f;
			struct bkd_decoded d;
			int rc = p[i].s.rc | p[i].r.rc | p[i].d.rc;

			assert_int_equal(frames_encode_status(&v, 0xB0, &f), rc);
			d = decode_ok(&f, BKD_MSG_TRACKER_STATUS);
			assert_close(d.u.status.sigma, p[i].s.out, 1e-4);
			assert_close(d.u.status.residual, p[i].r.out, 1e-6);
			assert_close(d.u.status.deformation, p[i].d.out, 1e-3);
			assert_int_equal(d.u.status.valid, v.valid);
			assert_int_equal(d.u.status.singular, v.singular);
			assert_int_equal(d.u.status.distorted, v.distorted);
			assert_int_equal(d.u.status.unresolved, v.unresolved);
			assert_int_equal(d.u.status.reseeded, v.reseeded);
			assert_int_equal(d.u.status.stale_sensors, v.stale_sensors);
			assert_int_equal(d.u.status.rejected, v.rejected);
			assert_int_equal(d.u.status.counter, v.counter & 0x0F);
		}
	}
}

static void test_counters(void **state)
{
	const uint8_t vals[] = { 0, 1, 128, 255 };

	(void)state;
	for (size_t i = 0; i < sizeof(vals); i++) {
		struct bkd_counters_msg v = {
			{ vals[i], vals[(i + 1) % 4], vals[(i + 2) % 4], vals[(i + 3) % 4] },
			vals[i], vals[(i + 1) % 4], vals[(i + 2) % 4], i % 2 == 1,
			(uint8_t)(vals[i] + 3),
		};
		struct bkd_frame f;
		struct bkd_decoded d;

		assert_int_equal(frames_encode_counters(&v, 0xB0, &f), 0);
		d = decode_ok(&f, BKD_MSG_TRACKER_COUNTERS);
		assert_int_equal(d.u.counters.rejected[BKD_REJECT_BAD_DLC], v.rejected[BKD_REJECT_BAD_DLC]);
		assert_int_equal(d.u.counters.rejected[BKD_REJECT_OUT_OF_RANGE], v.rejected[BKD_REJECT_OUT_OF_RANGE]);
		assert_int_equal(d.u.counters.rejected[BKD_REJECT_TOO_FAST], v.rejected[BKD_REJECT_TOO_FAST]);
		assert_int_equal(d.u.counters.rejected[BKD_REJECT_SENSOR_FAULT], v.rejected[BKD_REJECT_SENSOR_FAULT]);
		assert_int_equal(d.u.counters.unknown_id, v.unknown_id);
		assert_int_equal(d.u.counters.error_frames, v.error_frames);
		assert_int_equal(d.u.counters.reseeds, v.reseeds);
		assert_int_equal(d.u.counters.uncalibrated, v.uncalibrated);
		assert_int_equal(d.u.counters.counter, v.counter & 0x0F);
	}
}

static void test_bus_health(void **state)
{
	const uint16_t vals[] = { 0, 1, 32768, 65535 };

	(void)state;
	for (size_t i = 0; i < 4; i++) {
		struct bkd_bus_health_msg v = {
			vals[i], vals[(i + 1) % 4], vals[(i + 2) % 4], i % 2 == 1,
			(uint8_t)(vals[(i + 3) % 4] & 0xFF), (uint8_t)(i + 14), (uint8_t)(i * 3 + 1),
		};
		struct bkd_frame f;
		struct bkd_decoded d;
		char buf[256];

		assert_int_equal(frames_encode_bus_health(&v, 0x44, &f), 0);
		assert_int_equal(f.id, 0x18FF2644u);
		d = decode_ok(&f, BKD_MSG_BUS_HEALTH);
		assert_int_equal(d.u.bus.tx_dropped, v.tx_dropped);
		assert_int_equal(d.u.bus.late_unsent, v.late_unsent);
		assert_int_equal(d.u.bus.rx_dropped, v.rx_dropped);
		assert_int_equal(d.u.bus.trouble, v.trouble);
		assert_int_equal(d.u.bus.clock_steps, v.clock_steps);
		assert_int_equal(d.u.bus.requests_dropped, v.requests_dropped & 7);
		assert_int_equal(d.u.bus.counter, v.counter & 0x0F);
		if (i == 1) {
			frames_describe(&f, buf, sizeof(buf));
			assert_string_equal(buf, "BusHealth(TxDropped: 1, LateUnsent: 32768, RxDropped: 65535, "
					    "BusTrouble: 1, RequestsDropped: 4, ClockSteps: 0, Counter: 15)");
		}
	}
}

static void test_ids_and_lookup(void **state)
{
	(void)state;
	assert_int_equal(frames_id(BKD_MSG_BOOM_CYLINDER, 0x42), 0x18FF1081);
	assert_int_equal(frames_id(BKD_MSG_BUCKET_CYLINDER, 0x42), 0x18FF1283);
	assert_int_equal(frames_id(BKD_MSG_BUCKET_ANGLES, 0x42), 0x18FF2042);
	assert_int_equal(frames_id(BKD_MSG_TRACKER_STATUS, BKD_DEFAULT_SA), 0x18FF22B0);
	assert_int_equal(frames_id(BKD_MSG_BUCKET_RATES, 0x42), 0x18FF2542);
	assert_int_equal(frames_id(BKD_MSG_NONE, 0), 0);
	assert_int_equal(frames_id(BKD_MSG_COUNT, 0), 0);

	for (int m = 0; m < BKD_MSG_COUNT; m++) {
		assert_int_equal(frames_lookup(frames_id((enum bkd_msg)m, 0x17), true), m);
		assert_int_equal(frames_lookup(frames_id((enum bkd_msg)m, 0x17), false), BKD_MSG_NONE);
		assert_string_not_equal(frames_name((enum bkd_msg)m), "?");
	}
	/* inputs are matched with their own source address only */
	assert_int_equal(frames_lookup(0x18FF1080, true), BKD_MSG_NONE);
	assert_int_equal(frames_lookup(0x18FF1081, true), BKD_MSG_BOOM_CYLINDER);
	/* outputs by PGN, with any source address */
	assert_int_equal(frames_lookup(0x18FF21FE, true), BKD_MSG_BUCKET_TIP);
	/* ... and any priority ([bus] priority) */
	assert_int_equal(frames_lookup(0x1CFF21B0, true), BKD_MSG_BUCKET_TIP);
	assert_int_equal(frames_lookup(0x18FE21B0, true), BKD_MSG_NONE); /* another PGN */
	assert_int_equal(frames_lookup(0x123, true), BKD_MSG_NONE);
	assert_true(frames_is_output(BKD_MSG_BUCKET_TIP_3D));
	assert_false(frames_is_output(BKD_MSG_SWING));
	assert_false(frames_is_output(BKD_MSG_NONE));
	assert_string_equal(frames_name(BKD_MSG_NONE), "?");
	assert_int_equal(frames_cylinder_msg(BKD_CYL_STICK), BKD_MSG_STICK_CYLINDER);
}

static void test_decode_refusals(void **state)
{
	struct bkd_cylinder_msg v = { 1.0, 0 };
	struct bkd_frame f;
	struct bkd_decoded d;
	char err[128];

	(void)state;
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &f);
	f.len = 3;
	assert_int_equal(frames_decode(&f, &d, err, sizeof(err)), -1);
	assert_string_equal(err, "BoomCylinder: DLC 3, expected 8");
	assert_int_equal(d.msg, BKD_MSG_NONE);

	f.len = 8;
	f.rtr = true;
	assert_int_equal(frames_decode(&f, &d, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "remote request"));

	f.rtr = false;
	f.error = true;
	assert_int_equal(frames_decode(&f, &d, err, sizeof(err)), -1);
	assert_string_equal(err, "error frame");

	f.error = false;
	f.id = 0x18FF1000;
	assert_int_equal(frames_decode(&f, &d, err, sizeof(err)), -1);
	assert_string_equal(err, "not a bucketd frame");
	/* no buffer for the reason is fine too */
	assert_int_equal(frames_decode(&f, &d, NULL, 0), -1);
}

static void test_describe(void **state)
{
	struct bkd_frame f;
	char buf[256];
	struct bkd_cylinder_msg c = { 1.25, 0 };
	struct bkd_angles_msg a = { 0.5236, -1.2, 3.0,
		{ .valid = true, .distorted = false, .saturated = false, .stale = true, .counter = 7 } };
	struct bkd_rates_msg r = { 0.125, -0.04, 1.5,
		{ .valid = true, .distorted = true, .counter = 9 }, 0.0381 };
	struct bkd_status_msg s = { .sigma = 0.6, .residual = 2e-6, .deformation = 0.0,
		.valid = true, .stale_sensors = 5, .rejected = 3, .counter = 2 };
	int n;

	(void)state;
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &c, &f);
	n = frames_describe(&f, buf, sizeof(buf));
	assert_string_equal(buf, "BoomCylinder(Stroke: 1.25000 m, SensorStatus: 0)");
	assert_int_equal(n, (int)strlen(buf));

	frames_encode_angles(&a, 0x33, &f);
	frames_describe(&f, buf, sizeof(buf));
	assert_string_equal(buf, "BucketAngles(BoomAngle: 0.5236 rad, StickAngle: -1.2000 rad, "
			    "BucketAngle: 3.0000 rad, Valid: 1, Distorted: 0, Saturated: 0, Stale: 1, Counter: 7)");

	frames_encode_rates(&r, 0x33, &f);
	frames_describe(&f, buf, sizeof(buf));
	assert_string_equal(buf, "BucketRates(BoomRate: 0.125 rad/s, StickRate: -0.040 rad/s, "
			    "BucketRate: 1.500 rad/s, Valid: 1, Distorted: 1, Saturated: 0, Stale: 0, "
			    "SampleAge: 38, Counter: 9)");

	frames_encode_status(&s, 0xB0, &f);
	frames_describe(&f, buf, sizeof(buf));
	assert_string_equal(buf, "TrackerStatus(Sigma: 0.6000, Residual: 0.000002 m, Deformation: 0.000, "
			    "Valid: 1, Singular: 0, Distorted: 0, Unresolved: 0, StaleSensors: 5, "
			    "Reseeded: 0, Rejected: 3, Counter: 2)");

	/* every message renders with its name first */
	for (int m = 0; m < BKD_MSG_COUNT; m++) {
		struct bkd_frame g = { .id = frames_id((enum bkd_msg)m, 0xB0), .extended = true, .len = 8 };

		assert_true(frames_describe(&g, buf, sizeof(buf)) > 0);
		assert_int_equal(strncmp(buf, frames_name((enum bkd_msg)m), strlen(frames_name((enum bkd_msg)m))), 0);
		assert_int_equal(buf[strlen(frames_name((enum bkd_msg)m))], '(');
	}

	/* not ours: -1 and the reason */
	f.id = 0x123;
	f.extended = false;
	assert_int_equal(frames_describe(&f, buf, sizeof(buf)), -1);
	assert_string_equal(buf, "not a bucketd frame");
}

static void test_describe_truncates(void **state)
{
	struct bkd_cylinder_msg c = { 1.25, 0 };
	struct bkd_frame f;
	char buf[10];
	int n;

	(void)state;
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &c, &f);
	memset(buf, 'x', sizeof(buf));
	n = frames_describe(&f, buf, sizeof(buf));
	assert_int_equal(n, (int)strlen("BoomCylinder(Stroke: 1.25000 m, SensorStatus: 0)"));
	assert_string_equal(buf, "BoomCylin");
	assert_int_equal(frames_describe(&f, NULL, 0), n);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_cylinders),
		cmocka_unit_test(test_cylinder_layout),
		cmocka_unit_test(test_swing),
		cmocka_unit_test(test_angles),
		cmocka_unit_test(test_rates),
		cmocka_unit_test(test_tip),
		cmocka_unit_test(test_tip3d),
		cmocka_unit_test(test_status),
		cmocka_unit_test(test_counters),
		cmocka_unit_test(test_bus_health),
		cmocka_unit_test(test_ids_and_lookup),
		cmocka_unit_test(test_decode_refusals),
		cmocka_unit_test(test_describe),
		cmocka_unit_test(test_describe_truncates),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
