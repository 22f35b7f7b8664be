/* SPDX-License-Identifier: MIT */
/*
 * inputs.h - sensor frames of the integrator's DBC read as bucketd's
 * inputs, by the mapping of a configuration's [inputs] section
 * (struct bkd_input_map, config.h; docs/sensors.md).
 *
 * Pure: works on the signals config_resolve_inputs() copied into the
 * configuration; no database, no allocation, no globals.
 */
#ifndef BUCKETD_INPUTS_H
#define BUCKETD_INPUTS_H

#include <stdbool.h>
#include <stddef.h>

#include "bucketd/can_frame.h"
#include "bucketd/config.h"

/* The largest |pitch| or |roll| taken as a reading, rad: beyond a
 * quarter turn the two angles no longer describe an attitude. */
#define BKD_TILT_LIMIT_RAD (3.14159265358979323846 / 2.0)

/* Whether f is a frame of m's message under m's match rule, and for a
 * multiplexed signal one whose multiplexor has the signal's value. */
bool inputs_matches(const struct bkd_input_map *m, const struct bkd_frame *f);

/*
 * The value of m in f, (physical - zero) x scale, in m or rad. Returns -1
 * with *value set, or the reason the sample is refused, a bkd_reject
 * (frames.h): BAD_DLC for a frame shorter than its message's DLC;
 * SENSOR_FAULT for a J1939 message whose raw value is in J1939's
 * indicator, error or not-available range, or a health signal whose value
 * is not one of the healthy ones. Ranges are the engine's.
 */
int inputs_read(const struct bkd_input_map *m, const struct bkd_frame *f, double *value);

/* Half a step of m's value, in m or rad: the quantisation the range
 * checks allow for. */
double inputs_half_step(const struct bkd_input_map *m);

/* The end-stop band of a stroke sample: within 0..stroke_max, m,
 * widened by tol ([sensors] end_stop_tolerance). */
bool inputs_stroke_in_range(double stroke, double stroke_max, double tol);

/*
 * The stroke of cylinder c in f, a frame of its input's message
 * (inputs_matches()), under cfg's [inputs]: inputs_read() and the
 * end-stop band of cfg's stroke and end_stop_tolerance. Returns -1 with
 * *stroke set in m, or the bkd_reject: inputs_read()'s, or OUT_OF_RANGE.
 */
int inputs_read_stroke(const struct bkd_config *cfg, enum bkd_cyl c, const struct bkd_frame *f,
		       double *stroke);

/* The kernel filter that lets m's frames through: the exact identifier,
 * or for pgn_sa the PGN and source address (priority, and a PDU1
 * destination, masked out), for pgn the PGN alone. */
struct bkd_filter inputs_filter(const struct bkd_input_map *m);

#endif
