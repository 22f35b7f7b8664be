/* SPDX-License-Identifier: MIT */
/*
 * undistort.h - the undistorted output stage ([tracker] output =
 * undistorted, docs/model.md "The undistorted output"): while the
 * tracker's reference is deformed, the pose the TRUE geometry gives for
 * the measured lengths, filtered over time (or smoothed over the last
 * smoothing_window samples).
 *
 * Pure, fixed-size state (held inside struct bkd_tracker).
 */
#ifndef BUCKETD_UNDISTORT_H
#define BUCKETD_UNDISTORT_H

#include <stdbool.h>

#include "bucketd/linkage.h"

/* Most samples of history the stage keeps: the longest [tracker]
 * smoothing_window (1 s) at the highest rate_hz (1000 Hz). */
#define BKD_TRACKER_HIST 1000

struct bkd_undistort {
	/* the last per-sample solution on the true geometry */
	bool valid;
	double th[BKD_NTH];
	/* a ring of the latest per-sample (boom, stick, bucket) angles,
	 * newest at head - 1 */
	int window;                /* samples the smoother fits, <= BKD_TRACKER_HIST */
	int n;                     /* samples in the ring */
	int head;                  /* next slot */
	double q[BKD_TRACKER_HIST][3];
	/* the filter (undistort.c): per angle (boom, stick, bucket) the
	 * angle and its rate, x = (q, dq/dt), and their covariance
	 * p = (Pqq, Pqv, Pvv) */
	double dt;                 /* s between samples, 1 / rate_hz */
	double accel_psd;          /* rad^2/s^3: white angular acceleration */
	double length_noise;       /* m: one sigma of a measured length */
	bool filtering;            /* x and p hold a state */
	double x[3][2], p[3][3];
	double var[3];             /* rad^2: the next sample's variances (resolution) */
	double out_var[3];         /* rad^2: the last output angles' variances */
};

/* Empty stage that starts its filter from a line through window samples
 * (1..BKD_TRACKER_HIST), dt s apart; accel_psd (rad^2/s^3, > 0) and
 * length_noise (m, > 0): the filter's motion and measurement noise;
 * either 0: no filter, the line through the last window samples. */
void undistort_init(struct bkd_undistort *u, int window, double dt, double accel_psd,
		    double length_noise);

/* Forget the history and the last solution (a re-seed, a reset). */
void undistort_forget(struct bkd_undistort *u);

/* The history must be the samples just before the next one: drop it
 * after a sample the stage could not resolve. */
void undistort_break(struct bkd_undistort *u);

/* The reference is the true geometry: its pose is this sample's
 * per-sample solution. */
void undistort_push_exact(struct bkd_undistort *u, const struct bkd_pose *pose);

/*
 * The pose of machine m for the lengths dv, smoothed, in the configured
 * closure: 0 and *pose, or -1 (unresolved: the lengths are further from
 * anything the geometry can reach than residual_limit; the caller keeps
 * the distorted output). guess: the tracker's angles, for the first
 * sample; last: the last output (NULL if none), to pull towards.
 */
int undistort_step(struct bkd_undistort *u, const struct bkd_linkage *m,
		   const double dv[BKD_NDV], const double guess[BKD_NTH],
		   const struct bkd_pose *last, double residual_limit, struct bkd_pose *pose);

/* The variances (rad^2) of the angles of the last pose undistort_step()
 * gave: the filter's, or, without the filter, those of the line's value
 * for samples of the resolution at that pose. */
void undistort_angle_var(const struct bkd_undistort *u, double var[3]);

#endif
