// SPDX-License-Identifier: MIT
/*
 * fuzz_tracker.c - tracker_step() fed arbitrary cylinder lengths.
 *
 * Input: byte 0 picks the machine (bit 4: the reference backhoe, else the
 * reference face shovel) and the tracker settings (algorithm, output mode,
 * Newton iterations); then 7-byte records, one per tick: an op byte with two bits
 * per cylinder and three little-endian int16 values. The op bits say how
 * the value moves that cylinder:
 *   0  a step from the previous length, value * 20 um (up to +-0.65 m/tick)
 *   1  a length anywhere from 10 % below to 10 % above the stroke
 *   2  a special number: NaN, infinities, huge, tiny, the stroke ends, ...
 *   3  hold the previous length (a stuck sensor)
 * so the fuzzer can walk the linkage smoothly into its toggles, jump
 * across the workspace, and throw garbage, in any mix.
 *
 * Properties, every tick (tracker.h's contract and issue 7):
 *   - every number in the estimate is finite;
 *   - a non-finite length never gives a valid estimate;
 *   - a valid estimate has its tip within the reach of the front and its
 *     residual within residual_limit (the closure is held or it is said
 *     that it is not);
 *   - a length outside its stroke is flagged BKD_EST_OUT_OF_STROKE;
 *   - a valid estimate that is not flagged distorted is a pose of the
 *     true machine in its configured closure, and once the lengths have
 *     moved smoothly for SETTLE_TICKS it explains them to within
 *     residual_limit (see check_closure()).
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "bucketd/assembly.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "bucketd/machine.h"
#include "bucketd/tracker.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define TWO_PI 6.283185307179586
/* Ticks of smooth motion after which the output must have caught up. */
#define SETTLE_TICKS 40

static struct bkd_tracker tracker;
static struct bkd_linkage model; /* our own copy: tracker's is private */

/*
 * A valid estimate that is not flagged distorted must be a pose of the
 * true machine in its configured closure: assembly_inverse() of its three
 * angles succeeds. Once the lengths have moved smoothly (no faster than
 * the engine lets through, max_speed_mps) for a while, that pose must also
 * explain the measured lengths to within residual_limit.
 */
static void check_closure(const struct bkd_config *cfg, const double len[BKD_CYL_COUNT],
			  int smooth_ticks, const struct bkd_estimate *est)
{
	double dv[BKD_NDV], worst = 0;

	FUZZ_CHECK(assembly_inverse(&model, est->boom_angle, est->stick_angle, est->bucket_angle,
				    dv, NULL) == 0,
		   "valid undistorted estimate is not a pose of the machine in its closure "
		   "(flags 0x%x): lengths %.9g %.9g %.9g, angles %.6f %.6f %.6f",
		   (unsigned)est->flags, len[0], len[1], len[2], est->boom_angle,
		   est->stick_angle, est->bucket_angle);
	if (smooth_ticks < SETTLE_TICKS)
		return;
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		worst = fmax(worst, fabs(dv[c] - len[c]));
	FUZZ_CHECK(worst <= cfg->residual_limit,
		   "valid estimate does not explain the lengths (flags 0x%x): measured %.6f %.6f %.6f, "
		   "its pose needs %.6f %.6f %.6f", (unsigned)est->flags, len[0], len[1], len[2],
		   dv[0], dv[1], dv[2]);
}

static double reach(const struct bkd_config *cfg)
{
	/* No tip of an assembled front can be farther from pin a than the
	 * sum of its joints' distances along the chain to the tip: a-i, i-k,
	 * k-t on the face shovel (i on the boom, k the stick-bucket joint),
	 * a-f, f-i, i-t on the backhoe (f the boom-stick joint, i the
	 * stick-bucket joint). */
	static const enum bkd_pin chain[][4] = {
		[BKD_FRONT_FACE_SHOVEL] = { BKD_PIN_A, BKD_PIN_I, BKD_PIN_K, BKD_PIN_T },
		[BKD_FRONT_BACKHOE] = { BKD_PIN_A, BKD_PIN_F, BKD_PIN_I, BKD_PIN_T },
	};
	const enum bkd_pin *c = chain[cfg->front];
	const double (*p)[2] = cfg->pin;
	double r = 0;

	for (int n = 1; n < 4; n++)
		r += hypot(p[c[n]][0] - p[c[n - 1]][0], p[c[n]][1] - p[c[n - 1]][1]);
	return r;
}

static double special(const struct bkd_config *cfg, int c, unsigned v)
{
	const double lo = cfg->retracted[c], hi = cfg->retracted[c] + cfg->stroke[c];

	switch (v % 16) {
	case 0: return NAN;
	case 1: return INFINITY;
	case 2: return -INFINITY;
	case 3: return 0.0;
	case 4: return -0.0;
	case 5: return 1e300;
	case 6: return -1e300;
	case 7: return DBL_MIN;
	case 8: return 4.9e-324; /* smallest subnormal */
	case 9: return lo;
	case 10: return hi;
	case 11: return nextafter(lo, -INFINITY);
	case 12: return nextafter(hi, INFINITY);
	case 13: return DBL_MAX;
	case 14: return -1.0;
	default: return (lo + hi) / 2;
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];
	double len[BKD_CYL_COUNT];
	double max_reach, prev[BKD_CYL_COUNT];
	int smooth_ticks = 0;

	if (size < 1)
		return 0;
	fuzz_reference_config(data[0] & 16, &cfg);
	cfg.algorithm = (data[0] & 1) ? BKD_ALG_NEWTON : BKD_ALG_ROBUST;
	cfg.output = (data[0] & 2) ? BKD_OUTPUT_DEFORMED : BKD_OUTPUT_UNDISTORTED;
	cfg.newton_iterations = 1 + ((data[0] >> 2) & 3);
	if (tracker_init(&tracker, &cfg, err, sizeof(err)) != 0)
		FUZZ_FAIL("tracker_init on the reference machine: %s", err);
	if (machine_from_config(&cfg, &model, err, sizeof(err)) != 0)
		FUZZ_FAIL("machine_from_config on the reference machine: %s", err);
	max_reach = reach(&cfg);

	for (int c = 0; c < BKD_CYL_COUNT; c++)
		len[c] = cfg.retracted[c] + cfg.stroke[c] / 2;

	memcpy(prev, len, sizeof(prev));
	for (size_t at = 1; at + 7 <= size; at += 7) {
		const uint8_t op = data[at];
		struct bkd_estimate est;
		bool finite = true, outside = false, smooth = true;

		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			const int16_t v = (int16_t)(data[at + 1 + 2 * c] | data[at + 2 + 2 * c] << 8);
			const double lo = cfg.retracted[c], hi = lo + cfg.stroke[c];

			switch ((op >> (2 * c)) & 3) {
			case 0:
				len[c] += v * 20e-6;
				break;
			case 1:
				len[c] = lo - 0.1 * cfg.stroke[c] + 1.2 * cfg.stroke[c] * (v + 32768) / 65535.0;
				break;
			case 2:
				len[c] = special(&cfg, c, (uint16_t)v);
				break;
			default:
				break;
			}
			if (!(fabs(len[c] - prev[c]) <= cfg.max_speed_mps / cfg.rate_hz))
				smooth = false;
			prev[c] = len[c];
			if (!isfinite(len[c]))
				finite = false;
			else if (len[c] < lo - cfg.end_stop_tolerance - 1e-6 ||
				 len[c] > hi + cfg.end_stop_tolerance + 1e-6)
				outside = true; /* past the end-stop band the tracker allows */
		}

		smooth_ticks = smooth && !outside && finite ? smooth_ticks + 1 : 0;
		memset(&est, 0xff, sizeof(est)); /* NaN everywhere: all must be written */
		tracker_step(&tracker, len, &est);
		fuzz_check_estimate(&est, "tracker_step");
		FUZZ_CHECK(est.sigma >= 0, "sigma %g < 0", est.sigma);
		FUZZ_CHECK(est.residual >= 0, "residual %g < 0", est.residual);
		if (!finite)
			FUZZ_CHECK(!(est.flags & BKD_EST_VALID),
				   "valid estimate from a non-finite length (flags 0x%x)", (unsigned)est.flags);
		if (outside)
			FUZZ_CHECK(est.flags & BKD_EST_OUT_OF_STROKE,
				   "length outside its stroke not flagged (flags 0x%x)", (unsigned)est.flags);
		if (est.flags & BKD_EST_VALID) {
			FUZZ_CHECK(hypot(est.tip_x, est.tip_y) <= max_reach + 1e-6,
				   "valid tip (%g, %g) beyond the reach %g m", est.tip_x, est.tip_y, max_reach);
			FUZZ_CHECK(fabs(est.boom_angle) <= TWO_PI && fabs(est.stick_angle) <= TWO_PI &&
				   fabs(est.bucket_angle) <= TWO_PI,
				   "valid angles out of range: %g %g %g", est.boom_angle,
				   est.stick_angle, est.bucket_angle);
			FUZZ_CHECK(est.residual <= cfg.residual_limit,
				   "valid estimate with residual %g > residual_limit %g (flags 0x%x)",
				   est.residual, cfg.residual_limit, (unsigned)est.flags);
			if (!(est.flags & BKD_EST_DISTORTED))
				check_closure(&cfg, len, smooth_ticks, &est);
		}
	}
	return 0;
}
