/* SPDX-License-Identifier: MIT */
/*
 * sched.h - the tick scheduler: which frames go to the engine before which
 * tick, for live mode and replay alike (docs/architecture.md, "Time and
 * determinism").
 *
 * Pure: no clock, no sockets. The caller says "a frame stamped t arrived"
 * (sched_offer) and "time has reached t" (sched_run_through for live,
 * sched_run_before for replay); the scheduler calls back into the engine
 * in the order the contract demands:
 *
 *   - a frame stamped t is fed before the first tick whose time is >= t;
 *   - a frame that arrives while an earlier tick is still pending (the
 *     socket is drained before the timer is served) is held in a small
 *     ring until the ticks before it have run;
 *   - missed ticks (a late timer, a busy machine) run in order, so the
 *     output stays a function of the input, up to max_catchup ticks; a
 *     longer jump (a clock step, a suspended VM, a gap in a log) restarts
 *     the grid at the new time instead of replaying hours of ticks, and
 *     is counted in gaps;
 *   - live, the scheduler also watches the clock itself (sched_see_clock):
 *     CLOCK_REALTIME, whose time the ticks and the kernel's receive stamps
 *     use, may step (NTP or chrony stepping, timedatectl set-time, a GPS
 *     week rollover, a leap second), CLOCK_MONOTONIC never does. When
 *     their difference moves by more than BKD_SCHED_STEP_US between two
 *     calls, the clock has stepped, either way: the grid restarts at the
 *     new time and the engine forgets its samples (ops->clock_step),
 *     which were stamped on the old clock. A frame stamped more than that
 *     ahead of the clock (queued before a backward step) is dropped and
 *     counted in future; one stamped more than that before the new time
 *     of the last step (queued before a forward step) is dropped and
 *     counted in before_step. Replay restarts the same way when its reader
 *     finds a step in a log (sched_clock_step).
 */
#ifndef BUCKETD_SCHED_H
#define BUCKETD_SCHED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

/* Frames held for a later tick; at 200 Hz with three sensors a tick sees
 * about three, so this only fills when ticks are late by many periods. */
#define BKD_SCHED_HOLD 256

/* Missed ticks run in order up to this long a stall (live); beyond, the
 * grid restarts (a suspended machine, a clock step). Running them keeps
 * the engine's state what a replay of the same input computes. */
#define BKD_SCHED_MAX_CATCHUP_S 10

/* A change of CLOCK_REALTIME - CLOCK_MONOTONIC larger than this between
 * two wake-ups is a clock step. A slewing NTP daemon moves it by at most
 * 0.5 ms/s, a wake-up comes at least every 100 ms; chrony and ntpd step
 * only beyond 0.128 s or more, so a smaller step never happens. */
#define BKD_SCHED_STEP_US 100000u

/* What the scheduler drives; engine.c behind it in bucketd, a recorder in
 * the tests. */
struct bkd_sched_ops {
	uint64_t (*tick_time)(void *ctx, uint64_t k);
	uint64_t (*tick_index_at_or_after)(void *ctx, uint64_t t_us);
	void (*feed)(void *ctx, const struct bkd_stamped_frame *sf);
	void (*tick)(void *ctx, uint64_t k);
	/* the clock stepped to t_us: forget or re-base what is of the old one */
	void (*clock_step)(void *ctx, uint64_t t_us);
};

struct bkd_sched {
	const struct bkd_sched_ops *ops;
	void *ctx;
	uint64_t max_catchup; /* most ticks one call runs before it restarts the grid */
	bool started;
	uint64_t next_k;      /* the next tick to run */

	struct bkd_stamped_frame held[BKD_SCHED_HOLD]; /* ring, oldest at head */
	size_t head, count;

	/* Live only (sched_see_clock(), sched_run_due()). */
	bool clocks_seen;     /* real_us, offset_us hold the last call's */
	uint64_t real_us;     /* CLOCK_REALTIME at the last call */
	uint64_t offset_us;   /* CLOCK_REALTIME - CLOCK_MONOTONIC then, mod 2^64 */
	uint64_t newest_t;    /* newest stamp offered since the last step, 0: none */
	uint64_t floor_us;    /* frames stamped before this are of the clock
			       * before the last step (0: none) */

	/* Counters for the log and --stats. */
	uint64_t ticks;       /* ticks run */
	uint64_t fed;         /* frames fed */
	uint64_t held_total;  /* frames that had to wait for a pending tick */
	uint64_t overflow;    /* held ring full: frame fed early */
	uint64_t late;        /* frame stamped before a tick that had already run */
	uint64_t gaps;        /* grid restarts (jumps > max_catchup ticks) */
	uint64_t catchups;    /* calls that ran more than one tick */
	uint64_t max_run;     /* most ticks one call ran */
	uint64_t steps;       /* clock steps: grid restarted, samples forgotten */
	uint64_t future;      /* frames stamped ahead of the clock: dropped */
	uint64_t before_step; /* frames stamped before the last step: dropped */
};

void sched_init(struct bkd_sched *s, const struct bkd_sched_ops *ops, void *ctx,
		uint64_t max_catchup);

/* Start the grid at tick k (live: the tick at or after now; replay: the
 * tick at or after the first frame). Held frames are kept. */
void sched_start(struct bkd_sched *s, uint64_t k);

/* A frame arrived: feed it now if no pending tick lies before it, else
 * hold it. Before sched_start() the frame starts the grid (replay). */
void sched_offer(struct bkd_sched *s, const struct bkd_stamped_frame *sf);

/* Live: run every pending tick with tick time <= now_us. Returns the
 * number of ticks run. */
uint64_t sched_run_through(struct bkd_sched *s, uint64_t now_us);

/*
 * Live: the clocks were read as real_us and mono_us. If they show a clock
 * step, restart (see above) and return true. Call it before the socket
 * is drained: a frame offered is judged ahead of the clock against the
 * newest reading, and against an older one, a stall of the loop longer
 * than BKD_SCHED_STEP_US would drop every frame stamped in it.
 */
bool sched_see_clock(struct bkd_sched *s, uint64_t real_us, uint64_t mono_us);

/*
 * Live, after sched_see_clock() and the drain: run every pending tick up
 * to a limit: a guard_us after its time by the clock as last seen, or,
 * sooner, once a frame stamped after it has been offered (a socket
 * delivers in order, so every frame stamped up to the tick is in).
 * Returns the number of ticks run.
 */
uint64_t sched_run_due(struct bkd_sched *s, uint64_t guard_us);

/* sched_see_clock(), then, unless the clock stepped, sched_run_due(): a
 * wake-up with no frames between the two (the unit tests, fuzz_sched). */
uint64_t sched_run_live(struct bkd_sched *s, uint64_t real_us, uint64_t mono_us,
			uint64_t guard_us);

/* The clock stepped to t_us: feed the held frames, let the engine forget
 * its samples, restart the grid at the tick at or after t_us. */
void sched_clock_step(struct bkd_sched *s, uint64_t t_us);

/* Replay: run every pending tick with tick time < t_us (then offer the
 * frame stamped t_us). Returns the number of ticks run. */
uint64_t sched_run_before(struct bkd_sched *s, uint64_t t_us);

/* Time of the next pending tick (for arming the timer). */
uint64_t sched_next_time(const struct bkd_sched *s);

/* Feed every held frame now, in order (before swapping engines). */
void sched_flush_held(struct bkd_sched *s);

#endif
