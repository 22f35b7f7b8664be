/* SPDX-License-Identifier: MIT */
/*
 * bench_tracker.c - time per tracker step, and heap calls per step.
 *
 *   bench_tracker [STEPS]      (default 200000 per case, at least 100000)
 *
 * Cases, each on samples generated before timing (support_trace.c, the
 * reference machine, 0.2 mm noise, 0.1 mm quantisation, 200 Hz):
 *   alg1            Algorithm 1 on a dig cycle
 *   alg2+3          Algorithms 2+3 on the dig cycle (never singular)
 *   alg2+3 singular Algorithms 2+3 on a bucket-toggle approach, only the
 *                   steps where Algorithm 3 deforms the reference
 *   undistorted     the same steps with the undistorted output stage
 *   reseed          exact assembly (tracker_reset() before every step)
 *   dgesvd 8x8      LAPACKE_dgesvd_work alone ('A','A'), what the tracker
 *                   called for sigma, u, v before smallest_sv()
 *   smallest_sv 8x8 smallest_sv() alone (dsyevr on J^T J, u = J v / sigma),
 *                   the fallback of the tracker's certified warm route
 *                   (smallest_sv_warm(): bench_linalg times that one)
 * Each step is timed with CLOCK_MONOTONIC; median, 99th percentile and
 * maximum are printed in microseconds. Pin it to one core (tools/bench.sh
 * does). A bench, not a test: it prints figures and never judges them.
 *
 *   bench_tracker --ir [STEPS]  (default 4000 per case)
 *
 * The same cases, untimed, for `valgrind --tool=callgrind`: each step is
 * made through a wrapper named after its case (ir_alg1, ir_alg23 on the
 * dig cycle; ir_alg23_singular and ir_alg23_other, ir_undistorted and
 * ir_undistorted_other on the toggle approach; ir_reseed; the same cases
 * on the reference backhoe, ir_backhoe_*), so the wrapper's
 * inclusive instruction count over the step count printed here is the
 * instructions per step. Instruction counts repeat exactly on a shared
 * machine where times do not. The tracker is deterministic, so a first
 * untimed pass over the toggle trace finds which steps Algorithm 3 deforms
 * and a second pass from the same start routes exactly those through the
 * singular wrapper (tools/bench.sh runs this).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lapacke.h>

#include "bucketd/assembly.h"
#include "bucketd/config.h"
#include "bucketd/machine.h"
#include "bucketd/smallest_sv.h"
#include "bucketd/tracker.h"
#include "support_heap.h"
#include "support_trace.h"

#define RATE_HZ 200.0

struct samples {
	size_t n;
	double (*dv)[3];
};

static int64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* CPU time of this thread: what the steps cost when the machine is shared
 * and the wall clock also counts other jobs' time slices. */
static int64_t cpu_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;

	return (x > y) - (x < y);
}

static int gen(const struct bkd_linkage *m, const struct trace_key *k, size_t nk,
	       double t_end, uint64_t seed, struct samples *s)
{
	struct trace_rng r;
	size_t n = (size_t)(t_end * RATE_HZ);

	s->dv = malloc(n * sizeof(*s->dv));
	if (!s->dv)
		return -1;
	trace_rng_seed(&r, seed);
	for (size_t i = 0; i < n; i++) {
		struct trace_sample ts;

		if (trace_sample_at(m, k, nk, i / RATE_HZ, 0.0002, 0.0001, &r, &ts))
			return -1;
		memcpy(s->dv[i], ts.dv, sizeof(ts.dv));
	}
	s->n = n;
	return 0;
}

/* The engine asks for sigma on status ticks only (tracker_need_sigma()):
 * step i is one of them as tick i would be. */
static bool status_tick(const struct bkd_config *cfg, size_t i)
{
	return i % (size_t)config_decimation(cfg->rate_hz, cfg->status_rate_hz) == 0;
}

/*
 * Step the samples round and round until `want` steps are timed; with
 * only_flag, only steps whose estimate has that flag count. reset: call
 * tracker_reset() before each step (outside the timing).
 */
static void bench(const char *name, const struct bkd_config *cfg, const struct samples *s,
		  size_t want, uint32_t only_flag, int reset, int64_t *ns)
{
	struct bkd_tracker t;
	char err[BKD_ERR_MAX];
	size_t got = 0, steps = 0;
	long calls;
	double allsteps = 0, svd;
	int64_t cpu0, cpu1, wall_sum = 0;

	if (tracker_init(&t, cfg, err, sizeof(err))) {
		fprintf(stderr, "bench_tracker: %s\n", err);
		exit(1);
	}
	heap_count_begin();
	cpu0 = cpu_ns();
	while (got < want && steps < want * 50) {
		for (size_t i = 0; i < s->n && got < want; i++) {
			struct bkd_estimate e;
			int64_t t0, t1;

			if (reset)
				tracker_reset(&t);
			tracker_need_sigma(&t, status_tick(cfg, steps));
			t0 = now_ns();
			tracker_step(&t, s->dv[i], &e);
			t1 = now_ns();
			steps++;
			wall_sum += t1 - t0;
			if (only_flag && !(e.flags & only_flag))
				continue;
			ns[got++] = t1 - t0;
		}
	}
	cpu1 = cpu_ns();
	calls = heap_count_end();
	allsteps = (double)steps;
	if (got == 0) {
		printf("%-18s no steps with the flag\n", name);
		return;
	}
	qsort(ns, got, sizeof(*ns), cmp_i64);
	/* cpu: thread CPU time of the whole loop per step (every step, the
	 * clock calls included), scaled by the timed share of the wall time */
	/* svd: the share of all steps that computed sigma (the others
	 * waited, tracker_need_sigma()); warm: the share of those whose SVD
	 * took the certified warm route (smallest_sv.h), the rest dsyevr */
	svd = (double)(t.sv.counts.warm + t.sv.counts.no_start + t.sv.counts.not_certified +
		       t.sv.counts.not_converged + t.sv.counts.failed);
	printf("%-18s %8zu steps  median %6.2f us  p99 %7.2f us  max %9.2f us  "
	       "cpu %6.2f us/step  heap calls/step %.3g  svd %.1f%%, warm %.1f%%\n", name, got,
	       ns[got / 2] / 1e3, ns[(size_t)(got * 0.99)] / 1e3, ns[got - 1] / 1e3,
	       (cpu1 - cpu0) / allsteps / 1e3, calls / allsteps, 100.0 * svd / allsteps,
	       svd > 0 ? 100.0 * (double)t.sv.counts.warm / svd : 0.0);
	(void)wall_sum;
}

/* One wrapper per case, never inlined, so callgrind counts them apart. */
#define IR_WRAPPER(name)                                                      \
	__attribute__((noinline)) static void name(struct bkd_tracker *t,     \
						   const double dv[3],         \
						   struct bkd_estimate *e)     \
	{                                                                     \
		tracker_step(t, dv, e);                                       \
	}
IR_WRAPPER(ir_alg1)
IR_WRAPPER(ir_alg23)
IR_WRAPPER(ir_alg23_singular)
IR_WRAPPER(ir_alg23_other)
IR_WRAPPER(ir_undistorted)
IR_WRAPPER(ir_undistorted_other)
IR_WRAPPER(ir_reseed)
IR_WRAPPER(ir_backhoe_alg1)
IR_WRAPPER(ir_backhoe_alg23)
IR_WRAPPER(ir_backhoe_alg23_singular)
IR_WRAPPER(ir_backhoe_alg23_other)
IR_WRAPPER(ir_backhoe_undistorted)
IR_WRAPPER(ir_backhoe_undistorted_other)
IR_WRAPPER(ir_backhoe_reseed)

typedef void (*ir_fn)(struct bkd_tracker *, const double[3], struct bkd_estimate *);

/*
 * want steps of the samples (round and round): through `fn`, or, with
 * `sing`, through `sing` for the steps a first identical pass flagged
 * SINGULAR and through `fn` for the others.
 */
static void ir_case(const char *name, const struct bkd_config *cfg, const struct samples *s,
		    size_t want, int reset, ir_fn fn, ir_fn sing)
{
	static struct bkd_tracker t;
	char err[BKD_ERR_MAX];
	unsigned char *flagged = calloc(want, 1);
	size_t n_sing = 0;

	if (!flagged || tracker_init(&t, cfg, err, sizeof(err))) {
		fprintf(stderr, "bench_tracker: %s\n", flagged ? err : "out of memory");
		exit(1);
	}
	if (sing) {
		for (size_t i = 0; i < want; i++) {
			struct bkd_estimate e;

			tracker_need_sigma(&t, status_tick(cfg, i));
			tracker_step(&t, s->dv[i % s->n], &e);
			flagged[i] = !!(e.flags & BKD_EST_SINGULAR);
		}
		if (tracker_init(&t, cfg, err, sizeof(err)))
			exit(1);
	}
	for (size_t i = 0; i < want; i++) {
		struct bkd_estimate e;

		if (reset)
			tracker_reset(&t);
		tracker_need_sigma(&t, status_tick(cfg, i));
		if (flagged[i]) {
			sing(&t, s->dv[i % s->n], &e);
			n_sing++;
		} else {
			fn(&t, s->dv[i % s->n], &e);
		}
	}
	if (sing)
		printf("%-28s %8zu steps (singular wrapper), %zu (other wrapper)\n", name,
		       n_sing, want - n_sing);
	else
		printf("%-28s %8zu steps\n", name, want);
	free(flagged);
}

/* One machine's wrappers, one per case. */
struct ir_set {
	const char *prefix; /* "ir_" or "ir_backhoe_" */
	ir_fn alg1, alg23, alg23_other, alg23_singular, und_other, und, reseed;
};

/* Every case of one machine: Algorithm 1 and Algorithms 2+3 on the dig
 * cycle sd, Algorithms 2+3 and the undistorted stage on the toggle
 * approach st, the re-seed on sd. */
static void ir_cases(const struct ir_set *w, struct bkd_config cfg, const struct samples *sd,
		     const struct samples *st, size_t want)
{
	char name[64];

	cfg.algorithm = BKD_ALG_NEWTON;
	cfg.output = BKD_OUTPUT_DEFORMED;
	snprintf(name, sizeof(name), "%salg1", w->prefix);
	ir_case(name, &cfg, sd, want, 0, w->alg1, NULL);
	cfg.algorithm = BKD_ALG_ROBUST;
	snprintf(name, sizeof(name), "%salg23", w->prefix);
	ir_case(name, &cfg, sd, want, 0, w->alg23, NULL);
	snprintf(name, sizeof(name), "%salg23_singular", w->prefix);
	ir_case(name, &cfg, st, want, 0, w->alg23_other, w->alg23_singular);
	cfg.output = BKD_OUTPUT_UNDISTORTED;
	snprintf(name, sizeof(name), "%sundistorted", w->prefix);
	ir_case(name, &cfg, st, want, 0, w->und_other, w->und);
	cfg.output = BKD_OUTPUT_DEFORMED;
	snprintf(name, sizeof(name), "%sreseed", w->prefix);
	ir_case(name, &cfg, sd, want, 1, w->reseed, NULL);
}

/*
 * The toggle approach of test_tracker.c from pose q: 3 s to within 5e-4
 * rad of the bucket toggle tg (on side, the side of tg where the pose
 * assembles), held 0.5 s, 3 s back, 1.5 s still; 200 Hz samples, seed 2.
 */
static int toggle_samples(const struct bkd_linkage *m, const double q[3], double tg, int side,
			  struct samples *st)
{
	struct trace_key tog[5];

	tog[0].t = 0.0;
	memcpy(tog[0].q, q, sizeof(tog[0].q));
	tog[1] = tog[0];
	tog[1].t = 3.0;
	tog[1].q[2] = linkage_wrap(tg + side * 5e-4);
	tog[2] = tog[1];
	tog[2].t = 3.5;
	tog[3] = tog[0];
	tog[3].t = 6.5;
	tog[4] = tog[0];
	tog[4].t = 8.0;
	return gen(m, tog, 5, 8.0, 2, st);
}

/* Does the bucket angle b assemble at boom and stick, its cylinder within
 * its stroke? (1 yes, 0 no pose, -1 a pose out of stroke) */
static int bucket_pose(const struct bkd_linkage *m, double boom, double stick, double b)
{
	double dv[3];

	if (assembly_inverse(m, boom, stick, b, dv, NULL))
		return 0;
	return dv[2] >= m->dv_min[2] && dv[2] <= m->dv_max[2] ? 1 : -1;
}

/*
 * A bucket toggle of any front, from the geometry: from pose q the bucket
 * angle walks away (each way, in 0.5 degree steps, less than half a turn)
 * while the pose assembles within the strokes; where it stops being a
 * pose at all (the dead point, not a stroke end), bisection to 1e-12 rad
 * finds the edge. tg: the edge, side: the side of it where the pose
 * assembles. -1 when neither way reaches one.
 */
static int toggle_by_walk(const struct bkd_linkage *m, const double q[3], double *tg, int *side)
{
	const double step = 0.5 * 3.14159265358979323846 / 180.0;

	for (int dir = 1; dir >= -1; dir -= 2) {
		double in = q[2], out;
		int k, got = 1;

		for (k = 1; k < 360 && got == 1; k++) {
			out = linkage_wrap(q[2] + dir * k * step);
			got = bucket_pose(m, q[0], q[1], out);
			if (got == 1)
				in = out;
		}
		if (got != 0)
			continue;
		while (fabs(linkage_wrap(out - in)) > 1e-12) {
			double mid = linkage_wrap(in + 0.5 * linkage_wrap(out - in));

			if (bucket_pose(m, q[0], q[1], mid) == 1)
				in = mid;
			else
				out = mid;
		}
		*tg = in;
		*side = -dir;
		return 0;
	}
	return -1;
}

/* The backhoe (etc/reference-backhoe.ini) on the shovel's cases: the dig
 * cycle of the same stroke fractions, and the toggle approach from the
 * same strokes to its bucket's dead point (toggle_by_walk()). */
static int backhoe_ir(size_t want)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct trace_key dig[16];
	struct samples sd, st;
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tg;
	char err[BKD_ERR_MAX];
	size_t nd;
	int side;

	if (config_load("etc/reference-backhoe.ini", &cfg, err, sizeof(err)) ||
	    machine_from_config(&cfg, &m, err, sizeof(err))) {
		fprintf(stderr, "bench_tracker: %s\n", err);
		return 1;
	}
	cfg.rate_hz = RATE_HZ;
	nd = trace_dig_cycle(&m, dig, 16);
	if (nd < 2 || trace_pose_at_strokes(&m, f, q) || toggle_by_walk(&m, q, &tg, &side) ||
	    gen(&m, dig, nd, dig[nd - 1].t, 1, &sd) || toggle_samples(&m, q, tg, side, &st)) {
		fprintf(stderr, "bench_tracker: backhoe trace generation failed\n");
		return 1;
	}
	ir_cases(&(const struct ir_set){ "ir_backhoe_", ir_backhoe_alg1, ir_backhoe_alg23,
					 ir_backhoe_alg23_other, ir_backhoe_alg23_singular,
					 ir_backhoe_undistorted_other, ir_backhoe_undistorted,
					 ir_backhoe_reseed },
		 cfg, &sd, &st, want);
	free(sd.dv);
	free(st.dv);
	return 0;
}

int main(int argc, char **argv)
{
	int ir = argc > 1 && !strcmp(argv[1], "--ir");
	size_t want = argc > 1 + ir ? (size_t)strtoul(argv[1 + ir], NULL, 10) : ir ? 4000 : 200000;
	struct bkd_config cfg;
	struct bkd_linkage m;
	struct trace_key dig[16];
	struct samples sd, st;
	size_t nd;
	double q[3], tg, dv[3];
	const double f[3] = { 0.5, 0.25, 0.5 };
	char err[BKD_ERR_MAX];
	int64_t *ns;
	int side = 0;

	if (want < 100000 && !ir)
		want = 100000;
	config_defaults(&cfg);
	cfg.rate_hz = RATE_HZ;
	if (machine_from_config(&cfg, &m, err, sizeof(err))) {
		fprintf(stderr, "bench_tracker: %s\n", err);
		return 1;
	}
	nd = trace_dig_cycle(&m, dig, 16);
	/* the toggle approach of test_tracker.c, found from the geometry */
	if (trace_pose_at_strokes(&m, f, q) || trace_bucket_toggle(&m, q[0], q[1], &tg))
		return 1;
	for (int s = -1; s <= 1 && !side; s += 2)
		if (assembly_inverse(&m, q[0], q[1], tg + s * 1e-4, dv, NULL) == 0)
			side = s;
	if (gen(&m, dig, nd, dig[nd - 1].t, 1, &sd) || toggle_samples(&m, q, tg, side, &st)) {
		fprintf(stderr, "bench_tracker: trace generation failed\n");
		return 1;
	}
	if (ir) {
		printf("tracker step under callgrind: inclusive Ir of each ir_* wrapper / steps\n");
		ir_cases(&(const struct ir_set){ "ir_", ir_alg1, ir_alg23, ir_alg23_other,
						 ir_alg23_singular, ir_undistorted_other,
						 ir_undistorted, ir_reseed },
			 cfg, &sd, &st, want);
		free(sd.dv);
		free(st.dv);
		return backhoe_ir(want);
	}
	ns = malloc(want * sizeof(*ns));
	if (!ns)
		return 1;

	printf("tracker step, reference machine, %zu timed steps per case\n", want);
	cfg.algorithm = BKD_ALG_NEWTON;
	cfg.output = BKD_OUTPUT_DEFORMED;
	bench("alg1", &cfg, &sd, want, 0, 0, ns);
	cfg.algorithm = BKD_ALG_ROBUST;
	bench("alg2+3", &cfg, &sd, want, 0, 0, ns);
	bench("alg2+3 singular", &cfg, &st, want, BKD_EST_SINGULAR, 0, ns);
	cfg.output = BKD_OUTPUT_UNDISTORTED;
	bench("undistorted", &cfg, &st, want, BKD_EST_SINGULAR, 0, ns);
	bench("undistorted all", &cfg, &st, want, 0, 0, ns);
	bench("reseed", &cfg, &sd, want, 0, 1, ns);
	{
		double j[64], a[64], sv[8], u[64], vt[64], work[1024];

		linkage_jacobian(&m.nominal, m.theta_pin, j);
		for (size_t i = 0; i < want; i++) {
			int64_t t0;

			memcpy(a, j, sizeof(a));
			t0 = now_ns();
			LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'A', 'A', 8, 8, a, 8, sv, u, 8, vt,
					    8, work, 1024);
			ns[i] = now_ns() - t0;
		}
		qsort(ns, want, sizeof(*ns), cmp_i64);
		printf("%-18s %8zu calls  median %6.2f us  p99 %6.2f us\n", "dgesvd 8x8", want,
		       ns[want / 2] / 1e3, ns[(size_t)(want * 0.99)] / 1e3);
	}
	{
		/* what the tracker calls instead: the smallest eigenpair of
		 * J^T J, u = J v / sigma (smallest_sv.h) */
		static struct bkd_smallest_sv sv;
		double j[64], sigma, u[8], v[8];

		if (smallest_sv_init(&sv, err, sizeof(err))) {
			fprintf(stderr, "bench_tracker: %s\n", err);
			return 1;
		}
		linkage_jacobian(&m.nominal, m.theta_pin, j);
		for (size_t i = 0; i < want; i++) {
			int64_t t0 = now_ns();

			smallest_sv(&sv, j, true, &sigma, u, v);
			ns[i] = now_ns() - t0;
		}
		qsort(ns, want, sizeof(*ns), cmp_i64);
		printf("%-18s %8zu calls  median %6.2f us  p99 %6.2f us\n", "smallest_sv 8x8",
		       want, ns[want / 2] / 1e3, ns[(size_t)(want * 0.99)] / 1e3);
	}
	free(ns);
	free(sd.dv);
	free(st.dv);
	return 0;
}
