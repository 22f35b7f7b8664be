/* SPDX-License-Identifier: MIT */
/*
 * log.h - the shell's logging: one line per event on stderr, each line
 * prefixed with its syslog priority ("<4>reload refused: ...") so that
 * journald files it at the right level (see sd-daemon(3), SD_WARNING etc.).
 *
 * Never a line per frame: repeated conditions go through a rate limiter
 * (the first occurrence is logged, then a summary per window), and a
 * condition that lasts (the interface is down) is logged once when it
 * starts and once when it ends.
 */
#ifndef BUCKETD_LOG_H
#define BUCKETD_LOG_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* The syslog priorities we use (same numbers as LOG_ERR..LOG_DEBUG). */
enum bkd_log_prio {
	BKD_LOG_ERR = 3,
	BKD_LOG_WARNING = 4,
	BKD_LOG_NOTICE = 5,
	BKD_LOG_INFO = 6,
	BKD_LOG_DEBUG = 7,
};

/* Lines with a priority numerically above the level are dropped. The
 * default is BKD_LOG_INFO; -v raises it, -q lowers it. */
void log_set_level(int level);
int log_get_level(void);

/* Where lines go (stderr unless a test redirects it). */
void log_set_stream(FILE *f);

/*
 * Live mode: make the stream's file descriptor non-blocking (O_NONBLOCK)
 * and write each line with one write(2). A line the stream cannot take at
 * once (journald stalled, a pipe nobody reads) is dropped and counted;
 * the next line that goes out is preceded by a warning with the count.
 * Returns 0, or -1 if the descriptor refused (then lines block as before).
 */
int log_set_nonblocking(bool on);

/* Lines dropped by a non-blocking stream since start. */
uint64_t log_dropped(void);

void log_msg(int prio, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

struct j1939_ac_note;
/* The address claim's change (j1939_ac_note_text()), after the text
 * "when" ("" live, where the journal stamps each line; the frame's or
 * tick's time in replay): a warning when the address was lost, else a
 * notice. count > 1: the line stands for that many of the same event in
 * span_us (the engine's rate limit), and says so. */
void log_j1939_note(const struct j1939_ac_note *n, uint32_t count, uint64_t span_us,
		    const char *when);

#define log_err(...) log_msg(BKD_LOG_ERR, __VA_ARGS__)
#define log_warn(...) log_msg(BKD_LOG_WARNING, __VA_ARGS__)
#define log_notice(...) log_msg(BKD_LOG_NOTICE, __VA_ARGS__)
#define log_info(...) log_msg(BKD_LOG_INFO, __VA_ARGS__)
#define log_debug(...) log_msg(BKD_LOG_DEBUG, __VA_ARGS__)

/*
 * Rate limiter for a condition that can repeat at frame rate (a send
 * dropped with ENOBUFS, a timer overrun): the first occurrence in a window
 * is logged as given, later ones are only counted, and the first
 * occurrence after the window logs "(N more in the last S s)".
 */
struct bkd_ratelimit {
	uint64_t window_us;    /* length of a window */
	uint64_t window_start; /* time of the last logged line, us */
	uint64_t suppressed;   /* occurrences not logged since then */
	bool started;
};

void ratelimit_init(struct bkd_ratelimit *rl, uint64_t window_us);

/* Log (at most once per window) or count; now_us is any monotonic clock. */
void log_ratelimited(struct bkd_ratelimit *rl, uint64_t now_us, int prio, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

#endif
