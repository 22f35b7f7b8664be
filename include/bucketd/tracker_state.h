/* SPDX-License-Identifier: MIT */
/*
 * tracker_state.h - struct bkd_tracker, complete and fixed-size so callers
 * hold it by value (include bucketd/tracker.h, not this file).
 *
 * Fields are private to tracker.c.
 */
#ifndef BUCKETD_TRACKER_STATE_H
#define BUCKETD_TRACKER_STATE_H

#include <stdbool.h>

#include "bucketd/linkage.h"
#include "bucketd/smallest_sv.h"

/* Most samples of history the undistorted stage keeps: the longest
 * [tracker] smoothing_window (1 s) at the highest rate_hz (1000 Hz). */
#define BKD_TRACKER_HIST 1000

struct bkd_tracker {
	/* settings, copied from the config */
	enum bkd_algorithm algorithm;
	enum bkd_output_mode output;
	int newton_iterations;
	double sigma_t;
	double alpha, beta;
	double residual_limit;

	struct bkd_linkage model;  /* the true (nominal) geometry */

	/* the reference: parameters (deformed while singular) and angles */
	bool seeded;               /* false: next step assembles exactly */
	bool reseed_pending;       /* the last sound state was lost */
	struct bkd_params ref;
	double th[BKD_NTH];
	/* linkage_trig() of (ref, th) as the last step left them, kept so
	 * the next step need not recompute it; false when either changed */
	bool trig_valid;
	struct bkd_trig trig;

	/* cumulative perturbations of Algorithm 3 */
	double sum_dc[BKD_NDC];
	double sum_dv[BKD_NDV];
	double sum_phi[BKD_NPHI];
	bool singular;

	/* the last valid output, held (without VALID) while nothing sound
	 * can be said, so the outputs stay finite and do not jump */
	bool have_last;
	struct bkd_pose last;

	/*
	 * undistorted output stage: the last per-sample solution on the true
	 * geometry, and a ring of the latest per-sample (boom, stick, bucket)
	 * angles, newest at hist_head - 1
	 */
	bool und_valid;
	double und_th[BKD_NTH];
	int hist_window;           /* samples the smoother fits, <= BKD_TRACKER_HIST */
	int hist_n;                /* samples in the ring */
	int hist_head;             /* next slot */
	double hist_q[BKD_TRACKER_HIST][3];

	/* LAPACK workspaces, sized in tracker_init(): sigma, u, v of J, and
	 * the LU of J shared by the solves of one step */
	struct bkd_smallest_sv sv;
	double lu[BKD_NC * BKD_NTH];
	int ipiv[BKD_NTH];
};

#endif
