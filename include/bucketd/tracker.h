/* SPDX-License-Identifier: MIT */
/*
 * tracker.h - the bucket tracker: Algorithm 1 and Algorithms 2+3 of
 * Hall & McAree (2005), the undistorted output stage and recovery.
 *
 * Pure core: fixed-size state, no I/O, no allocation after tracker_init(),
 * no globals, deterministic. One call per sample.
 */
#ifndef BUCKETD_TRACKER_H
#define BUCKETD_TRACKER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/config.h"
#include "bucketd/linkage.h"

/* Bits of bkd_estimate.flags. */
#define BKD_EST_VALID        (1u << 0) /* angles and tip are usable */
#define BKD_EST_SINGULAR     (1u << 1) /* Algorithm 3 is deforming the reference */
#define BKD_EST_DISTORTED    (1u << 2) /* outputs come from a deformed reference */
#define BKD_EST_UNRESOLVED   (1u << 3) /* undistorted stage could not resolve; fell back */
#define BKD_EST_RESEEDED     (1u << 4) /* this step re-seeded from exact assembly */
#define BKD_EST_OUT_OF_STROKE (1u << 5) /* a length lies outside its stroke */
#define BKD_EST_NO_ASSEMBLY  (1u << 6) /* the lengths cannot assemble */
#define BKD_EST_LOST         (1u << 7) /* |C| passed residual_limit: re-seed next */

/*
 * Without BKD_EST_VALID the angles and tip repeat the last valid output (or
 * are 0 before the first), so they stay finite and never jump; sigma,
 * residual and deformation are 0 or what the failed step saw.
 */
struct bkd_estimate {
	double boom_angle;   /* rad, direction a->i, machine frame */
	double stick_angle;  /* rad, direction i->k */
	double bucket_angle; /* rad, direction k->t */
	double tip_x, tip_y; /* m, tooth tip t, origin at pin a */
	double sigma;        /* smallest singular value of J at the reference
			      * this step started from (after a re-seed: at the
			      * assembled state); without tracker_need_sigma(),
			      * possibly that of an earlier step */
	double residual;     /* |C| of the tracker's reference after the step, m */
	double deformation;  /* size of the present deformation: the norm of
			      * (Sdv, Sdc) in m together with Sphi in rad; 0
			      * when the reference is the true geometry */
	double tip_sigma;    /* m, 1-sigma of the tip along its least certain
			      * direction (tipsigma.h): from the lengths'
			      * variances (tracker_length_var()) through the
			      * exact pose, or from the undistorted stage's
			      * filter, with the geometry's own uncertainty
			      * added; INFINITY when nothing bounds it (a
			      * deformed or unresolved output) */
	uint32_t flags;      /* BKD_EST_* */
};

/* struct bkd_tracker is complete here so callers can hold it by value. */
#include "bucketd/tracker_state.h"

/* Build the model from cfg and set up the tracker (all allocation happens here
 * or nowhere). Returns 0, or -1 with a message. */
int tracker_init(struct bkd_tracker *t, const struct bkd_config *cfg, char *err, size_t errlen);

/* Forget the tracked state: the next step re-seeds from exact assembly. */
void tracker_reset(struct bkd_tracker *t);

/*
 * Whether the following tracker_step() calls must compute sigma afresh:
 * true (the default after tracker_init()) on every step. false: a step
 * of Algorithm 1 reports the last sigma computed instead, and a step of
 * Algorithms 2+3 does so whenever a proven bound shows that Algorithm 3
 * would not run (docs/model.md, "When the SVD can wait"); the tracked
 * state, pose and flags are those the full step would give. The engine
 * asks for sigma on the ticks that report it (status_rate_hz).
 */
void tracker_need_sigma(struct bkd_tracker *t, bool need);

/* The variances (m^2) of the lengths the following steps are given
 * (boom, stick, bucket), for TipSigma through the exact pose (the
 * default after tracker_init(): length_noise squared each): the engine
 * sets them each tick from the sensors' measured noise and their samples'
 * offsets in time. */
void tracker_length_var(struct bkd_tracker *t, const double var[BKD_CYL_COUNT]);

/* One tick: lengths are the pin-to-pin cylinder lengths (boom, stick,
 * bucket) in metres. Always fills out with finite numbers; when nothing
 * sound can be said, out->flags lacks BKD_EST_VALID. */
void tracker_step(struct bkd_tracker *t, const double length[BKD_CYL_COUNT], struct bkd_estimate *out);

/*
 * The angular rates (boom, stick, bucket; rad/s) of the reference the last
 * step left, for the pin-to-pin length rates dlen (m/s): the tracked
 * angles move as d theta/dt = -J^-1 (dC/d dv) dlen/dt, and the output
 * angles with them. 0, or -1 when there is no tracked state or J is
 * singular (rate left zero).
 */
int tracker_rates(const struct bkd_tracker *t, const double dlen[BKD_NDV], double rate[3]);

#endif
