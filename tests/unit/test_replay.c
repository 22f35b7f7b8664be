/* SPDX-License-Identifier: MIT */
/*
 * test_replay.c - replay mode's log reader and writer (src/replay.c):
 * good lines are fed and every output line is a candump -l line on the
 * tick grid with the input's interface name; corrupt lines, overlong
 * lines and backward time stamps are skipped and counted without
 * changing the output; two runs give the same bytes; a closed pipe or a
 * full disk ends the replay with an error, not a crash.
 *
 * The input is built here from the reference machine's pin pose (strokes
 * that assemble), encoded with the frames layer.
 */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "bucketd/candump.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"
#include "bucketd/replay.h"

#define T0 1765584000001234ull /* off the grid on purpose */
#define LOG_MAX (1 << 20)

static struct bkd_config cfg;
static struct bkd_engine eng;
static char logbuf[LOG_MAX];
static size_t loglen;
static uint64_t t_shift; /* added to add_samples()' stamps, mod 2^64 */

static double dist(const double *p, const double *q)
{
	return hypot(p[0] - q[0], p[1] - q[1]);
}

static void add_line(const char *s)
{
	size_t n = strlen(s);

	assert_true(loglen + n + 1 < LOG_MAX);
	memcpy(logbuf + loglen, s, n);
	loglen += n;
	logbuf[loglen++] = '\n';
	logbuf[loglen] = '\0';
}

/* Samples from..from+n-1 of three sensors at 200 Hz (0.7 ms apart),
 * strokes moving slowly around the pin pose, as candump -l lines. Calls
 * with consecutive ranges build one log that callers can interleave with
 * lines of their own. */
static void add_samples(unsigned from, unsigned n)
{
	static const enum bkd_pin ends[BKD_CYL_COUNT][2] = {
		{ BKD_PIN_C, BKD_PIN_E }, { BKD_PIN_D, BKD_PIN_J }, { BKD_PIN_H, BKD_PIN_L },
	};
	unsigned i;
	int c;

	for (i = from; i < from + n; i++) {
		for (c = 0; c < BKD_CYL_COUNT; c++) {
			struct bkd_cylinder_msg v = { 0 };
			struct bkd_stamped_frame sf;
			char line[BKD_CANDUMP_LINE_MAX];
			double len0 = dist(cfg.pin[ends[c][0]], cfg.pin[ends[c][1]]);

			v.stroke = len0 - cfg.retracted[c] + 0.05 * sin(0.01 * i + c);
			assert_int_equal(frames_encode_cylinder(frames_cylinder_msg((enum bkd_cyl)c),
								&v, &sf.f),
					 0);
			sf.t_us = T0 + t_shift + (uint64_t)i * 5000u + (uint64_t)c * 700u;
			candump_format_line(&sf, "vcan7", line, sizeof(line));
			add_line(line);
		}
	}
}

static int setup(void **state)
{
	(void)state;
	config_defaults(&cfg);
	cfg.calibrated = true; /* the reference machine, as etc/reference-machine.ini */
	loglen = 0;
	logbuf[0] = '\0';
	t_shift = 0;
	/* Replay writes to pipes in one test: EPIPE, not death by SIGPIPE. */
	signal(SIGPIPE, SIG_IGN);
	return 0;
}

/* Replay text through a fresh engine into *out (malloc'd, NUL-ended). */
static int replay_text(const char *text, size_t len, char **out, size_t *outlen,
		       struct bkd_replay_stats *st, char *err, size_t errlen)
{
	char engerr[BKD_ERR_MAX];
	FILE *in, *o;
	int rc;

	assert_int_equal(engine_init(&eng, &cfg, engerr, sizeof(engerr)), 0);
	in = fmemopen((void *)text, len, "r");
	assert_non_null(in);
	o = open_memstream(out, outlen);
	assert_non_null(o);
	rc = replay_run(&eng, in, o, st, err, errlen);
	fclose(in);
	fclose(o);
	return rc;
}

static void test_good_lines(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL, *line, *save = NULL;
	size_t outlen = 0;
	uint64_t first_k, last_t, k_expected, lines = 0;

	(void)state;
	add_samples(0, 200); /* 1 s */
	assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.lines, 600);
	assert_int_equal(st.frames_in, 600);
	assert_int_equal(st.bad_lines, 0);
	assert_int_equal(st.backwards, 0);
	assert_int_equal(engine_counters(&eng)->frames_in, 600);

	/* Ticks: from the first grid point at or after the first frame, every
	 * tick before the last frame, none after it. */
	first_k = engine_tick_index_at_or_after(&eng, T0);
	last_t = T0 + 199 * 5000u + 2 * 700u;
	k_expected = engine_tick_index_at_or_after(&eng, last_t) - first_k;
	assert_int_equal(st.ticks, k_expected);
	assert_true(st.frames_out > 0);

	for (line = strtok_r(out, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
		struct bkd_candump_line cl;
		char why[128];
		uint64_t k;

		assert_int_equal(candump_parse_line(line, &cl, why, sizeof(why)), BKD_CANDUMP_FRAME);
		assert_string_equal(cl.ifname, "vcan7");
		k = engine_tick_index_at_or_after(&eng, cl.sf.t_us);
		assert_int_equal(engine_tick_time(&eng, k), cl.sf.t_us); /* on the grid */
		assert_true(k >= first_k && k < first_k + k_expected);
		/* the address claim first, then outputs and diagnostics */
		if (lines == 0)
			assert_int_equal(cl.sf.f.id, 0x18EEFFB0);
		else
			assert_true(frames_is_output(frames_lookup(cl.sf.f.id, cl.sf.f.extended)) ||
				    ((cl.sf.f.id >> 8) & 0x3FFFF) == 65226 /* DM1 */);
		lines++;
	}
	assert_int_equal(lines, st.frames_out);
	free(out);
}

static void test_byte_identical_runs(void **state)
{
	struct bkd_replay_stats st1, st2;
	char err[256], *a = NULL, *b = NULL;
	size_t alen = 0, blen = 0;

	(void)state;
	add_samples(0, 400);
	assert_int_equal(replay_text(logbuf, loglen, &a, &alen, &st1, err, sizeof(err)), 0);
	assert_int_equal(replay_text(logbuf, loglen, &b, &blen, &st2, err, sizeof(err)), 0);
	assert_true(alen > 0);
	assert_int_equal(alen, blen);
	assert_memory_equal(a, b, alen);
	free(a);
	free(b);
}

/* Corrupt lines, an overlong line, comments and blank lines: skipped,
 * counted, the first bad line named, and the output exactly that of the
 * clean log. */
static void test_corrupt_lines_skipped(void **state)
{
	static char clean[LOG_MAX];
	size_t cleanlen;
	struct bkd_replay_stats st, st_clean;
	char err[256], *a = NULL, *b = NULL, longline[2000];
	size_t alen = 0, blen = 0;

	(void)state;
	add_samples(0, 300);
	memcpy(clean, logbuf, loglen + 1);
	cleanlen = loglen;

	loglen = 0;
	add_line("# a header comment");
	add_samples(0, 100);               /* lines 2..301 */
	add_line("garbage");               /* line 302: the first bad one */
	add_line("(1765584000.5) vcan7 18FF1081##"); /* CAN FD without its flags */
	add_line("");
	add_samples(100, 100);
	memset(longline, '0', sizeof(longline) - 1);
	longline[sizeof(longline) - 1] = '\0';
	memcpy(longline, "(1765584001.000000) vcan7 18FF1081#", 35);
	add_line(longline);                /* too long for the reader */
	add_line("(1765584001.1) vcan7 18FF1081#00112233445566778899");
	add_line("(17655");
	add_samples(200, 100);

	assert_int_equal(replay_text(logbuf, loglen, &a, &alen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.bad_lines, 5);
	assert_int_equal(st.first_bad_line, 302);
	assert_true(strlen(st.first_bad_reason) > 0);
	assert_int_equal(st.comments, 2);
	assert_int_equal(st.frames_in, 900);

	assert_int_equal(replay_text(clean, cleanlen, &b, &blen, &st_clean, err, sizeof(err)), 0);
	assert_int_equal(st_clean.bad_lines, 0);
	assert_int_equal(alen, blen);
	assert_memory_equal(a, b, alen);
	free(a);
	free(b);
}

/* A frame stamped before its predecessor is skipped and counted. */
/* 200 samples with one line inserted after the first 100 (line 301):
 * replayed, it must give the output of the 200 samples alone. */
static void replay_equals_without(const char *inserted, struct bkd_replay_stats *st)
{
	static char clean[LOG_MAX];
	size_t cleanlen;
	struct bkd_replay_stats st_clean;
	char err[256], *a = NULL, *b = NULL;
	size_t alen = 0, blen = 0;

	add_samples(0, 200);
	memcpy(clean, logbuf, loglen + 1);
	cleanlen = loglen;

	loglen = 0;
	add_samples(0, 100);
	add_line(inserted); /* line 301 */
	add_samples(100, 100);
	assert_int_equal(replay_text(logbuf, loglen, &a, &alen, st, err, sizeof(err)), 0);
	assert_int_equal(st->bad_lines, 1); /* the inserted line, a corrupt one */
	assert_int_equal(st->first_bad_line, 301);
	assert_int_equal(st->frames_in, 600);
	assert_int_equal(st->steps, 0);

	assert_int_equal(replay_text(clean, cleanlen, &b, &blen, &st_clean, err, sizeof(err)), 0);
	assert_int_equal(alen, blen);
	assert_memory_equal(a, b, alen);
	free(a);
	free(b);
}

static void test_backwards_frame_skipped(void **state)
{
	struct bkd_replay_stats st;

	(void)state;
	replay_equals_without("(1765584000.100000) vcan7 18FF1081#E803000000000000", &st);
	assert_int_equal(st.backwards, 1);
	assert_int_equal(st.first_backwards_line, 301);
	assert_non_null(strstr(st.first_bad_reason, "a lone time stamp 0.397634 s behind"));
}

/* The stamp rule of replay.h, case by case. */
static void test_judge_stamp(void **state)
{
	const uint64_t s = 1000000u;

	(void)state;
	assert_int_equal(replay_judge_stamp(false, 0, 5 * s, true, 0), BKD_REPLAY_ACCEPT);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s, false, 0), BKD_REPLAY_ACCEPT);
	/* back, the next agrees with the last: a lone line */
	assert_int_equal(replay_judge_stamp(true, 5 * s, 4 * s, true, 5 * s), BKD_REPLAY_BACKWARDS);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 4 * s, false, 0), BKD_REPLAY_BACKWARDS);
	/* back, the next follows it: a step */
	assert_int_equal(replay_judge_stamp(true, 5 * s, 4 * s, true, 4 * s + 1), BKD_REPLAY_STEP);
	/* ahead, by any amount, the next between: a lone stamp; the next
	 * confirms: accept (a pause, a step forward) */
	assert_int_equal(replay_judge_stamp(true, 5 * s, 1005 * s, true, 5 * s + 1), BKD_REPLAY_OUTLIER);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s + 800000, true, 5 * s + 5000),
			 BKD_REPLAY_OUTLIER);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s + 900, true, 5 * s + 800),
			 BKD_REPLAY_OUTLIER);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s + 900, true, 5 * s),
			 BKD_REPLAY_OUTLIER);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 1005 * s, true, 1005 * s), BKD_REPLAY_ACCEPT);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s + 800000, true, 5 * s + 800000),
			 BKD_REPLAY_ACCEPT);
	assert_int_equal(replay_judge_stamp(true, 5 * s, 1005 * s, false, 0), BKD_REPLAY_ACCEPT);
	/* ahead, the next before the last: a step back follows; the frame
	 * goes with the last (it cannot be told from the last before a step) */
	assert_int_equal(replay_judge_stamp(true, 5 * s, 5 * s + 5000, true, 4 * s), BKD_REPLAY_ACCEPT);
}

/* One line stamped 1000 s ahead (a flipped digit): that line is skipped,
 * not every frame after it. */
static void test_lone_jump_ahead_skipped(void **state)
{
	struct bkd_replay_stats st;

	(void)state;
	replay_equals_without("(1765585000.500000) vcan7 18FF1081#E803000000000000", &st);
	assert_int_equal(st.outliers, 1);
	assert_int_equal(st.first_outlier_line, 301);
	assert_int_equal(st.backwards, 0);
}

/* One line stamped 0.8 s ahead: a lone stamp, not a clock step (the
 * virtual clock used to restart at the next frame: invalid tips, extra
 * frames, output stamps going back). */
static void test_lone_stamp_0_8_s_ahead_skipped(void **state)
{
	struct bkd_replay_stats st;

	(void)state;
	replay_equals_without("(1765584001.301234) vcan7 18FF1081#E803000000000000", &st);
	assert_int_equal(st.outliers, 1);
	assert_int_equal(st.first_outlier_line, 301);
	assert_int_equal(st.backwards, 0);
	assert_non_null(strstr(st.first_bad_reason, "a lone time stamp 0.803600 s ahead"));
}

static void test_lone_stamp_5_s_ahead_skipped(void **state)
{
	struct bkd_replay_stats st;

	(void)state;
	replay_equals_without("(1765584005.500000) vcan7 18FF1081#E803000000000000", &st);
	assert_int_equal(st.outliers, 1);
	assert_int_equal(st.backwards, 0);
}

/* A step forward the next frames confirm (0.8 s, 5 s): every frame is
 * fed, the ticks run on through the gap, nothing is corrupt. */
static void test_step_forward_confirmed(void **state)
{
	static const uint64_t ahead_us[] = { 800000u, 5000000u };

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		struct bkd_replay_stats st;
		char err[256], *out = NULL;
		size_t outlen = 0;

		loglen = 0;
		t_shift = 0;
		add_samples(0, 100);
		t_shift = ahead_us[i];
		add_samples(100, 100);
		assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
		assert_int_equal(st.frames_in, 600);
		assert_int_equal(st.bad_lines + st.steps + st.gaps, 0);
		/* 1 s of samples and the gap, at 200 Hz */
		assert_in_range(st.ticks, 199 + ahead_us[i] / 5000u, 200 + ahead_us[i] / 5000u);
		free(out);
	}
}

/* A step back of 0.8 s the next frames confirm: a clock step. */
static void test_step_back_0_8_s_confirmed(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;

	(void)state;
	add_samples(0, 200);
	t_shift = (uint64_t)0 - 800000u - 1000000u;
	add_samples(200, 100);
	assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.steps, 1);
	assert_int_equal(st.first_step_line, 601);
	assert_int_equal(st.bad_lines, 0);
	assert_int_equal(st.frames_in, 900);
	free(out);
}

/* The recording's clock stepped back 1000 s and stayed there: the virtual
 * clock restarts, every later frame is fed and ticks run on the new time. */
static void test_clock_step_back_restarts(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;
	unsigned after = 0;

	(void)state;
	add_samples(0, 100);
	t_shift = (uint64_t)0 - 1000ull * 1000000u;
	add_samples(100, 100);
	assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.steps, 1);
	assert_int_equal(st.first_step_line, 301);
	assert_int_equal(st.backwards, 0);
	assert_int_equal(st.frames_in, 600);
	for (char *l = out; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL)
		if (strncmp(l, "(1765583", 8) == 0)
			after++;
	/* about 100 ticks of outputs on the new clock, some valid again */
	assert_true(after > 100);
	free(out);
}

/* A NUL byte inside a line: one corrupt line, not a frame and a rest. */
static void test_nul_is_one_corrupt_line(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;
	static const char bad[] = "(1765584000.500100) vcan7 18FF1081#E803000000000000\0"
				  "(1765584000.500200) vcan7 18FF1081#E803000000000000\n";

	(void)state;
	add_samples(0, 100);
	assert_true(loglen + sizeof(bad) < LOG_MAX);
	memcpy(logbuf + loglen, bad, sizeof(bad) - 1);
	loglen += sizeof(bad) - 1;
	add_samples(100, 100);
	assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.lines, 601);
	assert_int_equal(st.bad_lines, 1);
	assert_int_equal(st.first_bad_line, 301);
	assert_non_null(strstr(st.first_bad_reason, "NUL"));
	assert_int_equal(st.frames_in, 600);
	free(out);
}

static void test_empty_input(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;

	(void)state;
	assert_int_equal(replay_text("", 0, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.lines, 0);
	assert_int_equal(st.ticks, 0);
	assert_int_equal(outlen, 0);
	free(out);
	assert_int_equal(replay_text("# only\n\n", 8, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.comments, 2);
	assert_int_equal(outlen, 0);
	free(out);
	/* ... and a replay of nothing is one that read nothing */
	assert_int_equal(replay_check_read(&st, engine_counters(&eng), err, sizeof(err)), -1);
	assert_non_null(strstr(err, "no frame lines"));
}

/* A log candump wrote as -ta replays as its -l form, byte for byte. */
static void test_absolute_time_form(void **state)
{
	static char ta[LOG_MAX];
	struct bkd_replay_stats st_l, st_ta;
	char err[256], *out_l = NULL, *out_ta = NULL;
	size_t len_l = 0, len_ta = 0, n = 0;

	(void)state;
	add_samples(0, 300);
	for (const char *p = logbuf; *p; p = strchr(p, '\n') + 1) {
		struct bkd_candump_line l;
		char line[BKD_CANDUMP_LINE_MAX];

		snprintf(line, sizeof(line), "%.*s", (int)(strchr(p, '\n') - p), p);
		assert_int_equal(candump_parse_line(line, &l, err, sizeof(err)), BKD_CANDUMP_FRAME);
		n += (size_t)snprintf(ta + n, sizeof(ta) - n, " (%010llu.%06llu)  %s  %08X   [%u] ",
				      (unsigned long long)(l.sf.t_us / 1000000u),
				      (unsigned long long)(l.sf.t_us % 1000000u), l.ifname,
				      (unsigned)l.sf.f.id, l.sf.f.len);
		for (unsigned i = 0; i < l.sf.f.len; i++)
			n += (size_t)snprintf(ta + n, sizeof(ta) - n, " %02X", l.sf.f.data[i]);
		n += (size_t)snprintf(ta + n, sizeof(ta) - n, "\n");
		assert_true(n < sizeof(ta));
	}
	assert_int_equal(replay_text(logbuf, loglen, &out_l, &len_l, &st_l, err, sizeof(err)), 0);
	if (replay_text(ta, n, &out_ta, &len_ta, &st_ta, err, sizeof(err)))
		fail_msg("%s", err);
	assert_int_equal(st_ta.bad_lines, 0);
	assert_int_equal(st_ta.frames_in, 900);
	assert_int_equal(replay_check_read(&st_ta, engine_counters(&eng), err, sizeof(err)), 0);
	assert_true(len_l > 0 && len_l == len_ta);
	assert_memory_equal(out_l, out_ta, len_l);
	free(out_l);
	free(out_ta);
}

/* Every line refused, or no frame accepted: the replay read nothing. */
static void test_nothing_read(void **state)
{
	static const char rel[] = "(000.000000)  vcan7  18FF1081   [2]  11 22\n"
				  "(000.000700)  vcan7  18FF1182   [2]  11 22\n";
	static const char other[] = "(1765584000.000000) vcan7 123#00\n"
				    "(1765584000.001000) vcan7 124#00\n";
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;

	(void)state;
	assert_int_equal(replay_text(rel, sizeof(rel) - 1, &out, &outlen, &st, err, sizeof(err)), 0);
	free(out);
	assert_int_equal(st.bad_lines, 2);
	assert_int_equal(replay_check_read(&st, engine_counters(&eng), err, sizeof(err)), -1);
	assert_non_null(strstr(err, "no line of the log could be read; line 1: "));
	assert_non_null(strstr(err, "record with candump -l or candump -ta"));

	assert_int_equal(replay_text(other, sizeof(other) - 1, &out, &outlen, &st, err, sizeof(err)), 0);
	free(out);
	assert_int_equal(st.frames_in, 2);
	assert_int_equal(replay_check_read(&st, engine_counters(&eng), err, sizeof(err)), -1);
	assert_non_null(strstr(err, "accepted none of the log's 2 frames"));
}

/* A gap of a day between two frames does not run 17 million ticks. */
static void test_long_gap(void **state)
{
	struct bkd_replay_stats st;
	char err[256], *out = NULL;
	size_t outlen = 0;
	char line[BKD_CANDUMP_LINE_MAX];
	struct bkd_stamped_frame sf;
	struct bkd_cylinder_msg v = { .stroke = 1.0 };

	(void)state;
	add_samples(0, 10);
	frames_encode_cylinder(BKD_MSG_BOOM_CYLINDER, &v, &sf.f);
	sf.t_us = T0 + 86400ull * 1000000u;
	candump_format_line(&sf, "vcan7", line, sizeof(line));
	add_line(line);
	assert_int_equal(replay_text(logbuf, loglen, &out, &outlen, &st, err, sizeof(err)), 0);
	assert_int_equal(st.gaps, 1);
	assert_true(st.ticks < 20);
	free(out);
}

/* Replay into a FILE on fd; returns replay_run's result. */
static int replay_to_fd(int fd, char *err, size_t errlen)
{
	struct bkd_replay_stats st;
	char engerr[BKD_ERR_MAX];
	FILE *in, *o;
	int rc;

	assert_int_equal(engine_init(&eng, &cfg, engerr, sizeof(engerr)), 0);
	in = fmemopen(logbuf, loglen, "r");
	o = fdopen(fd, "w");
	assert_non_null(in);
	assert_non_null(o);
	rc = replay_run(&eng, in, o, &st, err, errlen);
	fclose(in);
	fclose(o);
	return rc;
}

/* The reader of our stdout went away (a pipe into head): an error with
 * the reason, not a crash or a silent success. */
static void test_closed_output(void **state)
{
	char err[256] = "";
	int p[2];

	(void)state;
	add_samples(0, 2000); /* far more output than a pipe buffer */
	assert_int_equal(pipe(p), 0);
	close(p[0]);
	assert_int_equal(replay_to_fd(p[1], err, sizeof(err)), -1);
	assert_non_null(strstr(err, strerror(EPIPE)));
}

/* A full disk: ENOSPC, reported. */
static void test_full_disk(void **state)
{
	char err[256] = "";
	FILE *full = fopen("/dev/full", "w");

	(void)state;
	if (!full)
		fail_msg("/dev/full: %s", strerror(errno));
	add_samples(0, 100);
	assert_int_equal(replay_to_fd(dup(fileno(full)), err, sizeof(err)), -1);
	fclose(full);
	assert_non_null(strstr(err, strerror(ENOSPC)));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_good_lines, setup),
		cmocka_unit_test_setup(test_byte_identical_runs, setup),
		cmocka_unit_test_setup(test_corrupt_lines_skipped, setup),
		cmocka_unit_test_setup(test_backwards_frame_skipped, setup),
		cmocka_unit_test_setup(test_judge_stamp, setup),
		cmocka_unit_test_setup(test_lone_jump_ahead_skipped, setup),
		cmocka_unit_test_setup(test_clock_step_back_restarts, setup),
		cmocka_unit_test_setup(test_lone_stamp_0_8_s_ahead_skipped, setup),
		cmocka_unit_test_setup(test_lone_stamp_5_s_ahead_skipped, setup),
		cmocka_unit_test_setup(test_step_forward_confirmed, setup),
		cmocka_unit_test_setup(test_step_back_0_8_s_confirmed, setup),
		cmocka_unit_test_setup(test_nul_is_one_corrupt_line, setup),
		cmocka_unit_test_setup(test_empty_input, setup),
		cmocka_unit_test_setup(test_absolute_time_form, setup),
		cmocka_unit_test_setup(test_nothing_read, setup),
		cmocka_unit_test_setup(test_long_gap, setup),
		cmocka_unit_test_setup(test_closed_output, setup),
		cmocka_unit_test_setup(test_full_disk, setup),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
