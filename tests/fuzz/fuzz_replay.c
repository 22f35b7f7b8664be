// SPDX-License-Identifier: MIT
/*
 * fuzz_replay.c - a whole candump -l file through replay_run(): the line
 * framing (NUL bytes, long lines, no final newline), the stamp rule across
 * lines (replay.h: outliers, steps back, lone lines out of order) and the
 * tick scheduling behind it, with the real engine.
 *
 * Properties: no sanitizer report; every line of the input is counted
 * once (a NUL does not split a line); every output line parses back as a
 * frame, and their number is frames_out; outputs of one stamp (one tick)
 * pass fuzz_check_output_values() (Valid=0 zeroed, one Valid per tick);
 * ticks give outputs; output stamps go back no more often than the clock
 * stepped back (a lone stamp is a corrupt line, never a step); the same
 * input gives the same output, byte for byte.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/candump.h"
#include "bucketd/config.h"
#include "bucketd/engine.h"
#include "bucketd/replay.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct bkd_engine engine;

static char *run(const uint8_t *data, size_t size, size_t *outlen, struct bkd_replay_stats *st)
{
	struct bkd_config cfg;
	char err[BKD_ERR_MAX], *out = NULL;
	FILE *in, *o;

	config_defaults(&cfg);
	cfg.calibrated = true;
	if (engine_init(&engine, &cfg, err, sizeof(err)) != 0)
		FUZZ_FAIL("engine_init: %s", err);
	in = fmemopen((void *)data, size, "r");
	o = open_memstream(&out, outlen);
	FUZZ_CHECK(in && o, "fmemopen/open_memstream");
	FUZZ_CHECK(replay_run(&engine, in, o, st, err, sizeof(err)) == 0, "replay_run: %s", err);
	fclose(in);
	fclose(o);
	return out;
}

/* Decode one output line's frame, or fail. */
static void parse_out(const char *line, struct bkd_candump_line *cl)
{
	char why[128];

	FUZZ_CHECK(candump_parse_line(line, cl, why, sizeof(why)) == BKD_CANDUMP_FRAME,
		   "output line does not parse: %s: %s", why, line);
}

/* Does frame id start a new tick after the n frames f of this stamp?
 * A tick writes its positions, then TrackerStatus, TrackerCounters and BusHealth: a
 * message again, or a position after the status, is the next tick (the
 * grid restarted at the same time after a step back). */
static bool starts_tick(const struct bkd_frame *f, size_t n, const struct bkd_frame *next)
{
	enum bkd_msg m = frames_lookup(next->id, next->extended);
	bool position = m == BKD_MSG_BUCKET_ANGLES || m == BKD_MSG_BUCKET_TIP ||
			m == BKD_MSG_BUCKET_TIP_3D;

	for (size_t i = 0; i < n; i++) {
		enum bkd_msg mi = frames_lookup(f[i].id, f[i].extended);

		if (f[i].id == next->id ||
		    (position && (mi == BKD_MSG_TRACKER_STATUS || mi == BKD_MSG_TRACKER_COUNTERS)))
			return true;
	}
	return false;
}

static void check_tick(uint64_t t, const struct bkd_frame *f, size_t n)
{
	bool status;

	(void)fuzz_check_output_values(engine_tick_index_at_or_after(&engine, t), f, n, &status);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct bkd_replay_stats st, st2;
	size_t outlen = 0, outlen2 = 0, lines = 0, frames = 0;
	char *out, *out2, *p;
	struct bkd_frame tick[BKD_ENGINE_MAX_OUT];
	size_t ntick = 0, back = 0;
	uint64_t tick_t = 0;

	if (size > 1 << 16)
		return 0;
	out = run(data, size, &outlen, &st);
	for (size_t i = 0; i < size; i++)
		lines += data[i] == '\n';
	if (size && data[size - 1] != '\n')
		lines++;
	FUZZ_CHECK(st.lines == lines, "%llu lines counted, %zu in the input",
		   (unsigned long long)st.lines, lines);

	/* Output: one frame per line; the frames of one stamp are a tick's.
	 * The engine's state at each tick is gone by now, so the sample-age
	 * rule is fuzz_sched's; the value rules hold per tick. */
	for (p = out; p && p < out + outlen;) {
		char *nl = memchr(p, '\n', (size_t)(out + outlen - p));
		struct bkd_candump_line cl;

		FUZZ_CHECK(nl, "output without a final newline");
		*nl = '\0';
		parse_out(p, &cl);
		frames++;
		back += frames > 1 && cl.sf.t_us < tick_t;
		if (ntick && (cl.sf.t_us != tick_t || starts_tick(tick, ntick, &cl.sf.f))) {
			check_tick(tick_t, tick, ntick);
			ntick = 0;
		}
		FUZZ_CHECK(ntick < BKD_ENGINE_MAX_OUT, "more than %d frames at one stamp",
			   BKD_ENGINE_MAX_OUT);
		tick[ntick++] = cl.sf.f;
		tick_t = cl.sf.t_us;
		p = nl + 1;
		*nl = '\n';
	}
	if (ntick)
		check_tick(tick_t, tick, ntick);
	FUZZ_CHECK(frames == st.frames_out, "%zu output lines, frames_out %llu", frames,
		   (unsigned long long)st.frames_out);
	FUZZ_CHECK(back <= st.steps, "output stamps went back %zu times, %llu clock steps", back,
		   (unsigned long long)st.steps);

	/* An accepted configuration emits outputs: status_every consecutive
	 * ticks (no step or gap between) hold a status tick. */
	FUZZ_CHECK(st.ticks < engine.status_every || st.steps || st.gaps || st.frames_out > 0,
		   "%llu ticks and no output", (unsigned long long)st.ticks);

	out2 = run(data, size, &outlen2, &st2);
	FUZZ_CHECK(outlen == outlen2 && (outlen == 0 || memcmp(out, out2, outlen) == 0),
		   "two replays of the same input differ");
	free(out);
	free(out2);
	return 0;
}
