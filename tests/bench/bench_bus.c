/* SPDX-License-Identifier: MIT */
/*
 * bench_bus.c - cost of the bus layer per operation: candump line parse
 * and format, frame decode, describe and encode, and the engine's frame
 * intake and tick (the tick includes one tracker step). Figures only.
 *
 *   build/bench/bench_bus [N]     N operations of each kind (default 1e6)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bucketd/candump.h"
#include "bucketd/engine.h"
#include "bucketd/frames.h"

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void report(const char *what, double seconds, long n)
{
	printf("  %-34s %9.1f ns/op  %12.0f ops/s\n", what, seconds / (double)n * 1e9,
	       (double)n / seconds);
}

/* Keep results alive so the compiler cannot drop the work. */
static volatile unsigned sink;

int main(int argc, char **argv)
{
	long n = argc > 1 ? atol(argv[1]) : 1000000;
	static const char *line = "(1700000000.123456) can0 18FF1081#A086010000000000";
	struct bkd_candump_line l;
	struct bkd_decoded d;
	struct bkd_frame f;
	char buf[512];
	double t;
	struct bkd_angles_msg a = { 0.66, -1.13, -0.31, { .valid = true, .counter = 3 } };
	static struct bkd_engine e;
	struct bkd_config cfg;
	char err[BKD_ERR_MAX];

	if (n < 1)
		n = 1;
	printf("== bus layer (%ld operations each)\n", n);

	t = now_s();
	for (long i = 0; i < n; i++)
		sink += (unsigned)candump_parse_line(line, &l, err, sizeof(err));
	report("candump_parse_line", now_s() - t, n);

	t = now_s();
	for (long i = 0; i < n; i++) {
		l.sf.t_us += 5000;
		sink += (unsigned)candump_format_line(&l.sf, "can0", buf, sizeof(buf));
	}
	report("candump_format_line", now_s() - t, n);

	f = l.sf.f;
	t = now_s();
	for (long i = 0; i < n; i++) {
		f.data[0] = (unsigned char)i;
		sink += (unsigned)frames_decode(&f, &d, err, sizeof(err));
	}
	report("frames_decode (BoomCylinder)", now_s() - t, n);

	t = now_s();
	for (long i = 0; i < n; i++) {
		a.bits.counter = (unsigned char)i;
		sink += (unsigned)frames_encode_angles(&a, 0xB0, &f);
	}
	report("frames_encode_angles", now_s() - t, n);

	t = now_s();
	for (long i = 0; i < n; i++) {
		f.data[0] = (unsigned char)i;
		sink += (unsigned)frames_describe(&f, buf, sizeof(buf));
	}
	report("frames_describe (BucketAngles)", now_s() - t, n);

	config_defaults(&cfg);
	if (engine_init(&e, &cfg, err, sizeof(err)) != 0) {
		fprintf(stderr, "bench_bus: engine_init: %s\n", err);
		return 1;
	}
	{
		/* three cylinders at the pin pose, one tick after each set */
		static const double stroke[3] = { 1.2613, 1.5062, 1.2094 };
		struct bkd_stamped_frame sf[3];
		struct bkd_frame out[BKD_ENGINE_MAX_OUT];
		uint64_t k = engine_tick_index_at_or_after(&e, 1700000000000000ull);
		long ticks = n / 10 > 0 ? n / 10 : 1;
		double t_frames = 0.0, t_ticks = 0.0;

		for (int c = 0; c < 3; c++) {
			struct bkd_cylinder_msg v = { stroke[c], 0 };

			frames_encode_cylinder(frames_cylinder_msg((enum bkd_cyl)c), &v, &sf[c].f);
		}
		for (long i = 0; i < ticks; i++, k++) {
			double t0 = now_s(), t1;

			for (int c = 0; c < 3; c++) {
				sf[c].t_us = engine_tick_time(&e, k) - 1000;
				engine_on_frame(&e, &sf[c]);
			}
			t1 = now_s();
			sink += (unsigned)engine_on_tick(&e, k, out);
			t_ticks += now_s() - t1;
			t_frames += t1 - t0;
		}
		report("engine_on_frame", t_frames, ticks * 3);
		report("engine_on_tick (tracker step incl.)", t_ticks, ticks);
	}
	return 0;
}
