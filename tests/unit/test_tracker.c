/* SPDX-License-Identifier: MIT */
/*
 * test_tracker.c - the tracker on synthetic traces (support_trace.c):
 * Algorithm 1 on a smooth dig cycle; a bucket-toggle approach with noise
 * and quantisation where Algorithm 1 loses the closure and Algorithms 2+3
 * hold; the undistorted output through the singular stretch; a model whose
 * pins are off the truth by up to 5 mm; recovery from bad input; no heap
 * allocation after tracker_init(); determinism.
 *
 * The toggle pose is found from the truth's geometry (z14 parallel to
 * z15), not written down.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/assembly.h"
#include "bucketd/machine.h"
#include "bucketd/tracker.h"
#include "support_heap.h"
#include "support_trace.h"

#define RATE_HZ 200.0
#define NOISE_SD 0.0002 /* m, sensor noise of the toggle traces */
#define QUANT 0.0001    /* m, sensor resolution */

/* ------------------------------------------------------------ traces */

struct trace {
	struct bkd_linkage truth;
	struct trace_key k[16];
	size_t n;
	double t_end;
};

/* The configured machine, or its pins moved by up to pin_err_m. */
static void make_truth(struct trace *tr, double pin_err_m, uint64_t seed)
{
	struct bkd_config cfg;
	struct trace_rng r;
	char err[BKD_ERR_MAX];

	config_defaults(&cfg);
	trace_rng_seed(&r, seed);
	if (pin_err_m > 0.0)
		trace_perturb_pins(&cfg, pin_err_m, &r);
	if (machine_from_config(&cfg, &tr->truth, err, sizeof(err)))
		fail_msg("truth: %s", err);
}

static void dig_cycle(struct trace *tr)
{
	tr->n = trace_dig_cycle(&tr->truth, tr->k, 16);
	assert_true(tr->n >= 4);
	tr->t_end = tr->k[tr->n - 1].t;
}

/*
 * From a mid-stroke pose (boom half out, stick a quarter out), curl the
 * bucket in 3 s to 0.5 mrad short of its toggle on the closure's side, hold
 * 0.5 s, return in 3 s, rest 1.5 s.
 */
static void toggle_approach(struct trace *tr)
{
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tog, dv[3];
	int side = 0;

	assert_int_equal(trace_pose_at_strokes(&tr->truth, f, q), 0);
	assert_int_equal(trace_bucket_toggle(&tr->truth, q[0], q[1], &tog), 0);
	for (int s = -1; s <= 1 && !side; s += 2)
		if (assembly_inverse(&tr->truth, q[0], q[1], tog + s * 1e-4, dv, NULL) == 0)
			side = s;
	assert_int_not_equal(side, 0);
	tr->n = 5;
	tr->k[0].t = 0.0;
	memcpy(tr->k[0].q, q, sizeof(q));
	tr->k[1] = tr->k[0];
	tr->k[1].t = 3.0;
	tr->k[1].q[2] = linkage_wrap(tog + side * 5e-4);
	tr->k[2] = tr->k[1];
	tr->k[2].t = 3.5;
	tr->k[3] = tr->k[0];
	tr->k[3].t = 6.5;
	tr->k[4] = tr->k[0];
	tr->k[4].t = 8.0;
	tr->t_end = 8.0;
}

struct stats {
	int steps;
	int valid, lost, reseeded, no_assembly, out_of_stroke;
	int singular, distorted, unresolved;
	int closure_bad;       /* reference or output outside the closure */
	int nonfinite;         /* any non-finite output */
	double max_err;        /* tooth tip, m, over valid steps */
	double max_err_sing;   /* ... while the truth is singular */
	double max_err_after;  /* ... from 0.5 s after leaving the region */
	double min_sigma;      /* reported sigma, valid steps */
	double t_enter, t_exit;/* the truth's singular region, s (-1: none) */
	struct bkd_sv_counts sv; /* the SVD's routes (smallest_sv_warm()) */
};

static bool out_in_closure(const struct bkd_linkage *m, const struct bkd_estimate *e)
{
	double dv[3];

	return assembly_inverse(m, e->boom_angle, e->stick_angle, e->bucket_angle, dv, NULL) == 0;
}

/* Run the trace through a tracker configured by cfg, at RATE_HZ. */
static void run(const struct bkd_config *cfg, const struct trace *tr, double noise,
		double quant, uint64_t seed, struct stats *st)
{
	struct bkd_tracker t;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	int n = (int)(tr->t_end * RATE_HZ) + 1;

	memset(st, 0, sizeof(*st));
	st->min_sigma = 1e9;
	st->t_enter = st->t_exit = -1.0;
	/* the truth's singular region, from a noise-free pass */
	for (int i = 0; i < n; i++) {
		struct trace_sample s;

		assert_int_equal(trace_sample_at(&tr->truth, tr->k, tr->n, i / RATE_HZ, 0, 0,
						 &r, &s), 0);
		if (s.sigma < cfg->sigma_threshold) {
			if (st->t_enter < 0)
				st->t_enter = i / RATE_HZ;
			st->t_exit = i / RATE_HZ;
		}
	}

	assert_int_equal(tracker_init(&t, cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, seed);
	for (int i = 0; i < n; i++) {
		double time = i / RATE_HZ, e;
		struct trace_sample s;
		struct bkd_estimate est;
		int sign[BKD_LOOP_COUNT];

		assert_int_equal(trace_sample_at(&tr->truth, tr->k, tr->n, time, noise, quant,
						 &r, &s), 0);
		tracker_step(&t, s.dv, &est);
		st->steps++;
		if (!isfinite(est.boom_angle) || !isfinite(est.stick_angle) ||
		    !isfinite(est.bucket_angle) || !isfinite(est.tip_x) || !isfinite(est.tip_y) ||
		    !isfinite(est.sigma) || !isfinite(est.residual) || !isfinite(est.deformation))
			st->nonfinite++;
		st->lost += !!(est.flags & BKD_EST_LOST);
		st->reseeded += !!(est.flags & BKD_EST_RESEEDED);
		st->no_assembly += !!(est.flags & BKD_EST_NO_ASSEMBLY);
		st->out_of_stroke += !!(est.flags & BKD_EST_OUT_OF_STROKE);
		st->singular += !!(est.flags & BKD_EST_SINGULAR);
		st->distorted += !!(est.flags & BKD_EST_DISTORTED);
		st->unresolved += !!(est.flags & BKD_EST_UNRESOLVED);
		if (!(est.flags & BKD_EST_VALID))
			continue;
		st->valid++;
		linkage_closure(&t.ref, t.th, sign);
		for (int l = 0; l < t.model.front.nclosure; l++)
			if (sign[l] != t.model.sign[l])
				st->closure_bad++;
		/* an output on the true geometry must be a pose of the closure */
		if (!(est.flags & BKD_EST_DISTORTED) && !out_in_closure(&t.model, &est))
			st->closure_bad++;
		st->min_sigma = fmin(st->min_sigma, est.sigma);
		e = hypot(est.tip_x - s.tip[0], est.tip_y - s.tip[1]);
		st->max_err = fmax(st->max_err, e);
		if (st->t_enter >= 0 && time >= st->t_enter && time <= st->t_exit)
			st->max_err_sing = fmax(st->max_err_sing, e);
		if (st->t_exit >= 0 && time >= st->t_exit + 0.5)
			st->max_err_after = fmax(st->max_err_after, e);
	}
	st->sv = t.sv.counts;
}

/*
 * The SVD took the certified warm route on every step but the re-seeds
 * (each of which drops the warm start) and at most 1 % of the others, so
 * the speed-up cannot vanish in silence.
 */
static void assert_warm_route(const struct stats *st)
{
	unsigned long other = st->sv.not_certified + st->sv.not_converged + st->sv.failed;

	print_message("  SVD: %lu warm, %lu cold after a re-seed, %lu other fallbacks; "
		      "%.2f Choleskys and %.2f solves per warm answer\n", st->sv.warm,
		      st->sv.no_start, other, (double)st->sv.cholesky / (double)st->sv.warm,
		      (double)st->sv.solves / (double)st->sv.warm);
	assert_true(st->sv.no_start == (unsigned long)st->reseeded);
	assert_true(st->sv.warm + st->sv.no_start + other == (unsigned long)st->steps);
	assert_true(other * 100 <= (unsigned long)st->steps);
}

static void config(struct bkd_config *cfg, enum bkd_algorithm alg, enum bkd_output_mode out)
{
	config_defaults(cfg);
	cfg->rate_hz = RATE_HZ;
	cfg->algorithm = alg;
	cfg->output = out;
}

static void print_stats(const char *what, const struct stats *st)
{
	print_message("%s: max tip error %.4f m (singular stretch %.4f, after %.4f), "
		      "lost %d, reseeded %d, singular %d, distorted %d, unresolved %d, "
		      "min sigma %.4f\n", what, st->max_err, st->max_err_sing,
		      st->max_err_after, st->lost, st->reseeded, st->singular,
		      st->distorted, st->unresolved, st->min_sigma);
}

/* ------------------------------------------------------------ tests */

static void test_newton_dig_cycle(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st;

	(void)state;
	config(&cfg, BKD_ALG_NEWTON, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	dig_cycle(&tr);
	run(&cfg, &tr, 0.0, 0.0, 1, &st);
	print_stats("Algorithm 1, dig cycle, noise-free", &st);
	assert_warm_route(&st);
	assert_int_equal(st.valid, st.steps);
	assert_int_equal(st.reseeded, 1);
	assert_int_equal(st.lost, 0);
	assert_true(st.max_err < 1e-3);
	assert_true(st.t_enter < 0); /* the cycle stays clear of singularities */

	/* more Newton steps per sample: no worse, and a smaller residual */
	{
		struct stats st3;

		cfg.newton_iterations = 3;
		run(&cfg, &tr, 0.0, 0.0, 1, &st3);
		print_stats("Algorithm 1, 3 Newton steps per sample", &st3);
		assert_int_equal(st3.valid, st3.steps);
		assert_true(st3.max_err <= st.max_err + 1e-9);
	}
}

static void test_robust_dig_cycle(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st;

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	dig_cycle(&tr);
	run(&cfg, &tr, 0.0, 0.0, 1, &st);
	print_stats("Algorithms 2+3, dig cycle, noise-free", &st);
	assert_int_equal(st.valid, st.steps);
	assert_int_equal(st.singular, 0);
	assert_int_equal(st.distorted, 0);
	assert_true(st.max_err < 1e-3);
	assert_true(st.min_sigma > 0.3);

	run(&cfg, &tr, NOISE_SD, QUANT, 2, &st);
	print_stats("Algorithms 2+3, dig cycle, noise + quantisation", &st);
	assert_warm_route(&st);
	assert_int_equal(st.valid, st.steps);
	assert_int_equal(st.lost, 0);
	assert_true(st.max_err < 1e-2); /* measured 5 mm: 0.2 mm noise on 10 m of lever */
}

/* Algorithm 1 through the toggle with noise: loses the closure (the
 * tracker flags LOST) or wanders off by decimetres. */
static void test_newton_toggle(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st;

	(void)state;
	config(&cfg, BKD_ALG_NEWTON, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	run(&cfg, &tr, NOISE_SD, QUANT, 3, &st);
	print_stats("Algorithm 1, toggle approach", &st);
	assert_true(st.t_enter > 0);
	assert_true(st.lost > 0 || st.max_err > 0.5);
	/* but it never reports a pose of the other closure, nor NaN */
	assert_int_equal(st.closure_bad, 0);
	assert_int_equal(st.nonfinite, 0);
}

/* Algorithms 2+3 with the paper's (deformed) output through the toggle. */
static void test_robust_toggle(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st;

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_DEFORMED);
	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	run(&cfg, &tr, NOISE_SD, QUANT, 3, &st);
	print_stats("Algorithms 2+3, toggle approach, deformed output", &st);
	assert_warm_route(&st);
	assert_int_equal(st.valid, st.steps);
	assert_int_equal(st.lost, 0);
	assert_int_equal(st.closure_bad, 0);
	assert_int_equal(st.nonfinite, 0);
	assert_true(st.singular > 0);
	assert_true(st.distorted >= st.singular);
	/* sigma held at sigma_t, to within the linearisation */
	assert_true(st.min_sigma >= cfg.sigma_threshold - 0.01);
	/* back to noise level within 0.5 s of leaving the region */
	assert_true(st.max_err_after < 0.01);
}

/*
 * The undistorted output through the same stretch, over four noise
 * draws. Measured on this trace: 4.2 - 5.0 cm against ~48 cm for the
 * deformed output (and 7 - 9 cm for an unsmoothed per-sample solve). The
 * bound asserted is what is reached with a margin, not the 5 cm goal.
 */
static void test_undistorted_toggle(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st, def;
	double worst = 0.0;

	(void)state;
	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	for (uint64_t seed = 3; seed < 7; seed++) {
		config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_DEFORMED);
		run(&cfg, &tr, NOISE_SD, QUANT, seed, &def);
		config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
		run(&cfg, &tr, NOISE_SD, QUANT, seed, &st);
		print_message("seed %d: singular stretch max tip error: undistorted %.4f m, "
			      "deformed %.4f m\n", (int)seed, st.max_err_sing, def.max_err_sing);
		assert_int_equal(st.valid, st.steps);
		assert_int_equal(st.lost, 0);
		assert_int_equal(st.closure_bad, 0);
		assert_int_equal(st.nonfinite, 0);
		assert_true(st.singular > 0);
		assert_true(st.max_err_after < 0.01);
		assert_true(st.max_err_sing < 0.06);
		assert_true(st.max_err_sing < 0.2 * def.max_err_sing);
		worst = fmax(worst, st.max_err_sing);
	}
	print_message("undistorted output, worst of 4 draws: %.4f m\n", worst);
}

/* A model whose pins are off the truth by up to 5 mm: sound, if less
 * accurate; near the toggle a few mm of length bias is a large angle. */
static void test_model_error(void **state)
{
	struct bkd_config cfg;
	struct trace tr;
	struct stats st;

	(void)state;
	for (uint64_t pins = 1; pins <= 3; pins++) {
		make_truth(&tr, 0.005, 100 + pins);
		dig_cycle(&tr);
		config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
		run(&cfg, &tr, NOISE_SD, QUANT, pins, &st);
		print_stats("5 mm pin error, dig cycle", &st);
		assert_int_equal(st.valid, st.steps);
		assert_int_equal(st.reseeded, 1);
		assert_int_equal(st.lost, 0);
		assert_int_equal(st.closure_bad, 0);
		assert_true(st.max_err < 0.05);

		toggle_approach(&tr);
		run(&cfg, &tr, NOISE_SD, QUANT, pins, &st);
		print_stats("5 mm pin error, toggle approach", &st);
		assert_int_equal(st.nonfinite, 0);
		assert_int_equal(st.lost, 0);
		assert_int_equal(st.closure_bad, 0);
		assert_int_equal(st.reseeded, 1);
		assert_true(st.valid == st.steps);
		assert_true(st.max_err < 0.5);
		assert_true(st.max_err_after < 0.05);
	}
}

static void assert_finite_estimate(const struct bkd_estimate *e)
{
	assert_true(isfinite(e->boom_angle) && isfinite(e->stick_angle) &&
		    isfinite(e->bucket_angle) && isfinite(e->tip_x) && isfinite(e->tip_y) &&
		    isfinite(e->sigma) && isfinite(e->residual) && isfinite(e->deformation));
}

/*
 * Bad input in the middle of a dig cycle: NaN, infinity, out of stroke,
 * garbage, a jump, lengths that cannot assemble, a reset. Outputs stay
 * finite, bad steps are not VALID, and sound data re-seeds and tracks.
 */
static void test_recovery(void **state)
{
	struct bkd_config cfg;
	struct bkd_tracker t;
	struct trace tr;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	int n, reseeds = 0;
	double worst_after = 0.0;

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	dig_cycle(&tr);
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 5);
	n = (int)(tr.t_end * RATE_HZ);
	for (int i = 0; i < n; i++) {
		struct trace_sample s;
		struct bkd_estimate e;
		double dv[3];
		int phase = i % 200;   /* a fault in each second, steps 50..59 */
		bool fault = phase >= 50 && phase < 60;
		int kind = (i / 200) % 7;

		assert_int_equal(trace_sample_at(&tr.truth, tr.k, tr.n, i / RATE_HZ, 0, 0, &r, &s), 0);
		memcpy(dv, s.dv, sizeof(dv));
		if (fault) {
			switch (kind) {
			case 0: dv[1] = NAN; break;
			case 1: dv[0] = INFINITY; dv[2] = -INFINITY; break;
			case 2: dv[1] = t.model.dv_max[1] + 0.1; break;
			case 3: /* garbage inside the strokes */
				for (int c = 0; c < 3; c++)
					dv[c] = t.model.dv_min[c] + trace_rng_uniform(&r) *
						(t.model.dv_max[c] - t.model.dv_min[c]);
				break;
			case 4: dv[0] -= 0.3; dv[2] += 0.4; break; /* a jump */
			case 5: dv[2] = t.model.dv_min[2]; dv[1] = t.model.dv_max[1]; break;
			default:
				if (phase == 50)
					tracker_reset(&t);
				break;
			}
		}
		tracker_step(&t, dv, &e);
		assert_finite_estimate(&e);
		if (!assembly_in_stroke(&t.model, dv, 0.0)) {
			assert_false(e.flags & BKD_EST_VALID);
			assert_true(e.flags & BKD_EST_OUT_OF_STROKE);
		}
		if (e.flags & BKD_EST_VALID)
			assert_false(e.flags & (BKD_EST_LOST | BKD_EST_NO_ASSEMBLY |
						BKD_EST_OUT_OF_STROKE));
		if (e.flags & BKD_EST_RESEEDED)
			reseeds++;
		if (kind == 6 && phase == 50)
			assert_true(e.flags & BKD_EST_RESEEDED);
		/* 0.2 s after each fault: valid and on the truth again */
		if (phase >= 100) {
			assert_true(e.flags & BKD_EST_VALID);
			worst_after = fmax(worst_after, hypot(e.tip_x - s.tip[0], e.tip_y - s.tip[1]));
		}
	}
	print_message("recovery: %d re-seeds, worst tip error 0.2 s after a fault %.2e m\n",
		      reseeds, worst_after);
	assert_true(reseeds >= 4);
	assert_true(worst_after < 1e-3);
}

/* tracker_reset() in the middle of the toggle hold: the next sound sample
 * re-seeds, tracking carries on in the closure, no loss. */
static void test_reset_at_toggle(void **state)
{
	struct bkd_config cfg;
	struct bkd_tracker t;
	struct trace tr;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	int n, valid_after = 0, reseeds = 0;

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 8);
	n = (int)(tr.t_end * RATE_HZ);
	for (int i = 0; i < n; i++) {
		struct trace_sample s;
		struct bkd_estimate e;
		int sign[BKD_LOOP_COUNT];

		assert_int_equal(trace_sample_at(&tr.truth, tr.k, tr.n, i / RATE_HZ, NOISE_SD,
						 QUANT, &r, &s), 0);
		if (i == (int)(3.2 * RATE_HZ))
			tracker_reset(&t);
		tracker_step(&t, s.dv, &e);
		assert_finite_estimate(&e);
		assert_false(e.flags & BKD_EST_LOST);
		reseeds += !!(e.flags & BKD_EST_RESEEDED);
		if (!(e.flags & BKD_EST_VALID))
			continue;
		linkage_closure(&t.ref, t.th, sign);
		for (int l = 0; l < t.model.front.nclosure; l++)
			assert_int_equal(sign[l], t.model.sign[l]);
		if (i > (int)(3.2 * RATE_HZ)) {
			valid_after++;
			assert_true(hypot(e.tip_x - s.tip[0], e.tip_y - s.tip[1]) < 0.1);
		}
	}
	assert_int_equal(reseeds, 2);
	/* samples past the toggle cannot be assembled, so a few may wait */
	assert_true(valid_after > n - (int)(3.2 * RATE_HZ) - 50);
}

/* The tracker state after tracker_init() never touches the heap. */
static void test_no_allocation(void **state)
{
	struct bkd_config cfg;
	struct bkd_tracker t;
	struct trace dig, tog;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	long calls;

	(void)state;
	/* the counter itself must see a heap call */
	heap_count_begin();
	{
		void *volatile p = malloc(64);

		free(p);
	}
	assert_int_equal(heap_count_end(), 2);

	make_truth(&dig, 0.0, 1);
	dig_cycle(&dig);
	make_truth(&tog, 0.0, 1);
	toggle_approach(&tog);
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 9);

	heap_count_begin();
	for (int i = 0; i < 10000; i++) {
		const struct trace *tr = (i / 1000) % 2 ? &tog : &dig;
		struct trace_sample s;
		struct bkd_estimate e;

		if (trace_sample_at(&tr->truth, tr->k, tr->n, fmod(i / RATE_HZ, tr->t_end),
				    NOISE_SD, QUANT, &r, &s))
			break;
		if (i % 1500 == 700)
			s.dv[0] = NAN;
		if (i % 2500 == 1200)
			tracker_reset(&t);
		tracker_step(&t, s.dv, &e);
	}
	calls = heap_count_end();
	print_message("heap calls in 10000 steps: %ld\n", calls);
	assert_int_equal(calls, 0);
}

/* Same input, same output, bit for bit. */
static void test_deterministic(void **state)
{
	struct bkd_config cfg;
	static struct bkd_tracker a, b;
	struct trace tr;
	struct trace_rng r;
	char err[BKD_ERR_MAX];

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	assert_int_equal(tracker_init(&a, &cfg, err, sizeof(err)), 0);
	assert_int_equal(tracker_init(&b, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 4);
	for (int i = 0; i < (int)(tr.t_end * RATE_HZ); i++) {
		struct trace_sample s;
		struct bkd_estimate ea, eb;

		assert_int_equal(trace_sample_at(&tr.truth, tr.k, tr.n, i / RATE_HZ, NOISE_SD,
						 QUANT, &r, &s), 0);
		tracker_step(&a, s.dv, &ea);
		tracker_step(&b, s.dv, &eb);
		assert_memory_equal(&ea, &eb, sizeof(ea));
	}
}

/* SVD calls a tracker made, by any route. */
static unsigned long svd_calls(const struct bkd_tracker *t)
{
	const struct bkd_sv_counts *c = &t->sv.counts;

	return c->warm + c->no_start + c->not_certified + c->not_converged + c->failed;
}

/*
 * One trace through two trackers, a asked for sigma on every step and b
 * on every tenth only (as the engine asks on status ticks): every step
 * has the same flags, the same pose to rounding (the SVD of b starts
 * from an older v, so the singular stretch may differ in the last bits),
 * and sigma on b's asked-for steps; most of b's steps skipped the SVD.
 */
static void sigma_waits(enum bkd_algorithm alg, enum bkd_output_mode out, bool toggle)
{
	struct bkd_config cfg;
	static struct bkd_tracker a, b;
	struct trace tr;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	int steps;
	double worst = 0.0;

	config(&cfg, alg, out);
	make_truth(&tr, 0.0, 1);
	if (toggle)
		toggle_approach(&tr);
	else
		dig_cycle(&tr);
	assert_int_equal(tracker_init(&a, &cfg, err, sizeof(err)), 0);
	assert_int_equal(tracker_init(&b, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 5);
	steps = (int)(tr.t_end * RATE_HZ);
	for (int i = 0; i < steps; i++) {
		struct trace_sample s;
		struct bkd_estimate ea, eb;
		const double *xa = &ea.boom_angle, *xb = &eb.boom_angle;

		assert_int_equal(trace_sample_at(&tr.truth, tr.k, tr.n, i / RATE_HZ, NOISE_SD,
						 QUANT, &r, &s), 0);
		tracker_need_sigma(&b, i % 10 == 0);
		tracker_step(&a, s.dv, &ea);
		tracker_step(&b, s.dv, &eb);
		assert_int_equal(ea.flags, eb.flags);
		for (int k = 0; k < 5; k++)
			worst = fmax(worst, fabs(xa[k] - xb[k]));
		if (i % 10 == 0)
			worst = fmax(worst, fabs(ea.sigma - eb.sigma));
	}
	print_message("%s/%s on the %s: %lu of %d steps computed sigma; worst difference "
		      "%.2e\n", bkd_algorithm_to_string(alg), bkd_output_mode_to_string(out),
		      toggle ? "toggle" : "dig cycle", svd_calls(&b), steps, worst);
	assert_true(worst <= 1e-9);
	assert_true(svd_calls(&a) == (unsigned long)steps);
	assert_true(svd_calls(&b) < (unsigned long)steps / 2);
}

static void test_sigma_waits(void **state)
{
	(void)state;
	sigma_waits(BKD_ALG_ROBUST, BKD_OUTPUT_DEFORMED, false);
	sigma_waits(BKD_ALG_ROBUST, BKD_OUTPUT_DEFORMED, true);
	sigma_waits(BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED, true);
	sigma_waits(BKD_ALG_NEWTON, BKD_OUTPUT_DEFORMED, false);
}

static void test_init_refuses(void **state)
{
	struct bkd_config cfg;
	struct bkd_tracker t;
	char err[BKD_ERR_MAX];

	(void)state;
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.newton_iterations = 0;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "newton_iterations"));

	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.algorithm = (enum bkd_algorithm)7;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "algorithm"));

	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.sigma_threshold = NAN;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "sigma_threshold"));

	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.pin[BKD_PIN_J][0] = cfg.pin[BKD_PIN_I][0];
	cfg.pin[BKD_PIN_J][1] = cfg.pin[BKD_PIN_I][1];
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "coincide"));

	/* the smoother's span: 0..1 s, never cut short in silence */
	{
		const double bad[] = { -0.01, 1.01, NAN, INFINITY };

		for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
			config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
			cfg.smoothing_window = bad[i];
			assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), -1);
			assert_non_null(strstr(err, "smoothing_window"));
		}
	}
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.smoothing_window = 1.0;
	cfg.rate_hz = 1000.0;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);

	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
}

/*
 * The largest difference of the undistorted bucket angle on the toggle
 * approach from the exact per-sample pose of the true geometry (where the
 * sample assembles), with smoothing_window and motion_noise as given.
 */
static double deviation_from_samples(double window, double motion_noise)
{
	static struct bkd_tracker t;
	struct bkd_config cfg;
	struct trace tr;
	struct trace_rng r;
	char err[BKD_ERR_MAX];
	double dev = 0.0;
	int compared = 0, n;

	make_truth(&tr, 0.0, 1);
	toggle_approach(&tr);
	n = (int)(tr.t_end * RATE_HZ);
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	cfg.smoothing_window = window;
	cfg.motion_noise = motion_noise;
	assert_int_equal(tracker_init(&t, &cfg, err, sizeof(err)), 0);
	trace_rng_seed(&r, 5);
	for (int i = 0; i < n; i++) {
		struct trace_sample s;
		struct bkd_estimate e;
		struct bkd_pose ps;
		double th[BKD_NTH];

		assert_int_equal(trace_sample_at(&tr.truth, tr.k, tr.n, i / RATE_HZ, NOISE_SD, QUANT,
						 &r, &s), 0);
		tracker_step(&t, s.dv, &e);
		if (!(e.flags & BKD_EST_VALID) || !(e.deformation > 0.0) ||
		    (e.flags & BKD_EST_UNRESOLVED))
			continue;
		if (assembly_solve(&t.model, s.dv, th))
			continue;
		{
			struct bkd_params p = t.model.nominal;

			memcpy(p.dv, s.dv, sizeof(p.dv));
			linkage_pose(&t.model, &p, th, &ps);
		}
		dev = fmax(dev, fabs(linkage_wrap(e.bucket_angle - ps.bucket_angle)));
		compared++;
	}
	print_message("smoothing_window %.2f s, motion_noise %g: %d undistorted steps, max |bucket "
		      "angle - per-sample pose| %.2e rad\n", window, motion_noise, compared, dev);
	assert_true(compared > 20);
	return dev;
}

/*
 * [tracker] smoothing_window reaches the undistorted stage's line (the
 * filter off, motion_noise = 0): with 0 (no smoothing) every undistorted
 * output on the toggle approach is the exact per-sample pose; with 0.08 s
 * the outputs there differ from it (the line averages the noise), and
 * with 0.5 s more than with 0.08 s.
 */
static void test_smoothing_window(void **state)
{
	double d0, d1;

	(void)state;
	d0 = deviation_from_samples(0.0, 0.0);
	d1 = deviation_from_samples(0.08, 0.0);
	assert_true(d0 < 1e-9);
	assert_true(d1 > 1e-4);
	assert_true(deviation_from_samples(0.5, 0.0) > d1);
}

/*
 * [tracker] motion_noise reaches the undistorted stage's filter: with
 * the default the outputs differ from the per-sample poses, and the less
 * the motion is allowed to change (a smaller motion_noise) the more the
 * filter averages, so the further they are from them.
 */
static void test_motion_noise(void **state)
{
	double d;

	(void)state;
	d = deviation_from_samples(0.08, 3.0);
	assert_true(d > 1e-4);
	assert_true(deviation_from_samples(0.08, 0.03) > d);
}

/* Lengths driven past the bucket toggle, further than residual_limit from
 * any pose of the true geometry: where the undistorted stage cannot
 * resolve, the deformed pose it falls back to is reported only when it
 * explains the lengths to within residual_limit, and otherwise without
 * Valid. */
static void test_unresolved_never_valid_off_limit(void **state)
{
	struct bkd_config cfg;
	struct bkd_tracker *t = calloc(1, sizeof(*t));
	struct trace tr;
	const double f[3] = { 0.5, 0.25, 0.5 };
	double q[3], tog, dtog[3], dv[3], dir = 0.0;
	char err[BKD_ERR_MAX];
	int unresolved = 0, steps = 0;

	(void)state;
	assert_non_null(t);
	make_truth(&tr, 0.0, 1);
	config(&cfg, BKD_ALG_ROBUST, BKD_OUTPUT_UNDISTORTED);
	assert_int_equal(tracker_init(t, &cfg, err, sizeof(err)), 0);
	assert_int_equal(trace_pose_at_strokes(&tr.truth, f, q), 0);
	assert_int_equal(trace_bucket_toggle(&tr.truth, q[0], q[1], &tog), 0);
	/* at the toggle itself the inverse may refuse by rounding: take the
	 * nearest angle it accepts, a hair to either side */
	{
		int ok = assembly_inverse(&tr.truth, q[0], q[1], tog, dtog, NULL) == 0;

		for (double h = 1e-12; !ok && h < 1e-6; h *= 10.0)
			ok = assembly_inverse(&tr.truth, q[0], q[1], tog + h, dtog, NULL) == 0 ||
			     assembly_inverse(&tr.truth, q[0], q[1], tog - h, dtog, NULL) == 0;
		assert_true(ok);
	}
	/* the toggle is the bucket length's extremum: past it lies the side
	 * no angle reaches */
	for (int s = -1; s <= 1; s += 2)
		if (assembly_inverse(&tr.truth, q[0], q[1], tog + s * 1e-3, dv, NULL) == 0)
			dir = dv[2] < dtog[2] ? 1.0 : -1.0;
	assert_true(dir != 0.0);
	for (int i = -200; i <= 300; i++) {
		struct bkd_estimate e;
		double fed[3] = { dtog[0], dtog[1], dtog[2] + dir * 5e-4 * i };

		if (!assembly_in_stroke(&tr.truth, fed, 0.0))
			break;
		tracker_step(t, fed, &e);
		steps++;
		unresolved += (e.flags & BKD_EST_UNRESOLVED) != 0;
		if (e.flags & BKD_EST_VALID) {
			assert_int_equal(assembly_inverse(&tr.truth, e.boom_angle, e.stick_angle,
							  e.bucket_angle, dv, NULL), 0);
			for (int k = 0; k < 3; k++)
				assert_true(fabs(dv[k] - fed[k]) <= cfg.residual_limit);
		}
	}
	print_message("past the toggle: %d steps, %d unresolved\n", steps, unresolved);
	assert_true(steps > 250);
	assert_true(unresolved > 0);
	free(t);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_init_refuses),
		cmocka_unit_test(test_newton_dig_cycle),
		cmocka_unit_test(test_robust_dig_cycle),
		cmocka_unit_test(test_newton_toggle),
		cmocka_unit_test(test_unresolved_never_valid_off_limit),
		cmocka_unit_test(test_robust_toggle),
		cmocka_unit_test(test_undistorted_toggle),
		cmocka_unit_test(test_model_error),
		cmocka_unit_test(test_recovery),
		cmocka_unit_test(test_reset_at_toggle),
		cmocka_unit_test(test_no_allocation),
		cmocka_unit_test(test_deterministic),
		cmocka_unit_test(test_sigma_waits),
		cmocka_unit_test(test_smoothing_window),
		cmocka_unit_test(test_motion_noise),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
