/* SPDX-License-Identifier: MIT */
/*
 * engine_state.h - struct bkd_engine, complete and fixed-size so the shell
 * holds it by value (include bucketd/engine.h, not this file: it needs the
 * counters and tracker types declared there).
 *
 * Fields are private to the engine (src/engine*.c); tests read them only
 * through engine.h.
 */
#ifndef BUCKETD_ENGINE_STATE_H
#define BUCKETD_ENGINE_STATE_H

#include <stdbool.h>
#include <stdint.h>

#include "bucketd/canopen.h"
#include "bucketd/config.h"
#include "bucketd/j1939.h"
#include "bucketd/tracker.h"

/* Intervals a sensor's period is the mean of: at 200 Hz, 320 ms. A mean
 * over a window, unlike a smoothed interval, is not moved by the frames
 * a stall held back and then delivered bunched: their count and the
 * stall come back together. A stall shorter than stale_after holds at
 * most 10 frames of a 200 Hz sensor, so the window's mean stays above
 * 54/64 of the period (two of which are over 1.5 periods). */
#define BKD_PERIOD_WINDOW 64

/* The newest accepted sample of one input, and what the engine knows of
 * the sensor beyond it. */
struct bkd_sample {
	bool seen;          /* any sample accepted since init */
	uint64_t t_us;      /* its time stamp */
	double value;       /* stroke (m) or swing angle (rad) */
	double rate;        /* per s: the speed of a confirmed fast motion the
			     * speed rule extrapolates along, 0 otherwise */
	bool fault;         /* SensorStatus != 0 since the last accepted sample */
	bool out_of_range;  /* its latest frame was refused as out of range, ... */
	bool bad_frame;     /* ... or for its length: both until one is accepted */

	/* A frame that failed the speed rule, held until the next frame
	 * tells real motion (it agrees) from a glitch (it does not). */
	bool held;
	uint64_t held_t_us;
	double held_value;

	/* The sensor's own period, to flag a late sample: the mean of its
	 * last BKD_PERIOD_WINDOW inter-arrival times (0 until two frames
	 * have arrived). An interval is < stale_after (<= 3600 s). */
	uint64_t arrival_us;
	uint32_t interval_us[BKD_PERIOD_WINDOW];
	uint64_t interval_sum;
	int intervals;      /* held in interval_us, newest at interval_head - 1 */
	int interval_head;
	uint64_t period_us;
};

/* The recent accepted samples of one cylinder, newest at head - 1, for
 * its stroke rate (a straight line over the last smoothing_window), and
 * what TipSigma knows of its length (engine_length_var()). */
struct bkd_stroke_hist {
	int n;                       /* samples held */
	int head;                    /* next slot */
	uint64_t t_us[BKD_TRACKER_HIST];
	double v[BKD_TRACKER_HIST];
	/* the sensor's noise, measured (engine_samples.c, noise_update()):
	 * the mean square of the second differences of evenly spaced samples
	 * over 6 (a smooth stroke's own is far below the noise), an
	 * exponential mean over the last few hundred (noise_n of them so far,
	 * a whole number: a double, as the mean's divisor) */
	double noise_var;            /* m^2 */
	double noise_n;
	/* its sample's offset from the other sensors' (engine_samples.c,
	 * engine_offset_var()): the mean within a period, us */
	double phase_us;
};

/* The claim's notes of one event, rate-limited (BKD_J1939_NOTE_WINDOW_US):
 * the last note, and how many arrived since the last shown. */
struct bkd_note_slot {
	struct bkd_j1939_note last;  /* the last note of the event */
	struct bkd_j1939_note out;   /* the one to show, with its count (due) */
	uint64_t shown_us;           /* when the last shown one was made */
	uint32_t held;               /* made since then, not shown */
	bool shown;                  /* one was shown: shown_us is valid */
	bool due;                    /* last is to be taken */
};

struct bkd_engine {
	struct bkd_config cfg;       /* a copy: the engine outlives no one's config */
	struct bkd_tracker tracker;

	/* tick grid: tick k at floor(k * 1e9 / rate_mhz) us */
	uint64_t rate_mhz;           /* rate_hz in millihertz */
	uint64_t output_every;       /* ticks between BucketAngles/BucketRates/BucketTip */
	uint64_t status_every;       /* ticks between TrackerStatus/TrackerCounters/BusHealth */
	uint64_t stale_us;           /* stale_after_s */
	uint64_t invalid_us;         /* invalid_after_s */

	uint32_t in_id[BKD_CYL_COUNT]; /* cylinder input identifiers */
	uint32_t swing_id;

	struct bkd_sample cyl[BKD_CYL_COUNT];
	struct bkd_stroke_hist hist[BKD_CYL_COUNT];
	uint64_t rate_window_us;     /* smoothing_window: span of the stroke-rate fits */
	struct bkd_sample swing;
	struct bkd_sample tilt[2];   /* [inputs] pitch, roll (rad) */

	bool invalid;                /* outputs invalid, tracker reset */
	bool reseeded;               /* a re-seed since the previous status tick */
	uint8_t stale_mask;          /* at the last tick, BKD_STALE_BIT()s (engine_stale_mask()) */

	/* BusHealth: the shell's tally (engine_note_bus()), and it and the
	 * error frames as the last BusHealth frame saw them */
	struct bkd_bus_tally bus, bus_sent;
	uint32_t error_frames_sent;

	struct bkd_estimate last;    /* of the last tick (zeroed when invalid) */
	struct bkd_counters counters;

	/* J1939 (docs/j1939.md): the address claim, the diagnostics, and
	 * the claim's last change for the shell to log. */
	struct j1939_ac ac;
	struct j1939_diag diag;
	struct bkd_note_slot notes[J1939_AC_EV_COUNT]; /* per event (engine_take_j1939_note()) */
	bool notes_held;             /* a slot holds events not yet shown */
	bool notes_due;              /* a slot may hold a note due to be taken */
	bool ticked;                 /* a tick has run since init or the last
				      * clock step: first_tick_us is valid */
	uint64_t first_tick_us;
	bool any_tick;               /* a tick has run since init: last_tick_us */
	uint64_t last_tick_us;       /* is valid (the clock a step leaves) */
	bool ticked_faults;          /* faults holds the set the diagnostics have */
	uint32_t faults;             /* the active faults, engine_j1939.c's DTC_BIT()s */

	/* The CANopen sensors (canopen.h): each node id of [inputs] once,
	 * and the node of each input (-1: not CANopen). */
	struct canopen_node canopen[BKD_INPUT_COUNT];
	int canopen_count;
	int canopen_of[BKD_INPUT_COUNT];
	uint64_t heartbeat_timeout_us;
};

#endif
