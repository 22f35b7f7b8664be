/* SPDX-License-Identifier: MIT */
/*
 * config_names.c - the string table of each enum of config.h (strtable.h):
 * the pins, the cylinders, the [inputs] inputs, the DBC match modes, the
 * algorithms, the output modes and the sample instants. The key table
 * (config.c) takes the values of its enum keys from them, and every
 * message and log line names pins and cylinders through them.
 */
#include "bucketd/config.h"

#define PIN_NAME_(u, n) [BKD_PIN_##u] = n,
static const char *const pin_table[] = { BKD_PIN_LIST(PIN_NAME_) };
#define CYL_NAME_(u, n) [BKD_CYL_##u] = n,
static const char *const cyl_table[] = { BKD_CYL_LIST(CYL_NAME_) };
#define INPUT_NAME_(u, n) [BKD_INPUT_##u] = n,
static const char *const input_table[] = { BKD_INPUT_LIST(INPUT_NAME_) };
static const char *const match_table[] = {
	[BKD_DBC_MATCH_ID] = "id",
	[BKD_DBC_MATCH_PGN_SA] = "pgn_sa",
	[BKD_DBC_MATCH_PGN] = "pgn",
};
static const char *const algorithm_table[] = {
	[BKD_ALG_NEWTON] = "newton",
	[BKD_ALG_ROBUST] = "robust",
};
static const char *const output_mode_table[] = {
	[BKD_OUTPUT_DEFORMED] = "deformed",
	[BKD_OUTPUT_UNDISTORTED] = "undistorted",
};
static const char *const sample_instant_table[] = {
	[BKD_INSTANT_NEWEST] = "newest",
	[BKD_INSTANT_MEDIAN] = "median",
};

BKD_DEFINE_STRING_TABLE(bkd_pin, enum bkd_pin, pin_table)
BKD_DEFINE_STRING_TABLE(bkd_cyl, enum bkd_cyl, cyl_table)
BKD_DEFINE_STRING_TABLE(bkd_input, enum bkd_input, input_table)
BKD_DEFINE_STRING_TABLE(bkd_dbc_match, enum bkd_dbc_match, match_table)
BKD_DEFINE_STRING_TABLE(bkd_algorithm, enum bkd_algorithm, algorithm_table)

/* The cylinders' inputs are the cylinders, in the same order. */
_Static_assert((int)BKD_INPUT_BOOM == (int)BKD_CYL_BOOM && (int)BKD_INPUT_STICK == (int)BKD_CYL_STICK &&
	       (int)BKD_INPUT_BUCKET == (int)BKD_CYL_BUCKET, "inputs start with the cylinders");
BKD_DEFINE_STRING_TABLE(bkd_output_mode, enum bkd_output_mode, output_mode_table)
BKD_DEFINE_STRING_TABLE(bkd_sample_instant, enum bkd_sample_instant, sample_instant_table)
