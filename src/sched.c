// SPDX-License-Identifier: MIT
/*
 * sched.c - the tick scheduler of docs/architecture.md (pure).
 *
 * Both modes reduce to two questions asked of the same code: "may this
 * frame go to the engine yet?" and "which ticks are due?". Keeping them
 * here, away from epoll and stdio, is what lets a replay reproduce a live
 * run and lets the tests check the ordering without a CAN bus.
 */
#include <string.h>

#include "bucketd/sched.h"

void sched_init(struct bkd_sched *s, const struct bkd_sched_ops *ops, void *ctx,
		uint64_t max_catchup)
{
	memset(s, 0, sizeof(*s));
	s->ops = ops;
	s->ctx = ctx;
	s->max_catchup = max_catchup ? max_catchup : 1;
}

void sched_start(struct bkd_sched *s, uint64_t k)
{
	s->started = true;
	s->next_k = k;
}

uint64_t sched_next_time(const struct bkd_sched *s)
{
	return s->ops->tick_time(s->ctx, s->next_k);
}

static void feed(struct bkd_sched *s, const struct bkd_stamped_frame *sf)
{
	s->fed++;
	s->ops->feed(s->ctx, sf);
}

static void feed_held_through(struct bkd_sched *s, uint64_t t_us)
{
	while (s->count && s->held[s->head].t_us <= t_us) {
		feed(s, &s->held[s->head]);
		s->head = (s->head + 1) % BKD_SCHED_HOLD;
		s->count--;
	}
}

void sched_flush_held(struct bkd_sched *s)
{
	feed_held_through(s, UINT64_MAX);
}

void sched_offer(struct bkd_sched *s, const struct bkd_stamped_frame *sf)
{
	uint64_t pending;

	if (s->clocks_seen && sf->t_us > s->real_us + BKD_SCHED_STEP_US) {
		s->future++;
		return;
	}
	if (sf->t_us < s->floor_us) {
		s->before_step++;
		return;
	}
	if (sf->t_us > s->newest_t)
		s->newest_t = sf->t_us;
	if (!s->started)
		sched_start(s, s->ops->tick_index_at_or_after(s->ctx, sf->t_us));
	pending = sched_next_time(s);
	/* Frames must reach the engine in arrival order: while older frames
	 * wait, a new one waits behind them even if it could go now. */
	if (sf->t_us <= pending && s->count == 0) {
		if (s->next_k > 0 && sf->t_us <= s->ops->tick_time(s->ctx, s->next_k - 1))
			s->late++;
		feed(s, sf);
		return;
	}
	if (s->count == BKD_SCHED_HOLD) {
		/* Ticks are so late that the ring is full: keep the order and
		 * the newest data, at the cost of feeding the oldest early. */
		s->overflow++;
		feed(s, &s->held[s->head]);
		s->head = (s->head + 1) % BKD_SCHED_HOLD;
		s->count--;
	}
	s->held[(s->head + s->count) % BKD_SCHED_HOLD] = *sf;
	s->count++;
	s->held_total++;
}

/* Run ticks next_k .. last (inclusive), each after the frames that belong
 * before it; restart the grid if that is more than max_catchup ticks. */
static uint64_t run_to(struct bkd_sched *s, uint64_t last, uint64_t restart_k)
{
	uint64_t n, run = 0;

	if (last < s->next_k)
		return 0;
	n = last - s->next_k + 1;
	if (n > s->max_catchup) {
		s->gaps++;
		/* The held frames belong to the old part of the grid: give them
		 * to the engine now rather than drop them. */
		feed_held_through(s, s->ops->tick_time(s->ctx, last));
		s->next_k = restart_k;
		return 0;
	}
	while (s->next_k <= last) {
		feed_held_through(s, s->ops->tick_time(s->ctx, s->next_k));
		s->ops->tick(s->ctx, s->next_k);
		s->next_k++;
		s->ticks++;
		run++;
	}
	if (run > 1)
		s->catchups++;
	if (run > s->max_run)
		s->max_run = run;
	/* Frames that waited for these ticks and now lie before the next
	 * pending one may go right away. */
	feed_held_through(s, s->ops->tick_time(s->ctx, s->next_k));
	return run;
}

uint64_t sched_run_through(struct bkd_sched *s, uint64_t now_us)
{
	uint64_t k;

	if (!s->started)
		return 0;
	/* The tick at or after now is either exactly now (due) or later. */
	k = s->ops->tick_index_at_or_after(s->ctx, now_us);
	if (s->ops->tick_time(s->ctx, k) > now_us) {
		if (k == 0)
			return 0;
		k--;
	}
	/* The clock stepped back by more than max_catchup ticks (NTP, an
	 * operator): waiting for it to catch up would stop the outputs, so
	 * the grid restarts at the next tick after now. */
	if (k + 1 < s->next_k && s->next_k - (k + 1) > s->max_catchup) {
		s->gaps++;
		sched_flush_held(s); /* stamped on the old clock */
		s->next_k = k + 1;
		return 0;
	}
	/* A jump forward: the next tick after now starts the new grid. */
	return run_to(s, k, k + 1);
}

void sched_clock_step(struct bkd_sched *s, uint64_t t_us)
{
	s->steps++;
	sched_flush_held(s);
	if (s->ops->clock_step)
		s->ops->clock_step(s->ctx, t_us);
	s->newest_t = 0;
	s->started = true;
	s->next_k = s->ops->tick_index_at_or_after(s->ctx, t_us);
}

bool sched_see_clock(struct bkd_sched *s, uint64_t real_us, uint64_t mono_us)
{
	uint64_t offset = real_us - mono_us; /* mod 2^64: only differences count */
	uint64_t moved = offset - s->offset_us;
	bool stepped = s->clocks_seen && moved > BKD_SCHED_STEP_US &&
		       -moved > BKD_SCHED_STEP_US; /* either way */

	s->clocks_seen = true;
	s->real_us = real_us;
	s->offset_us = offset;
	if (stepped) {
		sched_clock_step(s, real_us);
		/* a frame of the new clock is stamped at most a wake-up
		 * (BKD_SCHED_STEP_US) before this reading */
		s->floor_us = real_us > BKD_SCHED_STEP_US ? real_us - BKD_SCHED_STEP_US : 0;
	}
	return stepped;
}

uint64_t sched_run_due(struct bkd_sched *s, uint64_t guard_us)
{
	uint64_t by_clock = s->real_us > guard_us ? s->real_us - guard_us : 0;
	uint64_t by_bus = s->newest_t ? s->newest_t - 1 : 0;

	return sched_run_through(s, by_bus > by_clock ? by_bus : by_clock);
}

uint64_t sched_run_live(struct bkd_sched *s, uint64_t real_us, uint64_t mono_us,
			uint64_t guard_us)
{
	if (sched_see_clock(s, real_us, mono_us))
		return 0;
	return sched_run_due(s, guard_us);
}

uint64_t sched_run_before(struct bkd_sched *s, uint64_t t_us)
{
	uint64_t k;

	if (!s->started)
		return 0;
	k = s->ops->tick_index_at_or_after(s->ctx, t_us); /* first tick >= t: not due */
	if (k == 0)
		return 0;
	return run_to(s, k - 1, k);
}
