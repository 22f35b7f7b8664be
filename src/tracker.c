/* SPDX-License-Identifier: MIT */
/*
 * tracker.c - Algorithm 1 and Algorithms 2+3 of Hall & McAree (2005).
 * (Initial version: exact assembly per step; the algorithms follow.)
 */
#include <math.h>
#include <string.h>
#include <stdio.h>

#include "bucketd/assembly.h"
#include "bucketd/tracker.h"

int tracker_init(struct bkd_tracker *t, const struct bkd_config *cfg, char *err, size_t errlen)
{
	memset(t, 0, sizeof(*t));
	if (linkage_from_config(cfg, &t->model, err, errlen))
		return -1;
	t->algorithm = cfg->algorithm;
	t->output = cfg->output;
	t->newton_iterations = cfg->newton_iterations;
	t->sigma_t = cfg->sigma_threshold;
	t->alpha = cfg->alpha;
	t->beta = cfg->beta;
	t->residual_limit = cfg->residual_limit;
	t->ref = t->model.nominal;
	return 0;
}

void tracker_reset(struct bkd_tracker *t)
{
	t->seeded = false;
}

void tracker_step(struct bkd_tracker *t, const double length[BKD_CYL_COUNT], struct bkd_estimate *out)
{
	struct bkd_pose pose;

	memset(out, 0, sizeof(*out));
	if (!assembly_in_stroke(&t->model, length, 0.0)) {
		out->flags = BKD_EST_OUT_OF_STROKE;
		return;
	}
	if (assembly_solve(&t->model, length, t->th)) {
		out->flags = BKD_EST_NO_ASSEMBLY;
		return;
	}
	t->ref = t->model.nominal;
	memcpy(t->ref.dv, length, sizeof(t->ref.dv));
	linkage_pose(&t->model, &t->ref, t->th, &pose);
	out->boom_angle = pose.boom_angle;
	out->stick_angle = pose.stick_angle;
	out->bucket_angle = pose.bucket_angle;
	out->tip_x = pose.tip_x;
	out->tip_y = pose.tip_y;
	out->residual = linkage_residual(&t->ref, t->th);
	out->flags = BKD_EST_VALID | (t->seeded ? 0 : BKD_EST_RESEEDED);
	t->seeded = true;
}
