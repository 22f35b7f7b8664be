/* SPDX-License-Identifier: MIT */
/*
 * tracker_state.h - struct bkd_tracker, complete and fixed-size so callers
 * hold it by value (include bucketd/tracker.h, not this file).
 *
 * Fields are private to the tracker's modules (src/tracker*.c).
 */
#ifndef BUCKETD_TRACKER_STATE_H
#define BUCKETD_TRACKER_STATE_H

#include <stdbool.h>

#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "bucketd/lu.h"
#include "bucketd/smallest_sv.h"
#include "bucketd/undistort.h"

/*
 * The parameters Algorithm 3 deforms, as one vector p: the design lengths
 * dc, the measured lengths dv and the design angles phi_c, at these
 * offsets (docs/model.md, "The tracker").
 */
#define BKD_DEF_DC  0
#define BKD_DEF_DV  (BKD_DEF_DC + BKD_NDC)
#define BKD_DEF_PHI (BKD_DEF_DV + BKD_NDV)
#define BKD_NDEF    (BKD_DEF_PHI + BKD_NPHI)

struct bkd_tracker_algorithm; /* tracker.c's table */

struct bkd_tracker {
	/* settings, copied from the config */
	const struct bkd_tracker_algorithm *alg; /* [tracker] algorithm */
	enum bkd_output_mode output;
	int newton_iterations;
	double sigma_t;
	double alpha, beta;
	double residual_limit;
	double end_stop_tolerance; /* m a length may lie past its stroke */

	struct bkd_linkage model;  /* the true (nominal) geometry */
	double len_var[BKD_CYL_COUNT]; /* m^2, this step's lengths' variances
					* (tracker_length_var()) */
	/* the output angles' rows of the map from the tracked angles
	 * (linkage_angle_rates()), and the tip's segment lengths */
	double out_sel[3][BKD_NTH];
	double seg_len[3];
	/* the tip's map for its sigma (tracker.c, tip_sigma_of()): d tip /
	 * d length (TIP_MAP_LENGTHS) or d tip / d output angle
	 * (TIP_MAP_ANGLES), from the last step that computed sigma or changed
	 * the kind; TIP_MAP_NONE (0): none */
	int tip_map;
	double tip_m[2][3];
	/* the geometry's own uncertainty ([machine] geometry_cov, or from
	 * pin_tolerance: geomcov.h), if any, and its tip covariance (xx, xy,
	 * yy) at the pose of the map, added to the inputs' */
	bool geom;
	double geom_cov[BKD_GEOM_NCOV];
	double geom_c2[3];

	/* the reference: parameters (deformed while singular) and angles */
	bool seeded;               /* false: next step assembles exactly */
	struct bkd_params ref;
	double th[BKD_NTH];
	/* The state the next step starts from, as the last step left it
	 * (tracker_keep_start()): linkage_trig() of (ref, th), J and dC/ddv
	 * there, and, if start_lu, the LU of J in lu. Kept so the next step
	 * and tracker_rates() need not recompute them; start_valid is false
	 * when (ref, th) changed since. */
	bool start_valid;
	bool start_lu;
	struct bkd_trig trig;
	double start_j[BKD_NC * BKD_NTH];
	double start_gdv[BKD_NC * BKD_NDV];

	/* cumulative perturbation of Algorithm 3, laid out as BKD_DEF_* */
	double sum[BKD_NDEF];
	bool singular;

	/* the last valid output, held (without VALID) while nothing sound
	 * can be said, so the outputs stay finite and do not jump */
	bool have_last;
	struct bkd_pose last;

	struct bkd_undistort und;  /* the undistorted output stage */

	/* sigma on demand (tracker_need_sigma()), and the certificate that
	 * lets the SVD wait: sigma_min(sv_j) >= sv_lo, proven by the last
	 * certified answer of smallest_sv_warm() (tracker_robust.c) */
	bool need_sigma;
	double sigma_last;         /* the last sigma computed */
	bool sv_bound;             /* sv_lo and sv_j hold a certificate */
	double sv_lo;
	double sv_j[BKD_NC * BKD_NTH];

	/* LAPACK workspaces, sized in tracker_init(): sigma, u, v of J, and
	 * the LU of J shared by the solves of one step (between steps: of
	 * start_j, when start_lu) */
	struct bkd_smallest_sv sv;
	struct bkd_lu lu;
};

#endif
