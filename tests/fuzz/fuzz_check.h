/* SPDX-License-Identifier: MIT */
/*
 * fuzz_check.h - what every fuzz target asserts. A broken property aborts,
 * so libFuzzer keeps the input as a crash and it becomes a regression
 * input under tests/fuzz/regressions/.
 */
#ifndef BUCKETD_FUZZ_CHECK_H
#define BUCKETD_FUZZ_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/config.h"
#include "bucketd/engine.h"
#include "bucketd/canopen.h"
#include "bucketd/frames.h"
#include "bucketd/tracker.h"

#define FUZZ_FAIL(...) do { \
	fprintf(stderr, "%s:%d: property broken: ", __FILE__, __LINE__); \
	fprintf(stderr, __VA_ARGS__); \
	fputc('\n', stderr); \
	abort(); \
} while (0)

#define FUZZ_CHECK(cond, ...) do { if (!(cond)) FUZZ_FAIL(__VA_ARGS__); } while (0)

/* tracker.h: "Always fills out with finite numbers". */
static inline void fuzz_check_estimate(const struct bkd_estimate *e, const char *where)
{
	const double v[] = { e->boom_angle, e->stick_angle, e->bucket_angle, e->tip_x,
			     e->tip_y, e->sigma, e->residual, e->deformation };
	const char *name[] = { "boom_angle", "stick_angle", "bucket_angle", "tip_x",
			       "tip_y", "sigma", "residual", "deformation" };

	for (size_t i = 0; i < sizeof(v) / sizeof(v[0]); i++)
		FUZZ_CHECK(isfinite(v[i]), "%s: estimate %s = %g (flags 0x%x)", where, name[i],
			   v[i], (unsigned)e->flags);
}

/*
 * The reference machine of the front the input picks: the face shovel is
 * config_defaults() (etc/reference-machine.ini's values), the backhoe
 * etc/reference-backhoe.ini, read once (tools/fuzz.sh gives its path as
 * FUZZ_BACKHOE_INI).
 */
static inline void fuzz_reference_config(bool backhoe, struct bkd_config *cfg)
{
	static struct bkd_config bh;
	static bool loaded;
	char err[BKD_ERR_MAX];

	if (!backhoe) {
		config_defaults(cfg);
		return;
	}
	if (!loaded) {
		if (config_load(FUZZ_BACKHOE_INI, &bh, err, sizeof(err)) != 0)
			FUZZ_FAIL("the reference backhoe: %s", err);
		loaded = true;
	}
	*cfg = bh;
}

/* One of the J1939 service frames the engine sends besides bucketd's
 * messages (the address claim, DM1, the BAM transport, answers to
 * requests; docs/j1939.md): not decoded by frames.c. */
static inline bool fuzz_is_j1939(const struct bkd_frame *f)
{
	static const uint32_t pgns[] = { J1939_PGN_ADDRESS_CLAIM, J1939_PGN_TP_CM, J1939_PGN_TP_DT,
					 J1939_PGN_ACK, J1939_PGN_DM1, J1939_PGN_DM2,
					 J1939_PGN_SOFT_ID, J1939_PGN_ECU_ID };
	struct j1939_id id;

	if (!f->extended || frames_lookup(f->id, true) != BKD_MSG_NONE)
		return false;
	j1939_id_unpack(f->id, &id);
	for (size_t i = 0; i < sizeof(pgns) / sizeof(pgns[0]); i++)
		if (id.pgn == pgns[i])
			return true;
	return false;
}

/*
 * The value rules of one tick's outputs: Valid=0 implies zeroed values;
 * BucketAngles, BucketTip and TrackerStatus of one tick agree on Valid.
 * Returns that Valid (-1: no such frame); *status: a TrackerStatus was
 * among them.
 */
static inline int fuzz_check_output_values(uint64_t k, const struct bkd_frame *out, size_t n,
					   bool *status)
{
	int valid = -1;

	*status = false;
	for (size_t i = 0; i < n; i++) {
		struct bkd_decoded d;
		bool v;

		if (fuzz_is_j1939(&out[i]))
			continue;
		if (!out[i].extended) {
			/* the only 11-bit output: a CANopen NMT Start (canopen.h) */
			FUZZ_CHECK(out[i].id == CANOPEN_NMT_ID && out[i].len == 2 &&
				   out[i].data[0] == CANOPEN_NMT_START, "11-bit output 0x%x", out[i].id);
			continue;
		}
		FUZZ_CHECK(frames_decode(&out[i], &d, NULL, 0) == 0, "output id 0x%x undecodable",
			   out[i].id);
		switch (d.msg) {
		case BKD_MSG_BUCKET_ANGLES:
			v = d.u.angles.bits.valid;
			FUZZ_CHECK(v || (d.u.angles.boom == 0 && d.u.angles.stick == 0 &&
					 d.u.angles.bucket == 0), "BucketAngles Valid=0 not zeroed");
			break;
		case BKD_MSG_BUCKET_TIP:
			v = d.u.tip.bits.valid;
			FUZZ_CHECK(v || (d.u.tip.x == 0 && d.u.tip.y == 0), "BucketTip Valid=0 not zeroed");
			break;
		case BKD_MSG_TRACKER_STATUS:
			v = d.u.status.valid;
			*status = true;
			break;
		default:
			continue;
		}
		FUZZ_CHECK(valid < 0 || (int)v == valid, "tick %llu: outputs disagree on Valid",
			   (unsigned long long)k);
		valid = v;
	}
	return valid;
}

/*
 * The outputs of tick k at time t of engine e (its state after the tick):
 * the value rules above; Valid=1 implies every cylinder's sample is within
 * its stale and invalid limits (and from no further ahead than future_us,
 * the most a held frame can lie ahead); a status tick emits TrackerStatus
 * (an accepted configuration emits outputs).
 */
static inline void fuzz_check_tick_outputs(const struct bkd_engine *e, uint64_t k, uint64_t t,
					   const struct bkd_frame *out, size_t n,
					   uint64_t future_us)
{
	bool status;
	int valid = fuzz_check_output_values(k, out, n, &status);

	if (valid == 1) {
		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			const struct bkd_sample *s = &e->cyl[c];

			FUZZ_CHECK(s->seen, "Valid=1 with cylinder %d never seen", c);
			FUZZ_CHECK(s->t_us <= t + future_us, "Valid=1 from a sample %llu us ahead",
				   (unsigned long long)(s->t_us - t));
			FUZZ_CHECK(s->t_us > t || t - s->t_us <= e->stale_us + e->invalid_us,
				   "Valid=1 with cylinder %d %llu us old", c,
				   (unsigned long long)(t - s->t_us));
		}
	}
	/* (while the J1939 address is not bucketd's, nothing but claims) */
	FUZZ_CHECK(k % e->status_every != 0 || status || !j1939_ac_may_send(&e->ac, t),
		   "status tick %llu without TrackerStatus", (unsigned long long)k);
}

/*
 * After a clock step no output is Valid on a sample from before it: the
 * target counts the frames of each input (the cylinders, then the swing)
 * fed since the last step, and a Valid position or rate frame needs a
 * frame of every cylinder since then, BucketTip3D one of the swing too.
 */
struct fuzz_since_step {
	bool stepped;
	unsigned fed[BKD_CYL_COUNT + 1];
};

static inline void fuzz_note_step(struct fuzz_since_step *s)
{
	memset(s, 0, sizeof(*s));
	s->stepped = true;
}

static inline void fuzz_note_fed(struct fuzz_since_step *s, const struct bkd_engine *e,
				 const struct bkd_stamped_frame *sf)
{
	if (!sf->f.extended || sf->f.rtr || sf->f.error)
		return;
	for (int c = 0; c < BKD_CYL_COUNT; c++)
		s->fed[c] += sf->f.id == e->in_id[c];
	s->fed[BKD_CYL_COUNT] += sf->f.id == e->swing_id;
}

static inline void fuzz_check_since_step(const struct fuzz_since_step *s, uint64_t k,
					 const struct bkd_frame *out, size_t n)
{
	for (size_t i = 0; i < n && s->stepped; i++) {
		struct bkd_decoded d;
		bool v;

		if (fuzz_is_j1939(&out[i]) || frames_decode(&out[i], &d, NULL, 0) != 0)
			continue;
		v = (d.msg == BKD_MSG_BUCKET_ANGLES && d.u.angles.bits.valid) ||
		    (d.msg == BKD_MSG_BUCKET_RATES && d.u.rates.bits.valid) ||
		    (d.msg == BKD_MSG_BUCKET_TIP && d.u.tip.bits.valid) ||
		    (d.msg == BKD_MSG_BUCKET_TIP_3D && d.u.tip3d.bits.valid);
		for (int c = 0; c < BKD_CYL_COUNT && v; c++)
			FUZZ_CHECK(s->fed[c] > 0, "tick %llu: %s Valid=1 with no frame of cylinder "
				   "%d since the clock step", (unsigned long long)k,
				   frames_name(d.msg), c);
		FUZZ_CHECK(!v || d.msg != BKD_MSG_BUCKET_TIP_3D || s->fed[BKD_CYL_COUNT] > 0,
			   "tick %llu: BucketTip3D Valid=1 with no swing frame since the clock step",
			   (unsigned long long)k);
	}
}

#endif
