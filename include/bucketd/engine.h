/* SPDX-License-Identifier: MIT */
/*
 * engine.h - the step code that live mode and replay mode share.
 *
 * Pure: frames and a clock in, frames out. Validates and stores the newest
 * sample of each sensor, decides staleness, runs one tracker step per tick
 * and encodes the output frames. Everything it decides depends only on the
 * frames, their timestamps and the tick times, so a replayed log gives the
 * same output as the field run.
 *
 * Tick grid: ticks fall at absolute times k * 1e6 / rate_hz microseconds
 * since the epoch (engine_tick_time()). A frame stamped t belongs before
 * the first tick with tick_time >= t. Output decimation and the rolling
 * counters are derived from the tick index k, not from a count of frames
 * since start, so a run started earlier or later agrees frame for frame.
 */
#ifndef BUCKETD_ENGINE_H
#define BUCKETD_ENGINE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"
#include "bucketd/config.h"
#include "bucketd/tracker.h"

#include "bucketd/frames.h"

/* Counters of what the engine refused; each also lands in TrackerCounters. */
struct bkd_counters {
	uint32_t frames_in;      /* accepted sensor frames */
	/* by class (frames.h): wrong data length, stroke outside 0..stroke,
	 * a jump faster than max_speed_mps, SensorStatus != 0 */
	uint32_t rejected[BKD_REJECT_COUNT];
	uint32_t unknown_id;     /* frames that are not ours */
	uint32_t error_frames;   /* CAN error frames */
	uint32_t reseeds;        /* exact-assembly re-seeds */
	uint32_t fast_motion;    /* motions faster than max_speed confirmed as real */
	uint32_t clock_steps;    /* steps of the clock (engine_clock_step()) */
	uint32_t frames_out;     /* frames produced */
};

/* The bus's trouble as the shell counts it, each since start: outputs
 * the kernel refused or that were lost with the interface, outputs of
 * ticks served too late to send, frames the kernel dropped on receive.
 * Replay has no bus and leaves them 0. */
struct bkd_bus_tally {
	uint64_t tx_dropped;
	uint64_t late_unsent;
	uint64_t rx_dropped;
};

/* Most frames one tick can produce: bucketd's own messages, then the
 * address claim and the diagnostics (j1939.h). */
#define BKD_ENGINE_OWN_OUT 8
/* ... and an NMT Start per CANopen sensor (canopen.h) */
#define BKD_ENGINE_MAX_OUT (BKD_ENGINE_OWN_OUT + J1939_AC_OUT_MAX + J1939_DIAG_OUT_MAX + \
			    BKD_INPUT_COUNT)

/* A sample older than this many of its sensor's measured periods is
 * overdue and the outputs say Stale (never later than stale_after). */
#define BKD_OVERDUE_PERIODS 2

/* The address claim's changes for the log and STATUS=, limited per
 * event so that no peer can make a line per frame: the first note of an
 * event is shown at once; later ones of the same event within
 * BKD_J1939_NOTE_WINDOW_US of the last shown are counted, and the last
 * of them is shown with the count at the first tick after the window
 * (engine_flush_j1939_notes() at the end of a run). */
#define BKD_J1939_NOTE_WINDOW_US 1000000u

struct bkd_j1939_note {
	struct j1939_ac_note ac;
	uint64_t t_us;     /* the time of the frame or tick that made it */
	uint32_t count;    /* the notes it stands for: 1, or n made since since_us */
	uint64_t since_us; /* count > 1: when the previous note shown of the event was made */
};

#include "bucketd/engine_state.h" /* struct bkd_engine, complete */

int engine_init(struct bkd_engine *e, const struct bkd_config *cfg, char *err, size_t errlen);

/* Tick index k and time of the first tick at or after t_us. */
uint64_t engine_tick_index_at_or_after(const struct bkd_engine *e, uint64_t t_us);
uint64_t engine_tick_time(const struct bkd_engine *e, uint64_t k);

/* The clock stepped to t_us (sched.h), either way: every stored sample is
 * stamped on the old clock, so none can be judged fresh or stale on the
 * new one. Each input's sample (cylinders, swing, tilt, mapped or not), a
 * frame held by the speed rule, the stroke history of the rates and the
 * sensors' periods are forgotten, and the tracker (with the undistorted
 * stage) re-seeds: the outputs are invalid until each sensor has spoken
 * again, as after a start. The stale-sensor trouble codes wait
 * stale_after on the new clock; the J1939 timers are re-based to t_us
 * (j1939_clock_step()). */
void engine_clock_step(struct bkd_engine *e, uint64_t t_us);

/* The shell's bus tally, for the next BusHealth frame (live only). */
void engine_note_bus(struct bkd_engine *e, const struct bkd_bus_tally *b);

/* Feed one received frame (any ID, error frames too). */
/* Feed one received frame (any ID, error frames too). Address claims and
 * requests (J1939) go to the claim procedure and the diagnostics; an
 * error frame saying the controller restarted is a bus reset. */
void engine_on_frame(struct bkd_engine *e, const struct bkd_stamped_frame *sf);

/* The bus came back (bus-off recovered, the interface reopened): the
 * address is claimed again at the next tick (j1939_ac_bus_reset()). */
void engine_bus_reset(struct bkd_engine *e);

/* The address claim's changes (see BKD_J1939_NOTE_WINDOW_US above). A
 * note to show (true; the earliest first), false when none is due. The
 * shell calls it after every frame and tick until it returns false. */
bool engine_take_j1939_note(struct bkd_engine *e, struct bkd_j1939_note *out);
/* The end of a run: every count still held is due. */
void engine_flush_j1939_notes(struct bkd_engine *e);

/* The claim procedure's state and address, for the status line. */
const struct j1939_ac *engine_j1939_ac(const struct bkd_engine *e);

/* Run tick k: the address claim's frame first (the first tick claims),
 * then, while the address is held, one tracker step's frames due at this
 * tick from the held address, then the diagnostics (DM1 while a fault is
 * active, answers to requests), into out[0..n), n returned (n <=
 * BKD_ENGINE_MAX_OUT). The tracker steps whether or not its frames may
 * go out. */
size_t engine_on_tick(struct bkd_engine *e, uint64_t k, struct bkd_frame out[BKD_ENGINE_MAX_OUT]);

/* The input identifiers and masks for kernel filters (CAN_EFF_FLAG etc.
 * are the shell's business). Returns the count written, <= max. */
size_t engine_filters(const struct bkd_engine *e, struct bkd_filter *out, size_t max);

const struct bkd_counters *engine_counters(const struct bkd_engine *e);

/* Age at t of cylinder c's newest accepted sample, us; UINT64_MAX when
 * none was accepted, 0 for one stamped after t. */
uint64_t engine_sample_age(const struct bkd_engine *e, enum bkd_cyl c, uint64_t t);

/* Rejected input frames, all classes (TrackerStatus.Rejected before mod 256). */
uint32_t engine_rejected_total(const struct bkd_counters *c);
const struct bkd_estimate *engine_last_estimate(const struct bkd_engine *e);

/* Stale cylinders at the last tick, as TrackerStatus.StaleSensors:
 * boom = 1, stick = 2, bucket = 4. A cylinder counts as stale when it
 * was never seen, when its newest sample is overdue (older than
 * BKD_OVERDUE_PERIODS of its measured period, or than stale_after),
 * after it reported SensorStatus != 0, and while a frame of it that
 * failed the speed rule waits for the next one. */
uint8_t engine_stale_mask(const struct bkd_engine *e);

#endif
