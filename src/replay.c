// SPDX-License-Identifier: MIT
/*
 * replay.c - replay a candump log (-l or -ta) through the engine on its
 * own clock.
 *
 * Reads and writes in 64 KiB blocks, no stdio call per line (the throughput is
 * in docs/performance.md).
 * Everything that could differ between two runs (wall time, the order of
 * anything but the input) stays out of the output.
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/candump.h"
#include "bucketd/clock.h"
#include "bucketd/log.h"
#include "bucketd/replay.h"
#include "bucketd/sched.h"

/* The output in blocks: each tick's lines are formatted into buf (one
 * prefix per tick) and buf goes to out in one fwrite() when full and at
 * the end, instead of a stdio call per line. */
struct writer {
	FILE *out;
	char buf[1 << 16];
	size_t len;
	uint64_t frames;  /* frames in buf */
	int write_errno;  /* first write error; the replay stops on it */
};

/* Room for a tick's lines. */
#define TICK_TEXT_MAX (BKD_ENGINE_MAX_OUT * (BKD_CANDUMP_PREFIX_MAX + BKD_CANDUMP_FRAME_MAX + 1))

/* A direct-mapped cache of tick times: the scheduler asks for the same
 * few ticks (the next, the one before it) for every frame, and each
 * engine_tick_time() costs three 64-bit divisions. */
#define TICK_CACHE 4 /* a power of two */

struct replay {
	struct bkd_engine *e;
	struct writer *w;
	struct bkd_replay_stats *st;
	char ifname[BKD_IFNAME_MAX];
	uint64_t cache_k[TICK_CACHE], cache_t[TICK_CACHE];
	uint64_t last_index; /* the last answer of index_at_or_after() */
};

static void cache_init(struct replay *r)
{
	/* Slot i holds ticks k with k % TICK_CACHE == i: i + 1 is never one. */
	for (uint64_t i = 0; i < TICK_CACHE; i++)
		r->cache_k[i] = i + 1;
}

static uint64_t tick_time(struct replay *r, uint64_t k)
{
	size_t i = (size_t)(k & (TICK_CACHE - 1));

	if (r->cache_k[i] != k) {
		r->cache_k[i] = k;
		r->cache_t[i] = engine_tick_time(r->e, k);
	}
	return r->cache_t[i];
}

/* Write out what buf holds; false (write_errno set) on a write error. */
static bool flush_writer(struct writer *w, struct bkd_replay_stats *st)
{
	if (w->len && fwrite(w->buf, 1, w->len, w->out) != w->len) {
		w->write_errno = errno ? errno : EIO;
		return false;
	}
	st->frames_out += w->frames;
	w->len = 0;
	w->frames = 0;
	return true;
}

static uint64_t op_tick_time(void *ctx, uint64_t k)
{
	return tick_time(ctx, k);
}

/* engine_tick_index_at_or_after(), asked before every frame: the answer
 * is mostly the last one or the tick after it, which two cached tick
 * times around t decide (the first tick at or after t on the increasing
 * grid); anything else goes to the engine. */
static uint64_t index_at_or_after(struct replay *r, uint64_t t_us)
{
	uint64_t k = r->last_index;

	if (k > 0 && tick_time(r, k - 1) < t_us && t_us <= tick_time(r, k))
		return k;
	if (tick_time(r, k) < t_us && t_us <= tick_time(r, k + 1))
		return r->last_index = k + 1;
	return r->last_index = engine_tick_index_at_or_after(r->e, t_us);
}

static uint64_t op_index_at_or_after(void *ctx, uint64_t t_us)
{
	return index_at_or_after(ctx, t_us);
}

/* The address claim's changes go to the log as live (loop.c), with the
 * time of the frame or tick that made them. */
static void log_note(struct replay *r)
{
	struct bkd_j1939_note n;
	char when[32];

	while (engine_take_j1939_note(r->e, &n)) {
		snprintf(when, sizeof(when), "at %llu.%06llu: ",
			 (unsigned long long)(n.t_us / 1000000u),
			 (unsigned long long)(n.t_us % 1000000u));
		log_j1939_note(&n.ac, n.count, n.t_us - n.since_us, when);
	}
}

static void op_feed(void *ctx, const struct bkd_stamped_frame *sf)
{
	struct replay *r = ctx;

	engine_on_frame(r->e, sf);
	r->st->frames_in++;
	log_note(r);
}

static void op_tick(void *ctx, uint64_t k)
{
	struct replay *r = ctx;
	struct writer *w = r->w;
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	char prefix[BKD_CANDUMP_PREFIX_MAX];
	size_t i, n, plen;

	n = engine_on_tick(r->e, k, out);
	r->st->ticks++;
	log_note(r);
	if (w->write_errno || n == 0)
		return;
	if (sizeof(w->buf) - w->len < TICK_TEXT_MAX && !flush_writer(w, r->st))
		return;
	plen = candump_put_prefix(tick_time(r, k), r->ifname, prefix);
	for (i = 0; i < n; i++) {
		memcpy(w->buf + w->len, prefix, plen);
		w->len += plen;
		w->len += candump_put_frame(&out[i], w->buf + w->len);
		w->buf[w->len++] = '\n';
	}
	w->frames += n;
}

static void op_clock_step(void *ctx, uint64_t t_us)
{
	struct replay *r = ctx;

	engine_clock_step(r->e, t_us);
}

static const struct bkd_sched_ops replay_ops = {
	.tick_time = op_tick_time,
	.tick_index_at_or_after = op_index_at_or_after,
	.feed = op_feed,
	.tick = op_tick,
	.clock_step = op_clock_step,
};

/* A corrupt line (number line; a frame's stamp is judged a line later,
 * so the first is the lowest number). */
static void bad_line(struct bkd_replay_stats *st, uint64_t line, const char *why)
{
	if (!st->bad_lines++ || line < st->first_bad_line) {
		st->first_bad_line = line;
		snprintf(st->first_bad_reason, sizeof(st->first_bad_reason), "%s", why);
	}
}

/* Count an event and remember the line of its first occurrence. */
static void count_first(uint64_t *count, uint64_t *first_line, uint64_t line)
{
	if (!(*count)++)
		*first_line = line;
}

enum bkd_replay_verdict replay_judge_stamp(bool have_last, uint64_t last_us, uint64_t t_us,
					   bool have_next, uint64_t next_us)
{
	if (!have_last)
		return BKD_REPLAY_ACCEPT;
	if (t_us < last_us)
		return have_next && next_us >= t_us && next_us < last_us ? BKD_REPLAY_STEP
									: BKD_REPLAY_BACKWARDS;
	if (have_next && next_us >= last_us && next_us < t_us)
		return BKD_REPLAY_OUTLIER;
	return BKD_REPLAY_ACCEPT;
}

/* How read_line() found a line. */
enum line_kind { LINE_EOF, LINE_OK, LINE_TOO_LONG, LINE_NUL };

/* The input in blocks: memchr() finds the newlines and NULs, where a
 * character at a time through stdio cost a fifth of the replay's time. */
struct reader {
	FILE *in;
	char buf[1 << 16];
	size_t pos, len;
};

/* Refill when empty; false at end of input (or a read error: ferror()). */
static bool fill(struct reader *rd)
{
	if (rd->pos < rd->len)
		return true;
	rd->pos = 0;
	rd->len = fread(rd->buf, 1, sizeof(rd->buf), rd->in);
	return rd->len > 0;
}

/* One line up to its '\n' (kept) or the end of input, into line
 * (NUL-terminated, at most size - 1 characters). The whole line is
 * consumed whatever its length; a NUL byte inside does not end it. */
static enum line_kind read_line(struct reader *rd, char *line, size_t size)
{
	size_t n = 0;
	bool nul = false, any = false, end = false;

	while (!end && fill(rd)) {
		const char *p = rd->buf + rd->pos, *nl;
		size_t avail = rd->len - rd->pos, take;

		nl = memchr(p, '\n', avail);
		take = nl ? (size_t)(nl - p) + 1 : avail;
		end = nl != NULL;
		any = true;
		if (memchr(p, '\0', take))
			nul = true;
		if (n < size - 1)
			memcpy(line + n, p, take < size - 1 - n ? take : size - 1 - n);
		n += take;
		rd->pos += take;
	}
	line[n < size - 1 ? n : size - 1] = '\0';
	if (!any)
		return LINE_EOF;
	if (n > size - 1)
		return LINE_TOO_LONG;
	return nul ? LINE_NUL : LINE_OK;
}

/* A lone stamp off the sequence (replay.h): a corrupt line. */
static void lone_stamp(struct bkd_replay_stats *st, uint64_t line, uint64_t off_us,
		       const char *where)
{
	char why[96];

	snprintf(why, sizeof(why), "a lone time stamp %llu.%06llu s %s",
		 (unsigned long long)(off_us / BKD_US_PER_S),
		 (unsigned long long)(off_us % BKD_US_PER_S), where);
	bad_line(st, line, why);
}

/* The frame line waiting for the next one to judge its stamp. */
struct pending {
	bool have;
	uint64_t line;
	struct bkd_candump_line cl;
};

/* Judge the pending frame by the next frame line (if any), then feed it
 * or skip it. */
static void settle(struct replay *r, struct bkd_sched *sched, struct pending *p, bool have_next,
		   uint64_t next_us, bool *have_prev)
{
	struct bkd_replay_stats *st = r->st;
	const struct bkd_candump_line *cl = &p->cl;

	if (!p->have)
		return;
	p->have = false;
	switch (replay_judge_stamp(*have_prev, st->last_t_us, cl->sf.t_us, have_next, next_us)) {
	case BKD_REPLAY_BACKWARDS:
		/* The virtual clock cannot run backwards; such a frame
		 * would land before ticks that have already run. */
		count_first(&st->backwards, &st->first_backwards_line, p->line);
		lone_stamp(st, p->line, st->last_t_us - cl->sf.t_us, "behind the previous frame");
		return;
	case BKD_REPLAY_OUTLIER:
		count_first(&st->outliers, &st->first_outlier_line, p->line);
		lone_stamp(st, p->line, cl->sf.t_us - st->last_t_us, "ahead of both neighbours");
		return;
	case BKD_REPLAY_STEP:
		count_first(&st->steps, &st->first_step_line, p->line);
		sched_clock_step(sched, cl->sf.t_us);
		break;
	case BKD_REPLAY_ACCEPT:
		break;
	}
	if (!*have_prev) {
		snprintf(r->ifname, sizeof(r->ifname), "%s", cl->ifname);
		st->first_t_us = cl->sf.t_us;
		*have_prev = true;
	}
	st->last_t_us = cl->sf.t_us;
	sched_run_before(sched, cl->sf.t_us);
	sched_offer(sched, &cl->sf);
}

int replay_run(struct bkd_engine *e, FILE *in, FILE *out, struct bkd_replay_stats *st,
	       char *err, size_t errlen)
{
	static struct reader rd; /* 64 KiB each: not on the stack; one replay at a time */
	static struct writer w;
	struct replay r = { .e = e, .w = &w, .st = st };
	struct bkd_sched sched;
	struct pending p = { .have = false };
	char line[BKD_REPLAY_LINE_MAX];
	char why[128];
	bool have_prev = false;
	uint64_t max_gap_ticks;
	enum line_kind lk;
	int rc = 0;

	memset(st, 0, sizeof(*st));
	cache_init(&r);
	w.out = out;
	w.len = 0;
	w.frames = 0;
	w.write_errno = 0;
	/* At most BKD_REPLAY_MAX_GAP_S of ticks between two frames. */
	max_gap_ticks = engine_tick_index_at_or_after(e, engine_tick_time(e, 0) +
						      (uint64_t)BKD_REPLAY_MAX_GAP_S * BKD_US_PER_S);
	sched_init(&sched, &replay_ops, &r, max_gap_ticks);

	rd.in = in;
	rd.pos = rd.len = 0;
	while (!w.write_errno && (lk = read_line(&rd, line, sizeof(line))) != LINE_EOF) {
		struct bkd_candump_line cl;
		enum bkd_candump_kind kind;

		st->lines++;
		if (lk == LINE_TOO_LONG) {
			bad_line(st, st->lines, "line too long");
			continue;
		}
		if (lk == LINE_NUL) {
			bad_line(st, st->lines, "a NUL byte in the line");
			continue;
		}
		/* Blank lines and '#' comments (trace headers) are not corrupt. */
		kind = candump_parse_line(line, &cl, why, sizeof(why));
		if (kind == BKD_CANDUMP_BLANK) {
			st->comments++;
			continue;
		}
		if (kind != BKD_CANDUMP_FRAME) {
			bad_line(st, st->lines, why);
			continue;
		}
		settle(&r, &sched, &p, true, cl.sf.t_us, &have_prev);
		p.have = true;
		p.line = st->lines;
		p.cl = cl;
	}
	if (!w.write_errno)
		settle(&r, &sched, &p, false, 0, &have_prev);
	engine_flush_j1939_notes(e);
	log_note(&r);
	if (!w.write_errno)
		flush_writer(&w, st);
	st->gaps = sched.gaps;

	if (!w.write_errno && ferror(in)) {
		snprintf(err, errlen, "reading the log: %s", strerror(errno ? errno : EIO));
		rc = -1;
	}
	if (fflush(out) && !w.write_errno)
		w.write_errno = errno ? errno : EIO;
	if (!w.write_errno && ferror(out))
		w.write_errno = EIO;
	if (w.write_errno) {
		snprintf(err, errlen, "writing the output: %s%s", strerror(w.write_errno),
			 w.write_errno == EPIPE ? " (the reader went away)" : "");
		rc = -1;
	}
	return rc;
}

int replay_check_read(const struct bkd_replay_stats *st, const struct bkd_counters *c,
		      char *err, size_t errlen)
{
	uint64_t frame_lines = st->lines - st->comments - st->bad_lines;

	if (st->lines == st->comments) {
		snprintf(err, errlen, "the log has no frame lines (%llu line%s read)",
			 (unsigned long long)st->lines, st->lines == 1 ? "" : "s");
		return -1;
	}
	if (frame_lines == 0) {
		snprintf(err, errlen, "no line of the log could be read; line %llu: %s",
			 (unsigned long long)st->first_bad_line, st->first_bad_reason);
		return -1;
	}
	if (c->frames_in == 0) {
		snprintf(err, errlen, "the engine accepted none of the log's %llu frame%s: none "
			 "is a sensor frame that [inputs] names (see --stats for what was rejected)",
			 (unsigned long long)frame_lines, frame_lines == 1 ? "" : "s");
		return -1;
	}
	return 0;
}

void replay_log_summary(const struct bkd_replay_stats *st)
{
	if (st->bad_lines)
		log_warn("replay: skipped %llu corrupt line%s (%llu a lone time stamp behind, "
			 "%llu ahead); the first is line %llu: %s",
			 (unsigned long long)st->bad_lines, st->bad_lines == 1 ? "" : "s",
			 (unsigned long long)st->backwards, (unsigned long long)st->outliers,
			 (unsigned long long)st->first_bad_line, st->first_bad_reason);
	if (st->steps)
		log_warn("replay: the log's clock stepped back %llu time%s: virtual clock "
			 "restarted; the first is line %llu",
			 (unsigned long long)st->steps, st->steps == 1 ? "" : "s",
			 (unsigned long long)st->first_step_line);
	if (st->gaps)
		log_warn("replay: %llu gap%s longer than %d s between frames: the ticks inside were not run",
			 (unsigned long long)st->gaps, st->gaps == 1 ? "" : "s",
			 BKD_REPLAY_MAX_GAP_S);
}

void replay_print_stats(FILE *f, const struct bkd_replay_stats *st,
			const struct bkd_counters *c, double wall_s)
{
	double span_s = st->last_t_us > st->first_t_us ?
				bkd_us_to_seconds(st->last_t_us - st->first_t_us) : 0.0;

	fprintf(f,
		"replay stats:\n"
		"  lines          %llu (%llu blank/comment, %llu corrupt: %llu a lone stamp "
		"behind, %llu ahead)\n"
		"  clock steps    %llu back (virtual clock restarted)\n"
		"  frames in      %llu fed, %u accepted by the engine\n"
		"  rejected      ",
		(unsigned long long)st->lines, (unsigned long long)st->comments,
		(unsigned long long)st->bad_lines, (unsigned long long)st->backwards,
		(unsigned long long)st->outliers, (unsigned long long)st->steps,
		(unsigned long long)st->frames_in, c->frames_in);
	for (int r = 0; r < BKD_REJECT_COUNT; r++)
		fprintf(f, " %s %u,", bkd_reject_to_string((enum bkd_reject)r), c->rejected[r]);
	fprintf(f,
		"\n"
		"                 unknown_id %u, error_frames %u\n"
		"  reseeds        %u\n"
		"  fast_motion    %u\n"
		"  ticks          %llu (%llu gaps)\n"
		"  frames out     %llu\n"
		"  log span       %.3f s\n"
		"  wall time      %.3f s\n",
		c->unknown_id, c->error_frames, c->reseeds, c->fast_motion,
		(unsigned long long)st->ticks, (unsigned long long)st->gaps,
		(unsigned long long)st->frames_out, span_s, wall_s);
	if (wall_s > 0)
		fprintf(f,
			"  speed          %.0f input frames/s, %.0f lines/s, %.1fx real time\n",
			(double)st->frames_in / wall_s, (double)st->lines / wall_s,
			span_s / wall_s);
}
