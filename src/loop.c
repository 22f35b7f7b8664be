// SPDX-License-Identifier: MIT
/*
 * loop.c - live mode's event loop (epoll + timerfd + signalfd), in the
 * manner of CANopenLinux's CO_epoll_interface.c: the loop knows file
 * descriptors and time, canbus.c knows sockets, the engine knows neither.
 *
 * The tick timer is a one-shot TFD_TIMER_ABSTIME timer on CLOCK_REALTIME,
 * re-armed at the next grid point engine_tick_time(k) after each wake-up.
 * Which ticks are due is decided from the clock, not from the timer's
 * expiration count, so a late wake-up runs every missed tick in order
 * (sched.c). TFD_TIMER_CANCEL_ON_SET wakes us when the clock is set.
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "bucketd/canbus.h"
#include "bucketd/clock.h"
#include "bucketd/engine.h"
#include "bucketd/log.h"
#include "bucketd/loop.h"
#include "bucketd/notify.h"
#include "bucketd/sched.h"

#ifndef TFD_TIMER_CANCEL_ON_SET
#define TFD_TIMER_CANCEL_ON_SET (1 << 1)
#endif

/* Most frames read per wake-up before the ticks get their turn. */
#define DRAIN_MAX 4096
/* Longest epoll sleep: retries of a lost interface and the watchdog need
 * no finer granularity than this. */
#define MAX_SLEEP_MS 100
/* Outputs of a tick older than this when it runs are computed but not
 * sent: after a long stall, seconds of stale positions in one burst would
 * only flood the bus; the rolling counters show consumers the gap. Below
 * it every output goes out, late, so the bus carries what a replay of
 * the input writes (ordinary scheduling delays are far shorter). */
#define MAX_SEND_LATE_US BKD_US_PER_S
/* A STATUS= line: within BKD_NOTIFY_MSG_MAX with READY=1 before it. */
#define STATUS_MAX (BKD_NOTIFY_MSG_MAX - 32)

struct live {
	const struct bkd_options *opts;
	struct bkd_engine *engine;  /* the one running */
	struct bkd_engine *spare;   /* the one a reload builds into */
	struct bkd_config cfg;      /* the running engine's configuration */
	bool engine_ok;
	struct bkd_canbus bus;
	struct bkd_sched sched;
	struct bkd_notify notify;
	int ep, tfd, sfd;
	uint64_t armed_t;           /* time the timer is set for, 0: none */
	uint64_t guard_us;          /* a tick runs this long after its grid time */
	bool running;
	uint64_t frames_sent;
	uint64_t late_unsent;       /* outputs of ticks run too late to send */
	struct bkd_ratelimit drop_rl;
	struct bkd_ratelimit catchup_rl;
	uint64_t logged_gaps;
	uint64_t logged_steps;
	uint64_t reopens_seen;      /* bus.reopens the engine has been told of */
};

static uint64_t mono_us(void)
{
	return bkd_clock_us(CLOCK_MONOTONIC);
}

static uint64_t real_us(void)
{
	return bkd_clock_us(CLOCK_REALTIME);
}

/* ------------------------------------------------------------ scheduler */

static uint64_t op_tick_time(void *ctx, uint64_t k)
{
	struct live *l = ctx;

	return engine_tick_time(l->engine, k);
}

static uint64_t op_index_at_or_after(void *ctx, uint64_t t_us)
{
	struct live *l = ctx;

	return engine_tick_index_at_or_after(l->engine, t_us);
}

static void status_line(const struct live *l, char *buf, size_t len);

/* The address claim's changes: to the log, and to STATUS= at once. */
static void report_note(struct live *l)
{
	struct bkd_j1939_note n;
	char status[STATUS_MAX];
	bool any = false;

	while (engine_take_j1939_note(l->engine, &n)) {
		log_j1939_note(&n.ac, n.count, n.t_us - n.since_us, "");
		any = true;
	}
	if (!any)
		return;
	status_line(l, status, sizeof(status));
	notify_status(&l->notify, mono_us(), status);
}

static void op_feed(void *ctx, const struct bkd_stamped_frame *sf)
{
	struct live *l = ctx;

	engine_on_frame(l->engine, sf);
	report_note(l);
}

static void op_tick(void *ctx, uint64_t k)
{
	struct live *l = ctx;
	struct bkd_frame out[BKD_ENGINE_MAX_OUT];
	uint64_t now = mono_us();
	size_t i, n;

	engine_note_bus(l->engine, &(struct bkd_bus_tally){
		.tx_dropped = l->bus.tx_dropped,
		.late_unsent = l->late_unsent,
		.rx_dropped = l->bus.rx_kernel_drops,
	});
	n = engine_on_tick(l->engine, k, out);
	report_note(l);
	if (n && real_us() > engine_tick_time(l->engine, k) + MAX_SEND_LATE_US) {
		l->late_unsent += n;
		return;
	}
	for (i = 0; i < n; i++) {
		int rc = canbus_send(&l->bus, &out[i], now);

		if (rc == 0) {
			l->frames_sent++;
		} else if (rc > 0 && canbus_is_open(&l->bus)) {
			log_ratelimited(&l->drop_rl, now, BKD_LOG_WARNING,
					"%s: send queue full, output frames dropped (%llu so far)",
					l->bus.ifname, (unsigned long long)l->bus.tx_dropped);
		}
	}
}

static void op_clock_step(void *ctx, uint64_t t_us)
{
	struct live *l = ctx;

	engine_clock_step(l->engine, t_us);
}

static const struct bkd_sched_ops live_ops = {
	.tick_time = op_tick_time,
	.tick_index_at_or_after = op_index_at_or_after,
	.feed = op_feed,
	.tick = op_tick,
	.clock_step = op_clock_step,
};

/* ------------------------------------------------------------ helpers */

static void status_line(const struct live *l, char *buf, size_t len)
{
	const struct bkd_estimate *est = engine_last_estimate(l->engine);
	const struct bkd_counters *c = engine_counters(l->engine);
	uint8_t stale = engine_stale_mask(l->engine);
	const struct j1939_ac *ac = engine_j1939_ac(l->engine);
	char stale_txt[32] = "none";
	size_t used = 0;

	for (int cyl = 0; cyl < BKD_CYL_COUNT && stale; cyl++)
		if (stale & BKD_STALE_BIT(cyl))
			used += (size_t)snprintf(stale_txt + used, sizeof(stale_txt) - used, "%s%s",
						 used ? " " : "", bkd_cyl_to_string((enum bkd_cyl)cyl));
	/* The bus's trouble too: outputs the kernel would not queue (ENOBUFS:
	 * a bus without ACK, bus off), outputs too late to send, frames the
	 * kernel dropped on receive (SO_RXQ_OVFL), CAN FD frames, log lines
	 * a stalled journal cost. */
	snprintf(buf, len,
		 "J1939 0x%02X %s; %s %s; sigma %.3f%s%s; stale %s; in %u, out %llu, rejected %lu, unknown %u, "
		 "error frames %u, reseeds %u; tx dropped %llu, late unsent %llu, "
		 "kernel rx drops %llu, fd %llu; clock steps %llu; log dropped %llu",
		 j1939_ac_address(ac), j1939_ac_state_name(ac->state),
		 l->bus.ifname, canbus_is_open(&l->bus) ? "up" : "down", est->sigma,
		 (est->flags & BKD_EST_SINGULAR) ? ", singular" : "",
		 (est->flags & BKD_EST_VALID) ? ", valid" : ", INVALID", stale_txt, c->frames_in,
		 (unsigned long long)l->frames_sent, (unsigned long)engine_rejected_total(c),
		 c->unknown_id, c->error_frames, c->reseeds,
		 (unsigned long long)l->bus.tx_dropped, (unsigned long long)l->late_unsent,
		 (unsigned long long)l->bus.rx_kernel_drops, (unsigned long long)l->bus.rx_fd,
		 (unsigned long long)l->sched.steps, (unsigned long long)log_dropped());
}

/* Arm the timer on the next pending tick, unless it already is: frames
 * wake the loop far more often than ticks, and each re-arm is a syscall. */
static int arm_timer(struct live *l)
{
	uint64_t t = sched_next_time(&l->sched) + l->guard_us;
	struct itimerspec its = { .it_value = bkd_us_to_timespec(t) };

	if (t == l->armed_t)
		return 0;
	for (int tries = 0; tries < 2; tries++) {
		uint64_t exp;

		if (timerfd_settime(l->tfd, TFD_TIMER_ABSTIME | TFD_TIMER_CANCEL_ON_SET, &its, NULL) == 0) {
			l->armed_t = t;
			return 0;
		}
		if (errno != ECANCELED)
			break;
		/* The clock was set since the timer last fired: the kernel
		 * refuses to re-arm until the cancellation is read. The
		 * scheduler sees the step itself at the next wake-up. */
		if (read(l->tfd, &exp, sizeof(exp)) < 0 && errno != ECANCELED && errno != EAGAIN)
			break;
	}
	log_err("timerfd_settime: %s", strerror(errno));
	return -1;
}

/* BKD_SCHED_MAX_CATCHUP_S in ticks of e's grid. */
static uint64_t catchup_ticks(const struct bkd_engine *e)
{
	return engine_tick_index_at_or_after(e, engine_tick_time(e, 0) + BKD_SCHED_MAX_CATCHUP_S * BKD_US_PER_S);
}

/*
 * The kernel stamps a frame when the driver hands it over and queues it
 * to our socket a little later (softirq; on a loaded or emulated machine,
 * milliseconds later). A tick served the instant its time comes could
 * miss a frame stamped just before it, which a replay of the same input
 * would feed before that tick. So a tick T runs as soon as the socket
 * proves that every frame stamped <= T is in: a frame stamped after T has
 * arrived (a socket delivers in order). Only when the bus stays silent
 * does the clock decide, a guard time after T: one period
 * (sched_run_due()).
 */
static uint64_t guard_for(const struct bkd_engine *e)
{
	return engine_tick_time(e, 1) - engine_tick_time(e, 0);
}

static void apply_filters(struct live *l)
{
	struct bkd_filter f[BKD_CANBUS_MAX_FILTERS + 1];
	size_t n = engine_filters(l->engine, f, BKD_CANBUS_MAX_FILTERS + 1);

	canbus_set_filters(&l->bus, f, n);
}

static void drain(struct live *l)
{
	struct bkd_stamped_frame sf;
	uint64_t now = mono_us();
	int i;

	for (i = 0; i < DRAIN_MAX; i++) {
		if (canbus_recv(&l->bus, &sf, now) != 1)
			return;
		sched_offer(&l->sched, &sf);
	}
}

static void reload(struct live *l)
{
	struct bkd_config cfg;
	const char *source;
	char err[BKD_ERR_MAX];
	struct bkd_engine *old;
	double old_rate = l->cfg.rate_hz;
	char status[STATUS_MAX];

	notify_reloading(&l->notify, mono_us());
	if (options_load_config(l->opts, &cfg, &source, err, sizeof(err)) ||
	    engine_init(l->spare, &cfg, err, sizeof(err))) {
		log_warn("SIGHUP: configuration refused, keeping the running one: %s", err);
		status_line(l, status, sizeof(status));
		notify_reloaded(&l->notify, mono_us(), status);
		return;
	}
	old = l->engine;
	l->engine = l->spare;
	l->spare = old;
	l->cfg = cfg;
	/* A new rate is a new grid; the held frames stay held for it. */
	if (cfg.rate_hz != old_rate) {
		l->sched.max_catchup = catchup_ticks(l->engine);
		l->guard_us = guard_for(l->engine);
		sched_start(&l->sched, engine_tick_index_at_or_after(l->engine,
								     real_us()));
	}
	apply_filters(l);
	log_notice("SIGHUP: configuration reloaded from %s (%s, %.0f Hz); tracker re-seeds",
		   source, cfg.name, cfg.rate_hz);
	if (!cfg.calibrated)
		log_warn("%s: %s", source, BKD_UNCALIBRATED_NOTE);
	status_line(l, status, sizeof(status));
	notify_reloaded(&l->notify, mono_us(), status);
}

static int handle_signals(struct live *l)
{
	struct signalfd_siginfo si;

	while (read(l->sfd, &si, sizeof(si)) == (ssize_t)sizeof(si)) {
		switch (si.ssi_signo) {
		case SIGTERM:
		case SIGINT:
			log_info("%s: stopping", si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
			l->running = false;
			break;
		case SIGHUP:
			reload(l);
			break;
		}
	}
	return 0;
}

static int add_fd(int ep, int fd)
{
	struct epoll_event ev = { .events = EPOLLIN, .data.fd = fd };

	return epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev);
}

void loop_signals(sigset_t *set)
{
	sigemptyset(set);
	sigaddset(set, SIGTERM);
	sigaddset(set, SIGINT);
	sigaddset(set, SIGHUP);
}

static int setup(struct live *l, const struct bkd_config *cfg)
{
	char err[BKD_ERR_MAX];
	sigset_t sigs;

	l->ep = l->tfd = l->sfd = -1;
	l->engine = calloc(1, sizeof(*l->engine));
	l->spare = calloc(1, sizeof(*l->spare));
	if (!l->engine || !l->spare) {
		log_err("out of memory");
		return -1;
	}
	if (engine_init(l->engine, cfg, err, sizeof(err))) {
		log_err("engine: %s", err);
		return -1;
	}
	l->cfg = *cfg;
	l->engine_ok = true;
	if (canbus_init(&l->bus, l->opts->interface, err, sizeof(err))) {
		log_err("-i: %s", err);
		return -1;
	}
	apply_filters(l);

	/* Blocked since main() (loop_signals()); pending ones are read
	 * from the signalfd at the first wake-up. */
	loop_signals(&sigs);
	if (sigprocmask(SIG_BLOCK, &sigs, NULL) < 0 ||
	    (l->sfd = signalfd(-1, &sigs, SFD_NONBLOCK | SFD_CLOEXEC)) < 0) {
		log_err("signalfd: %s", strerror(errno));
		return -1;
	}
	l->tfd = timerfd_create(CLOCK_REALTIME, TFD_NONBLOCK | TFD_CLOEXEC);
	if (l->tfd < 0) {
		log_err("timerfd_create: %s", strerror(errno));
		return -1;
	}
	l->ep = epoll_create1(EPOLL_CLOEXEC);
	if (l->ep < 0 || add_fd(l->ep, l->sfd) < 0 || add_fd(l->ep, l->tfd) < 0) {
		log_err("epoll: %s", strerror(errno));
		return -1;
	}
	sched_init(&l->sched, &live_ops, l, catchup_ticks(l->engine));
	l->guard_us = guard_for(l->engine);
	sched_start(&l->sched, engine_tick_index_at_or_after(l->engine, real_us()));
	ratelimit_init(&l->drop_rl, 60u * BKD_US_PER_S);
	ratelimit_init(&l->catchup_rl, 60u * BKD_US_PER_S);
	notify_init(&l->notify, mono_us());
	return 0;
}

static void teardown(struct live *l)
{
	canbus_close(&l->bus);
	if (l->ep >= 0)
		close(l->ep);
	if (l->tfd >= 0)
		close(l->tfd);
	if (l->sfd >= 0)
		close(l->sfd);
	free(l->engine);
	free(l->spare);
}

static void after_ticks(struct live *l, uint64_t ran, uint64_t now)
{
	/* A tick or two late is scheduling jitter; a tenth of a second is a
	 * stall worth a (rate-limited) warning. Both are caught up in order. */
	if (ran > 1 && (double)(ran - 1) >= l->cfg.rate_hz / 10)
		log_ratelimited(&l->catchup_rl, now, BKD_LOG_WARNING,
				"late by %llu ticks: ran them in order, outputs older than %u ms not "
				"sent (%llu late wake-ups, %llu outputs unsent so far)",
				(unsigned long long)(ran - 1), MAX_SEND_LATE_US / 1000u,
				(unsigned long long)l->sched.catchups,
				(unsigned long long)l->late_unsent);
	if (l->sched.gaps != l->logged_gaps) {
		log_warn("no tick for more than %d s (a stall or a clock step): tick grid restarted",
			 BKD_SCHED_MAX_CATCHUP_S);
		l->logged_gaps = l->sched.gaps;
	}
	if (l->sched.steps != l->logged_steps) {
		log_warn("CLOCK_REALTIME stepped by more than %u ms: tick grid restarted, samples "
			 "stamped on the old clock dropped (%llu steps, %llu frames stamped ahead, "
			 "%llu before a step so far)",
			 BKD_SCHED_STEP_US / 1000u, (unsigned long long)l->sched.steps,
			 (unsigned long long)l->sched.future, (unsigned long long)l->sched.before_step);
		l->logged_steps = l->sched.steps;
	}
}

/* Read the events of one wake-up: signals, and the timer's expiration. */
static void handle_events(struct live *l, const struct epoll_event *evs, int n)
{
	for (int i = 0; i < n; i++) {
		if (evs[i].data.fd == l->sfd) {
			handle_signals(l);
		} else if (evs[i].data.fd == l->tfd) {
			uint64_t exp;

			/* The count is not used: due ticks come from the
			 * clock. ECANCELED: the clock was set, which
			 * disarmed the timer; arm it again. */
			if (read(l->tfd, &exp, sizeof(exp)) < 0) {
				if (errno == ECANCELED)
					l->armed_t = 0;
				else if (errno != EAGAIN)
					log_debug("timerfd read: %s", strerror(errno));
			}
		}
	}
}

/* Drain the socket, then run the due ticks; frames stamped after a due
 * tick wait in the scheduler. The clock is read before the drain: a
 * frame stamped a guard before this reading is in the socket by now, so
 * the drain gets it; read after the drain, a preemption between the two
 * could let the clock run a tick whose frames were queued after the drain
 * ended. */
static void drain_and_tick(struct live *l)
{
	char status[STATUS_MAX];
	uint64_t rt = real_us(), mono = mono_us(), now, ran = 0;

	/* The frames are judged against this reading, not the last loop's. */
	bool stepped = sched_see_clock(&l->sched, rt, mono);

	drain(l);
	now = mono_us();
	if (!stepped)
		ran = sched_run_due(&l->sched, l->guard_us);
	after_ticks(l, ran, now);
	/* Only ticks that ran prove the daemon works: a loop that wakes but
	 * runs none (a clock it cannot follow) must let the watchdog fire. */
	if (ran)
		notify_watchdog(&l->notify, now);
	if (notify_status_due(&l->notify, now)) {
		status_line(l, status, sizeof(status));
		notify_status(&l->notify, now, status);
	}
}

static void log_stopped(const struct live *l)
{
	char status[STATUS_MAX];

	status_line(l, status, sizeof(status));
	log_info("stopped: %s; %llu output frames dropped, %llu not sent for being late, "
		 "%llu input frames lost in the kernel, %llu reads cut short, %llu log lines dropped",
		 status, (unsigned long long)l->bus.tx_dropped,
		 (unsigned long long)l->late_unsent,
		 (unsigned long long)l->bus.rx_kernel_drops,
		 (unsigned long long)l->bus.rx_truncated, (unsigned long long)log_dropped());
	log_info("ticks: %llu run, %llu late wake-ups (at most %llu ticks at once), "
		 "%llu frames held for a pending tick, %llu late frames, %llu grid restarts, "
		 "%llu clock steps, %llu frames stamped ahead of the clock, %llu before a step",
		 (unsigned long long)l->sched.ticks, (unsigned long long)l->sched.catchups,
		 (unsigned long long)l->sched.max_run, (unsigned long long)l->sched.held_total,
		 (unsigned long long)l->sched.late, (unsigned long long)l->sched.gaps,
		 (unsigned long long)l->sched.steps, (unsigned long long)l->sched.future,
		 (unsigned long long)l->sched.before_step);
}

int loop_run(const struct bkd_options *o, const struct bkd_config *cfg, const char *source)
{
	struct live *l = calloc(1, sizeof(*l));
	struct epoll_event evs[4];
	char status[STATUS_MAX];
	bool ready = false;
	int rc = BKD_EXIT_FAILURE;

	if (!l) {
		log_err("out of memory");
		return BKD_EXIT_FAILURE;
	}
	l->opts = o;
	if (setup(l, cfg))
		goto out;
	log_info("live on %s: %s from %s, %.0f Hz, %s", o->interface, cfg->name, source,
		 cfg->rate_hz, bkd_algorithm_to_string(cfg->algorithm));
	/* From here the tick thread logs: never block it on a stalled
	 * journal (log.h); the stop summary below is written blocking. */
	if (log_set_nonblocking(true))
		log_warn("stderr: cannot make it non-blocking: %s", strerror(errno));
	l->running = true;
	while (l->running) {
		uint64_t now = mono_us();
		int n;

		if (canbus_service(&l->bus, now)) {
			if (add_fd(l->ep, l->bus.fd) < 0)
				log_warn("epoll: %s", strerror(errno));
			/* the interface is back: claim the address again */
			if (l->bus.reopens != l->reopens_seen) {
				l->reopens_seen = l->bus.reopens;
				engine_bus_reset(l->engine);
			}
		}
		if (arm_timer(l))
			goto out;
		if (!ready) {
			/* READY only now: the loop is about to wait for its
			 * first tick, whatever the state of the bus. */
			status_line(l, status, sizeof(status));
			notify_ready(&l->notify, now, status);
			ready = true;
		}
		n = epoll_wait(l->ep, evs, 4, MAX_SLEEP_MS);
		if (n < 0 && errno != EINTR) {
			log_err("epoll_wait: %s", strerror(errno));
			goto out;
		}
		handle_events(l, evs, n);
		drain_and_tick(l);
	}
	rc = BKD_EXIT_OK;
out:
	log_set_nonblocking(false);
	notify_stopping(&l->notify);
	if (l->engine_ok) {
		engine_flush_j1939_notes(l->engine);
		report_note(l);
		log_stopped(l);
	}
	teardown(l);
	free(l);
	return rc;
}
