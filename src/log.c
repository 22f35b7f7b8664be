// SPDX-License-Identifier: MIT
/*
 * log.c - priority-prefixed lines on stderr for journald.
 *
 * The level and the stream are the shell's only process-wide state: a
 * logger is by nature one per process, and passing it through every call
 * would only add noise. The pure core never logs.
 *
 * Live mode makes the stream non-blocking (log_set_nonblocking()): the
 * tick thread writes its own log lines, and a stalled journald must cost
 * it a dropped line, never a blocked 200 Hz loop.
 */
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "bucketd/clock.h"
#include "bucketd/j1939.h"
#include "bucketd/log.h"

static int log_level = BKD_LOG_INFO;
static FILE *log_stream;
static bool log_nonblocking;
static uint64_t log_dropped_lines;   /* since start */
static uint64_t log_dropped_unsaid;  /* not yet reported in the log */

void log_set_level(int level)
{
	if (level < BKD_LOG_ERR)
		level = BKD_LOG_ERR; /* errors are never silenced */
	if (level > BKD_LOG_DEBUG)
		level = BKD_LOG_DEBUG;
	log_level = level;
}

int log_get_level(void)
{
	return log_level;
}

void log_set_stream(FILE *f)
{
	log_stream = f;
}

int log_set_nonblocking(bool on)
{
	FILE *f = log_stream ? log_stream : stderr;
	int fd = fileno(f), fl;

	fflush(f);
	if (fd < 0 || (fl = fcntl(fd, F_GETFL)) < 0 ||
	    fcntl(fd, F_SETFL, on ? fl | O_NONBLOCK : fl & ~O_NONBLOCK) < 0)
		return -1;
	log_nonblocking = on;
	return 0;
}

uint64_t log_dropped(void)
{
	return log_dropped_lines;
}

/* One whole line with one write(2); false if the stream took none of it
 * (full: EAGAIN). A partial write (a stream socket) is not retried. */
static bool write_line(int fd, const char *s, size_t n)
{
	ssize_t w;

	do
		w = write(fd, s, n);
	while (w < 0 && errno == EINTR);
	return w > 0;
}

static void log_vline(int prio, const char *suffix, const char *fmt, va_list ap)
{
	FILE *f = log_stream ? log_stream : stderr;
	char line[1024], out[1200];
	int n;

	if (prio > log_level)
		return;
	/* Build the whole line first so that one write puts it out: lines
	 * from a process and its journal stream never interleave half-way. */
	vsnprintf(line, sizeof(line), fmt, ap);
	if (!log_nonblocking) {
		fprintf(f, "<%d>%s%s\n", prio, line, suffix ? suffix : "");
		fflush(f);
		return;
	}
	if (log_dropped_unsaid) {
		n = snprintf(out, sizeof(out), "<%d>log: %llu line%s dropped: the log stream "
			     "was not writable (%llu since start)\n", BKD_LOG_WARNING,
			     (unsigned long long)log_dropped_unsaid,
			     log_dropped_unsaid == 1 ? "" : "s",
			     (unsigned long long)log_dropped_lines);
		if (!write_line(fileno(f), out, (size_t)n)) {
			log_dropped_lines++;
			log_dropped_unsaid++;
			return;
		}
		log_dropped_unsaid = 0;
	}
	n = snprintf(out, sizeof(out), "<%d>%s%s\n", prio, line, suffix ? suffix : "");
	if (n >= (int)sizeof(out)) {
		n = (int)sizeof(out) - 1;
		out[n - 1] = '\n';
	}
	if (!write_line(fileno(f), out, (size_t)n)) {
		log_dropped_lines++;
		log_dropped_unsaid++;
	}
}

void log_msg(int prio, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	log_vline(prio, NULL, fmt, ap);
	va_end(ap);
}

void ratelimit_init(struct bkd_ratelimit *rl, uint64_t window_us)
{
	rl->window_us = window_us;
	rl->window_start = 0;
	rl->suppressed = 0;
	rl->started = false;
}

void log_ratelimited(struct bkd_ratelimit *rl, uint64_t now_us, int prio, const char *fmt, ...)
{
	char suffix[80] = "";
	va_list ap;

	if (rl->started && now_us - rl->window_start < rl->window_us) {
		rl->suppressed++;
		return;
	}
	if (rl->suppressed)
		snprintf(suffix, sizeof(suffix), " (%llu more in the last %.0f s)",
			 (unsigned long long)rl->suppressed,
			 bkd_us_to_seconds(now_us - rl->window_start));
	rl->started = true;
	rl->window_start = now_us;
	rl->suppressed = 0;
	va_start(ap, fmt);
	log_vline(prio, suffix, fmt, ap);
	va_end(ap);
}

void log_j1939_note(const struct j1939_ac_note *n, uint32_t count, uint64_t span_us,
		    const char *when)
{
	char line[160], times[64] = "";
	bool lost = j1939_ac_note_text(n, line, sizeof(line));

	if (count > 1)
		snprintf(times, sizeof(times), " (%lu times in %.3f s)", (unsigned long)count,
			 bkd_us_to_seconds(span_us));
	if (line[0])
		log_msg(lost ? BKD_LOG_WARNING : BKD_LOG_NOTICE, "%s%s%s", when, line, times);
}
