/* SPDX-License-Identifier: MIT */
/* config_defaults.c - the defaults: the reference face shovel of
 * etc/reference-machine.ini, and the optional sections' defaults. */
#include <string.h>

#include "bucketd/config.h"

void config_defaults(struct bkd_config *cfg)
{
	static const double pins[BKD_PIN_COUNT][2] = {
		{ 0.000, 0.000 },  /* a */
		{ -0.164, 0.948 }, /* b */
		{ 1.529, -2.258 }, /* c */
		{ 3.124, 2.596 },  /* d */
		{ 4.876, 4.016 },  /* e */
		{ 4.463, 6.643 },  /* f */
		{ 5.444, 4.746 },  /* g */
		{ 6.968, 5.982 },  /* h */
		{ 7.200, 5.600 },  /* i */
		{ 6.186, 6.682 },  /* j */
		{ 9.000, 1.800 },  /* k */
		{ 9.670, 2.498 },  /* l */
		{ 11.500, 1.000 }, /* t */
	};

	memset(cfg, 0, sizeof(*cfg));
	strcpy(cfg->name, "reference-face-shovel");
	cfg->calibrated = false;
	cfg->boom_foot_height = 4.20;
	cfg->boom_foot_ahead_of_swing = 2.40;
	memcpy(cfg->pin, pins, sizeof(pins));

	cfg->retracted[BKD_CYL_BOOM] = 5.850;
	cfg->stroke[BKD_CYL_BOOM] = 2.500;
	cfg->retracted[BKD_CYL_STICK] = 3.600;
	cfg->stroke[BKD_CYL_STICK] = 2.900;
	cfg->retracted[BKD_CYL_BUCKET] = 3.200;
	cfg->stroke[BKD_CYL_BUCKET] = 2.600;

	cfg->rate_hz = 200.0;
	cfg->sigma_threshold = 0.15;
	cfg->alpha = 1e-3;
	cfg->beta = 1e3;
	cfg->newton_iterations = 1;
	cfg->algorithm = BKD_ALG_ROBUST;
	cfg->output = BKD_OUTPUT_UNDISTORTED;
	cfg->sample_instant = BKD_INSTANT_NEWEST;
	cfg->residual_limit = 0.05;
	cfg->smoothing_window = 0.08;
	cfg->length_noise = 3e-4;
	cfg->motion_noise = 3.0;
	cfg->tip_sigma_limit = 0.010;

	cfg->stale_after_s = 0.05;
	cfg->invalid_after_s = 0.25;
	cfg->max_speed_mps = 1.0;
	cfg->end_stop_tolerance = 1e-4;
	cfg->swing_min = -6.283185307179586; /* one turn either way */
	cfg->swing_max = 6.283185307179586;
	cfg->swing_max_speed = 1.0;

	cfg->source_address = BKD_SOURCE_ADDRESS_DEFAULT;
	cfg->j1939_name = j1939_name_default();
	cfg->address_range = (struct bkd_addr_range){ .set = false };
	cfg->priority = BKD_PRIORITY_DEFAULT;
	cfg->output_rate_hz = 200.0;
	cfg->status_rate_hz = 20.0;

	cfg->inputs.heartbeat_timeout_s = 1.0;
}
