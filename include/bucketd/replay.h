/* SPDX-License-Identifier: MIT */
/*
 * replay.h - replay mode: a candump -l log in, the engine on the virtual
 * clock of the log's timestamps, output frames out in the same format.
 *
 *   (1700000000.005000) can0 18FF1081#A086010000000000     in
 *   (1700000000.005000) can0 18FF20B0#...                  out, tick time
 *
 * The driver is the tick scheduler of sched.h: before a frame stamped t
 * is fed, every tick with tick time < t runs; at end of input it stops.
 * Output lines carry the interface name of the first frame in the input.
 * Same input, same output, byte for byte.
 */
#ifndef BUCKETD_REPLAY_H
#define BUCKETD_REPLAY_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "bucketd/engine.h"

/* A line longer than this is corrupt (a candump -l line is < 60), and so
 * is a line with a NUL byte in it (one line, not two). */
#define BKD_REPLAY_LINE_MAX 512

/* A jump between consecutive frames longer than this starts a new grid
 * instead of running every tick in between (a log with a gap of days, or
 * a corrupt but parseable timestamp). Counted in gaps. */
#define BKD_REPLAY_MAX_GAP_S 600

/*
 * A frame's stamp is judged by its neighbours, the last frame accepted
 * and the next frame line (a lookahead of one frame line). A change of
 * the sequence is a clock step only when the frame after it confirms it;
 * a lone stamp off the sequence its neighbours agree on, by any amount,
 * is a corrupt line (counted with them, and by side in backwards and
 * outliers):
 *   - stamped before the last one, while the next agrees with the last
 *     (is not before it): a lone stamp behind, skipped (backwards);
 *   - stamped before the last one, and the next follows it (stamped at or
 *     after it, before the last): the recording's clock stepped back; the
 *     virtual clock restarts there (steps, sched_clock_step());
 *   - stamped after the last one while the next lies between the two (at
 *     or after the last, before it): a lone stamp ahead (a flipped digit,
 *     a stamp from another clock), skipped (outliers);
 *   - else accepted (a forward jump the next line confirms is a pause or
 *     a step forward: ticks run on, or the grid restarts past
 *     BKD_REPLAY_MAX_GAP_S).
 * A lone stamp next to a step (the next frame already on the new clock)
 * cannot be told from the last frame before it: it is accepted.
 */

/* What replay_judge_stamp() decides. */
enum bkd_replay_verdict {
	BKD_REPLAY_ACCEPT,
	BKD_REPLAY_BACKWARDS, /* lone stamp before the last: a corrupt line */
	BKD_REPLAY_OUTLIER,   /* lone stamp ahead of both neighbours: a corrupt line */
	BKD_REPLAY_STEP,      /* the clock stepped back: restart, then accept */
};

/* The rule above; have_last/have_next false: none (first line, end of
 * input). Pure. */
enum bkd_replay_verdict replay_judge_stamp(bool have_last, uint64_t last_us, uint64_t t_us,
					   bool have_next, uint64_t next_us);

struct bkd_replay_stats {
	uint64_t lines;            /* lines read */
	uint64_t comments;         /* blank and comment lines */
	uint64_t bad_lines;        /* corrupt lines skipped, lone stamps too */
	uint64_t first_bad_line;   /* its line number, 0 if none */
	char first_bad_reason[128];
	uint64_t backwards;        /* of them, lone stamps behind the previous frame */
	uint64_t first_backwards_line;
	uint64_t outliers;         /* of them, lone stamps ahead of both neighbours */
	uint64_t first_outlier_line;
	uint64_t steps;            /* clock steps back: the virtual clock restarted */
	uint64_t first_step_line;
	uint64_t frames_in;        /* frames fed to the engine */
	uint64_t frames_out;       /* frames written */
	uint64_t ticks;
	uint64_t gaps;             /* grid restarts, see BKD_REPLAY_MAX_GAP_S */
	uint64_t first_t_us, last_t_us; /* span of the input */
};

/*
 * Replay in through the engine e (initialised) to out. Returns 0 at end of
 * input (corrupt lines and backward frames do not fail a replay), or -1
 * with a message in err if reading in or writing out failed (EPIPE, a full
 * disk): the caller exits non-zero. out is flushed before returning.
 */
int replay_run(struct bkd_engine *e, FILE *in, FILE *out, struct bkd_replay_stats *st,
	       char *err, size_t errlen);

/*
 * Whether a finished replay read anything: -1 with the reason in err if
 * no line of the log was a frame (an empty log, or every line corrupt: the
 * first line's reason, as for a log candump wrote without absolute time)
 * or the engine accepted none of its frames (c: none names an [inputs]
 * sensor); the caller exits non-zero. 0 otherwise.
 */
int replay_check_read(const struct bkd_replay_stats *st, const struct bkd_counters *c,
		      char *err, size_t errlen);

/* The end-of-replay warnings (corrupt lines, backward frames, gaps). */
void replay_log_summary(const struct bkd_replay_stats *st);

/* --stats: lines, frames, rejects by class, ticks, wall time, speed. */
void replay_print_stats(FILE *f, const struct bkd_replay_stats *st,
			const struct bkd_counters *c, double wall_s);

#endif
