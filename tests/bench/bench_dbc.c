/* SPDX-License-Identifier: MIT */
/*
 * bench_dbc.c - what reading a DBC costs (issue 26): dbc_load() of FILE,
 * RUNS times (default 20), and the memory a load holds.
 *
 *   bench_dbc FILE [RUNS]
 *
 * Prints the file's size, its messages and signals, the median and
 * slowest load (text read, parsed, freed), the peak the load holds (the
 * text and the tables as they grew), and what a mapping keeps after it
 * (the [inputs] copies in struct bkd_config). A bench, not a test: it
 * prints figures and never judges them (make bench, tools/bench.sh).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bucketd/config.h"
#include "bucketd/dbcfile.h"

#define RUNS_MAX 1000

static double now(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
	static double t[RUNS_MAX];
	struct bkd_dbc db = { .msg = NULL };
	char err[BKD_ERR_MAX];
	int runs = argc > 2 ? atoi(argv[2]) : 20;
	long size;
	FILE *f;

	if (argc < 2 || runs < 1 || runs > RUNS_MAX) {
		fprintf(stderr, "usage: bench_dbc FILE [RUNS 1..%d]\n", RUNS_MAX);
		return 2;
	}
	f = fopen(argv[1], "rb");
	if (!f || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0) {
		perror(argv[1]);
		return 1;
	}
	fclose(f);
	for (int i = 0; i < runs; i++) {
		double t0 = now();

		if (dbc_load(argv[1], &db, err, sizeof(err)) != 0) {
			fprintf(stderr, "bench_dbc: %s\n", err);
			return 1;
		}
		t[i] = now() - t0;
		if (i + 1 < runs)
			dbc_free(&db);
	}
	qsort(t, (size_t)runs, sizeof(t[0]), cmp);
	printf("%s: %ld bytes, %zu messages, %zu signals\n", argv[1], size, db.n_msg, db.n_sig);
	printf("  load (read + parse): median %.2f ms, slowest %.2f ms of %d\n", 1e3 * t[runs / 2],
	       1e3 * t[runs - 1], runs);
	printf("  held while loading: text %ld B + tables %zu B (%zu x %zu B messages, "
	       "%zu x %zu B signals)\n", size + 1,
	       db.cap_msg * sizeof(db.msg[0]) + db.cap_sig * sizeof(db.sig[0]), db.cap_msg,
	       sizeof(db.msg[0]), db.cap_sig, sizeof(db.sig[0]));
	printf("  kept by a mapping after the load: %zu B (struct bkd_inputs, whatever the "
	       "file)\n", sizeof(struct bkd_inputs));
	dbc_free(&db);
	return 0;
}
